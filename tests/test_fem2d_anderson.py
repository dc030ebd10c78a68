"""The Anderson acceleration of fem2d's modified Newton (fem2d.stepper._Anderson, Setup.anderson):
on a linear fixed-point problem it converges where the plain iteration crawls, it does not
depend on the units of the unknowns, depth 0 is the plain iteration; on Schooner's dome stage it
reaches the same states as the plain modified Newton with fewer residual evaluations."""
import dataclasses

import numpy as np

from fem2d import dome
from fem2d.stepper import Setup, Simulation, _Anderson
from fem2d.switches import check_switches
from radial import load_scene


def _linear_problem(n=12, seed=3):
    """A x = b with a kept 'tangent' K0 = diag(A) * 1.6: the plain iteration's rate (the spectral
    radius of I - K0^-1 A) is about 0.8."""
    rng = np.random.default_rng(seed)
    A = np.eye(n) * 4.0 + rng.normal(scale=0.6, size=(n, n))
    b = rng.normal(size=n)
    K0 = np.diag(np.diag(A)) * 1.6
    return A, b, K0


def _iterate(A, b, K0, depth, n_u, scale=None, iters=200, tol=1e-12):
    """The iterates x -> x + step(g), g = -K0^-1 (A x - b), until |A x - b| < tol |b|."""
    acc = _Anderson(depth, n_u)
    x = np.zeros(b.size)
    xs = [x]
    for k in range(iters):
        r = A @ x - b
        if np.linalg.norm(r) < tol * np.linalg.norm(b):
            return x, k, xs
        g = -np.linalg.solve(K0, r)
        x = x + acc.step(x, g)
        xs.append(x)
    return x, iters, xs


def test_depth_zero_is_the_plain_iteration():
    A, b, K0 = _linear_problem()
    acc = _Anderson(0, 6)
    g = np.arange(12.0)
    assert acc.step(np.zeros(12), g) is g
    x, k, _ = _iterate(A, b, K0, 0, 6)
    assert k > 100                         # the plain iteration crawls (rate about 0.8)


def test_anderson_converges_where_the_plain_iteration_crawls():
    A, b, K0 = _linear_problem()
    x, k, _ = _iterate(A, b, K0, 12, 6)
    assert k <= 16, k                      # the depth spans the space: GMRES-like, about n steps
    assert np.allclose(x, np.linalg.solve(A, b), rtol=0, atol=1e-10)
    x5, k5, _ = _iterate(A, b, K0, 5, 6)
    assert k5 <= 40 and np.allclose(x5, np.linalg.solve(A, b), rtol=0, atol=1e-10)


def test_the_step_does_not_depend_on_the_units():
    """The second part of the unknowns in other units (pascals for megapascals: x2 -> 1e6 x2, its
    equations divided by 1e6): the iterates are the same, converted. An unweighted least squares
    would take other steps."""
    A, b, K0 = _linear_problem()
    S = np.diag(np.r_[np.ones(6), 1e6 * np.ones(6)])          # x' = S x
    Si = np.linalg.inv(S)
    A2, b2, K02 = Si @ A @ Si, Si @ b, Si @ K0 @ Si          # (S^-1 A S^-1) (S x) = S^-1 b
    _, _, xs = _iterate(A, b, K0, 5, 6, iters=8, tol=0)
    _, _, xs2 = _iterate(A2, b2, K02, 5, 6, iters=8, tol=0)
    for u, u2 in zip(xs, xs2):
        assert np.allclose(S @ u, u2, rtol=1e-9, atol=1e-12 * np.abs(u2).max())


def test_the_memory_holds_depth_corrections_and_clears():
    acc = _Anderson(3, 2)
    rng = np.random.default_rng(0)
    for _ in range(5):
        acc.step(rng.normal(size=4), rng.normal(size=4))
    assert len(acc.xs) == len(acc.gs) == 3
    acc.clear()
    g = rng.normal(size=4)
    assert acc.step(rng.normal(size=4), g) is g and len(acc.xs) == 1


def test_one_remembered_pair_is_the_secant_step():
    """On a scalar linear map x -> x + g(x), g = c (x* - x), the second step lands on x*."""
    acc, xstar, c = _Anderson(2, 1), 3.0, 0.3
    x = np.array([0.0])
    x = x + acc.step(x, c * (xstar - x))
    x = x + acc.step(x, c * (xstar - x))
    assert abs(x[0] - xstar) < 1e-12


def _dome_simulation(depth, kinematics="free", tol_factor=1.0):
    scene = load_scene("schooner")
    sw = check_switches(kinematics, "full", None, True, "field", theta_max_deg=scene.values.get("model.theta_max_deg"))
    setup, _ = dome.scene_setup(scene, sw)
    setup = dataclasses.replace(setup, anderson=depth, tol=setup.tol * tol_factor)
    rm, spec, _ = dome.scene_mesh(scene, "coarse")
    return Simulation(rm.quadratic(), setup, velocity=dome.initial_velocity(scene, spec.Rf, sw["initial"], sw["cone"]))


