"""`compare calibrate`: known parameters refitted, the covariance's coverage, bad specs,
the pool / in-process / Dask fits, resuming, the shipped sand calibration."""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

import radial
from compare.calibrate import CalibrationSpec, least_squares_fit, load_calibration_spec, run_calibration

MU, THETA = 2.0e5, 88.0           # the "true" sand of the synthetic observations


def quiet(*a, **k):
    pass


def synthetic_spec(tmp_path, extra="", models='["radial"]'):
    """Sand scenes whose observed R+ the radial model itself made with mu = 2e5 Pa, theta0 = 88 deg."""
    obs = {n: radial.solve(radial.load_scene(n).replace(**{"medium.shear_modulus": MU, "model.theta_max_deg": THETA}),
                           200).crater_radius for n in ("sand-404", "sand-230")}
    p = tmp_path / "syn.toml"
    p.write_text(f"""models = {models}
cells = 200
scenes = ["sand-404", "sand-230"]
target = "crater_radius"
profile_points = 0
{extra}
[fit]
"medium.shear_modulus" = {{low = 1e5, high = 1e6, log = true}}
"model.theta_max_deg" = [85.0, 89.9]
[observed]
"sand-404" = {obs['sand-404']!r}
"sand-230" = {obs['sand-230']!r}
""")
    return p


def test_known_parameters_are_refitted_from_the_middle(tmp_path):
    p = synthetic_spec(tmp_path)
    doc = run_calibration(p, tmp_path / "o", workers=1, echo=quiet)
    assert doc["start"]["model.theta_max_deg"] == pytest.approx(87.45)          # the bounds' middle
    assert doc["start"]["medium.shear_modulus"] == pytest.approx(math.sqrt(1e5 * 1e6))
    assert abs(doc["best"]["medium.shear_modulus"] / MU - 1) < 0.005, doc["best"]
    assert abs(doc["best"]["model.theta_max_deg"] / THETA - 1) < 0.005, doc["best"]
    for name in ("sand-404", "sand-230"):         # the calibrated scenes load and carry the fit
        s = radial.load_scene(str(tmp_path / "o" / "calibrated" / f"{name}.toml"))
        assert s["medium.shear_modulus"] == pytest.approx(doc["best"]["medium.shear_modulus"], rel=1e-12)
        assert "compare calibrate" in s.source["medium.shear_modulus"]
    saved = json.loads((tmp_path / "o" / "calibration.json").read_text())
    assert saved["evaluation_count"] == len(saved["evaluations"]) > 5
    assert all(w > 0 for e in saved["evaluations"] for w in e["walls"])
    assert (tmp_path / "o" / "report.md").read_text().count("sand-") >= 2


def _linear_spec(obs, sigma):
    fit = {"a": {"low": 0.0, "high": 4.0, "log": False}, "b": {"low": -2.0, "high": 3.0, "log": False}}
    return CalibrationSpec("<synthetic>", "radial", 200, "coarse", [], "crater_radius", sigma, {}, fit, list(obs),
                           "", 0, 200, 0.02)


@pytest.mark.parametrize("given_sigma", [True, False])
def test_one_sigma_bands_cover_the_truth_68_percent(given_sigma):
    """A model v_i = a + b t_i observed with a relative noise of 2%: over 300 seeded draws the
    one-sigma intervals of a and b, and the band of the value at t = 1, cover the truth in
    68% of them (binomial sd 2.7%: the bounds are 2.6 sd). With sigma estimated from the
    residuals (40 points) the coverage is that of Student's t with 38 dof, 67.7%."""
    rng = np.random.default_rng(20261217)
    a0, b0, sig = 2.0, 1.0, 0.02
    m = 10 if given_sigma else 40
    t = np.linspace(0.0, 1.0, m)
    truth = a0 + b0 * t
    hits = np.zeros(3)
    draws = 300
    for _ in range(draws):
        obs = truth * (1 + sig * rng.standard_normal(m))
        spec = _linear_spec(obs, sig if given_sigma else None)

        def evaluate(points):
            return np.array([[p["a"] + p["b"] * ti for ti in t] for p in points])
        f = least_squares_fit(spec, evaluate)
        sd = np.sqrt(np.diag(f.covariance))
        hits[0] += abs(f.x["a"] - a0) <= sd[0]
        hits[1] += abs(f.x["b"] - b0) <= sd[1]
        hits[2] += abs(f.values[-1] - truth[-1]) <= f.bands[-1]
    cover = hits / draws
    assert np.all(np.abs(cover - 0.683) < 0.07), cover


