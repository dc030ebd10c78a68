"""Hard cases (issue 6): every run ends with a documented outcome word, finite numbers and
bounded time, never an exception; where an answer is known it matches, and refinement
converges. The finite-element runs of the same cases are in tests/test_fem2d_hard_cases.py
(slow). docs/limits.md has the numbers these tests check."""
import math

import hypothesis
import numpy as np
import pytest

import radial

SAND = radial.load_scene("sand-404")
A = SAND["charge.cavity_radius"]
P1 = SAND["charge.cavity_pressure"]


def finite(r):
    """Every number of a result finite, radii >= 0 and 0 unless the outcome is ejection."""
    assert r.outcome in radial.OUTCOMES
    for x in (r.crater_radius, r.crater_radius_final, r.breakdown_time, r.apex_velocity, r.apex_rise,
              r.cavity_pressure, r.cavity_volume, r.theta_plus):
        assert math.isfinite(x), r
    for k in ("r1", "r2", "v0", "tau0"):
        assert np.all(np.isfinite(r.state[k])), k
    assert r.crater_radius >= 0 and r.crater_radius_final >= 0 and r.breakdown_time >= 0
    if r.outcome != "ejection":
        assert r.crater_radius == 0.0 and r.crater_radius_final == 0.0
    return r


def refined(scene, key="crater_radius", cells=(200, 800, 3200)):
    """The observable at three resolutions, checked finite; returns (values, results)."""
    rs = [finite(radial.solve(scene, n)) for n in cells]
    return np.array([getattr(r, key) for r in rs]), rs


def assert_converges(values, at_middle=0.005, helps=True):
    """The middle resolution within `at_middle` of the finest and, with `helps`, closer to it
    than the coarsest, or both within 5e-4 (below that R+ wanders as the last ray to pass
    (5.1) moves by whole cells: 1.3e-4 between 800 and 3200 cells at mu = 1e7 Pa). Times at which the apex stops or reaches the
    breakdown rise are interpolated within a step and wander by about 0.2% under refinement
    (docs/limits.md): for them only the first holds."""
    err = np.abs(values[:-1] / values[-1] - 1.0)
    if helps:
        assert err[1] < max(err[0], 5e-4), err
    assert err[1] < at_middle, err


# -- the edge of the moving region near 90 deg ------------------------------------------------

def test_theta_max_near_90_stays_finite_and_converges():
    """The outermost rays grow as 1/cos(theta0) and carry enormous mass near 90 deg: no
    overflow, the answer converges in cells at every theta0. R+ depends on theta0 (READING.md:
    it is a scene parameter; the sand rows calibrate it), growing without a limit as
    theta0 -> 90 deg, so it is not compared with the 85 deg value (docs/limits.md)."""
    R = []
    for th in (85.0, 89.0, 89.5, 89.9, 89.99):
        vals, rs = refined(SAND.replace(**{"model.theta_max_deg": th}))
        assert all(r.outcome == "ejection" for r in rs)
        assert_converges(vals)
        R.append(vals[-1])
    assert np.all(np.diff(R) > 0)
    # theta0 = 89.9999 deg. Measured (this test's runs, radial at commit e1f1e8d): R+ = 0.1751 m
    # at 200 cells, 0.1696 m at 800, 0.1681 m at 3200; its neighbours at 3200 cells are
    # 0.1596 m (89.9 deg), 0.1721 m (89.99 deg, docs/limits.md) and 0.1856 m (89.999 deg). So
    # the converged R+ lies in 0.15-0.19 m (+-12% about 0.168 m; a 2x error fails), and
    # 200 cells are within 6% of 3200 (measured 4.2%; 2.1% at 89.99 deg, docs/limits.md).
    # (R+ does not keep growing here: 89.9999 deg gives less than 89.999 deg.)
    s = SAND.replace(**{"model.theta_max_deg": 89.9999})
    r, fine = finite(radial.solve(s, 200)), finite(radial.solve(s, 3200))
    assert r.outcome == "ejection" and fine.outcome == "ejection"
    assert 0.15 < fine.crater_radius < 0.19, fine.crater_radius
    assert abs(r.crater_radius / fine.crater_radius - 1.0) < 0.06, (r.crater_radius, fine.crater_radius)


