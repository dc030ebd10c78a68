"""The output policy of every `compare` command, in one place (docs/usage.md, "Output folders").

- An output folder is used only if it does not exist, is empty, or holds an earlier output of
  the same command: a folder that compare wrote carries a marker, `.compare-output.json`,
  listing the files it wrote (folders of earlier versions, without the marker, are recognised
  by their metrics.json / sweep.json and their file names). A folder with any other file in
  it is refused, with or without `--force`; `--force` allows replacing the output of another
  compare command. Nothing ever deletes, moves or hides a file that compare did not write.
- A file, `.`, `..`, the current folder (by any path) or a folder above it, or the root is
  refused. A symbolic link is followed: the folder it points to is the output folder.
- `compare run` builds its outputs in a temporary folder beside the output folder and puts
  it in place only when complete (signals held off while it does); `compare convergence` and
  `compare sweep` write in place, each file under a temporary name first.
- Every failure of the file system (read-only, no permission, disk full, a path through a
  file) is an OutputError (exit status 2, one line), and leaves no half-written file.
- Files and folders get the user's umask, as any other tool's outputs do.
"""
from __future__ import annotations

import contextlib
import errno
import fnmatch
import json
import math
import os
import re
import shutil
import signal
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["atomic_write_text", "atomic_write_bytes", "write_json", "to_jsonable", "OutputError",
           "check_out_path", "claim", "owner_of", "Staged", "InPlace", "MARKER", "os_errors", "signals_held"]

MARKER = ".compare-output.json"
# what each command writes, to recognise folders written before the marker existed
LEGACY = {
    "run": ("metrics.json", "report.md", "scene.toml", "*.png", "*.pvd", "*.vtu"),
    "convergence": ("convergence.md", "convergence.json", "convergence.png", "fem2d_*.json", "fem2d_*_steps.csv"),
    "sweep": ("results.csv", "sweep.json"),
}
_PART = re.compile(r"^\.(?P<name>.+)\.[^.]+\.part$")       # a temporary name of atomic_write


class OutputError(OSError):
    """An output folder or file that cannot be written; the message names it."""


def _modes():
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask, 0o777 & ~mask


def _why(e: OSError) -> str:
    if e.errno in (errno.ENOSPC, errno.EDQUOT):
        return "no space left on the device"
    if e.errno == errno.EFBIG:
        return "file size limit exceeded"
    if e.errno == errno.EROFS:
        return "read-only file system"
    if e.errno in (errno.EACCES, errno.EPERM):
        return "permission denied"
    return e.strerror or str(e)


@contextlib.contextmanager
def os_errors(where, after=""):
    """Turn a file-system failure inside the block into an OutputError naming `where`."""
    try:
        yield
    except OutputError:
        raise
    except OSError as e:
        raise OutputError(f"{where}: cannot write the outputs ({_why(e)}){after}") from None


@contextlib.contextmanager
def signals_held():
    """Ctrl-C and SIGTERM wait until the block is done (a folder swap is never left half-way)."""
    sigs = {signal.SIGINT, signal.SIGTERM}
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    except (AttributeError, ValueError, OSError):
        old = None
    try:
        yield
    finally:
        if old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)


# -- atomic files ------------------------------------------------------------------------

def atomic_write_bytes(path, data: bytes) -> Path:
    """Write path under a temporary name in its folder, then move it into place."""
    path = Path(path)
    with os_errors(path.parent):
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
        tmp = Path(tmp)
        try:
            with os.fdopen(fd, "wb") as f:
                os.fchmod(f.fileno(), _modes()[0])
                f.write(data)
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
    return path


