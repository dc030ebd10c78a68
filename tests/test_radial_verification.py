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


def semi_discrete_reference(scene, N, t_end, friction=True, rtol=1e-10):
    """Independent integration of the semi-discrete system with friction on N uniform cells
    in theta over [0, theta0], with scipy's DOP853, written here from the paper's equations
    (READING.md) and the spatial discretisation that radial/kernel.py's docstring describes:

    - nodes theta_i = i theta0 / N carry r1, r2 = (r1^3 + M_i)^(1/3) (2.6) and v0; node N is
      the edge of the moving region, at rest (section 4); M_i = (H / cos theta_i)^3 - R^3;
    - dr1/dt = Q / r1^2 with Q = S v0 / 3, S = r1^2 + r1 r2 + r2^2 (2.7);
    - dv0/dt = (p1 - p2) S / (rho M) - g cos theta + 3 / (2 rho M dc_i) (F_{i+1/2} - F_{i-1/2})
      (3.6) in flux form, F_{j+1/2} = (r2^2 - r1^2) sin(theta_{j+1/2}) tau0_j with r1, r2 the
      means of the two nodes, F_{-1/2} = 0; dc_i = cos theta_{i-1/2} - cos theta_{i+1/2}
      (theta_{-1/2} = 0, theta_{N+1/2} = theta0);
    - dtau0_j/dt = 2 mu / (r1 r2 (r1 + r2)) (Q_{j+1} - Q_j) / dtheta (3.7) while
      |tau0_j| < tau*_j = c + k p0_j, p0 = (p1 (2 r1 + r2) + p2 (r1 + 2 r2)) / (3 (r1 + r2)) (3.8);
    - p1 = p1(0) (V1(0) / V1)^gamma, V1 = 2 pi / 3 (sum r1^3 dc + r1(0)^3 (1 + cos theta0)) (3.9).

    The Coulomb limit is integrated exactly, as a switched system: a half node is elastic
    until |tau0| reaches tau* (an event), then held at tau0 = s tau* (s = +-1) while the
    elastic trial rate would push past the limit, s dtau_trial/dt > d tau*/dt (d tau*/dt from
    the chain rule through p1 and the geometry), and elastic again from the event where that
    stops. Between events the system is smooth, and DOP853 restarts at each event.

    Beside the state it integrates the work the rays do against the inter-ray forces,
    W = -int sum m_i v0_i a_tau_i dt (m_i = 2 pi rho M_i dc_i / 3), and the dissipation of the
    Coulomb limit D = int sum_held V_j tau* (s dtau_trial/dt - d tau*/dt) / mu dt, and returns
    the shear elastic energy sum V_j tau0^2 / (2 mu) (V_j = 2 pi / 3 (M_j + M_{j+1}) / 2
    (cos theta_j - cos theta_{j+1}), the volume between the rays) at t_end. friction=False
    drops the tangential stress. Returns a dict: apex rise, apex velocity, W, D, elastic
    energy, the event log."""
    v = scene.values
    H, r10, R = v["charge.depth"], v["charge.cavity_radius"], v["charge.charge_radius"]
    rho, mu, p2, g = v["medium.density"], v["medium.shear_modulus"], v["ambient.pressure"], v["ambient.gravity"]
    gam, p10, c, k = v["charge.gamma"], v["charge.cavity_pressure"], v["medium.cohesion"], v["medium.friction"]
    assert v["charge.kinetic_fraction"] == 0.0 and p10 is not None      # starts at rest, p1(0) given
    th0 = math.radians(v["model.theta_max_deg"])
    th = np.linspace(0.0, th0, N + 1)
    half = 0.5 * (th[1:] + th[:-1])
    edges = np.concatenate(([0.0], half, [th0]))
    dc = np.cos(edges[:-1]) - np.cos(edges[1:])
    M = (H / np.cos(th)) ** 3 - R ** 3
    dth = np.diff(th)
    V_fixed = 2 * np.pi / 3 * r10 ** 3 * (1 + np.cos(th0))
    V0 = V_fixed + 2 * np.pi / 3 * np.sum(r10 ** 3 * dc)
    mass = 2 * np.pi * rho * M * dc / 3
    vol_half = 2 * np.pi / 3 * 0.5 * (M[:-1] + M[1:]) * (np.cos(th[:-1]) - np.cos(th[1:]))

    def parts(y, held):
        r1 = np.append(y[:N], r10)
        v0 = np.append(y[N:2 * N], 0.0)
        r2 = np.cbrt(r1 ** 3 + M)
        S = r1 * r1 + r1 * r2 + r2 * r2
        Q = S * v0 / 3
        d1, d2 = Q / r1 ** 2, Q / r2 ** 2
        V = V_fixed + 2 * np.pi / 3 * np.sum(r1 ** 3 * dc)
        p1 = p10 * (V0 / V) ** gam
        dp1 = -gam * p1 * 2 * np.pi * np.sum(r1 ** 2 * d1 * dc) / V
        q1, q2 = 0.5 * (r1[1:] + r1[:-1]), 0.5 * (r2[1:] + r2[:-1])
        e1, e2 = 0.5 * (d1[1:] + d1[:-1]), 0.5 * (d2[1:] + d2[:-1])
        rate = 2 * mu / (q1 * q2 * (q1 + q2)) * np.diff(Q) / dth
        D3 = 3 * (q1 + q2)
        p0 = (p1 * (2 * q1 + q2) + p2 * (q1 + 2 * q2)) / D3
        dp0 = (dp1 * (2 * q1 + q2) + p1 * (2 * e1 + e2) + p2 * (e1 + 2 * e2) - 3 * p0 * (e1 + e2)) / D3
        lim, dlim = np.maximum(c + k * p0, 0.0), k * dp0
        tau = np.where(held == 0, y[2 * N:3 * N], held * lim)
        return dict(r1=r1, r2=r2, v0=v0, S=S, d1=d1, p1=p1, q1=q1, q2=q2, rate=rate, lim=lim, dlim=dlim, tau=tau)

    def rhs_for(held):
        def rhs(t, y):
            P = parts(y, held)
            a = (P["p1"] - p2) * P["S"] / (rho * M) - g * np.cos(th)
            if friction:
                F = np.concatenate(([0.0], (P["q2"] ** 2 - P["q1"] ** 2) * np.sin(half) * P["tau"]))
                atau = 1.5 / (rho * M[:N] * dc[:N]) * np.diff(F)
                dtau = np.where(held == 0, P["rate"], held * P["dlim"])
            else:
                atau, dtau = np.zeros(N), np.zeros(N)
            dW = -np.sum(mass[:N] * P["v0"][:N] * atau)
            dD = np.sum(np.where(held != 0, vol_half * P["lim"] * (held * P["rate"] - P["dlim"]), 0.0)) / mu
            return np.concatenate((P["d1"][:N], a[:N] + atau, dtau, [dW, dD]))
        return rhs

    def events_for(held):
        out = []
        for j in range(N):
            if held[j] == 0:            # elastic: |tau0| reaches the limit
                f = lambda t, y, j=j: parts(y, held)["lim"][j] - abs(y[2 * N + j])
            else:                       # held: the trial rate stops pushing past the limit
                f = lambda t, y, j=j: (lambda P: held[j] * P["rate"][j] - P["dlim"][j])(parts(y, held))
            f.terminal, f.direction = True, -1
            out.append(f)
        return out

    held = np.zeros(N, int)
    y = np.concatenate((np.full(N, r10), np.zeros(2 * N), [0.0, 0.0]))
    t, log = 0.0, []
    while True:
        sol = scipy_integrate.solve_ivp(rhs_for(held), (t, t_end), y, method="DOP853", rtol=rtol, atol=1e-14,
                                        events=events_for(held) if friction else None)
        assert sol.success, sol.message
        if sol.status != 1:
            y = sol.y[:, -1]
            break
        j = next(j for j, te in enumerate(sol.t_events) if te.size)
        t, y = sol.t_events[j][0], sol.y_events[j][0].copy()
        if held[j] == 0:
            held[j] = 1 if y[2 * N + j] > 0 else -1
            log.append((t, j, "yield"))
        else:
            y[2 * N + j] = held[j] * parts(y, held)["lim"][j]
            held[j] = 0
            log.append((t, j, "unload"))
    P = parts(y, held)
    r2, S, v0 = P["r2"], P["S"], P["v0"]
    return dict(rise=r2[0] - H, apex_velocity=S[0] * v0[0] / (3 * r2[0] ** 2), W=y[-2], D=y[-1],
                elastic=np.sum(vol_half * P["tau"] ** 2) / (2 * mu), log=log)


