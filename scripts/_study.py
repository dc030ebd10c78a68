"""What the study scripts of the consistent variant share: a patched copy of the package in a
temporary folder (the shipped kernel stays as it is), and how a script ends on bad input (one
line, exit 2) or on Ctrl-C / SIGTERM (exit 130 / 143, the temporary folder gone)."""
import contextlib
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


class StudyInputError(ValueError):
    """A bad argument of a study script: its message says which and what is allowed."""


class StudyOutOfDate(RuntimeError):
    """The kernel no longer has the text a study patches: the study needs updating (exit 1)."""


@contextlib.contextmanager
def patched_package(replacements=(), patch=None):
    """A copy of radial/ in a temporary folder with `patch` (a unified diff, git apply) and the
    (old, new) text `replacements` in radial/consistent.py applied, each old text found exactly
    once. Yields (folder, environment): run Python there with cwd=folder and env=environment
    (its own numba cache), so that it imports the copy."""
    with tempfile.TemporaryDirectory() as tmp:
        shutil.copytree(ROOT / "radial", Path(tmp) / "radial", ignore=shutil.ignore_patterns("__pycache__"))
        if patch is not None:
            r = subprocess.run(["git", "apply", str(patch)], cwd=tmp, capture_output=True, text=True)
            if r.returncode != 0:
                raise StudyOutOfDate(f"{Path(patch).name} no longer applies to radial/ "
                                     f"({r.stderr.strip().splitlines()[-1] if r.stderr.strip() else 'git apply failed'}); "
                                     "the study's patch needs updating")
        if replacements:
            f = Path(tmp) / "radial" / "consistent.py"
            text = f.read_text()
            for old, new in replacements:
                if text.count(old) != 1:
                    raise StudyOutOfDate(f"radial/consistent.py has changed: {old[:60]!r} is found "
                                       f"{text.count(old)} times, not once; the study's patch needs updating")
                text = text.replace(old, new)
            f.write_text(text)
        yield tmp, {**os.environ, "PYTHONPATH": tmp, "NUMBA_CACHE_DIR": os.path.join(tmp, "cache")}


def indices(text, n, what):
    """Comma-separated indices into a list of n (the --cases / --forms of the scripts)."""
    try:
        out = [int(i) for i in text.split(",")]
    except ValueError:
        out = None
    if not out or any(not 0 <= i < n for i in out):
        raise StudyInputError(f"{what} = {text!r}: it must be indices from 0 to {n - 1}, comma-separated")
    return out


def run(main):
    """Run a study's main(): a StudyInputError is one line and exit 2; Ctrl-C ends with 130, SIGTERM
    with 143, a closed output pipe with 141, without a traceback (the temporary folders are
    removed on the way out)."""
    def terminated(*_):
        print(f"{Path(sys.argv[0]).name}: terminated", file=sys.stderr)
        sys.exit(143)
    signal.signal(signal.SIGTERM, terminated)
    try:
        main()
    except StudyInputError as e:
        print(f"{Path(sys.argv[0]).name}: {e}", file=sys.stderr)
        sys.exit(2)
    except StudyOutOfDate as e:
        print(f"{Path(sys.argv[0]).name}: {e}", file=sys.stderr)
        sys.exit(1)
    except KeyboardInterrupt:
        print(f"{Path(sys.argv[0]).name}: interrupted", file=sys.stderr)
        sys.exit(130)
    except BrokenPipeError:             # the reader went away (| head): no traceback, no second error at exit
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        sys.exit(141)
