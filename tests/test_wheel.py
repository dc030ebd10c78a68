"""What a wheel user gets (issue 18, point 5): the wheel built from this tree carries docs/ as
compare/docs, and `compare docs` serves it from the installed files, not from a checkout."""
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def unpacked(tmp_path_factory):
    """The wheel of a copy of the tree (the build leaves nothing in the checkout), unpacked.
    pip builds it in an isolated environment with pyproject's build requirements (from the
    package index, as `pip install .` does)."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, src / name)
    for name in ("radial", "fem2d", "compare", "docs"):
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    p = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                        str(tmp / "dist"), str(src)], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    wheel = next((tmp / "dist").glob("ejecta-*.whl"))
    site = tmp / "site"
    zipfile.ZipFile(wheel).extractall(site)
    return wheel, site


def _python(site, *args, cwd):
    """This interpreter with the unpacked wheel first on the path (its dependencies from this
    environment), in a folder that is not the checkout."""
    import os
    env = {**os.environ, "PYTHONPATH": str(site)}
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=cwd, env=env, timeout=300)


def test_the_wheel_carries_every_docs_page(unpacked):
    wheel, _ = unpacked
    names = set(zipfile.ZipFile(wheel).namelist())
    pages = sorted(p.name for p in (ROOT / "docs").glob("*.md"))
    assert pages and all(f"compare/docs/{n}" in names for n in pages), pages


def test_compare_docs_serves_the_installed_pages(unpacked, tmp_path):
    _, site = unpacked
    where = _python(site, "-c", "import compare; print(compare.__file__)", cwd=tmp_path)
    assert where.stdout.strip().startswith(str(site)), where.stdout     # the wheel's compare, not the checkout's
    path = _python(site, "-m", "compare", "docs", "--path", cwd=tmp_path)
    assert path.returncode == 0 and Path(path.stdout.strip()) == site / "compare" / "docs", path.stdout
    page = _python(site, "-m", "compare", "docs", "limits", cwd=tmp_path)
    assert page.returncode == 0
    assert page.stdout.rstrip("\n") == (ROOT / "docs" / "limits.md").read_text(encoding="utf-8").rstrip("\n")
    listed = _python(site, "-m", "compare", "docs", cwd=tmp_path)
    assert {"usage", "theory", "studies"} <= {ln.split()[0] for ln in listed.stdout.splitlines() if ln[:1].isalpha()}
