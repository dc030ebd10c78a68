"""The finite-element reference's answer pinned on two real scenes, sand-404 and Schooner, at
the coarse preset (the one CI can afford): R+, R_final and the breakdown time against the fine
preset's (docs/verification.md, mesh convergence), and the same with the apex rise at ten
times against the coarse run of the commit named in tests/data/fem2d_reference.json.

The tolerances are written in that file beside the runs that justify them
(scripts/fem2d_reference.py): against fine, the coarse preset's measured error on four Newton
paths of the same tolerance plus their spread; against the pinned run, twice the spread
(sand-404 0.16%, Schooner 0.73% in R+). A speed-up or a restructuring that changes the answer
by more than a machine's round-off moves it fails here; a bit-for-bit pin would fail on another
machine's BLAS (it did: 243 steps against 242 from the same code). The steps, remeshes and the
histories row by row are not pinned for that reason."""
import json
import re
from pathlib import Path

import numpy as np
import pytest

import fem2d
from radial import load_scene

HERE = Path(__file__).parent
REF = json.loads((HERE / "data" / "fem2d_reference.json").read_text())
ANSWERS = ("crater_radius", "crater_radius_final", "breakdown_time")


@pytest.fixture(scope="module", params=sorted(REF["scenes"]))
def run(request):
    return request.param, fem2d.solve(request.param, resolution=REF["resolution"], progress=False)


def test_the_fine_answers_are_the_documented_ones():
    """The fine values the pin holds the coarse run to are those of docs/verification.md's
    mesh-convergence table (R+, R_final, breakdown time of the fine rows), not numbers of their own."""
    text = (HERE.parent / "docs" / "verification.md").read_text()
    for name, e in REF["scenes"].items():
        row = re.search(rf"^\| {re.escape(name)} \| fine \| (\d+) \| \d+ \| \d+ \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \|",
                        text, re.M)
        assert row, name
        assert [float(row.group(i)) for i in (2, 3, 4)] == [e["fine"][k] for k in ANSWERS], name


def test_fem2d_answers_against_the_fine_preset(run):
    name, f = run
    want = REF["scenes"][name]
    assert f.outcome == want["outcome"] == "ejection" and f.dofs == want["dofs"]
    for k in ANSWERS:
        got, fine, tol = getattr(f, k), want["fine"][k], want["tolerance_fine"][k]
        assert abs(got / fine - 1.0) <= tol, f"{name} {k}: {got:.6g} is {got / fine - 1:+.3%} from fine {fine}, allowed {tol:.3%}"
    assert abs(f.volume_drift) < 1e-5 and f.energy_error < 0.02


def test_fem2d_answers_unchanged(run):
    name, f = run
    want = REF["scenes"][name]
    for k in ANSWERS:
        change = (getattr(f, k) - want[k]) / want["fine"][k]
        assert abs(change) <= want["tolerance_run"][k], f"{name} {k}: moved by {change:+.3%} from the pinned run"


def test_fem2d_dome_rise_unchanged(run):
    name, f = run
    want = REF["scenes"][name]
    H = load_scene(name).values["charge.depth"]
    h = f.history
    got = np.interp(np.array(want["rise_fractions"]) * want["breakdown_time"], h["time"], h["apex_rise"]) / H
    diff = np.abs(got - np.array(want["apex_rise_over_H"]))
    assert diff.max() <= want["tolerance_run"]["apex_rise"], (name, diff.max(), want["tolerance_run"]["apex_rise"])
