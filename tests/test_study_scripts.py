"""The consistent variant's study scripts (scripts/consistent_*.py, scripts/_study.py) as a user
meets them: a bad value or an --out that is not theirs is one line and exit 2, the user's file
untouched; a real Ctrl-C ends with 130, one line, no traceback, no temporary copy left."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_interrupts import _children, _interrupt_when

SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"


def _run(args, cwd):
    return subprocess.run([sys.executable, str(SCRIPTS / args[0]), *args[1:]], cwd=cwd, capture_output=True,
                          text=True, timeout=120)


@pytest.mark.parametrize("args, says", [
    (["consistent_fields.py", "--cases", "9"], "--cases = '9': it must be indices from 0 to 4"),
    (["consistent_fields.py", "--cases", "a"], "--cases = 'a'"),
    (["consistent_share.py", "--forms", "99"], "--forms = '99'"),
    (["consistent_fields.py", "--report", "--out", "nothere.json"], "there is no such file to report"),
    (["consistent_fields.py", "--out", "nodir/x.json"], "it cannot be written there"),
    (["consistent_fields.py", "--fractions", "0.5,0.2"], "--fractions = '0.5,0.2': it must be increasing"),
    (["consistent_fields.py", "--fractions", "1.5"], "--fractions = '1.5'"),
    (["consistent_fields.py", "--preset", "huge"], "--preset = 'huge': allowed are coarse, medium, fine"),
    (["consistent_split.py", "--preset", "huge"], "--preset = 'huge': allowed are coarse, medium, fine"),
    (["consistent_split.py", "--cone", "sky"], "--cone = 'sky': allowed are scene, corner"),
    (["consistent_split.py", "--workers", "0"], "--workers = 0: give at least 1"),
    (["consistent_split.py", "--max-steps", "0"], "--max-steps = 0: give at least 1"),
    (["consistent_split.py", "--mesh", "ray"], "--mesh = 'ray': allowed are conformal, rays"),
    (["consistent_split.py", "--out", "nodir/x.json"], "it cannot be written there"),
    (["validity_map.py", "--resolution", "huge"], "--resolution = 'huge': allowed are coarse, medium, fine"),
    (["validity_map.py", "--workers", "0"], "--workers = 0: give at least 1"),
    (["validity_map.py", "--out", "nodir/x.json"], "it cannot be written there"),
])
def test_a_bad_value_is_one_line_and_exit_2(tmp_path, args, says):
    r = _run(args, tmp_path)
    assert r.returncode == 2, r.stderr
    assert says in r.stderr and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr, r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_an_out_that_is_a_users_file_or_folder_is_refused_and_kept(tmp_path):
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes\n")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "a.txt").write_text("a\n")
    for out in ("notes.txt", "mine"):
        r = _run(["consistent_fields.py", "--cases", "2", "--out", out], tmp_path)
        assert r.returncode == 2 and "not a results file of this script" in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert notes.read_text() == "my notes\n" and (tmp_path / "mine" / "a.txt").read_text() == "a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine", "notes.txt"]


def test_the_split_refuses_to_add_results_of_the_other_mesh_and_keeps_the_file(tmp_path):
    """--mesh rays with an --out whose results were made on the conformal mesh (an entry without
    "mesh" is of that mesh, as every file before the option), and the other way round: one line,
    exit 2, before any run, the file as it was. The file holds every variant of the map, so that
    without the check the script would run nothing and print its table (exit 0), not fem2d."""
    sys.path.insert(0, str(SCRIPTS))
    try:
        from validity_map import key, variants
    finally:
        sys.path.remove(str(SCRIPTS))
    for mine, mesh in (({"outcome": "ejection", "crater_radius": 0.1}, "rays"),
                       ({"outcome": "ejection", "crater_radius": 0.1, "mesh": "rays"}, "conformal")):
        out = tmp_path / "split.json"
        text = json.dumps({key(*v): mine for v in variants()}, indent=1)
        out.write_text(text)
        r = _run(["consistent_split.py", "--mesh", mesh, "--out", str(out)], tmp_path)
        assert r.returncode == 2 and f"not --mesh {mesh}: give another --out" in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr, r.stderr
        assert out.read_text() == text and sorted(p.name for p in tmp_path.iterdir()) == ["split.json"]


@pytest.mark.parametrize("script", ["consistent_split.py", "validity_map.py"])
def test_a_read_only_folder_as_out_is_refused_before_any_run(tmp_path, script):
    """--out in a folder that cannot be written to (read-only for real): one line, exit 2, at once."""
    from test_outputs import read_only
    with read_only(tmp_path / "ro") as ro:
        r = _run([script, "--out", str(ro / "map.json")], tmp_path)
        assert r.returncode == 2 and "it cannot be written there" in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and list(ro.iterdir()) == []


@pytest.mark.parametrize("script", ["consistent_split.py", "validity_map.py"])
def test_the_split_and_the_map_refuse_an_out_that_is_not_theirs_and_keep_it(tmp_path, script):
    """scripts/consistent_split.py and scripts/validity_map.py: a user's file (text, or JSON of
    another shape) or folder as --out is refused before any run, and left as it was."""
    mine = {"notes.txt": "my notes\n", "other.json": '{"a": 1}\n', "list.json": "[1, 2]\n",
            "fem.json": '{"fem2d": {"x": 1}}\n'}
    for name, text in mine.items():
        (tmp_path / name).write_text(text)
    (tmp_path / "mine").mkdir()
    for out in (*mine, "mine"):
        r = _run([script, "--out", out], tmp_path)
        assert r.returncode == 2 and "not a results file of this script" in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert {p.name: p.read_text() for p in tmp_path.iterdir() if p.is_file()} == mine
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([*mine, "mine"])


def test_the_map_refuses_to_add_runs_of_another_resolution(tmp_path):
    """scripts/validity_map.py: a map kept at one resolution is not extended with runs at another
    (the table would mix meshes); one line, exit 2, the file as it was."""
    kept = tmp_path / "map.json"
    kept.write_text('{"resolution": "coarse", "fem2d": {"sand-404|0.06|0.3": {"outcome": "ejection"}}}\n')
    before = kept.read_text()
    r = _run(["validity_map.py", "--resolution", "medium", "--out", "map.json"], tmp_path)
    assert r.returncode == 2 and "it holds a map at resolution 'coarse'" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and kept.read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.json"]


def test_ctrl_c_ends_a_study_with_130_and_leaves_no_copy(tmp_path):
    """A real SIGINT while the study runs its patched copy: 130, one line, the copy removed."""
    env = {**os.environ, "TMPDIR": str(tmp_path)}          # the patched copy's folder goes here
    p = subprocess.Popen([sys.executable, str(SCRIPTS / "consistent_share.py"), "--forms", "1"], cwd=tmp_path,
                         env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 60
    while not any(tmp_path.iterdir()) and time.monotonic() < deadline:   # the copy exists: the study runs
        time.sleep(0.1)
    assert any(tmp_path.iterdir()), "the study made no temporary copy"
    time.sleep(2.0)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert err.strip() == "consistent_share.py: interrupted", err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("script", ["consistent_split.py", "validity_map.py"])
def test_ctrl_c_on_a_pool_study_ends_it_with_130_and_no_worker_left(tmp_path, script):
    """A real Ctrl-C (SIGINT to the whole process group, as a terminal sends it) while the two
    workers run fem2d: 130, the one line "interrupted", no traceback from the parent or the
    workers, no worker left, no --out half written (no variant has finished yet)."""
    p = subprocess.Popen([sys.executable, str(SCRIPTS / script), "--workers", "2", "--out", "map.json"],
                         cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    kids = set()

    def started():
        kids.update(_children(p.pid))
        return len(kids) >= 2
    out, err = _interrupt_when(p, started, "the pool's start", 2.0)     # 2 s: the workers inside fem2d
    assert p.returncode == 130, err
    assert err.strip() == f"{script}: interrupted", err
    for k in kids:
        assert not Path(f"/proc/{k}").exists() or "Z" in Path(f"/proc/{k}/stat").read_text().split()[2]
    assert sorted(x.name for x in tmp_path.iterdir()) == []


def test_a_patch_that_no_longer_applies_is_one_line(tmp_path, monkeypatch):
    """The kernel's text changed under a study: it says so in one line (StudyOutOfDate), exit 1."""
    sys.path.insert(0, str(SCRIPTS))
    import _study
    with pytest.raises(_study.StudyOutOfDate, match="has changed"):
        with _study.patched_package([("this text is not in the kernel", "x")]):
            pass
    bad = tmp_path / "bad.patch"
    bad.write_text("--- a/radial/consistent.py\n+++ b/radial/consistent.py\n@@ -1,1 +1,1 @@\n-no such line\n+x\n")
    with pytest.raises(_study.StudyOutOfDate, match="no longer applies"):
        with _study.patched_package(patch=bad):
            pass
    monkeypatch.setattr(sys, "argv", ["study.py"])

    def main():
        raise _study.StudyOutOfDate("radial/consistent.py has changed")
    handler = signal.getsignal(signal.SIGTERM)
    try:
        with pytest.raises(SystemExit) as e:
            _study.run(main)
    finally:
        signal.signal(signal.SIGTERM, handler)             # run() installs the study's own
    assert e.value.code == 1


