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
    "run": ("metrics.json", "report.md", "scene.toml", "*.png", "*.pvd", "*.vtu", "open_in_paraview.py"),
    "convergence": ("convergence.md", "convergence.json", "convergence.png", "fem2d_*.json", "fem2d_*_steps.csv"),
    "sweep": ("results.csv", "sweep.json"),
    "decompose": ("decompose.md", "decompose.json", "decompose.csv", "decompose.png"),
    "calibrate": ("calibration.json", "evaluations.json", "report.md", "calibration.png", "calibrated"),
}
# a folder that compare wrote inside its output folder (calibrate's calibrated/) is listed in
# the parent's marker with this stand-in for size and time; its own marker lists its files
_FOLDER = [-1, 0]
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
def signals_held(raise_at_end=True):
    """Ctrl-C and SIGTERM wait until the block is done (a folder swap is never left half-way).

    The signals are blocked, and the command line's handler, should Python run it inside the
    block (a signal that reached the process just before it: CI, 2026-12-18, a second Ctrl-C
    30 ms after the first cut an interrupted sweep's last save short), only records the signal
    (radial._signals.hold); the block's end raises the KeyboardInterrupt instead, or, with
    raise_at_end False (a commit of finished outputs: the caller goes on to say where they are),
    leaves it recorded for the command line, which ends with 130 / 143 when the command returns."""
    from radial import _signals
    sigs = {signal.SIGINT, signal.SIGTERM}
    old = None
    try:
        _signals.hold()                # inside the try: released whatever lands after it
        try:
            old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
        except (AttributeError, ValueError, OSError):
            old = None
        yield
    finally:
        if old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
        if _signals.release() and raise_at_end:
            raise KeyboardInterrupt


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
    path that can never be an output folder: the current folder or one above it ('.', '..'
    and any other path to them), the root, an existing file, a path through a file, a link
    that loops."""
    text = os.fspath(out)
    if not text.strip() or "\0" in text:
        raise OutputError(f"{option} {text!r}: give the name of a folder for the outputs")
    try:
        res = Path(text).expanduser().resolve()
        cwd = Path.cwd().resolve()
    except (RuntimeError, OSError) as e:        # a symbolic link that loops, a vanished cwd
        raise OutputError(f"{option} {text}: cannot be resolved ({e})") from None
    if res == Path(res.anchor):
        raise OutputError(f"{option} {text}: is the root of the file system; give a folder of its own")
    here = res == cwd or res in cwd.parents
    if not here and res.is_dir():
        try:                                     # the same folder by another name (a bind mount, case)
            here = os.path.samefile(res, cwd) or any(os.path.samefile(res, q) for q in cwd.parents)
        except OSError:
            pass
    if here:
        raise OutputError(f"{option} {text}: is the current folder ({cwd}) or holds it; compare writes a folder "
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


def _stat(path: Path):
    """What the marker keeps of a file: its size and modification time (ns). A file changed
    since compare wrote it (an edited report.md) no longer matches, and counts as the user's."""
    if path.is_dir() and not path.is_symlink():
        return list(_FOLDER)
    st = path.lstat()
    return [st.st_size, st.st_mtime_ns]


# files whose content the command checks when it takes them up again (a sweep's table, row by
# row): a change since compare wrote them is allowed, the rows that do not check out are redone
CHECKED_ON_RESUME = {"sweep": ("results.csv", "sweep.json"), "calibrate": ("evaluations.json",)}