def test_same_states_with_fewer_residuals_on_schooner():
    """Twenty steps of Schooner's coarse dome stage from the same state with the same steps: the
    accelerated and the plain modified Newton end on the same state (to what the Newton
    tolerance leaves), the accelerated with fewer iterations."""
    plain, fast = _dome_simulation(0), _dome_simulation(Setup.anderson)
    assert Setup.anderson > 0
    dt, its = 2e-3, {0: 0, 1: 0}
    for _ in range(20):
        for i, sim in enumerate((plain, fast)):
            its[i] += sim.step(dt)["iterations"]
    a, b = plain.state, fast.state
    scale = np.abs(a.v).max()
    assert np.abs(a.v - b.v).max() <= 1e-6 * scale, np.abs(a.v - b.v).max() / scale
    assert abs(a.p1 / b.p1 - 1.0) <= 1e-9
    assert its[1] < 0.85 * its[0], its


def test_solve_takes_the_depth_and_refuses_a_bad_one():
    import fem2d
    import pytest
    for bad in (-1, 2.5, True, "5"):
        with pytest.raises(ValueError, match="anderson"):
            fem2d.solve("sand-404", "coarse", anderson=bad, max_steps=1, progress=False)
        with pytest.raises(ValueError, match="anderson"):
            Setup(None, anderson=bad).check()
    runs = {d: fem2d.solve("sand-404", "coarse", anderson=d, max_steps=12, progress=False) for d in (0, 5)}
    its = {d: sum(r.history["newton"]) for d, r in runs.items()}
    assert its[5] < its[0], its            # the keyword reaches the stepper


def test_the_rays_kinematics_stay_on_the_rays_and_converge_as_well():
    """kinematics = "radial" (the unknowns reduced to the rays, u = T a): twenty steps with and
    without the acceleration against a run at a thousandth of the tolerance. Every iterate stays
    in the range of T and the held unknowns stay zero; the accelerated run is no further from
    the tight one than twice the plain run's distance (measured 1.9e-5 against 2.0e-4 of the
    largest velocity: in this reduced system the velocity is sensitive to the tolerance)."""
    sims = {"tight": _dome_simulation(0, "radial", 1e-3), "plain": _dome_simulation(0, "radial"),
            "fast": _dome_simulation(Setup.anderson, "radial")}
    fast = sims["fast"]
    seen = []
    orig = fast._evaluate

    def evaluate(state, x, dt, tangent):
        T = fast._reduction(state)[0]
        free = state.pattern.free
        xf = x[free]
        seen.append((np.abs(xf - T @ (T.T @ xf)).max() / max(np.abs(xf).max(), 1e-300), np.abs(x[~free]).max()))
        return orig(state, x, dt, tangent)

    fast._evaluate = evaluate
    for _ in range(20):
        for sim in sims.values():
            sim.step(2e-3)
    a = sims["tight"].state
    scale = np.abs(a.v).max()
    err = {k: np.abs(a.v - sims[k].state.v).max() / scale for k in ("plain", "fast")}
    assert err["fast"] <= 2.0 * err["plain"] + 1e-6, err
    assert abs(a.p1 / fast.state.p1 - 1.0) <= 1e-9
    assert len(seen) > 20 and max(s[0] for s in seen) <= 1e-12 and max(s[1] for s in seen) == 0.0


def test_the_line_search_returns_the_evaluation_of_its_iterate():
    """A residual that no backtracking factor improves: the search ends at 1/16 and returns the
    evaluation made at x + dx / 16 (the search before 2026-12-22 returned x + dx / 16 with the
    evaluation of x + dx / 8)."""
    sim = _dome_simulation(0)
    st = sim.state
    x = np.concatenate([np.zeros(st.pattern.Nu), st.p, [st.p1]])
    current = sim._evaluate(st, x, 2e-3, tangent=False)
    calls = []

    def worse(state, xx, dt, tangent):
        ev = dataclasses.replace(current, res=tuple(1e6 * np.asarray(current.res) + 1.0))
        calls.append((xx.copy(), ev))
        return ev

    sim._evaluate = worse
    dx = np.ones_like(x)
    lam, x_trial, trial = sim._backtrack(st, x, dx, 2e-3, current)
    assert lam == 1.0 / 16 and len(calls) == 4
    assert np.array_equal(x_trial, x + dx / 16) and np.array_equal(calls[-1][0], x_trial) and trial is calls[-1][1]


def test_reuse_rate_comes_from_the_preset_or_the_keyword_and_a_bad_one_is_refused():
    """The preset's reuse_rate reaches the stepper (medium keeps its factorisation longer), the
    keyword overrides it, and it changes the work: twelve steps of sand-404 coarse at 0.95 make
    fewer factorisations than at 0.2."""
    import fem2d
    import pytest
    from fem2d.presets import PRESETS
    assert PRESETS["medium"]["reuse_rate"] > PRESETS["coarse"]["reuse_rate"]
    assert dome.DomeRun("sand-404", "medium", progress=False).sim.setup.reuse_rate == PRESETS["medium"]["reuse_rate"]
    assert dome.DomeRun("sand-404", "medium", progress=False, reuse_rate=0.3).sim.setup.reuse_rate == 0.3
    for bad in (0, 1.5, -0.1, True, "0.5"):
        with pytest.raises(ValueError, match="reuse_rate"):
            fem2d.solve("sand-404", "coarse", reuse_rate=bad, max_steps=1, progress=False)
    runs = {q: fem2d.solve("sand-404", "coarse", reuse_rate=q, max_steps=12, progress=False) for q in (0.2, 0.95)}
    fact = {q: sum(r.history["factorisations"]) for q, r in runs.items()}
    assert fact[0.95] < fact[0.2], fact
