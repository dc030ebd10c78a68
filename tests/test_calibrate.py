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
    # the issue asks for 0.5%; the observations are the model's own, so the fit reaches them to
    # round-off (review: 1e-12): 1e-4 of mu and 1e-4 deg of theta0 (2e-5 of the box)
    assert abs(doc["best"]["medium.shear_modulus"] / MU - 1) < 1e-4, doc["best"]
    assert abs(doc["best"]["model.theta_max_deg"] - THETA) < 1e-4, doc["best"]
    assert doc["ok"] and doc["converged"] and not doc["warnings"]
    for name in ("sand-404", "sand-230"):         # the calibrated scenes load and carry the fit
        s = radial.load_scene(str(tmp_path / "o" / "calibrated" / f"{name}.toml"))
        assert s["medium.shear_modulus"] == pytest.approx(doc["best"]["medium.shear_modulus"], rel=1e-12)
        assert "compare calibrate" in s.source["medium.shear_modulus"]
    saved = json.loads((tmp_path / "o" / "calibration.json").read_text())
    assert saved["evaluation_count"] == len(saved["evaluations"]) > 5
    assert all(w > 0 for e in saved["evaluations"] for w in e["walls"])
    assert (tmp_path / "o" / "report.md").read_text().count("sand-") >= 2


T_LIN = np.linspace(0.0, 1.0, 10)


def _linear_spec(obs, sigma, log_b=False):
    fit = {"a": {"low": 0.0, "high": 4.0, "log": False},
           "b": {"low": 0.1, "high": 10.0, "log": True} if log_b else {"low": -2.0, "high": 3.0, "log": False}}
    return CalibrationSpec("<synthetic>", "radial", 200, "coarse", [], "crater_radius", sigma, {}, fit, list(obs),
                           "", 0, 200, 0.02)


def _linear_fit(obs, sigma, t=T_LIN, log_b=False):
    spec = _linear_spec(obs, sigma, log_b)

    def evaluate(points):
        return np.array([[p["a"] + p["b"] * ti for ti in t] for p in points])
    return spec, least_squares_fit(spec, evaluate)


@pytest.mark.parametrize("sigma_given,noise", [(0.02, 0.02), (0.02, 0.005), (None, 0.02)])
def test_covariance_equals_the_closed_form_of_the_linear_problem(sigma_given, noise):
    """v_i = a + b t_i, r_i = (v_i / o_i - 1) / sigma: r is linear in (a, b) with the matrix
    A_i = [1, t_i] / (sigma o_i), so C = s^2 (A^T A)^-1 exactly; with sigma given s^2 = 1
    whatever the residuals (a noise 4 x smaller must not shrink C), without it s^2 = SSR/(m-2)."""
    rng = np.random.default_rng(7)
    truth = 2.0 + 1.0 * T_LIN
    obs = truth * (1 + noise * rng.standard_normal(T_LIN.size))
    spec, f = _linear_fit(obs, sigma_given)
    sig = sigma_given or 1.0
    A = np.stack([np.ones_like(T_LIN), T_LIN], axis=1) / (sig * obs)[:, None]
    s2 = 1.0 if sigma_given else float(f.residuals @ f.residuals) / (T_LIN.size - 2)
    C = s2 * np.linalg.inv(A.T @ A)
    assert np.allclose(f.covariance, C, rtol=1e-6, atol=0), (f.covariance, C)
    assert f.values[-1] == pytest.approx(f.x["a"] + f.x["b"], rel=1e-9)
    g = A * (obs * sig)[:, None]                                      # d v / d (a, b)
    assert np.allclose(f.bands, np.sqrt(np.einsum("ij,jk,ik->i", g, C, g)), rtol=1e-6)