def owner_of(folder: Path):
    """(command, files) of a folder compare wrote: the command that wrote it ('run',
    'convergence', 'sweep', or None) and the names in it that compare did not write (or
    that were changed since it wrote them, but for CHECKED_ON_RESUME)."""
    names = sorted(os.listdir(folder))
    listed = None                              # {name: [size, mtime_ns]} or, for old outputs, {name: None}
    command = None
    if MARKER in names:
        try:
            m = json.loads((folder / MARKER).read_text(encoding="utf-8"))
            command, listed = m["command"], dict(m["files"])
            if command not in LEGACY or not all(isinstance(v, list) and len(v) == 2 for v in listed.values()):
                command, listed = None, None
        except (OSError, ValueError, KeyError, TypeError):
            command, listed = None, None
    else:                                     # written before the marker: the known names and records
        real = [n for n in names if not _PART.match(n)]
        for cmd, pats in LEGACY.items():
            if real and all(_matches(n, pats) for n in real) and _legacy_record(folder, cmd, real):
                command, listed = cmd, {n: None for n in real}
                break
    if listed is None:
        return None, [n for n in names]
    foreign = []
    for n in names:
        if n == MARKER:
            continue
        if n in listed:
            p = folder / n
            if listed[n] == _FOLDER and p.is_dir() and not p.is_symlink():
                sub, sub_foreign = owner_of(p)         # a folder of ours: ours if everything in it is
                if sub != command or sub_foreign:
                    foreign.append(n)
                continue
            changed = listed[n] is not None and _stat(p) != listed[n] and n not in CHECKED_ON_RESUME.get(command, ())
            if p.is_symlink() or not p.is_file() or changed:
                foreign.append(n)             # changed since compare wrote it, or not a plain file
            continue
        m = _PART.match(n)
        if m and (m.group("name") in listed or _matches(m.group("name"), LEGACY.get(command, ()))) \
                and (folder / n).is_file() and not (folder / n).is_symlink():
            continue                          # a temporary file of ours that a killed run left
        foreign.append(n)
    return command, foreign


def _json(path):
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
        return d if isinstance(d, dict) else None
    except (OSError, ValueError):
        return None