def atomic_write_text(path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def to_jsonable(x):
    """Plain JSON types: numpy scalars to floats/ints, arrays to lists, non-finite floats to None."""
    if isinstance(x, dict):
        return {str(k): to_jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [to_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return to_jsonable(x.tolist())
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if math.isfinite(x) else None
    return x


def write_json(path, obj) -> Path:
    return atomic_write_text(path, json.dumps(to_jsonable(obj), indent=2) + "\n")


# -- the policy --------------------------------------------------------------------------

def check_out_path(out, option="--out") -> Path:
    """The folder an output path names (symbolic links followed), or an OutputError for a
    path that can never be an output folder: '.', '..', the current folder or one above it,
    the root, an existing file."""
    text = os.fspath(out)
    parts = [q for q in re.split(r"[/\\]+", text) if q]
    if not text.strip() or "\0" in text:
        raise OutputError(f"{option} {text!r}: give the name of a folder for the outputs")
    if parts and parts[-1] in (".", ".."):
        raise OutputError(f"{option} {text}: names the current folder or the one above it; compare writes a "
                          "folder of its own: give a new name, e.g. --out results/run1")
    res = Path(text).expanduser().resolve()
    cwd = Path.cwd().resolve()
    if not parts or res == Path(res.anchor):
        raise OutputError(f"{option} {text}: is the root of the file system; give a folder of its own")
    if res == cwd or res in cwd.parents:
        raise OutputError(f"{option} {text}: is the current folder ({res}) or holds it; compare writes a folder "
                          "of its own: give a new name, e.g. --out results/run1")
    if res.exists() and not res.is_dir():
        raise OutputError(f"{option} {text}: is a file, not a folder; compare writes a folder of outputs "
                          "and never replaces a file: give another name")
    for q in res.parents:                      # a path through a file
        if q.exists() and not q.is_dir():
            raise OutputError(f"{option} {text}: {q} is a file, so no folder can be made below it")
    return res


def _matches(name, patterns):
    return any(fnmatch.fnmatchcase(name, p) for p in patterns)


def owner_of(folder: Path):
    """(command, files) of a folder compare wrote: the command that wrote it ('run',
    'convergence', 'sweep', or None) and the names in it that compare did not write."""
    names = sorted(os.listdir(folder))
    marker = folder / MARKER
    listed = None
    command = None
    if MARKER in names:
        try:
            m = json.loads(marker.read_text(encoding="utf-8"))
            command, listed = m["command"], set(m["files"])
            if command not in LEGACY:
                command, listed = None, None
        except (OSError, ValueError, KeyError, TypeError):
            command, listed = None, None
    else:                                     # written before the marker: the known names
        for cmd, pats in LEGACY.items():
            if names and all(_matches(n, pats) or _PART.match(n) for n in names) and _legacy_record(folder, cmd, names):
                command, listed = cmd, set(names)
                break
    if listed is None:
        return None, [n for n in names]
    foreign = []
    for n in names:
        if n == MARKER or n in listed:
            continue
        m = _PART.match(n)
        if m and (m.group("name") in listed or _matches(m.group("name"), LEGACY.get(command, ()))):
            continue                          # a temporary file of ours that a killed run left
        foreign.append(n)
    return command, foreign


def _legacy_record(folder, cmd, names):
    try:
        if cmd == "run":
            return "scene" in json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
        if cmd == "sweep":
            return "fingerprint" in json.loads((folder / "sweep.json").read_text(encoding="utf-8"))
    except (OSError, ValueError, TypeError):
        return False
    return cmd == "convergence"


def _listing(names, n=4):
    return ", ".join(names[:n]) + (f" and {len(names) - n} more" if len(names) > n else "")


def claim(out: Path, command: str, shown=None, force=False) -> str:
    """Check that `command` may write into the folder `out` (checked by check_out_path);
    returns 'new', 'empty', 'ours' or 'other' (another command's output, with force)."""
    shown = shown or out
    if not out.exists():
        return "new"
    with os_errors(shown):
        names = os.listdir(out)
    if not names:
        return "empty"
    with os_errors(shown):
        cmd, foreign = owner_of(out)
    if foreign:
        what = ("holds files that compare did not write" if cmd else
                "is not an output folder of compare (it holds files that compare did not write")
        raise OutputError(f"{shown}: {what}{')' if not cmd else ''}: {_listing(foreign)}. compare never replaces "
                          "them: give a new or empty folder with --out (or move those files away)")
    if cmd != command:
        if not force:
            raise OutputError(f"{shown}: holds the outputs of `compare {cmd}`; give another --out, or --force to "
                              f"replace them with those of `compare {command}`")
        return "other"
    return "ours"


def _write_marker(folder: Path, command: str, files, **extra):
    import radial
    write_json(folder / MARKER, {"command": command, "ejecta": radial.__version__,
                                 "files": sorted(set(files) - {MARKER}), **extra})


def _remove_ours(folder: Path):
    """Remove the files compare listed as its own in folder (checked by claim just before)."""
    cmd, foreign = owner_of(folder)
    for n in os.listdir(folder):
        if n not in foreign:
            (folder / n).unlink()


class Staged:
    """`compare run`'s outputs: built in a temporary folder beside `out`, put in place by
    commit(). An unfinished run goes beside a finished one as <out>.incomplete/."""

    def __init__(self, out, command="run", force=False, option="--out"):
        self.shown = Path(out)
        self.out = check_out_path(out, option)
        self.command, self.force = command, force
        claim(self.out, command, self.shown, force)
        self.stale = self.out.with_name(self.out.name + ".incomplete")
        if self.stale.exists():
            if not self.stale.is_dir():
                raise OutputError(f"{self.stale}: is a file where an interrupted run would be kept; move it away")
            claim(self.stale, command, self.stale)
        with os_errors(self.out.parent, "; nothing was written"):
            self.out.parent.mkdir(parents=True, exist_ok=True)
            self.tmp = Path(tempfile.mkdtemp(prefix=f".{self.out.name}.part-", dir=self.out.parent))
            os.chmod(self.tmp, _modes()[1])

    def discard(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def _holds_complete_run(self) -> bool:
        try:
            return json.loads((self.out / "metrics.json").read_text()).get("complete", True) is not False
        except (OSError, ValueError, AttributeError):
            return self.out.exists() and any(self.out.iterdir())

    def commit(self, complete=True, echo=print) -> Path:
        """Put the finished temporary folder in place; returns where it went."""
        target = self.out
        if not complete and self._holds_complete_run():
            target = self.stale                        # never replace a finished run by an unfinished one
        with signals_held(), os_errors(target, "; the previous outputs are unchanged"):
            _write_marker(self.tmp, self.command, os.listdir(self.tmp), complete=complete)
            if target.exists():
                old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
                os.rmdir(old)
                os.replace(target, old)                # atomic: nothing can be added to old after this
                cmd, foreign = owner_of(old) if os.listdir(old) else (self.command, [])
                if foreign or (cmd != self.command and not self.force):
                    os.replace(old, target)            # someone wrote into it meanwhile: leave it be
                    keep = Path(tempfile.mkdtemp(prefix=f"{target.name}.new-", dir=target.parent))
                    os.rmdir(keep)
                    os.replace(self.tmp, keep)
                    raise OutputError(f"{target}: files that compare did not write appeared in it during the run "
                                      f"({_listing(foreign)}); it is left as it was and the outputs are in {keep}")
                os.replace(self.tmp, target)
                shutil.rmtree(old, ignore_errors=True)
            else:
                os.replace(self.tmp, target)
            if complete and self.stale.is_dir():       # a finished run replaces its unfinished sibling
                cmd, foreign = owner_of(self.stale)
                if cmd == self.command and not foreign:
                    shutil.rmtree(self.stale, ignore_errors=True)
                    echo(f"removed {self.stale}/ (an interrupted earlier run of this folder)")
        return target


class InPlace:
    """`compare convergence` and `compare sweep`: files written one by one into `out`, each
    atomically, the marker listing them updated as they come."""

    def __init__(self, out, command, force=False, option="--out"):
        self.shown = Path(out)
        self.out = check_out_path(out, option)
        self.command = command
        state = claim(self.out, command, self.shown, force)
        with os_errors(self.shown, "; nothing was written"):
            if state == "other":
                _remove_ours(self.out)                 # --force: another command's outputs, ours
            self.out.mkdir(parents=True, exist_ok=True)
            self.files = set()
            if state == "ours" and (self.out / MARKER).exists():
                self.files = set(json.loads((self.out / MARKER).read_text(encoding="utf-8")).get("files", []))
            elif state == "ours":
                self.files = set(os.listdir(self.out))
            _write_marker(self.out, command, self.files)

    def __truediv__(self, name) -> Path:
        return self.out / name

    def register(self, name):
        if name not in self.files:
            self.files.add(name)
            _write_marker(self.out, self.command, self.files)

    def write_text(self, name, text):
        self.register(name)
        return atomic_write_text(self.out / name, text)

    def write_json(self, name, obj):
        self.register(name)
        return write_json(self.out / name, obj)

    def remove(self, name):
        """Remove a file of ours (sweep --force starting afresh)."""
        if name in self.files:
            (self.out / name).unlink(missing_ok=True)