def run_cli(args, cwd):
    return subprocess.run([sys.executable, "-m", "compare.cli", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300)


@pytest.mark.parametrize("change,words", [
    (('"model.theta_max_deg" = [85.0, 89.9]', '"model.theta_max_dg" = [85.0, 89.9]'),
     ["model.theta_max_dg", "model.theta_max_deg"]),
    (('"model.theta_max_deg" = [85.0, 89.9]', '"model.theta_max_deg" = [85.0, 95.0]'),
     ["model.theta_max_deg", "95", "< 90"]),
    (('models = ["radial"]', 'models = ["radial", "fem2d"]'), ["models", "one model"]),
    (('cells = 200', 'cells = 200\nsteps = 3'), ["steps", "the keys are"]),
    (('scenes = ["sand-404", "sand-230"]', 'scenes = ["sand-404", "bare.toml"]'), ["bare", "observed.crater_radius"]),
])
def test_bad_specs_exit_2_with_one_line(tmp_path, change, words):
    p = synthetic_spec(tmp_path)
    text = p.read_text()
    assert change[0] in text
    text = text.replace(change[0], change[1])
    if "bare.toml" in change[1]:
        base = open(radial.scene.shipped_scene_path("sand-230"), encoding="utf-8").read()
        lines = [ln for ln in base.splitlines() if "observed" not in ln and not ln.startswith('name =')]
        (tmp_path / "bare.toml").write_text('name = "bare"\n' + "\n".join(lines) + "\n")
        text = text.replace('"sand-230" = ', '# "sand-230" = ')
    p.write_text(text)
    r = run_cli(["calibrate", str(p), "--out", str(tmp_path / "o")], tmp_path)
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert str(p) in lines[0] and all(w in lines[0] for w in words), lines[0]
    assert not (tmp_path / "o").exists()


def test_fem2d_cannot_fit_the_radial_models_theta0(tmp_path):
    p = synthetic_spec(tmp_path, models='["fem2d"]')
    r = run_cli(["calibrate", str(p), "--out", str(tmp_path / "o")], tmp_path)
    assert r.returncode == 2 and "fem2d does not use model.theta_max_deg" in r.stderr, r.stderr


def test_pool_in_process_and_dask_give_the_same_fit(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    p = synthetic_spec(tmp_path)
    one = run_calibration(p, tmp_path / "one", workers=1, echo=quiet)
    pool = run_calibration(p, tmp_path / "pool", workers=2, echo=quiet)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        dask = run_calibration(p, tmp_path / "dask", scheduler=c.scheduler_address, echo=quiet)
    for other in (pool, dask):
        for k, v in one["best"].items():
            assert abs(other["best"][k] / v - 1) < 1e-10, (k, v, other["best"][k])
        assert other["evaluation_count"] == one["evaluation_count"]


def test_a_second_run_takes_up_the_evaluations(tmp_path):
    """Run again on the same folder: nothing is evaluated again and the fit is the same; with
    half the evaluations (a run cut off) only the rest are run, to the same fit."""
    p = synthetic_spec(tmp_path)
    out = tmp_path / "o"
    first = run_calibration(p, out, workers=1, echo=quiet)
    lines = []
    again = run_calibration(p, out, workers=1, echo=lines.append)
    assert again["best"] == first["best"]
    assert f"{first['evaluation_count']} evaluation(s) already" in lines[0]
    assert "(0 evaluation(s) run" in lines[-1]
    ev = json.loads((out / "evaluations.json").read_text())
    half = len(ev["evaluations"]) // 2
    ev["evaluations"] = ev["evaluations"][:half]
    (out / "evaluations.json").write_text(json.dumps(ev))
    lines = []
    third = run_calibration(p, out, workers=1, echo=lines.append)
    assert third["best"] == first["best"]
    assert f"({first['evaluation_count'] - half} evaluation(s) run" in lines[-1]


def test_a_users_file_in_calibrated_is_never_touched(tmp_path):
    p = synthetic_spec(tmp_path)
    out = tmp_path / "o"
    run_calibration(p, out, workers=1, echo=quiet)
    mine = out / "calibrated" / "notes.txt"
    mine.write_text("my notes")
    r = run_cli(["calibrate", str(p), "--out", str(out), "--force"], tmp_path)
    assert r.returncode == 2 and "calibrated" in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert mine.read_text() == "my notes"


def test_the_shipped_sand_calibration_reproduces_the_shipped_scenes(tmp_path):
    """calibrate-sand refits mu and theta0 to the paper's calculated R+/H: the shipped sand
    scenes' values (rounded from scripts/calibrate_sand.py's optimum) within 2%."""
    (tmp_path / "calibrate-sand").mkdir()        # a folder of the spec's name is not the spec (it once was)
    r = run_cli(["calibrate", "calibrate-sand", "--out", str(tmp_path / "sand")], tmp_path)
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "sand" / "calibration.json").read_text())
    for name in ("sand-404", "sand-230"):
        s = radial.load_scene(name)
        assert abs(doc["best"]["medium.shear_modulus"] / s["medium.shear_modulus"] - 1) < 0.02
        assert abs(doc["best"]["model.theta_max_deg"] / s["model.theta_max_deg"] - 1) < 0.02
        assert abs(doc["scenes"][name]["relative_error"]) < 1e-3
    assert doc["covariance"]["matrix"] is not None and doc["one_sigma"]