def test_the_ray_frame_shear_of_a_deviator_built_in_the_ray_frame():
    """consistent_fields.ray_frame_shear, which reads fem2d's tau_r_theta and normal mode for the
    inter-ray shear study: a deviator made of a known shear and normal mode on the ray at angle
    theta, written in the cylinder's (r, z, hoop) Mandel form, gives them back; a rotation by the
    wrong angle does not."""
    sys.path.insert(0, str(SCRIPTS))
    try:
        from consistent_fields import ray_frame_shear
    finally:
        sys.path.remove(str(SCRIPTS))
    import numpy as np
    for theta, tau, sn in ((0.0, 1.5, -2.0), (0.7, 3.0, 1.0), (1.4, -0.8, 4.0)):
        er, et = np.array([np.sin(theta), np.cos(theta)]), np.array([np.cos(theta), -np.sin(theta)])
        # e_n = diag(-2, 1, 1) / sqrt 6 in (r, theta, phi): s_rr = -2 sn / sqrt 6, s_tt = s_pp = sn / sqrt 6
        a = sn / np.sqrt(6.0)
        S = tau * (np.outer(er, et) + np.outer(et, er)) - 2.0 * a * np.outer(er, er) + a * np.outer(et, et)
        mandel = np.array([S[0, 0], S[1, 1], a, np.sqrt(2.0) * S[0, 1]])
        got_tau, got_sn = ray_frame_shear(mandel, theta)
        assert abs(got_tau - tau) < 1e-12 and abs(got_sn - sn) < 1e-12
        if abs(tau) > 0:
            assert abs(ray_frame_shear(mandel, theta + 0.2)[0] - tau) > 1e-3


