"""The finite-element reference's answer pinned on two real scenes, sand-404 and Schooner, at
the coarse preset (the one CI can afford): R+, R_final and the breakdown time against the fine
preset's (docs/verification.md, mesh convergence), the apex rise at ten times against the
coarse run of the commit named in tests/data/fem2d_reference.json.

Each tolerance is written in that file beside the measurements that justify it
(scripts/fem2d_reference.py): the coarse preset's own difference from fine in the convergence
table plus the spread of the answer over four Newton paths of the same tolerance. They are
0.2-1.0%: a speed-up or a restructuring that changes the answer by more than a machine's
round-off moves it (Schooner's R+ by 0.4%) fails here, and a bit-for-bit pin would fail on
another machine's BLAS. The steps, remeshes and histories row by row are not pinned for the
same reason."""
import json
from pathlib import Path

import numpy as np
import pytest

import fem2d
from radial import load_scene

REF = json.loads((Path(__file__).parent / "data" / "fem2d_reference.json").read_text())
ANSWERS = ("crater_radius", "crater_radius_final", "breakdown_time")


@pytest.fixture(scope="module", params=sorted(REF["scenes"]))
def run(request):
    return request.param, fem2d.solve(request.param, resolution=REF["resolution"], progress=False)


def test_the_tolerances_are_the_measured_ones():
    """The tolerances are the sum the file says, not a number typed in, and no wider than 1%."""
    for name, e in REF["scenes"].items():
        for k in ANSWERS:
            want = abs(e["table_coarse"][k] / e["fine"][k] - 1.0) + e["spread"][k]
            assert e["tolerance"][k] == pytest.approx(want, rel=1e-12) and e["tolerance"][k] <= 0.01, (name, k)
            values = [p[k] for p in e["paths"].values()]
            assert e["spread"][k] == pytest.approx((max(values) - min(values)) / e["fine"][k], rel=1e-12)
        assert e["tolerance"]["apex_rise"] == pytest.approx(e["profile_coarse_vs_fine"] + e["spread"]["apex_rise"])


def test_fem2d_answers_against_the_fine_preset(run):
    name, f = run
    want = REF["scenes"][name]
    assert f.outcome == want["outcome"] == "ejection" and f.dofs == want["dofs"]
    for k in ANSWERS:
        got, fine, tol = getattr(f, k), want["fine"][k], want["tolerance"][k]
        assert abs(got / fine - 1.0) <= tol, f"{name} {k}: {got:.6g} is {got / fine - 1:+.3%} from fine {fine}, allowed {tol:.3%}"
    assert abs(f.volume_drift) < 1e-5 and f.energy_error < 0.02


def test_fem2d_dome_rise_unchanged(run):
    name, f = run
    want = REF["scenes"][name]
    H = load_scene(name).values["charge.depth"]
    t_break = want["breakdown_time"]
    h = f.history
    got = np.interp(np.array(want["rise_fractions"]) * t_break, h["time"], h["apex_rise"]) / H
    diff = np.abs(got - np.array(want["apex_rise_over_H"]))
    assert diff.max() <= want["tolerance"]["apex_rise"], (name, diff.max(), want["tolerance"]["apex_rise"])
