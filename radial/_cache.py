"""Where numba keeps the compiled kernels: beside the sources (``__pycache__``) or in the
user's cache folder, as numba itself decides; where neither can be written (a read-only
container, a shared install with a read-only home), a private folder in the temporary
directory instead, with one warning. Without this, ``import radial`` would fail with numba's
"cannot cache function" error."""
from __future__ import annotations

import os
import stat
import tempfile
import warnings
from pathlib import Path

__all__ = ["ensure_numba_cache"]


def _writable(folder: Path) -> bool:
    """Can a file be made in folder (creating it if needed)? numba asks the same."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
        return True
    except OSError:
        return False


def _private_tmp() -> Path:
    """A folder of this user's alone in the temporary directory, reused across processes; one
    that another user made or that others can write is never used (cached code is loaded)."""
    base = Path(tempfile.gettempdir()) / f"ejecta-numba-{os.getuid() if hasattr(os, 'getuid') else 'user'}"
    try:
        base.mkdir(mode=0o700)
    except FileExistsError:
        pass
    st = base.lstat()
    if (not stat.S_ISDIR(st.st_mode) or (hasattr(os, "getuid") and st.st_uid != os.getuid())
            or st.st_mode & 0o022):
        return Path(tempfile.mkdtemp(prefix="ejecta-numba-"))
    return base


def ensure_numba_cache() -> str | None:
    """Point numba at a private temporary folder when it could cache nowhere else; returns
    that folder, or None when numba's own places serve (or the user chose NUMBA_CACHE_DIR)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    here = Path(__file__).resolve().parent / "__pycache__"
    xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    if _writable(here) or _writable(Path(xdg) / "numba"):
        return None
    try:
        folder = str(_private_tmp())
    except OSError:
        return None                       # nowhere at all: numba says so itself
    os.environ["NUMBA_CACHE_DIR"] = folder
    import numba
    numba.config.CACHE_DIR = folder
    warnings.warn(f"radial: neither {here} nor {xdg}/numba can be written; the compiled kernels are "
                  f"cached in {folder} instead", RuntimeWarning, stacklevel=3)
    return folder
