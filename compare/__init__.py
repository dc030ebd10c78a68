"""compare: the command line `compare` (compare.cli) and everything that writes files: both
models on a scene side by side (run), speed against error (convergence), many variants
(sweep), the matching of the two models (match), figures, the report, VTK, and the output
policy (outputs). It sits on top: it imports radial and fem2d, neither imports it."""
