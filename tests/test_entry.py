"""`python -m compare` is the `compare` program."""
import subprocess
import sys


def test_python_m_compare_is_the_program(tmp_path):
    r = subprocess.run([sys.executable, "-m", "compare", "--help"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    for cmd in ("run", "convergence", "sweep", "decompose", "calibrate", "list"):
        assert cmd in r.stdout
    bad = subprocess.run([sys.executable, "-m", "compare", "run", "no-such-scene"], cwd=tmp_path, capture_output=True,
                         text=True, timeout=120)
    assert bad.returncode == 2 and "no-such-scene" in bad.stderr and "Traceback" not in bad.stderr


def test_the_figures_never_switch_the_users_backend(tmp_path):
    """A notebook's backend stays as it is: compare draws through matplotlib's object API
    (once: matplotlib.use("Agg") switched the whole process), and never imports pyplot."""
    code = (
        "import sys, matplotlib\n"
        "matplotlib.use('svg')\n"
        "import compare.run, compare.figures\n"
        "from compare.run import run_scene\n"
        "import radial\n"
        "run_scene(radial.load_scene('sand-404'), out='o', only='radial', cells=60, echo=lambda *a, **k: None)\n"
        "print(matplotlib.get_backend(), 'matplotlib.pyplot' in sys.modules)\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split()[-2:] == ["svg", "False"], r.stdout
    pngs = sorted(p.name for p in (tmp_path / "o").glob("*.png"))
    assert len(pngs) >= 3, pngs
    assert all((tmp_path / "o" / p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
