"""Verification of the radial solver against independent calculations and its own invariants."""
import math

import numpy as np
import pytest

import radial

scipy_integrate = pytest.importorskip("scipy.integrate")


def frictionless_reference(scene, theta, t_end):
    """Independent integration of the frictionless system (k = c = 0: tau0 = 0) with scipy's
    DOP853 on the same rays: dr1/dt = S v0 / (3 r1^2) (2.7), dv0/dt = (p1 - p2)/(rho (r2 - r1))
    - g cos(theta) (3.6), p1 from the adiabat (3.9) with V1 by the midpoint rule over the rays'
    cones and the still cavity beyond theta0. Returns the apex rise at t_end."""
    v = scene.values
    H, r10, R = v["charge.depth"], v["charge.cavity_radius"], v["charge.charge_radius"]
    rho, p2, g = v["medium.density"], v["ambient.pressure"], v["ambient.gravity"]
    gam, p10 = v["charge.gamma"], v["charge.cavity_pressure"]
    th0 = theta[-1]
    N = theta.size - 1
    edges = np.concatenate(([0.0], 0.5 * (theta[1:] + theta[:-1]), [th0]))
    dc = np.cos(edges[:-1]) - np.cos(edges[1:])
    M = (H / np.cos(theta)) ** 3 - R ** 3

    def volume(r1):
        return 2 * np.pi / 3 * (np.sum(r1 ** 3 * dc) + r10 ** 3 * (1 + np.cos(th0)))

    V0 = volume(np.full(N + 1, r10))

    def rhs(t, y):
        r1, v0 = y[:N], y[N:]
        r2 = np.cbrt(r1 ** 3 + M[:N])
        p1 = p10 * (V0 / volume(np.append(r1, r10))) ** gam
        return np.concatenate((
            (r1 * r1 + r1 * r2 + r2 * r2) * v0 / (3 * r1 * r1),
            (p1 - p2) / (rho * (r2 - r1)) - g * np.cos(theta[:N])))

    y0 = np.concatenate((np.full(N, r10), np.zeros(N)))
    sol = scipy_integrate.solve_ivp(rhs, (0, t_end), y0, method="DOP853", rtol=1e-11, atol=1e-14)
    r1 = sol.y[:N, -1]
    return float(np.cbrt(r1[0] ** 3 + M[0]) - H)


@pytest.fixture(scope="module")
def frictionless():
    return radial.load_scene("sand-404").replace(**{"medium.friction": 0.0, "medium.cohesion": 0.0})


@pytest.mark.parametrize("grid", ["wave", "uniform"])
def test_frictionless_agrees_with_solve_ivp(frictionless, grid):
    t = 0.010
    r = radial.solve(frictionless, 200, grid=grid, profiles=True, profile_rises=(), profile_times=[t])
    (prof,) = [p for p in r.profiles if p.label.startswith("t=")]
    ref = frictionless_reference(frictionless, r.theta, t)
    assert ref > 0.1 * frictionless["charge.depth"] * 0.5     # the dome has risen noticeably
    assert abs(prof.rise / ref - 1.0) < 1e-4


@pytest.mark.parametrize("p2", [None, 0.0])
def test_gas_work_equals_kinetic_energy_without_gravity_and_friction(frictionless, p2):
    s = frictionless.replace(**{"ambient.gravity": 0.0})
    if p2 is not None:
        s = s.replace(**{"ambient.pressure": p2})
    r = radial.solve(s, 200, history=True)
    h = r.history
    assert r.outcome == "ejection"
    work = h["gas_work"] - h["ambient_work"]
    ke = h["kinetic_energy"] - h["kinetic_energy"][0]
    assert work[-1] > 0
    assert np.max(np.abs(ke[1:] - work[1:])) < 1e-3 * work[-1]
    if p2 == 0.0:
        assert np.all(h["ambient_work"] == 0.0)


def test_field_kinetic_energy_exceeds_the_model_energy(frictionless):
    """The gap READING.md reports: v_r = Q / r^2 carries about 38% more energy (theta0 = 85 deg)."""
    s = frictionless.replace(**{"ambient.gravity": 0.0, "model.theta_max_deg": 85.0})
    h = radial.solve(s, 200, history=True).history
    ratio = h["field_kinetic_energy"][-1] / h["kinetic_energy"][-1]
    assert 1.33 < ratio < 1.43


def test_energy_budget_closes_with_friction_and_gravity():
    for name in ("sand-404", "schooner"):
        r = radial.solve(name, 200, history=True)
        h = r.history
        lhs = h["gas_work"] - h["ambient_work"]
        rhs = (h["kinetic_energy"] - h["kinetic_energy"][0]) + h["gravity_energy"] + h["tangential_force_work"]
        assert np.max(np.abs(lhs - rhs)) < 1e-3 * lhs[-1], name


