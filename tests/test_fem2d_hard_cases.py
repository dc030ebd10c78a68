"""Hard cases for the finite-element reference (issue 6), at the coarse preset: each ends with
a documented outcome word, the radial model's word, finite numbers, the volume kept, and no
exception. About a minute each: marked slow (CI runs `-m "not slow"`); the measured numbers
are in docs/limits.md (`python benchmarks/hard_cases.py --only-fem`)."""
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


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_fem2d_hard_case(name):
    changes, word = CASES[name]
    s = SAND.replace(**changes)
    f = fem2d.solve(s, resolution="coarse", progress=False)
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