def _kernel_at(scene, N, cfl):
    """radial.solve on the reference's cells: the uniform grid, no numerical viscosity, the
    CFL limit (3.10) setting the step (the motion limit at its loosest, 0.1 H a step, is
    not reached here), up to the scene's max_time."""
    return radial.solve(scene, N, grid="uniform", cfl=cfl, motion=0.1, visc=0.0, hyper=0.0, history=True)


def _orders(errors, ratio=2.0):
    e = np.abs(np.asarray(errors, float))
    return np.log(e[:-1] / e[1:]) / np.log(ratio)


def _second_order(errors, floor=1e-7):
    """Each halving of the step divides the error by at least 2^1.8, or the error is already
    below `floor` (1000 x the reference's tolerance: there an error coefficient that happens
    to be near zero makes the ratio meaningless)."""
    e = np.abs(np.asarray(errors, float))
    return bool(np.all((e[1:] <= e[:-1] / 2 ** 1.8) | (e[1:] < floor)))


@pytest.mark.parametrize("N", [4, 6, 8])
def test_elastic_friction_agrees_with_the_semi_discrete_ode(N):
    """No yielding (cohesion 1e9 Pa): the kernel on N cells converges to the DOP853 solution of
    the same semi-discrete elastic system (semi_discrete_reference, written from the paper's
    equations) at second order in the time step, in the apex rise and apex velocity at
    t = 8 ms (80% of the way to breakdown), in the work against the inter-ray forces
    (`tangential_force_work`, summed in the kernel from the accelerations) and in the shear
    elastic energy (`shear_elastic_energy` and `friction_work`, which must be the same thing
    here, with no dissipation). It can fail: a wrong coefficient or sign of (3.6) or (3.7)
    in the kernel, or a term on the wrong node, leaves an error that does not vanish with
    the step (the observed order falls to 0); dropping the tangential stress changes the
    answer by far more than the tolerance (checked: the kernel without friction is compared
    with the frictional reference). The reference shows W != elastic energy (30% apart):
    the pair (3.6)-(3.7) does not conserve energy (docs/theory.md, "Energy", gap 2), so the
    two are checked separately."""
    T = 0.008
    s = radial.load_scene("sand-404").replace(**{"medium.cohesion": 1e9, "model.max_time": T})
    ref = semi_discrete_reference(s, N, T)
    assert ref["log"] == [] and ref["D"] == 0.0                           # nothing yields
    errs = {k: [] for k in ("rise", "velocity", "W", "elastic", "friction_work")}
    for cfl in (0.1, 0.05, 0.025):
        r = _kernel_at(s, N, cfl)
        h = r.history
        assert r.outcome == "timeout" and h["time"][-1] == T
        assert h["plastic_dissipation"][-1] == 0.0
        errs["rise"].append(r.apex_rise / ref["rise"] - 1)
        errs["velocity"].append(r.apex_velocity / ref["apex_velocity"] - 1)
        errs["W"].append(h["tangential_force_work"][-1] / ref["W"] - 1)
        errs["elastic"].append(h["shear_elastic_energy"][-1] / ref["elastic"] - 1)
        errs["friction_work"].append(h["friction_work"][-1] / ref["elastic"] - 1)
    for k, e in errs.items():
        assert abs(e[-1]) < 5e-4, (k, e)
        assert _second_order(e), (k, e, _orders(e))
    # the same kernel without friction misses the frictional answer by far more
    off = _kernel_at(s.replace(**{"medium.cohesion": 0.0, "medium.friction": 0.0}), N, 0.025)
    assert abs(off.apex_rise / ref["rise"] - 1) > 100 * abs(errs["rise"][-1])
    assert abs(off.apex_velocity / ref["apex_velocity"] - 1) > 100 * abs(errs["velocity"][-1])
    assert abs(off.apex_rise / ref["rise"] - 1) > 0.01