# -- thin and deep -----------------------------------------------------------------------------

def test_thin_dome_converges():
    vals, rs = refined(SAND.replace(**{"charge.depth": 1.1 * A}))
    assert all(r.outcome == "ejection" for r in rs)
    assert_converges(vals)
    vals, _ = refined(SAND.replace(**{"charge.depth": 1.1 * A}), "breakdown_time")
    assert_converges(vals, helps=False)


@pytest.mark.parametrize("depth_over_H", [3.0, 10.0])
def test_deep_charge_is_a_camouflet_at_every_resolution(depth_over_H):
    s = SAND.replace(**{"charge.depth": depth_over_H * SAND["charge.depth"]})
    tb, rs = refined(s, "breakdown_time")
    assert all(r.outcome == "camouflet" for r in rs)
    assert_converges(tb, helps=False)                          # the time the apex stops


def test_strong_medium_throws_nothing():
    for name in ("sand-404", "schooner"):
        s = radial.load_scene(name)
        r = finite(radial.solve(s.replace(**{"medium.cohesion": 1e3 * s["charge.cavity_pressure"]
                                              if s["charge.cavity_pressure"] else 1e8,
                                              "medium.shear_modulus": 1e10}), 200))
        assert r.outcome == "camouflet" and r.crater_radius == 0.0 and r.crater_radius_final == 0.0


# -- stiff and soft media ----------------------------------------------------------------------

def test_shear_modulus_from_1e3_to_1e11():
    """Converged at every shear modulus; where the CFL limit of (3.10) sets the step, the steps
    per unit time grow as sqrt(mu). Very stiff sand is held elastically: a camouflet whose
    stop time falls as 1/sqrt(mu) (the elastic period) and whose rise falls as 1/mu."""
    rate, stop, rise = {}, {}, {}
    for mu in (1e3, 1e5, 1e7, 1e9, 1e10, 1e11):
        s = SAND.replace(**{"medium.shear_modulus": mu})
        tb, rs = refined(s, "breakdown_time")
        assert_converges(tb, helps=False)
        r = rs[1]                                            # 800 cells
        if r.outcome == "ejection":
            assert_converges(np.array([x.crater_radius for x in rs]))     # the same three solves
        rate[mu] = r.steps / r.breakdown_time
        stop[mu], rise[mu] = r.breakdown_time, r.apex_rise
    assert rate[1e11] / rate[1e9] == pytest.approx(10.0, rel=0.1)
    assert rate[1e3] < 2 * rate[1e5]                       # soft: the motion limit, not the CFL, sets the step
    assert stop[1e10] / stop[1e11] == pytest.approx(math.sqrt(10.0), rel=0.1)
    assert rise[1e10] / rise[1e11] == pytest.approx(10.0, rel=0.1)


# -- friction, gas and ambient at their extremes ---------------------------------------------

@pytest.mark.parametrize("changes", [
    {"medium.friction": 0.0},                      # frictionless (c = 0 too)
    {"medium.friction": 1.5},
    {"ambient.pressure": 0.0},                     # vacuum above the ground
    {"charge.gamma": 1.05},
    {"charge.gamma": 5.0 / 3.0},
    {"ambient.pressure": P1 / 10.0},
    {"ambient.pressure": P1 / 1e6},
], ids=["k0", "k1.5", "vacuum", "gamma1.05", "gamma5/3", "p1/p2=10", "p1/p2=1e6"])
def test_extremes_end_in_ejection_and_converge(changes):
    vals, rs = refined(SAND.replace(**changes))
    assert all(r.outcome == "ejection" for r in rs)
    assert_converges(vals)


def test_known_limits_of_the_gas_and_the_ambient():
    """p1/p2 -> infinity is the vacuum; a stiffer adiabat (larger gamma) does less work on
    the dome at the same p1 and throws less."""
    vac = radial.solve(SAND.replace(**{"ambient.pressure": 0.0}), 200).crater_radius
    far = radial.solve(SAND.replace(**{"ambient.pressure": P1 / 1e6}), 200).crater_radius
    assert far == pytest.approx(vac, rel=1e-4)
    R = [radial.solve(SAND.replace(**{"charge.gamma": g}), 200).crater_radius for g in (1.05, 1.2, 1.4, 5 / 3)]
    assert np.all(np.diff(R) < 0)