def test_spec_loads_with_defaults(tmp_path):
    s = load_calibration_spec(synthetic_spec(tmp_path))
    assert s.model == "radial" and s.keys == ["medium.shear_modulus", "model.theta_max_deg"]
    assert s.coordinates() == ["log10 medium.shear_modulus", "model.theta_max_deg"]
    assert os.path.basename(s.path) == "syn.toml"


@pytest.mark.parametrize("name", ["schooner", "sand-404", "teapot-ess"])
def test_cone_depth_keeps_the_cone_volume(name):
    """radial.ballistics.cone_depth: the slumped cone holds the intermediate crater's volume,
    pi R+^2 H / 3 = pi R_final^2 D / 3; where nothing slumps its depth is H."""
    from radial.ballistics import cone_depth
    s = radial.load_scene(name)
    r = radial.solve(s, 200)
    H = s["charge.depth"]
    D = cone_depth(r, H)
    if r.slope_corrected:
        assert D < H and r.crater_radius_final > r.crater_radius
        assert r.crater_radius_final ** 2 * D == pytest.approx(r.crater_radius ** 2 * H, rel=1e-12)
    else:
        assert D == H


def test_ctrl_c_keeps_the_evaluations_and_the_rerun_ends_at_the_same_fit(tmp_path):
    """A real SIGINT to the `compare calibrate` program on a process pool (each batch a fork:
    the run takes tens of seconds): exit 130, one line saying how many evaluations were
    kept, no worker left; the same command again finishes at the fit of an uninterrupted run."""
    import signal
    import time
    p = synthetic_spec(tmp_path)
    whole = run_calibration(p, tmp_path / "whole", workers=1, echo=quiet)
    exe = os.path.join(os.path.dirname(sys.executable), "compare")
    args = [exe, "calibrate", str(p), "--out", str(tmp_path / "cut"), "--workers", "2"]
    proc = subprocess.Popen(args, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    t0 = time.monotonic()
    while not (tmp_path / "cut" / "evaluations.json").exists():
        assert proc.poll() is None and time.monotonic() - t0 < 120, proc.communicate()
        time.sleep(0.1)
    time.sleep(1.0)
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "Traceback" not in err, (proc.returncode, err)
    assert "interrupted" in err and "evaluation(s) kept in evaluations.json" in err, err
    kept = len(json.loads((tmp_path / "cut" / "evaluations.json").read_text())["evaluations"])
    assert 0 < kept < whole["evaluation_count"]
    assert not (tmp_path / "cut" / "calibration.json").exists()
    r = subprocess.run(args[:-2] + ["--workers", "1"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "cut" / "calibration.json").read_text())
    assert doc["best"] == whole["best"]
    assert f"{kept} evaluation(s) already" in r.stdout
