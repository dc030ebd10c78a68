"""`compare run` end to end at the coarse preset: every output exists and reopens, and the report
says what metrics.json says."""
import json
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from compare.cli import main
from compare.report import COMPARISON_ROWS, RESULT_ROWS, consistent_rows, fmt, pct

meshio = pytest.importorskip("meshio")
pv = pytest.importorskip("pyvista")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "sand-404"
    assert main(["run", "sand-404", "--resolution", "coarse", "--out", str(out)]) == 0
    return out, json.loads((out / "metrics.json").read_text()), (out / "report.md").read_text()


def test_metrics_follow_the_contract(run):
    out, m, _ = run
    assert m["scene"] == "sand-404"
    for model in ("radial", "radial_consistent"):             # both radial variants, the same fields
        for key in ("outcome", "crater_radius", "crater_radius_final", "breakdown_time", "apex_velocity", "cells",
                    "wall_time"):
            assert key in m[model], (model, key)
        assert set(m[model]) == set(m["radial"])
    assert m["radial"]["variant"] == "paper" and m["radial_consistent"]["variant"] == "consistent"
    for key in ("outcome", "crater_radius", "crater_radius_final", "breakdown_time", "apex_velocity", "dofs",
                "volume_drift", "wall_time"):
        assert key in m["fem2d"]
    for key in ("crater_radius_rel_diff", "dome_profile_max_diff_over_H", "speedup"):
        assert np.isfinite(m["comparison"][key])
    assert m["comparison"]["speedup"] == pytest.approx(m["fem2d"]["wall_time"] / m["radial"]["wall_time"])
    cc = m["comparison_consistent"]                          # the same comparison for the consistent variant
    for key in ("crater_radius_rel_diff", "dome_profile_max_diff_over_H", "speedup"):
        assert np.isfinite(cc[key])
    assert cc["speedup"] == pytest.approx(m["fem2d"]["wall_time"] / m["radial_consistent"]["wall_time"])
    assert cc["crater_radius_rel_diff"] == pytest.approx(m["radial_consistent"]["crater_radius"]
                                                         / m["fem2d"]["crater_radius"] - 1.0)
    assert cc["radial_consistent_vs_observed_rel_diff"] == pytest.approx(
        m["radial_consistent"]["crater_radius_final"] / m["observed"]["crater_radius"] - 1.0)
    assert "radial_consistent_vs_observed_rel_diff" not in m["comparison"]
    assert (out / "scene.toml").read_text().count("[charge]") == 1
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]      # no temporary folder left