# -- the section-4 discontinuity ---------------------------------------------------------------

def _noise(v):
    """Excess total variation (TV - range) / range and the number of extrema of v0 over theta."""
    dv = np.diff(v)
    return (np.sum(np.abs(dv)) - np.ptp(v)) / np.ptp(v), int(np.sum(np.diff(np.sign(dv)) != 0))


def test_schooner_plastic_rays_stay_free_of_grid_noise():
    """Where characteristics of (3.10) cross (the paper's section-4 discontinuity) and the
    rays slide at the Coulomb limit, the leapfrog leaves grid-scale noise that nothing in the
    model damps; the grid-scale viscosity (hyper) keeps v0 at breakdown as smooth at 6400
    cells as at 800, and the noise does not grow in time. Without it the test's measure
    sees the noise (so it can fail)."""
    tv800, _ = _noise(radial.solve("schooner", 800).state["v0"])
    tv6400, ext = _noise(radial.solve("schooner", 6400).state["v0"])
    assert tv6400 < 1.5 * tv800 and tv6400 < 0.005 and ext < 50, (tv800, tv6400, ext)
    bare, ext0 = _noise(radial.solve("schooner", 6400, hyper=0.0).state["v0"])
    assert bare > 10 * tv6400 and ext0 > 200
    tb = radial.solve("schooner", 200).breakdown_time
    times = list(np.linspace(0.1, 0.9, 9) * tb)
    grown = [_noise(st["v0"])[1] for _, st in radial.solve("schooner", 3200, frame_times=times).frames]
    bare = [_noise(st["v0"])[1] for _, st in radial.solve("schooner", 3200, hyper=0.0, frame_times=times).frames]
    assert max(grown) < 50 and max(bare) > 100, (grown, bare)   # bounded in time; without it, growing


# -- resolutions -------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["sand-404", "schooner"])
def test_resolutions_from_10_to_5000_cells(name):
    ref = finite(radial.solve(name, 5000)).crater_radius
    errs = {}
    for n in (10, 20, 50, 100, 200, 400, 1000):
        r = finite(radial.solve(name, n))
        assert r.outcome == "ejection"
        errs[n] = abs(r.crater_radius / ref - 1.0)
    assert errs[10] < 0.1                                  # even 10 cells is within 10%
    assert errs[200] < 0.005 and errs[1000] < errs[200]    # the default within 0.5% of 5000 cells


# -- every draw of the valid box ---------------------------------------------------------------

st = hypothesis.strategies


def _log(lo, hi):
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda x: 10.0 ** x)


# the valid box of the draws (shared with tests/test_consistent_hard_cases.py)
DRAWS = dict(depth=st.floats(1.05, 20.0), density=_log(500.0, 5000.0), mu=_log(1e3, 1e11),
             cohesion=st.one_of(st.just(0.0), _log(1.0, 1e8)), friction=st.floats(0.0, 1.5),
             ratio=st.one_of(st.just(math.inf), _log(1.0, 1e6)), gamma=st.floats(1.05, 5.0 / 3.0),
             gravity=st.floats(0.0, 20.0), theta=st.floats(30.0, 89.99), rise=st.floats(0.05, 2.0))


def drawn_scene(base, depth, density, mu, cohesion, friction, ratio, gamma, gravity, theta, rise):
    return base.replace(**{"charge.depth": depth * A, "medium.density": density, "medium.shear_modulus": mu,
                           "medium.cohesion": cohesion, "medium.friction": friction,
                           "ambient.pressure": P1 / ratio, "charge.gamma": gamma, "ambient.gravity": gravity,
                           "model.theta_max_deg": theta, "model.breakdown_rise": rise})


@hypothesis.settings(max_examples=60, deadline=None, derandomize=True,
                     suppress_health_check=list(hypothesis.HealthCheck))
@hypothesis.given(**DRAWS)
def test_every_draw_ends_with_a_word_and_finite_numbers(**draw):
    r = finite(radial.solve(drawn_scene(SAND, **draw), 40, max_steps=200_000))
    assert r.steps <= 200_000