def test_friction_work_never_negative():
    """Friction work = the stress power of tau0 on the shear of the medium: elastic energy
    sum V tau0^2 / (2 mu) plus the dissipation of the Coulomb limit; the dissipation grows."""
    for name in ("sand-404", "sand-230", "schooner", "sedan"):
        h = radial.solve(name, 200, history=True).history
        d = h["plastic_dissipation"]
        assert d[0] == 0.0 and d[-1] > 0.0, name
        assert np.all(np.diff(d) >= 0.0), name
        assert np.all(h["shear_elastic_energy"] >= 0.0), name
        assert np.all(h["friction_work"] >= 0.0) and h["friction_work"][-1] > 0.0, name
        # the work the rays do against the inter-ray forces ends positive too
        assert h["tangential_force_work"][-1] > 0.0, name


def test_friction_work_is_the_elastic_energy_while_nothing_yields():
    """No yielding (huge cohesion): the friction work is all stored elastic energy."""
    s = radial.load_scene("sand-404").replace(**{"medium.cohesion": 1e9, "model.max_time": 0.004})
    h = radial.solve(s, 100, history=True).history
    assert np.all(h["plastic_dissipation"] == 0.0)
    assert np.allclose(h["friction_work"], h["shear_elastic_energy"])
    assert h["friction_work"][-1] > 0


def test_elastic_run_dissipates_nothing():
    s = radial.load_scene("sand-404").replace(**{"medium.cohesion": 1e9, "model.max_time": 0.004})
    r = radial.solve(s, 100, history=True)
    assert r.history["plastic_dissipation"][-1] == 0.0
    assert np.all(r.history["plastic_fraction"] == 0.0)


def test_frictionless_scene_has_no_tangential_stress(frictionless):
    r = radial.solve(frictionless, 100)
    assert np.all(r.state["tau0"] == 0.0)


def _order(values, ratio=2.0):
    d = np.abs(np.diff(values))
    return np.log(d[:-1] / d[1:]) / np.log(ratio)


@pytest.mark.parametrize("name", ["sand-404", "sand-230"])
def test_crater_radius_converges(name):
    cells = np.array([100, 200, 400, 800, 1600, 3200])
    R = np.array([radial.solve(name, int(n)).crater_radius for n in cells])
    assert abs(R[1] / R[-1] - 1.0) < 0.005              # N = 200 within 0.5% of the finest
    # at least first order: every error against the finest under the first-order envelope
    # from the coarsest (below about 1e-4 of R+ the differences are not monotone: the ray
    # that passes (5.1) last moves by whole cells)
    err = np.abs(R[:-1] - R[-1])
    assert np.all(err[1:] <= err[0] * cells[0] / cells[1:-1]), err
    assert np.median(_order(R)) > 1.0                      # observed order


def test_schooner_crater_radius_converges_monotonically():
    # Schooner yields over most of the dome: without the grid-scale viscosity (hyper) the
    # plastic rays keep grid-scale noise and R+ stops converging above 800 cells
    # (docs/theory.md); with it R+ rises monotonically, its differences shrinking (slowly:
    # an observed order of about 0.6, docs/limits.md)
    cells = [100, 200, 400, 800, 1600, 3200, 6400]
    R = np.array([radial.solve("schooner", n).crater_radius for n in cells])
    d = np.diff(R)
    assert np.all(d > 0) and np.all(d[1:] < d[:-1]), d
    assert abs(R[1] / R[-1] - 1.0) < 0.005


def test_table1_rows_match_the_paper():
    for name, calc in (("sand-404", 1.93), ("sand-230", 1.54)):
        s = radial.load_scene(name)
        r = radial.solve(s, 200)
        assert r.outcome == "ejection"
        assert abs(r.crater_radius / s["charge.depth"] / calc - 1.0) < 0.03, name


def test_time_step_convergence(frictionless):
    """The time error vanishes as the motion limit shrinks; at the default limit it is 1e-5."""
    t = 0.010
    rises = []
    for m in (0.006, 0.003, 0.0015, 0.00075):
        r = radial.solve(frictionless, 100, motion=m, profiles=True, profile_rises=(), profile_times=[t])
        rises.append(r.profiles[-1].rise)
    ref = frictionless_reference(frictionless, r.theta, t)
    e = np.abs(np.array(rises) - ref) / ref
    assert np.all(np.diff(e) < 0)
    assert np.log(e[0] / e[-1]) / np.log(8.0) > 1.0
    assert e[1] < 1e-5          # motion = 0.003 is the default
