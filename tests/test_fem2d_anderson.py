"""The Anderson acceleration of fem2d's modified Newton (fem2d.stepper._Anderson, Setup.anderson):
on a linear fixed-point problem it converges where the plain iteration crawls, it does not
depend on the units of the unknowns, depth 0 is the plain iteration; on Schooner's dome stage it
reaches the same states as the plain modified Newton with fewer residual evaluations."""
import dataclasses

import numpy as np

from fem2d import dome
from fem2d.stepper import Setup, Simulation, _Anderson
from radial import load_scene


def _linear_problem(n=12, seed=3):
    """A x = b with a kept 'tangent' K0 = diag(A) * 1.6: the plain iteration's rate about 0.9."""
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
    assert k > 100                         # the plain iteration crawls (rate about 0.9)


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


def _dome_simulation(depth):
    scene = load_scene("schooner")
    setup, _ = dome.scene_setup(scene)
    setup = dataclasses.replace(setup, anderson=depth)
    rm, spec, _ = dome.scene_mesh(scene, "coarse")
    return Simulation(rm.quadratic(), setup, velocity=dome.initial_velocity(scene, spec.Rf))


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
    runs = {d: fem2d.solve("sand-404", "coarse", anderson=d, max_steps=12, progress=False) for d in (0, 5)}
    its = {d: sum(r.history["newton"]) for d, r in runs.items()}
    assert its[5] < its[0], its            # the keyword reaches the stepper
