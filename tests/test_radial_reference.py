"""The radial model's answers pinned: every shipped scene at 200 and 800 cells against
tests/data/radial_reference.json, saved by `python scripts/radial_reference.py` from the
commit it names (before the kernel was split into interruptible chunks). A change of the
numbers (R+, the final radius, the breakdown time, the apex velocity, the step count, the
histories) fails here: the paper's model must stay exactly as it is."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

import radial

REF = json.loads((Path(__file__).parent / "data" / "radial_reference.json").read_text())
RUNS = sorted(REF["scenes"])
# the consistent variant's answers (200 cells), saved with --variant consistent
CONS = json.loads((Path(__file__).parent / "data" / "radial_consistent_reference.json").read_text())


@pytest.mark.parametrize("key", [("paper", k) for k in RUNS] + [("consistent", k) for k in sorted(CONS["scenes"])],
                         ids=lambda v: f"{v[0]}:{v[1]}")
def test_radial_answers_unchanged(key):
    variant, key = key
    name, cells = key.split("@")
    want = (REF if variant == "paper" else CONS)["scenes"][key]
    r = radial.solve(radial.load_scene(name).replace(**{"model.variant": variant}), int(cells), history=True)
    assert r.outcome == want["outcome"] and r.steps == want["steps"]
    # a camouflet's apex velocity is the zero crossing interpolated within a step: round-off of
    # the run's velocity scale, so its absolute tolerance is 1e-12 of the largest apex velocity
    vscale = float(np.max(np.abs(want["history"]["apex_velocity"])))
    # the paper kernel gives the same bits on the same machine (1e-12 leaves room for another
    # CPU's rounding only); the consistent kernel's plastic flow amplifies the rounding of a
    # different compilation (fastmath reassociation): four compilations gave Schooner's R+ as
    # 90.21166091, ...126, ...141 and ...279 m and its apex velocity 39.596672 to 39.596676 m/s,
    # so its pins hold to 1e-6
    rel = 1e-12 if variant == "paper" else 1e-6
    for k in ("crater_radius", "crater_radius_final", "breakdown_time", "apex_velocity"):
        tol = rel * vscale if k == "apex_velocity" else 1e-300
        assert getattr(r, k) == pytest.approx(want[k], rel=rel, abs=tol), k
    h = r.history
    assert len(h["time"]) == want["history_rows"]
    rows = want["sample_rows"]
    for col, vals in want["history"].items():
        got = h[col][rows]
        scale = max(1e-300, float(np.max(np.abs(vals))))
        # the consistent kernel's histories: a different compilation moved Schooner's by up to 2e-3
        # of a column's scale (the plastic fraction; the shear elastic energy 8e-4; the energies
        # that close the budget 1e-5 and less)
        htol = 1e-11 if variant == "paper" else 5e-3
        assert np.allclose(got, vals, rtol=htol, atol=htol * scale), col
    assert math.isfinite(r.crater_radius)


@pytest.mark.parametrize("variant", ["paper", "consistent"])
def test_a_solve_in_many_kernel_calls_is_the_same_to_the_bit(monkeypatch, variant):
    """The kernel returns to Python every CHUNK_WORK / cells steps (so that Ctrl-C reaches a
    long solve); cutting a solve into 64-step (consistent: 16-step) calls must not change a bit of it."""
    import radial.solver as S
    sc = radial.load_scene("schooner").replace(**{"model.variant": variant})
    one = radial.solve(sc, 200, history=True, profiles=True, frame_times=[0.1, 0.5], heap=True)
    assert one.steps > 10 * 64
    monkeypatch.setattr(S, "CHUNK_WORK", 1)                    # 64 steps a call
    many = radial.solve(sc, 200, history=True, profiles=True, frame_times=[0.1, 0.5], heap=True)
    assert many.steps == one.steps and many.crater_radius == one.crater_radius
    assert many.breakdown_time == one.breakdown_time
    for k in one.history:
        assert np.array_equal(one.history[k], many.history[k]), k
    for a, b in zip(one.frames, many.frames):
        assert all(np.array_equal(a[1][k], b[1][k]) for k in a[1])
    assert np.array_equal(one.heap_h, many.heap_h)