def test_coulomb_friction_agrees_with_the_semi_discrete_ode():
    """sand-404 as shipped (c = 0, k = 0.78) on 6 cells up to t = 7 ms (70% of the way to
    breakdown): four of the six half nodes reach the Coulomb limit (3.8) and slide there.
    The kernel's clip converges to the exactly switched reference (semi_discrete_reference:
    the limit as events, the stress held at the limit in between) at second order in the
    step, fitted over cfl = 0.2 ... 0.0125, in the apex rise and velocity, the work against the
    inter-ray forces and the shear elastic energy; its plastic dissipation converges at first
    order (the kernel weights each step's plastic strain by the stress at the end of the
    step, and the limit changes with p0 when k > 0), and so does friction_work, the elastic
    energy plus the dissipation. It can fail: a wrong limit (3.8) (a wrong p0 or k), a clip at
    the wrong time or a wrong dissipation sum leaves errors that do not vanish; without
    friction the answer is 10% off."""
    T = 0.007
    s = radial.load_scene("sand-404").replace(**{"model.max_time": T})
    ref = semi_discrete_reference(s, 6, T)
    assert sum(1 for e in ref["log"] if e[2] == "yield") >= 3 and ref["D"] > 0.5 * ref["elastic"]
    cfls = np.array([0.2, 0.1, 0.05, 0.025, 0.0125])
    errs = {k: [] for k in ("rise", "velocity", "W", "elastic", "D", "friction_work")}
    for cfl in cfls:
        r = _kernel_at(s, 6, cfl)
        h = r.history
        assert r.outcome == "timeout" and h["time"][-1] == T
        errs["rise"].append(r.apex_rise / ref["rise"] - 1)
        errs["velocity"].append(r.apex_velocity / ref["apex_velocity"] - 1)
        errs["W"].append(h["tangential_force_work"][-1] / ref["W"] - 1)
        errs["elastic"].append(h["shear_elastic_energy"][-1] / ref["elastic"] - 1)
        errs["D"].append(h["plastic_dissipation"][-1] / ref["D"] - 1)
        errs["friction_work"].append(h["friction_work"][-1] / (ref["elastic"] + ref["D"]) - 1)
    fit = {k: np.polyfit(np.log(cfls), np.log(np.abs(e)), 1)[0] for k, e in errs.items()}
    for k in ("rise", "velocity", "W", "elastic"):
        assert fit[k] > 1.8 and abs(errs[k][-1]) < 5e-5, (k, errs[k], fit[k])
    for k in ("D", "friction_work"):
        assert 0.85 < fit[k] < 1.15 and abs(errs[k][-1]) < 3e-3, (k, errs[k], fit[k])
        assert np.all(_orders(errs[k]) > 0.8), (k, errs[k])
    off = _kernel_at(s.replace(**{"medium.friction": 0.0}), 6, 0.0125)
    assert abs(off.apex_rise / ref["rise"] - 1) > 0.05 and abs(off.apex_velocity / ref["apex_velocity"] - 1) > 0.05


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
