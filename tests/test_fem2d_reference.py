"""The finite-element reference's answers pinned: sand-404 and Schooner at the coarse preset
against tests/data/fem2d_reference.json, saved by `python scripts/fem2d_reference.py` from
the commit it names. A restructuring must give the same run (the same steps and remeshes, the
numbers to the Newton tolerance, 1e-6 relative here); a change of the answer (R+, the final
radius, the breakdown time, the apex velocity, the histories) fails here. A deliberate change
of the numerics saves the file anew and says by how much the answers moved."""
import json
from pathlib import Path

import numpy as np
import pytest

import fem2d

REF = json.loads((Path(__file__).parent / "data" / "fem2d_reference.json").read_text())


@pytest.fixture(scope="module", params=sorted(REF["scenes"]))
def run(request):
    return request.param, fem2d.solve(request.param, resolution=REF["resolution"], progress=False)


def test_fem2d_answers_unchanged(run):
    name, f = run
    want = REF["scenes"][name]
    assert f.outcome == want["outcome"] and f.dofs == want["dofs"]
    assert f.steps == want["steps"] and f.remeshes == want["remeshes"]
    for k in ("crater_radius", "crater_radius_final", "breakdown_time", "apex_velocity"):
        assert getattr(f, k) == pytest.approx(want[k], rel=1e-6), k
    assert abs(f.volume_drift) < 1e-5 and f.energy_error < 0.02


def test_fem2d_histories_unchanged(run):
    name, f = run
    want = REF["scenes"][name]
    assert len(f.history["time"]) == want["history_rows"]
    rows = want["sample_rows"]
    for col, vals in want["history"].items():
        got = np.asarray(f.history[col])[rows]
        scale = float(np.max(np.abs(vals)))
        assert np.allclose(got, vals, rtol=1e-6, atol=1e-6 * scale), col
