"""Hard cases for the finite-element reference (issue 6), at the coarse preset: each ends with
a documented outcome word, the radial model's word, finite numbers, the volume kept, and no
exception. About a minute each: marked slow (CI runs `-m "not slow"`); the measured numbers
are in docs/limits.md (`python benchmarks/hard_cases.py --only-fem`).

CI's fast subset (not slow, about 10 s): a camouflet (the deep charge), an ejection (vacuum
above the ground) and the strong medium on a mesh one step coarser than the coarse preset
(every element doubled, as each preset halves the last's: XCOARSE), with the same checks."""
import math

import numpy as np
import pytest

import fem2d
import radial

SAND = radial.load_scene("sand-404")
A = SAND["charge.cavity_radius"]
H = SAND["charge.depth"]
P1 = SAND["charge.cavity_pressure"]

CASES = {
    "thin dome": ({"charge.depth": 1.1 * A}, "ejection"),
    "deep charge": ({"charge.depth": 3 * H}, "camouflet"),
    "strong medium": ({"medium.cohesion": 1e3 * P1, "medium.shear_modulus": 1e10}, "camouflet"),
    "high friction": ({"medium.friction": 1.5}, "ejection"),
    "vacuum": ({"ambient.pressure": 0.0}, "ejection"),
}


@pytest.mark.slow
def test_fem2d_without_strength_says_it_is_unreliable():
    """c = k = 0: the continuum is Rayleigh-Taylor unstable where the gas drives the heavy
    medium (the radial model's rays cannot be); runs tangle the mesh and differ by round-off
    (camouflet or ejection). The run must still end with a word and finite numbers, and say so."""
    f = fem2d.solve(SAND.replace(**{"medium.friction": 0.0}), resolution="coarse", progress=False)
    assert f.outcome in fem2d.OUTCOMES
    assert all(math.isfinite(x) for x in (f.crater_radius, f.breakdown_time, f.volume_drift, f.energy_error))
    assert any("Rayleigh-Taylor" in n and "not reliable" in n for n in f.notes)
    assert f.outcome != "failed" or any("energy budget" in n or "cuts" in n for n in f.notes)


# one step coarser than fem2d.dome.PRESETS["coarse"] (24, 8, 1.44): half the lines, the growth
# ratio squared. The thin dome does not run on it (an element of the initial mesh is inverted
# at H = 1.1 r1: the run ends `failed` at step 1), so it stays in the slow set only.
XCOARSE = dict(n_up=12, n_down=4, growth=1.44 ** 2)


def check_case(name, resolution):
    """fem2d and the radial model (200 cells) on a hard case: the documented word, the same
    for both; finite numbers and histories; the volume kept; no inverted element; an ejection
    at the breakdown rise with a crater, a camouflet below it without one."""
    changes, word = CASES[name]
    s = SAND.replace(**changes)
    f = fem2d.solve(s, resolution=resolution, progress=False)
    r = radial.solve(s, 200)
    assert f.outcome in fem2d.OUTCOMES and f.outcome == r.outcome == word, (f.outcome, r.outcome, f.notes)
    for x in (f.crater_radius, f.crater_radius_final, f.breakdown_time, f.apex_velocity, f.apex_rise,
              f.volume_drift, f.energy_error, f.cavity_pressure):
        assert math.isfinite(x)
    for k in ("time", "apex_rise", "cavity_pressure", "volume", "kinetic_energy"):
        assert np.all(np.isfinite(f.history[k])), k
    assert abs(f.volume_drift) < 1e-3                    # incompressible to the solver's tolerance
    assert f.min_jacobian_ratio > 0                       # no element ever inverted
    if word == "ejection":
        assert f.crater_radius > 0 and f.apex_rise == pytest.approx(s["model.breakdown_rise"] * s["charge.depth"])
    else:
        assert f.crater_radius == 0.0 and f.apex_rise < s["model.breakdown_rise"] * s["charge.depth"]
    return f


# the answers on the next finer mesh, the coarse preset (docs/limits.md, the table of
# `python benchmarks/hard_cases.py --only-fem`), and how far XCOARSE may be from them: measured
# 3.9% (deep charge stop time, 0.02277 s), 0.2% and 0.9% (vacuum: 0.02088 s, 0.1105 m)
COARSE_ANSWERS = {
    "deep charge": [("breakdown_time", 0.02369, 0.10)],
    "vacuum": [("breakdown_time", 0.02092, 0.05), ("crater_radius", 0.1115, 0.05)],
    "strong medium": [],          # it stops within 4 steps on XCOARSE: its time is not resolved
}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_fem2d_hard_case(name):
    check_case(name, "coarse")


@pytest.mark.parametrize("name", ["deep charge", "vacuum", "strong medium"])
def test_fem2d_hard_case_extra_coarse(name):
    """CI's fast subset of test_fem2d_hard_case (the checks of check_case) on XCOARSE, and the
    stop or breakdown time and R+ within a discretisation error of the coarse preset's. It
    can fail: a fem2d that throws the deep charge out, keeps the vacuum case below breakdown,
    raises or loses volume gives another word than the radial model's or the case's; one that
    breaks down or stops at the wrong moment misses the finer mesh's time."""
    f = check_case(name, XCOARSE)
    for key, value, tol in COARSE_ANSWERS[name]:
        assert getattr(f, key) == pytest.approx(value, rel=tol), (key, getattr(f, key), value)


def test_a_singular_tangent_is_a_failed_step_not_an_exception():
    """A deep charge on a very coarse mesh meets a tangent that SuperLU cannot factorise
    ("Factor is exactly singular"): once a RuntimeError out of fem2d.solve (a traceback through
    the CLI), now a failed step, cut and retried; the run ends with its word."""
    s = SAND.replace(**{"charge.depth": 3 * H})
    f = fem2d.solve(s, resolution=dict(n_up=16, n_down=6, growth=1.7), progress=False)
    assert f.outcome == "camouflet" and f.crater_radius == 0.0
    assert math.isfinite(f.breakdown_time) and f.breakdown_time > 0
