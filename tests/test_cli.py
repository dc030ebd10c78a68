"""The command line as a user meets it."""
import json
import subprocess
import sys

import numpy as np
import pytest

from compare.cli import main


def run_cli(*args):
    p = subprocess.run([sys.executable, "-m", "compare.cli", *args], capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


def test_list_shows_the_scenes(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) >= 5
    assert any(line.startswith("schooner") for line in out)
    studies = out.index(next(ln for ln in out if ln.startswith("studies (compare sweep NAME")))
    assert any(ln.split()[0] == "sand-404" for ln in out[:studies])
    assert {"validity-map", "table1"} <= {ln.split()[0] for ln in out[studies:] if ln.startswith("  ")}
    assert any(ln.split()[0] == "calibrate-sand" for ln in out if ln.startswith("  "))
    assert main(["list", "scenes"]) == 0
    scenes = capsys.readouterr().out.splitlines()
    assert scenes == out[:studies - 1] and all(not ln.startswith(" ") for ln in scenes)


def test_run_radial_writes_metrics(tmp_path, capsys):
    assert main(["run", "sand-404", "--only", "radial", "--cells", "100", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for word in ("outcome", "R+", "final crater radius", "breakdown time", "apex velocity", "wall time"):
        assert word in out
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["scene"] == "sand-404"
    assert m["radial"]["cells"] == 100
    assert m["resolved_scene"]["charge"]["depth"] == 0.078
    assert not list(tmp_path.glob("*.part"))


@pytest.mark.parametrize("args,words", [
    (["run", "no-such-scene", "--only", "radial"], ["no-such-scene", "Shipped scenes"]),
    (["run", "schooer", "--only", "radial"], ["schooner"]),
    (["run", "sand-404", "--cells", "zero"], ["--cells", "integer"]),
    (["run", "sand-404", "--only", "fem"], ["fem2d"]),
    (["run", "sand-404", "--resolution", "ultra"], ["coarse", "medium", "fine"]),
    (["run", "sand-404", "--bogus"], ["--bogus"]),
    (["frobnicate"], ["frobnicate"]),
    (["run", "sand-404", "--cels", "100"], ["--cels", "did you mean '--cells'"]),
    (["run", "sand-404", "--resolution"], ["--resolution", "expected one argument"]),
    (["run", "sand-404", "--revolve", "400"], ["--revolve", "0 to 360"]),
    (["run", "sand-404", "--only", "radial", "--cells", "1"], ["--cells", "10 to 5000", "verified"]),
    (["run", "sand-404", "--only", "radial", "--cells", "3"], ["--cells", "10 to 5000", "verified"]),
    (["run", "sand-404", "--only", "radial", "--cells", "5001"], ["--cells", "10 to 5000", "verified"]),
    (["convergence", "sand-404", "--resolutions", "coarse,ultra"], ["ultra", "coarse, medium, fine"]),
    (["convergence", "sand-404", "--cells", "25,x"], ["--cells", "integer"]),
    (["run"], ["scene"]),
])
def test_bad_input_exits_2_without_traceback(args, words):
    code, out, err = run_cli(*args)
    assert code == 2
    assert "Traceback" not in err
    for w in words:
        assert w in err, (w, err)


def test_bad_scene_file(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('name = "x"\n[charge]\ndepth = -1\n')
    code, out, err = run_cli("run", str(p), "--only", "radial", "--out", str(tmp_path / "o"))
    assert code == 2 and "charge.depth" in err and str(p) in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_convergence_radial_only(tmp_path, capsys):
    out = tmp_path / "cv"
    assert main(["convergence", "sand-404", "--cells", "50,25,100", "--resolutions", "none", "--out", str(out)]) == 0
    d = json.loads((out / "convergence.json").read_text())
    es = d["entries"]
    assert [e["size"] for e in es] == [25, 50, 100]                 # sorted, coarse to fine
    assert es[-1]["R_err_self"] is None and es[0]["R_err_self"] > es[1]["R_err_self"] > 0
    assert es[0]["profile_err_self"] > 0 and d["reference"] is None
    assert (out / "convergence.png").stat().st_size > 1000
    assert "| radial | 25 cells |" in (out / "convergence.md").read_text()


def test_fem_steps_csv_has_a_row_a_step(tmp_path):
    from compare.convergence import write_steps
    hist = {"time": [0.0, 0.1, 0.25], "dt": [0.0, 0.1, 0.15], "newton": [0, 4, 7], "factorisations": [0, 1, 3],
            "wall": [0.5, 1.5, 3.25], "apex_rise": [0.0, 1e-3, 3e-3], "cavity_pressure": [1.0, 0.9, 0.8]}
    write_steps(tmp_path / "s.csv", hist)
    lines = (tmp_path / "s.csv").read_text().splitlines()
    assert lines[0] == "time,dt,newton,factorisations,wall,apex_rise"
    rows = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    assert rows.shape == (3, 6) and np.array_equal(rows[:, 2], [0, 4, 7]) and rows[2, 4] == 3.25


def test_convergence_refuses_a_kept_run_of_another_scene(tmp_path):
    from compare.outputs import write_json
    out = tmp_path / "cv"
    write_json(out / "fem2d_coarse.json", {"resolved_scene": {"name": "other"}, "entry": {"wall_time": 1.0}})
    code, _, err = run_cli("convergence", "sand-404", "--cells", "25", "--resolutions", "coarse", "--reuse",
                           "--out", str(out))
    assert code == 2 and "fem2d_coarse.json" in err and "another scene" in err


def test_interrupted_run_leaves_the_old_outputs(tmp_path, monkeypatch, capsys):
    out = tmp_path / "o"
    assert main(["run", "sand-404", "--only", "radial", "--cells", "50", "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def interrupt(*a, **k):
        raise KeyboardInterrupt
    import compare.vtk as V
    monkeypatch.setattr(V, "write_radial_series", interrupt)
    assert main(["run", "sand-404", "--only", "radial", "--cells", "100", "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert "interrupted" in err and "previous contents are unchanged" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["o"]            # no temporary folder left


def test_radial_vtk_revolved_into_3d(tmp_path):
    meshio = pytest.importorskip("meshio")
    pv = pytest.importorskip("pyvista")
    out = tmp_path / "r"
    assert main(["run", "sand-404", "--only", "radial", "--cells", "40", "--revolve", "12", "--out", str(out)]) == 0
    frames = sorted(out.glob("radial_0*.vtu"))
    m = meshio.read(frames[-1])
    assert m.cells[0].type == "hexahedron" and {"v_r", "tau0", "pressure"} <= set(m.point_data)
    z = m.points[:, 2]
    assert np.ptp(m.points[:, 1]) > 0 and np.ptp(z) > 0                 # a solid of revolution, not a plane
    reader = pv.get_reader(str(out / "radial.pvd"))
    assert len(reader.time_values) == len(frames)


def _start_and_interrupt(tmp_path, out, after):
    """`compare run sand-404 --resolution coarse`, SIGTERM `after` s into the fem2d run (after
    the summary of the last radial variant)."""
    import signal
    import time
    p = subprocess.Popen([sys.executable, "-m", "compare.cli", "run", "sand-404", "--resolution", "coarse",
                          "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen = False
    for line in p.stdout:                                   # the radial summaries come first (paper, consistent)
        seen = seen or "radial (consistent) model" in line
        if seen and "wall time" in line:
            break
    time.sleep(after)
    p.send_signal(signal.SIGTERM)
    rest, err = p.communicate(timeout=300)
    return p.returncode, rest, err


def test_interrupt_keeps_the_finished_frames(tmp_path):
    """Ctrl-C/SIGTERM during fem2d: the radial outputs, the fem2d frames so far with a .pvd
    listing only them, metrics.json marked incomplete; then a second, interrupted run does not
    replace a finished one."""
    meshio = pytest.importorskip("meshio")
    out = tmp_path / "o"
    code, rest, err = _start_and_interrupt(tmp_path, out, 4.0)
    assert code == 143 and "interrupted" in err and "Traceback" not in err, err
    assert sorted(q.name for q in tmp_path.iterdir()) == ["o"]         # no temporary folder left
    m = json.loads((out / "metrics.json").read_text())
    assert m["complete"] is False and "fem2d stopped at t = " in m["interrupted"]
    assert m["fem2d"]["outcome"] == "interrupted" and m["fem2d"]["crater_radius"] == 0.0
    assert m["radial"]["outcome"] == "ejection"
    assert "crater_radius_rel_diff" not in m.get("comparison", {})     # no comparison with an unfinished run
    import xml.etree.ElementTree as ET
    listed = [d.get("file") for d in ET.parse(out / "fem2d.pvd").getroot().iter("DataSet")]
    on_disk = sorted(q.name for q in out.glob("fem2d_*.vtu"))
    assert sorted(listed) == on_disk and len(on_disk) >= 1
    times = [float(d.get("timestep")) for d in ET.parse(out / "fem2d.pvd").getroot().iter("DataSet")]
    assert times == sorted(times) and times[-1] <= m["fem2d"]["breakdown_time"] + 1e-12
    for name in on_disk:                                    # every listed frame opens
        assert meshio.read(out / name).points.shape[0] > 0
    assert "INCOMPLETE" in (out / "report.md").read_text()
    # a finished run is never replaced by an unfinished one
    done = tmp_path / "done"
    assert main(["run", "sand-404", "--only", "radial", "--cells", "50", "--out", str(done)]) == 0
    before = {q.name: q.read_bytes() for q in done.iterdir()}
    code, rest, err = _start_and_interrupt(tmp_path, done, 2.0)
    assert code == 143 and "done.incomplete" in err
    assert {q.name: q.read_bytes() for q in done.iterdir()} == before
    assert json.loads((tmp_path / "done.incomplete" / "metrics.json").read_text())["complete"] is False
    assert main(["run", "sand-404", "--only", "radial", "--cells", "50", "--out", str(done)]) == 0
    assert not (tmp_path / "done.incomplete").exists()           # a finished run replaces it


def test_run_without_the_viz_extra_writes_metrics_and_report(tmp_path, monkeypatch, capsys):
    import compare.run as R
    real = R._have
    monkeypatch.setattr(R, "_have", lambda m: False if m in ("matplotlib", "meshio") else real(m))
    out = tmp_path / "o"
    assert main(["run", "sand-404", "--only", "radial", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [".compare-output.json", "metrics.json", "report.md", "scene.toml"]
    assert "matplotlib is not installed" in (out / "report.md").read_text()
    assert "pip install '.[viz]'" in capsys.readouterr().out


@pytest.mark.parametrize("old,new,words", [
    ("depth = 0.078 ", "# no depth ", ["charge.depth", "missing", "> 0"]),
    ("friction = 0.78 ", "frictoin = 0.78 ", ["medium.frictoin", "did you mean 'medium.friction'"]),
    ("density = 1520.0 ", 'density = "heavy" ', ["medium.density", "'heavy'", "finite number > 0"]),
    ("density = 1520.0 ", "density = nan ", ["medium.density", "nan", "finite"]),
    ("density = 1520.0 ", "density = -inf ", ["medium.density", "-inf", "finite"]),
    ("cohesion = 0.0 ", "cohesion = -5.0 ", ["medium.cohesion", "-5.0", ">= 0"]),
    ("depth = 0.078 ", "depth = 0.033 ", ["charge.cavity_radius", "charge.depth", "smaller"]),
    ("theta_max_deg = 89.5 ", "theta_max_deg = 91.0 ", ["model.theta_max_deg", "91.0", "< 90"]),
    ("breakdown_rise = 0.5 ", "breakdown_rise = 0.0 ", ["model.breakdown_rise", "0.0", "> 0 and <= 2"]),
    ("breakdown_rise = 0.5 ", "breakdown_rise = 2.01 ", ["model.breakdown_rise", "2.01", "<= 2"]),
    ("[medium]", "[medium\n", ["not valid TOML"]),
], ids=["missing", "unknown", "type", "nan", "inf", "negative", "depth", "theta", "rise0", "rise2", "toml"])
def test_bad_scene_file_through_the_cli(tmp_path, capsys, old, new, words):
    """Each bad scene: exit status 2, one message naming the file, the key, the value and what
    is allowed; no output folder, no temporary file."""
    import radial.scene
    base = open(radial.scene.shipped_scene_path("sand-404"), encoding="utf-8").read()
    assert old in base
    p = tmp_path / "bad.toml"
    p.write_text(base.replace(old, new, 1))
    out = tmp_path / "o"
    assert main(["run", str(p), "--only", "radial", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(p) in err, err
    for w in words:
        assert w.lower() in err.lower(), (w, err)
    assert sorted(q.name for q in tmp_path.iterdir()) == ["bad.toml"]


def test_unreadable_scene_through_the_cli(tmp_path):
    p = tmp_path / "bin.toml"
    p.write_bytes(b"\xff\xfe\x00\x01")
    code, out, err = run_cli("run", str(p), "--only", "radial", "--out", str(tmp_path / "o"))
    assert code == 2 and str(p) in err and "not a text" in err and "Traceback" not in err
    code, out, err = run_cli("run", str(tmp_path / "missing.toml"), "--only", "radial")
    assert code == 2 and "missing.toml" in err and "Shipped scenes" in err and "Traceback" not in err
    assert sorted(q.name for q in tmp_path.iterdir()) == ["bin.toml"]


# -- the two radial variants ---------------------------------------------------------------

def _variants_seen(monkeypatch):
    """Spy on radial.solve: the model.variant of every scene it is given."""
    import radial
    seen, real = [], radial.solve

    def spy(scene, *a, **k):
        seen.append(radial.load_scene(scene)["model.variant"])
        return real(scene, *a, **k)
    monkeypatch.setattr(radial, "solve", spy)
    return seen


def test_only_radial_consistent_runs_only_it(tmp_path, monkeypatch, capsys):
    seen = _variants_seen(monkeypatch)
    out = tmp_path / "o"
    assert main(["run", "sand-404", "--only", "radial_consistent", "--cells", "60", "--out", str(out)]) == 0
    assert seen and set(seen) == {"consistent"}
    m = json.loads((out / "metrics.json").read_text())
    assert "radial_consistent" in m and "radial" not in m and "fem2d" not in m
    assert m["radial_consistent"]["variant"] == "consistent" and m["radial_consistent"]["cells"] == 60
    for key in ("outcome", "crater_radius", "crater_radius_final", "breakdown_time", "apex_velocity", "wall_time"):
        assert key in m["radial_consistent"]
    assert (out / "radial_consistent.pvd").exists() and (out / "radial_consistent_crater.vtu").exists()
    assert not (out / "radial.pvd").exists() and not list(out.glob("radial_0*.vtu"))
    assert len(list(out.glob("radial_consistent_0*.vtu"))) >= 10
    rows = [ln for ln in (out / "report.md").read_text().splitlines() if ln.startswith("| R+ ")]
    assert rows == [f"| R+ (intermediate crater radius) [m] | - | {m['radial_consistent']['crater_radius']:.4g} | - | "
                    f"{m['observed']['crater_radius']:.4g} |"]
    assert "radial (consistent) model, 60 cells" in capsys.readouterr().out


def test_radial_is_the_paper_variant_whatever_the_scene_says(tmp_path, monkeypatch, capsys):
    """A scene with model.variant = "consistent": --only radial still runs the paper variant
    (and says so in the notes); --only radial_consistent the consistent one."""
    import radial.scene
    base = open(radial.scene.shipped_scene_path("sand-404"), encoding="utf-8").read()
    assert "[model]\n" in base
    p = tmp_path / "c.toml"
    p.write_text(base.replace("[model]\n", '[model]\nvariant = "consistent"\n', 1))
    seen = _variants_seen(monkeypatch)
    assert main(["run", str(p), "--only", "radial", "--cells", "40", "--out", str(tmp_path / "a")]) == 0
    assert seen and set(seen) == {"paper"}
    m = json.loads((tmp_path / "a" / "metrics.json").read_text())
    assert m["radial"]["variant"] == "paper" and m["resolved_scene"]["model"]["variant"] == "consistent"
    assert "the column 'radial' is the paper variant" in (tmp_path / "a" / "report.md").read_text()
    seen.clear()
    assert main(["run", str(p), "--only", "radial_consistent", "--cells", "40", "--out", str(tmp_path / "b")]) == 0
    assert set(seen) == {"consistent"}


def test_only_with_a_bad_name_lists_the_models():
    code, out, err = run_cli("run", "sand-404", "--only", "radial-consistent")
    assert code == 2 and "Traceback" not in err
    assert "radial-consistent" in err and "radial, radial_consistent, fem2d" in err, err


def test_figures_have_a_curve_for_each_variant(tmp_path, monkeypatch):
    """The histories, pressure and heap figures and the crater bars of a run with both radial
    variants: a curve (a bar) labelled 'radial (paper)' and one 'radial (consistent)'."""
    pytest.importorskip("matplotlib")
    import radial
    from compare import figures
    from compare.run import Run, _figures, compute, make_metrics
    scene = radial.load_scene("sand-404")
    a, b = compute(scene, "radial", 60, "coarse", echo=lambda *x: None), \
        compute(scene, "radial_consistent", 60, "coarse", echo=lambda *x: None)
    run = Run(results={**a.results, **b.results}, notes=[])
    labels = {}
    real = figures.save

    def spy(fig, path):
        labels[path.name] = {t.get_text() for ax in fig.axes for t in
                             (ax.get_legend().get_texts() if ax.get_legend() else [])}
        labels[path.name] |= {t.get_text() for ax in fig.axes for t in ax.get_xticklabels()}
        return real(fig, path)
    monkeypatch.setattr(figures, "save", spy)
    fig = _figures(tmp_path, scene, run, make_metrics(scene, run))
    assert {"histories", "pressure", "heap", "craters"} <= set(fig)
    for name in ("histories.png", "pressure.png", "heap.png"):
        assert {"radial (paper)", "radial (consistent)"} <= labels[name], (name, labels[name])
    assert {"radial (paper) R+", "radial (consistent) R+"} <= labels["craters.png"]


def test_sweep_has_a_column_set_per_radial_variant(tmp_path, monkeypatch, capsys):
    seen = _variants_seen(monkeypatch)
    spec = tmp_path / "s.toml"
    spec.write_text('base = "sand-404"\nmodels = ["radial", "radial_consistent"]\ncells = 40\n'
                    '[vary]\n"medium.friction" = {values = [0.6, 0.8]}\n')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "sw"), "--workers", "1"]) == 0
    import csv
    rows = list(csv.DictReader(open(tmp_path / "sw" / "results.csv")))
    assert len(rows) == 2
    for r in rows:
        for m in ("radial", "radial_consistent"):
            assert r[f"{m}_outcome"] == "ejection" and float(r[f"{m}_crater_radius"]) > 0
    assert seen.count("paper") == 2 and seen.count("consistent") == 2


@pytest.mark.parametrize("command", ["list", "run", "convergence", "sweep", "decompose", "calibrate", "docs"])
def test_every_commands_help_lists_its_choices_defaults_outputs_and_exit_codes(command):
    p = subprocess.run([sys.executable, "-m", "compare", command, "--help"], capture_output=True, text=True)
    assert p.returncode == 0 and p.stderr == ""
    text = " ".join(p.stdout.split())                  # argparse wraps lines
    assert "outputs:" in text and "exit status: 0" in text and "130 Ctrl-C" in text
    assert "-q, --quiet" in text and "-v, --verbose" in text
    if command in ("run", "decompose"):
        assert "{radial,radial_consistent,fem2d}" in text or command == "decompose"
        assert "{coarse,medium,fine}" in text and "default: coarse" in text
    if command != "list" and command != "docs":
        assert "compare docs " in text                  # the documentation a wheel user can reach


def test_docs_lists_and_prints_the_shipped_pages(tmp_path):
    p = subprocess.run([sys.executable, "-m", "compare", "docs"], capture_output=True, text=True, cwd=tmp_path)
    names = [ln.split()[0] for ln in p.stdout.splitlines() if ln.strip() and not ln.startswith("`")]
    assert p.returncode == 0 and {"usage", "theory", "scene-format", "limits"} <= set(names)
    page = subprocess.run([sys.executable, "-m", "compare", "docs", "scene-format"], capture_output=True, text=True,
                          cwd=tmp_path)
    assert page.returncode == 0 and page.stdout.startswith("# ")
    from pathlib import Path
    here = Path(__file__).resolve().parent.parent / "docs" / "scene-format.md"
    assert page.stdout.rstrip("\n") == here.read_text(encoding="utf-8").rstrip("\n")
    bad = subprocess.run([sys.executable, "-m", "compare", "docs", "usag"], capture_output=True, text=True)
    assert bad.returncode == 2 and "did you mean 'usage'" in bad.stderr and "Traceback" not in bad.stderr
