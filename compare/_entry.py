"""The `compare` program: Ctrl-C or SIGTERM while the modules are still being imported (the
first few tenths of a second) ends it quietly with status 130 / 143, as later ones do."""
import signal
import sys


def _terminated(signum, frame):
    raise SystemExit(128 + signum)


def main():
    try:
        signal.signal(signal.SIGTERM, _terminated)
    except ValueError:
        pass
    try:
        from .cli import main as cli_main
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        sys.exit(130)
    sys.exit(cli_main())