def test_one_sigma_of_a_log_scaled_key_is_ten_to_q_plus_minus_sd():
    """b fitted in log10: C is in log10 b, and one_sigma gives 10^(log10 b -+ sd) (cut at the box)."""
    from compare.calibrate import one_sigma
    rng = np.random.default_rng(3)
    truth = 2.0 + 1.0 * T_LIN
    obs = truth * (1 + 0.02 * rng.standard_normal(T_LIN.size))
    spec, f = _linear_fit(obs, 0.02, log_b=True)
    b = f.x["b"]
    A = np.stack([np.ones_like(T_LIN), b * math.log(10) * T_LIN], axis=1) / (0.02 * obs)[:, None]   # d r / d log10 b
    C = np.linalg.inv(A.T @ A)
    assert np.allclose(f.covariance, C, rtol=1e-4), (f.covariance, C)
    sd = math.sqrt(C[1, 1])
    lo, hi = one_sigma(spec, f)["b"]
    assert lo == pytest.approx(b * 10 ** -sd, rel=1e-4) and hi == pytest.approx(b * 10 ** sd, rel=1e-4)
    sa = math.sqrt(C[0, 0])
    assert one_sigma(spec, f)["a"] == pytest.approx([f.x["a"] - sa, f.x["a"] + sa], rel=1e-4)


def _coverage(draws, sigma_given, m, scale=1.0, seed=20261217):
    """How often the one-sigma intervals of a and b (through one_sigma) and the band of the
    value at t = 1 hold the truth, for a relative noise of 2%; scale widens them (a test of
    the test)."""
    from compare.calibrate import one_sigma
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, m)
    truth = 2.0 + 1.0 * t
    hits = np.zeros(3)
    for _ in range(draws):
        obs = truth * (1 + 0.02 * rng.standard_normal(m))
        spec, f = _linear_fit(obs, 0.02 if sigma_given else None, t=t)
        iv = one_sigma(spec, f)
        for j, (k, true) in enumerate((("a", 2.0), ("b", 1.0))):
            mid = f.x[k]
            hits[j] += abs(true - mid) <= scale * (iv[k][1] - iv[k][0]) / 2
        hits[2] += abs(f.values[-1] - truth[-1]) <= scale * f.bands[-1]
    return hits / draws


@pytest.mark.parametrize("sigma_given,m", [(True, 10), (False, 6)])
def test_one_sigma_bands_cover_the_truth_as_they_should(sigma_given, m):
    """600 seeded draws (binomial sd 1.9%; the window is 3 sd): with sigma given, 68.3%; with
    sigma estimated from 6 residuals (4 degrees of freedom), Student's t: P(|t_4| < 1) = 62.6%,
    which an s^2 of SSR/m (52%) or a given sigma (68%) would miss."""
    from scipy.stats import t as student
    want = 0.6827 if sigma_given else float(student.cdf(1, m - 2) - student.cdf(-1, m - 2))
    cover = _coverage(600, sigma_given, m)
    assert np.all(np.abs(cover - want) < 0.057), (cover, want)


def test_the_coverage_test_sees_bands_23_percent_too_wide():
    """The power of the test above: intervals 1.23 x too wide (a covariance 1.5 x too large)
    cover 78% and fail its window."""
    cover = _coverage(600, True, 10, scale=1.23)
    assert np.all(np.abs(cover - 0.6827) >= 0.057), cover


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
    (('profile_points = 0', 'profile_points = 0\nsigma = 1e-308'), ["sigma", "1e-308", "from 1e-6"]),
    (('"model.theta_max_deg" = [85.0, 89.9]', '"observed.crater_depth" = [1.0, 2.0]'), ["observed.crater_depth",
                                                                                       "not a model parameter"]),
    (('"model.theta_max_deg" = [85.0, 89.9]', '"model.theta_max_deg" = [85.0, 85.00000001]'), ["too narrow"]),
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
    # and scripts/calibrate_sand.py's optimum (docs/calibration.md: 3.079e5 Pa, 89.522 deg)
    assert doc["best"]["medium.shear_modulus"] == pytest.approx(3.079e5, rel=1e-3)
    assert doc["best"]["model.theta_max_deg"] == pytest.approx(89.522, abs=0.005)
    assert doc["ok"] and doc["covariance"]["matrix"] is not None and doc["one_sigma"]
    lo, hi = doc["one_sigma"]["medium.shear_modulus"]
    assert f"| {lo:.4g} to {hi:.4g} |" in (tmp_path / "sand" / "report.md").read_text()