def test_the_balance_read_from_the_variants_own_state_leaves_the_fields_inertia():
    """consistent_fields.balance_terms, which splits each ray's radial balance into gravity, the
    normal deviator and the shear for the term-by-term comparison with the continuum: on the
    variant's own state (sand-404, H 0.078 m, k 1, at 0.1 of its end), sigma_rr less gravity and
    the normal deviator's term must leave exactly the field's inertia of (C6), rho Qdot (1/r0 - 1/r)
    - rho Q^2 (1/r0^4 - 1/r^4) / 2, a two-parameter form in r: so the terms are read with the
    kernel's own quadrature. The normal term off by 5% leaves a misfit far beyond round-off."""
    sys.path.insert(0, str(SCRIPTS))
    try:
        from consistent_fields import balance_terms, inertia_fit, variant_snapshots
        from validity_map import scene_of
    finally:
        sys.path.remove(str(SCRIPTS))
    import numpy as np
    from radial.rays import RaySet
    scene = scene_of("sand-404", 0.078, 1.0).replace(**{"model.variant": "consistent"})
    c, k = scene.values["medium.cohesion"], scene.values["medium.friction"]
    _, cr, snaps = variant_snapshots(scene, [0.1])
    s = snaps[0]
    rays = RaySet.build(scene, 200, "uniform")
    n = s["sn"].shape[0]
    srr = -(s["Yn"] - c) / k - 2.0 * s["sn"] / np.sqrt(6.0)
    terms = balance_terms(rays, cr, s["rq"], s["sn"], s["tau"], s["rq"], s["sn"], s["tau"][:n - 1])
    checked = 0
    for i in range(0, n - 1, 7):
        if np.any(s["Yn"][i] <= 0.0):             # a clipped yield stress does not give p
            continue
        d = srr[i] - srr[i, 0]
        D = d - (terms["A_var"][i] - terms["A_var"][i, 0]) - (terms["B_var"][i] - terms["B_var"][i, 0])
        scale = np.max(np.abs(d))
        assert inertia_fit(s["rq"][i], D)[1] < 1e-7 * scale, i
        D_off = D - 0.05 * (terms["B_var"][i] - terms["B_var"][i, 0])
        if np.max(np.abs(terms["B_var"][i] - terms["B_var"][i, 0])) > 0.05 * scale:
            assert inertia_fit(s["rq"][i], D_off)[1] > 1e-4 * scale, i
        checked += 1
    assert checked >= 20


def test_the_wide_fit_of_the_shear_divergence_is_second_order_in_its_window():
    """consistent_fields.shear_divergence_wide, which reads the continuum's inter-ray shear at the
    mesh's scale: for tau = f(theta) on the half nodes (the same at every radius) it gives
    (1 / sin theta) d(sin theta f)/dtheta = f' + f cot(theta) within 1% of the largest value over
    10-75 deg at a half-width of 5 deg, and its error falls as the square of the window (2.5 deg:
    under a third of 5 deg's)."""
    sys.path.insert(0, str(SCRIPTS))
    try:
        from consistent_fields import shear_divergence_wide
    finally:
        sys.path.remove(str(SCRIPTS))
    import math
    import numpy as np
    import radial
    from radial.rays import RaySet
    scene = radial.load_scene("sand-404")
    rays = RaySet.build(scene, 200, "uniform")
    cr = rays.consistent_arrays(scene.values["charge.cavity_radius"], 8)
    rq = np.cbrt(cr.rinit3)
    th = rays.theta
    thh = 0.5 * (th[:-1] + th[1:])
    tau_h = np.repeat((1e3 * (np.sin(2 * thh) + 0.3 * thh))[:, None], 8, axis=1)
    m = (th > math.radians(10)) & (th < math.radians(75))
    exact = 1e3 * (2 * np.cos(2 * th[m]) + 0.3) + 1e3 * (np.sin(2 * th[m]) + 0.3 * th[m]) / np.tan(th[m])
    err = {}
    for w in (2.5, 5.0):
        got = shear_divergence_wide(rays, cr, rq, tau_h, w)[m]
        assert np.all(np.isfinite(got))
        err[w] = np.max(np.abs(got - exact[:, None])) / np.max(np.abs(exact))
    assert err[5.0] < 0.01 and err[2.5] < err[5.0] / 3, err