def _table(report, header, after=None):
    """Rows of the markdown table that follows the line `header` (the first one after the line
    `after`, if given): {first cell: [cells]}."""
    lines = report.splitlines()
    start = lines.index(after) if after else 0
    i = next(k for k, line in enumerate(lines) if k > start and line.startswith(header))
    rows = {}
    for line in lines[i + 2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[cells[0]] = cells[1:]
    return rows


def test_report_numbers_equal_the_metrics(run):
    _, m, report = run
    res = _table(report, "| | radial (paper) | radial (consistent) | fem2d | observed |")
    assert len(res) >= len(RESULT_ROWS)
    for label, key, okey in RESULT_ROWS:
        assert res[label][0] == fmt(m["radial"][key]), label
        assert res[label][1] == fmt(m["radial_consistent"][key]), label
        assert res[label][2] == fmt(m["fem2d"][key]), label
        if okey:
            assert res[label][3] == fmt(m["observed"].get(okey)), label
    for block, rows, title, least in (("comparison", COMPARISON_ROWS, "## Comparison", 10),
                                      ("comparison_consistent", consistent_rows(),
                                       "## Comparison: the consistent variant", 9)):
        comp = _table(report, "| quantity | value |", after=title)
        c = m[block]
        shown = 0
        for label, key, kind in rows:
            if key in c:
                assert comp[label][0] == (pct(c[key]) if kind == "pct" else fmt(c[key])), (block, label)
                shown += 1
            else:
                assert label not in comp
        assert shown >= least and len(comp) == shown, (block, shown, len(comp))
        prof = _table(report, "| matched at | max / H |", after=title)
        assert set(prof) == set(c["profiles"])
        for lab, d in c["profiles"].items():
            assert prof[lab][0] == fmt(d["max_over_H"]) and prof[lab][1] == fmt(d["rms_over_H"])


def test_figures_exist_and_are_images(run):
    out, _, report = run
    names = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", report)
    assert {"profiles.png", "histories.png", "pressure.png", "craters.png", "heap.png",
            "fem2d_breakdown.png", "view3d.png"} <= set(names)
    import matplotlib.image as mpimg
    for n in names:
        img = mpimg.imread(out / n)
        assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
        assert np.ptp(img[..., :3]) > 0.1                   # not a blank picture


FIELDS = {"radial": {"v_r", "tau0", "pressure"}, "radial_consistent": {"v_r", "tau0", "pressure"},
          "fem2d": {"velocity", "pressure", "sqrtJ2", "plastic_strain", "yielding", "initial_position"}}


@pytest.mark.parametrize("series", ["radial", "radial_consistent", "fem2d"])
def test_vtk_series_reopen_with_their_times(run, series):
    out, m, _ = run
    pvd = out / f"{series}.pvd"
    entries = [(float(d.get("timestep")), d.get("file")) for d in ET.parse(pvd).getroot().iter("DataSet")]
    times = [t for t, _ in entries]
    assert len(entries) >= 10 and times == sorted(times) and times[0] == 0.0
    assert times[-1] >= 0.99 * m[series]["breakdown_time"]
    for _, name in entries:
        mesh = meshio.read(out / name)
        assert FIELDS[series] <= set(mesh.point_data) | set(mesh.cell_data)
        assert len(mesh.points) > 100
    reader = pv.get_reader(str(pvd))
    assert np.allclose(reader.time_values, times)
    reader.set_active_time_value(times[-1])
    grid = reader.read()[0]
    assert FIELDS[series] <= set(grid.point_data) | set(grid.cell_data)
    assert grid.n_cells > 100


@pytest.mark.parametrize("name", ["radial_crater.vtu", "radial_consistent_crater.vtu", "fem2d_crater.vtu"])
def test_crater_profiles_reopen(run, name):
    out, _, _ = run
    mesh = meshio.read(out / name)
    assert "height" in mesh.point_data and len(mesh.points) > 10
    z = mesh.point_data["height"]
    assert z.min() < 0                                       # the crater is below the ground
    assert pv.read(out / name).n_points == len(mesh.points)


def test_the_paraview_script_opens_this_runs_three_series(run, tmp_path):
    """open_in_paraview.py beside the .pvd files names exactly the run's series; where ParaView
    is installed, pvbatch opens them side by side and saves the view (skipped elsewhere)."""
    import os
    import shutil
    import subprocess
    out, m, _ = run
    script = out / "open_in_paraview.py"
    text = script.read_text()
    compile(text, str(script), "exec")
    for series in ("radial", "radial_consistent", "fem2d"):
        assert f"'{series}.pvd'" in text and (out / f"{series}.pvd").exists()
    pvbatch = shutil.which("pvbatch")
    if pvbatch is None:
        pytest.skip("ParaView's pvbatch is not installed (Debian: apt install paraview python3-paraview xvfb)")
    work = tmp_path / "copy"
    shutil.copytree(out, work)
    cmd = [pvbatch, str(work / "open_in_paraview.py")]
    if not os.environ.get("DISPLAY") and shutil.which("xvfb-run"):
        cmd = ["xvfb-run", "-a", "-s", "-screen 0 1920x1080x24"] + cmd
    p = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=180)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    import matplotlib.image as mpimg
    img = mpimg.imread(work / "paraview_view.png")[..., :3]
    assert img.shape[1] == 3 * img.shape[0] and np.ptp(img) > 0.3


def test_the_outputs_that_run_help_lists_are_written(run):
    """Every file name `compare run --help` gives under "outputs:" is in a finished run's folder
    (<model> standing for each model that ran)."""
    import re
    import subprocess
    import sys
    out, m, _ = run
    text = subprocess.run([sys.executable, "-m", "compare", "run", "--help"], capture_output=True, text=True).stdout
    listed = " ".join(text.split("outputs:", 1)[1].split("exit status:", 1)[0].split())
    names = set(re.findall(r"[\w<>/.-]+\.(?:json|md|png|pvd|vtu|py|toml)\b", listed))
    assert {"metrics.json", "report.md", "open_in_paraview.py", "scene.toml"} <= names, names
    have = {p.name for p in out.iterdir()}
    for n in names:
        if n in (".vtu",) or n.startswith("."):
            continue
        if "<model>" in n:
            assert all(n.replace("<model>", model) in have for model in ("radial", "radial_consistent", "fem2d")), n
        else:
            assert n in have, (n, sorted(have))