def _legacy_record(folder, cmd, names):
    """An output of an earlier version (no marker) is recognised by its own records, not by
    its file names alone: run by metrics.json (scene, code_version, resolved_scene), sweep by
    sweep.json (spec, fingerprint), convergence by every JSON file being one it writes."""
    if cmd == "run":
        d = _json(folder / "metrics.json")
        return d is not None and {"scene", "code_version", "resolved_scene"} <= set(d)
    if cmd in ("decompose", "calibrate"):      # newer than the marker: never written without it
        return False
    if cmd == "sweep":
        d = _json(folder / "sweep.json")
        return d is not None and {"spec", "fingerprint"} <= set(d)
    jsons = [n for n in names if n.endswith(".json")]
    for n in jsons:
        d = _json(folder / n)
        want = {"scene", "entries"} if n == "convergence.json" else {"resolved_scene", "entry"}
        if d is None or not want <= set(d):
            return False
    return bool(jsons)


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
        what = ("holds files that compare did not write (or that were changed since it wrote them)" if cmd else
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
    """The marker: the command and every file compare wrote here, with its size and time."""
    import radial
    stats = {n: _stat(folder / n) for n in sorted(set(files) - {MARKER})
             if (folder / n).is_file() or (folder / n).is_dir()}
    write_json(folder / MARKER, {"command": command, "ejecta": radial.__version__, "files": stats, **extra})


def _remove_ours(folder: Path, keep_as=None):
    """Remove the files of folder that compare wrote (as owner_of says, just now), then the
    folder if it is empty. Anything else in it stays: the folder is renamed to keep_as (a
    visible name) if given, and the names left are returned."""
    cmd, foreign = owner_of(folder)
    for n in os.listdir(folder):
        if n not in foreign:
            p = folder / n
            if p.is_dir() and not p.is_symlink():    # a folder of ours (owner_of checked all of it)
                _remove_ours(p)
            else:
                p.unlink()
    left = os.listdir(folder)
    if not left:
        folder.rmdir()
    elif keep_as is not None:
        os.replace(folder, keep_as)
    return left


def _unique_sibling(path: Path, tag: str) -> Path:
    """A visible name beside path that does not exist yet: <name>.<tag>-<n>."""
    for i in range(1, 10000):
        q = path.with_name(f"{path.name}.{tag}-{i}")
        if not q.exists() and not q.is_symlink():
            return q
    raise OutputError(f"{path}: no free name beside it for {tag}")


class Staged:
    """`compare run`'s outputs: built in a temporary folder beside `out`, put in place by
    commit(). An unfinished run goes beside a finished one as <out>.incomplete/."""

    def __init__(self, out, command="run", force=False, option="--out"):
        self.shown = Path(out)
        self.out = check_out_path(out, option)
        self.command, self.force = command, force
        if self.out.is_dir() and os.path.ismount(self.out):
            raise OutputError(f"{self.shown}: is a mount point; compare run puts its output folder in place as a "
                              f"whole, so it needs a folder inside it: give e.g. --out {self.shown}/run1")
        claim(self.out, command, self.shown, force)
        self.stale = self.out.with_name(self.out.name + ".incomplete")
        if self.stale.exists() or self.stale.is_symlink():
            if self.stale.is_symlink() or not self.stale.is_dir():
                raise OutputError(f"{self.stale}: is not a folder where an interrupted run would be kept; move it away")
            claim(self.stale, command, self.stale)
        with os_errors(self.out.parent, f"; compare run builds its outputs beside the output folder, in "
                                        f"{self.out.parent}; nothing was written"):
            self.out.parent.mkdir(parents=True, exist_ok=True)
            self.tmp = Path(tempfile.mkdtemp(prefix=f".{self.out.name}.part-", dir=self.out.parent))
            os.chmod(self.tmp, _modes()[1])

    def discard(self):
        shutil.rmtree(self.tmp, ignore_errors=True)        # our own temporary folder, nobody else's

    def _holds_complete_run(self) -> bool:
        try:
            return json.loads((self.out / "metrics.json").read_text()).get("complete", True) is not False
        except (OSError, ValueError, AttributeError):
            return self.out.exists() and any(self.out.iterdir())

    def _stale_is_an_interrupted_run(self) -> bool:
        """<out>.incomplete holds an interrupted run of compare (its marker says so), and
        nothing else: only then may a finished run remove it."""
        if self.stale.is_symlink() or not self.stale.is_dir():
            return False
        d = _json(self.stale / MARKER)
        cmd, foreign = owner_of(self.stale)
        return d is not None and d.get("complete") is False and cmd == self.command and not foreign

    def commit(self, complete=True, echo=print) -> Path:
        """Put the finished temporary folder in place; returns where it went. The folder it
        replaces is emptied of compare's files only; anything that appeared in it meanwhile
        (a process writing there during the run) stays, in a visible <out>.kept-N/."""
        target = self.out
        if not complete and self._holds_complete_run():
            target = self.stale                        # never replace a finished run by an unfinished one
        with signals_held(raise_at_end=False), os_errors(target, "; the previous outputs are unchanged"):
            _write_marker(self.tmp, self.command, os.listdir(self.tmp), complete=complete)
            if target.exists():
                cmd, foreign = owner_of(target) if os.listdir(target) else (self.command, [])
                if foreign or (cmd != self.command and not self.force):
                    keep = _unique_sibling(target, "new")
                    os.replace(self.tmp, keep)
                    raise OutputError(f"{target}: files that compare did not write appeared in it during the run "
                                      f"({_listing(foreign)}); it is left as it was and the outputs are in {keep}")
                old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
                os.rmdir(old)
                os.replace(target, old)
                os.replace(self.tmp, target)
                kept = _unique_sibling(target, "kept")
                left = _remove_ours(old, keep_as=kept)
                if left:
                    echo(f"note: {_listing(left)} appeared in {target}/ while it was being replaced; kept in {kept}/")
            else:
                os.replace(self.tmp, target)
            if complete and self._stale_is_an_interrupted_run():   # a finished run replaces its unfinished sibling
                if not _remove_ours(self.stale):
                    echo(f"removed {self.stale}/ (an interrupted earlier run of this folder)")
        return target


class InPlace:
    """`compare convergence` and `compare sweep`: files written one by one into `out`, each
    atomically, the marker listing them (with their sizes and times) updated as they come."""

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
            if state == "ours":
                self.files = set(json.loads((self.out / MARKER).read_text(encoding="utf-8"))["files"]) \
                    if (self.out / MARKER).exists() else set(os.listdir(self.out))
                self.files = {n for n in self.files if ((self.out / n).is_file() or (self.out / n).is_dir())
                              and not _PART.match(n)}
            _write_marker(self.out, command, self.files)

    def __truediv__(self, name) -> Path:
        return self.out / name

    def register(self, name):
        """Record a file that compare has just written here (call it after the write)."""
        self.files.add(name)
        _write_marker(self.out, self.command, self.files)

    def write_text(self, name, text):
        path = atomic_write_text(self.out / name, text)
        self.register(name)
        return path

    def write_json(self, name, obj):
        path = write_json(self.out / name, obj)
        self.register(name)
        return path

    def remove(self, name):
        """Remove a file of ours (sweep --force starting afresh)."""
        if name in self.files:
            (self.out / name).unlink(missing_ok=True)
            self.files.discard(name)
            _write_marker(self.out, self.command, self.files)