def test_spec_loads_with_defaults(tmp_path):
    s = load_calibration_spec(synthetic_spec(tmp_path))
    assert s.model == "radial" and s.keys == ["medium.shear_modulus", "model.theta_max_deg"]
    assert s.coordinates() == ["log10 medium.shear_modulus", "model.theta_max_deg"]
    assert os.path.basename(s.path) == "syn.toml"


@pytest.mark.parametrize("name", ["schooner", "sedan", "sand-404"])
def test_the_drawn_crater_holds_the_intermediate_craters_volume(name):
    """radial.ballistics.final_ground draws the crater down to cone_depth: the volume of the
    drawn profile, 2 pi int x |z| dx over x < R_final, is the intermediate cone's
    pi R+^2 H / 3 (slumping moves material, it does not make any); without slumping the
    depth is H."""
    from radial.ballistics import cone_depth, final_ground
    s = radial.load_scene(name)
    r = radial.solve(s, 200)
    H = s["charge.depth"]
    x, z = final_ground(r, H, n=4000)
    inside = x <= r.crater_radius_final
    xi, zi = x[inside], z[inside]
    vol = float(np.sum(np.pi * (xi[1:] + xi[:-1]) * 0.5 * -(zi[1:] + zi[:-1]) * np.diff(xi)))
    assert vol == pytest.approx(np.pi * r.crater_radius ** 2 * H / 3, rel=2e-3)
    assert -zi.min() == pytest.approx(cone_depth(r, H), rel=1e-12)
    assert (cone_depth(r, H) < H) == bool(r.slope_corrected)


def test_ctrl_c_keeps_the_evaluations_and_the_rerun_ends_at_the_same_fit(tmp_path):
    """A real SIGINT to the `compare calibrate` program on a process pool: exit 130, one line
    saying how many evaluations were kept, no worker left; the same command again finishes at
    the fit of an uninterrupted run. The signal goes as soon as the first evaluation is kept:
    the whole run takes about a second on two workers, and a second's wait after the first
    evaluation let it finish before the signal (a CI run of 2026-12-25: 70 of 70 kept)."""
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
        time.sleep(0.01)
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
    # the kept evaluations were made by pool workers, the rest here: the standard for
    # pool against in-process, 1e-10 (a CI machine differed from the uninterrupted fit by 3e-13)
    for k, v in whole["best"].items():
        assert abs(doc["best"][k] / v - 1) < 1e-10, (k, v, doc["best"][k])
    assert f"{kept} evaluation(s) already" in r.stdout


def _spec_text(tmp_path, body):
    p = tmp_path / "x.toml"
    p.write_text(body)
    return p


def test_a_fit_without_a_crater_at_the_optimum_fails_with_status_1(tmp_path):
    """The box's middle (15.5 kPa above sand-404) is a camouflet and so is everything the
    fit reaches: exit 1, the reason on stderr, calibration.json says so, no calibrated/."""
    p = _spec_text(tmp_path, 'scenes = ["sand-404"]\ntarget = "crater_radius"\nprofile_points = 0\n'
                   '[fit]\n"ambient.pressure" = [1000.0, 30000.0]\n')
    r = run_cli(["calibrate", str(p), "--out", str(tmp_path / "o")], tmp_path)
    assert r.returncode == 1 and "no crater at the optimum in scene sand-404 (camouflet)" in r.stderr, r.stderr
    doc = json.loads((tmp_path / "o" / "calibration.json").read_text())
    assert doc["ok"] is False and doc["problems"]
    assert not (tmp_path / "o" / "calibrated").exists()


