"""The `compare` program: Ctrl-C or SIGTERM while the modules are still being imported (the
first second or so) ends it quietly with status 130 / 143, as later ones do.

During the imports Ctrl-C is only recorded, and acted on once they are done: a
KeyboardInterrupt raised inside the import machinery can land in one of importlib's weakref
callbacks, where Python prints it as an "Exception ignored" traceback and carries on
(CI, 2026-12-17: Ctrl-C 0.25 s after the start)."""
import signal
import sys


def _terminated(signum, frame):
    raise SystemExit(128 + signum)


def main():
    interrupted = []
    try:
        signal.signal(signal.SIGTERM, _terminated)
        previous = signal.signal(signal.SIGINT, lambda signum, frame: interrupted.append(signum))
    except ValueError:      # not the main thread: nothing to defer
        previous = None
    try:
        from .cli import main as cli_main
    except KeyboardInterrupt:
        interrupted.append(signal.SIGINT)
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
    if interrupted:
        print("interrupted", file=sys.stderr)
        sys.exit(130)
    sys.exit(cli_main())
