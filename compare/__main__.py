"""`python -m compare` is the `compare` program (compare._entry: Ctrl-C during the imports
ends it quietly too)."""
from ._entry import main

main()