def test_a_key_at_its_bound_is_said(tmp_path):
    """Observations made with mu = 5e4 Pa, below the box [1e5, 1e6]: the fit ends at the
    bound, and calibration.json, the report and the console say so."""
    obs = {n: radial.solve(radial.load_scene(n).replace(**{"medium.shear_modulus": 5e4, "model.theta_max_deg": THETA}),
                           200).crater_radius for n in ("sand-404", "sand-230")}
    p = synthetic_spec(tmp_path)
    text = p.read_text()
    for n, v in obs.items():
        text = "\n".join(f'"{n}" = {v!r}' if ln.startswith(f'"{n}" =') else ln for ln in text.splitlines()) + "\n"
    p.write_text(text)
    lines = []
    doc = run_calibration(p, tmp_path / "o", workers=1, echo=lines.append)
    assert doc["at_bound"]["medium.shear_modulus"] is True
    assert doc["best"]["medium.shear_modulus"] == pytest.approx(1e5, rel=1e-4)
    assert any(ln.startswith("warning: medium.shear_modulus ended at a bound") for ln in lines), lines
    assert "ended at a bound" in (tmp_path / "o" / "report.md").read_text()


def test_an_evaluations_file_that_is_not_ours_is_never_replaced(tmp_path):
    p = synthetic_spec(tmp_path)
    out = tmp_path / "o"
    run_calibration(p, out, workers=1, echo=quiet)
    (out / "evaluations.json").write_text('{"my": "own data"}')
    for extra in ([], ["--force"]):
        r = run_cli(["calibrate", str(p), "--out", str(out)] + extra, tmp_path)
        assert r.returncode == 2 and "not the evaluations of a calibration" in r.stderr, r.stderr
        assert (out / "evaluations.json").read_text() == '{"my": "own data"}'


def test_unreadable_kept_evaluations_are_run_again(tmp_path):
    p = synthetic_spec(tmp_path)
    out = tmp_path / "o"
    first = run_calibration(p, out, workers=1, echo=quiet)
    ev = json.loads((out / "evaluations.json").read_text())
    ev["evaluations"][0]["values"][0] = None
    ev["evaluations"][1]["x"] = [1, 2]
    ev["evaluations"][2]["outcomes"][0] = "timeout"
    (out / "evaluations.json").write_text(json.dumps(ev))
    lines = []
    again = run_calibration(p, out, workers=1, echo=lines.append)
    assert any("3 evaluation(s) unreadable" in ln for ln in lines), lines
    assert "(3 evaluation(s) run" in lines[-1], lines[-1]
    assert again["best"] == first["best"]


def test_force_on_another_calibrations_folder_leaves_none_of_its_results(tmp_path):
    p = synthetic_spec(tmp_path)
    out = tmp_path / "o"
    run_calibration(p, out, workers=1, echo=quiet)
    q = tmp_path / "one.toml"
    q.write_text('scenes = ["schooner"]\nsigma = 0.05\nprofile_points = 0\n[fit]\n"charge.kinetic_fraction" = [0.0, 0.2]\n')
    with pytest.raises(Exception, match="another calibration"):
        run_calibration(q, out, workers=1, echo=quiet)
    run_calibration(q, out, workers=1, force=True, echo=quiet)
    assert sorted(os.listdir(out / "calibrated")) == [".compare-output.json", "schooner.toml"]


def test_a_scan_starts_the_fit_where_the_middle_has_no_crater(tmp_path):
    """Observations the radial model made with 3 kPa above sand-404; the box [1, 30] kPa has a
    camouflet at its middle (15.5 kPa): from there the fit has no answer (exit 1), with
    scan = 5 it starts at the best of five points and finds 3 kPa."""
    obs = radial.solve(radial.load_scene("sand-404").replace(**{"ambient.pressure": 3000.0}), 200).crater_radius
    body = ('scenes = ["sand-404"]\ntarget = "crater_radius"\nprofile_points = 0\n{scan}'
            '[fit]\n"ambient.pressure" = [1000.0, 30000.0]\n[observed]\n"sand-404" = ' + repr(obs) + "\n")
    p = _spec_text(tmp_path, body.format(scan=""))
    r = run_cli(["calibrate", str(p), "--out", str(tmp_path / "mid")], tmp_path)
    assert r.returncode == 1 and "no crater at the optimum" in r.stderr, r.stderr
    p = _spec_text(tmp_path, body.format(scan="scan = 5\n"))
    doc = run_calibration(p, tmp_path / "scan", workers=1, echo=quiet)
    assert doc["ok"] and doc["scan"]["points"] == 5
    assert doc["best"]["ambient.pressure"] == pytest.approx(3000.0, rel=1e-3)
