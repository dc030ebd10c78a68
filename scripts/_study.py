"""What the study scripts of the consistent variant share: a patched copy of the package in a
temporary folder (the shipped kernel stays as it is), and how a script ends on bad input (one
line, exit 2) or on Ctrl-C / SIGTERM (exit 130 / 143, the temporary folder gone)."""
import contextlib
import json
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


def read_results(path, is_ours):
    """The JSON kept in a study's --out, None when there is no such file yet. Anything else there
    (not JSON, a folder, JSON for which is_ours(data) is false) is a StudyInputError: a user's
    file is refused, never overwritten."""
    if not os.path.exists(path):
        return None
    try:
        with open(path) as fh:
            d = json.load(fh)
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise StudyInputError(f"--out {path}: not a results file of this script ({e.__class__.__name__}); "
                              "give a new path or one it wrote") from None
    if not is_ours(d):
        raise StudyInputError(f"--out {path}: not a results file of this script; give a new path or one it wrote")
    return d


def check_writable(path):
    """That a file can be made beside --out (before minutes of runs, not after them)."""
    try:
        tempfile.TemporaryFile(dir=os.path.dirname(os.path.abspath(path))).close()
    except OSError as e:
        raise StudyInputError(f"--out {path}: it cannot be written there ({e.strerror})") from None


def write_results(path, text):
    """Write --out whole (compare.outputs.atomic_write_text: a temporary file beside it and a
    rename, so that an interrupt leaves the last complete file)."""
    from compare.outputs import OutputError, atomic_write_text
    try:
        atomic_write_text(path, text)
    except OutputError as e:
        raise StudyInputError(f"--out {path}: {e}") from None


def pool_worker_signals():
    """Initializer of a study's multiprocessing pool: Ctrl-C is the parent's to handle (a terminal
    sends it to the whole group; the parent's KeyboardInterrupt ends the pool), SIGTERM ends a
    worker quietly (the pool's terminate() sends it; a forked worker would otherwise run the
    parent's handler of run() and report "terminated"). The rule of compare.sweep's workers."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def variant_results(d):
    """Whether d is a dict of the map's variants ("scene|H|k") each with an "outcome"."""
    return isinstance(d, dict) and all(isinstance(k, str) and k.count("|") == 2 and isinstance(v, dict)
                                       and "outcome" in v for k, v in d.items())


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
