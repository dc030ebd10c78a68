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
    (once: matplotlib.use("Agg") switched the whole process). compare's own figures never
    import pyplot; pyvista (the 3D view) does when it renders, which leaves the backend as
    it is, and no figure is left open in pyplot's registry."""
    code = (
        "import sys, matplotlib\n"
        "matplotlib.use('svg')\n"
        "import compare.run, compare.figures\n"
        "from compare.run import run_scene\n"
        "import radial\n"
        "r = radial.solve(radial.load_scene('sand-404'), cells=60, history=True, profiles=True, heap=True)\n"
        "for f in (compare.figures.plot_rise, compare.figures.plot_profiles):\n"
        "    f({'radial': r}, 0.078)\n"
        "print('pyplot after our figures:', 'matplotlib.pyplot' in sys.modules)\n"
        "run_scene(radial.load_scene('sand-404'), out='o', only='radial', cells=60, echo=lambda *a, **k: None)\n"
        "import matplotlib.pyplot as plt\n"
        "print(matplotlib.get_backend(), plt.get_fignums())\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "pyplot after our figures: False" in r.stdout, r.stdout
    assert r.stdout.split()[-2:] == ["svg", "[]"], r.stdout
    assert (tmp_path / "o" / "view3d.png").exists()
    pngs = sorted(p.name for p in (tmp_path / "o").glob("*.png"))
    assert len(pngs) >= 3, pngs
    assert all((tmp_path / "o" / p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)


def test_metrics_json_says_what_ran(tmp_path):
    """metrics.json and report.md record the commit (this is a git checkout), the versions of
    every dependency that changes a number, the CPU, the command line and the numerical
    options of each model that ran, with the linear solver of fem2d."""
    import json
    import subprocess as sp
    from compare.run import numerical_options, provenance
    pv = provenance()
    head = sp.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                  cwd=__import__("pathlib").Path(__file__).parent)
    if head.returncode == 0:
        assert pv["commit"] == head.stdout.strip()
    assert {"numpy", "numba", "scipy", "scikit-fem", "meshio"} <= set(pv["versions"])
    assert pv["cpu"]["cores"] >= 1 and pv["command"]
    o = numerical_options(123, "medium")
    assert o["radial"]["cells"] == 123 and o["radial"]["cfl"] == 0.75
    assert o["fem2d"]["mesh"] == {"n_up": 48, "n_down": 16, "growth": 1.2}
    assert o["fem2d"]["mesh_lines"] == "conformal"                  # fem2d.solve's mesh, not lost under the preset's
    assert o["fem2d"]["reuse_rate"] == 0.85 and numerical_options(123, "coarse")["fem2d"]["reuse_rate"] == 0.5
    assert o["fem2d"]["linear_solver"]["name"] in ("superlu", "pardiso")
    r = sp.run([sys.executable, "-m", "compare", "run", "sand-404", "--only", "radial", "--cells", "50", "--out", "o"],
               cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert m["provenance"]["command"][-8:] == ["run", "sand-404", "--only", "radial", "--cells", "50", "--out", "o"]
    assert set(m["options"]) == {"radial"} and m["options"]["radial"]["cells"] == 50
    rep = (tmp_path / "o" / "report.md").read_text()
    assert "## Provenance" in rep and "cells = 50" in rep and "scikit-fem" in rep


def test_crater_depth_and_volume_are_positive_and_converge_with_the_grid():
    """Each model's crater depth and volume (compare.match.crater_shape) on Schooner, the
    radial model at 100 to 800 cells: positive, and each doubling changes them less than the
    one before, to below 0.3% between 400 and 800 cells (measured: 0.06% and 0.19%) (fem2d's presets: docs/verification.md)."""
    import radial
    from compare.match import crater_shape, glasstone_depth
    s = radial.load_scene("schooner")
    H = s["charge.depth"]
    shapes = [crater_shape(radial.solve(s, n, heap=True), H) for n in (100, 200, 400, 800)]
    for sh in shapes:
        assert 0 < sh["crater_depth"] <= H and sh["crater_volume"] > 0 and sh["lip_height"] > 0
    for key in ("crater_depth", "crater_volume"):
        v = [sh[key] for sh in shapes]
        steps = [abs(v[i + 1] / v[i] - 1) for i in range(3)]
        assert steps[2] < steps[0] and steps[2] < 0.003, (key, v, steps)
    # Glasstone's Fig. 6.72b for Schooner: about 72 m (../shared/data/cratering.md)
    assert abs(glasstone_depth("dry hard rock", s["charge.energy"], H) - 72.0) < 2.0
