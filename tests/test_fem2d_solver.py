"""fem2d's sparse direct solve of the Newton tangent (fem2d.stepper.LinearSolver with SuperLU),
on the tangent of a real scene: the first step of Schooner's dome stage at the coarse preset,
whose entries span 1e-3 to 1e19 (metres, pascals, and the inertia M / dt^2 of the far nodes).
The solve is checked against the solution refined with residuals in extended precision."""
import numpy as np
import pytest
import scipy.sparse.linalg as spla

from fem2d import dome
from fem2d.stepper import LinearSolver, Simulation, equilibrated
from radial import load_scene


@pytest.fixture(scope="module")
def system():
    scene = load_scene("schooner")
    setup, _ = dome.scene_setup(scene)
    rm, spec, _ = dome.scene_mesh(scene, "coarse")
    sim = Simulation(rm.quadratic(), setup, velocity=dome.initial_velocity(scene, spec.Rf))
    st = sim.state
    x = np.concatenate([np.zeros(st.pattern.Nu), st.p, [st.p1]])
    ev = sim._evaluate(st, x, 1e-4, tangent=True)
    K, b = ev.tangent().tocsr(), -ev.R[st.pattern.free]
    lu = spla.splu(K.tocsc())
    x = lu.solve(b)
    for _ in range(5):     # iterative refinement, the residual in long double
        x = x + lu.solve((b.astype(np.longdouble) - K.astype(np.longdouble) @ x.astype(np.longdouble)).astype(float))
    n_u = st.pattern.n_red - st.pattern.Np - 1          # the free displacements come first
    return K, b, x, n_u


def errors(x, exact, n_u):
    return [float(np.linalg.norm(x[s] - exact[s]) / np.linalg.norm(exact[s])) for s in (slice(0, n_u), slice(n_u, None))]


def test_the_tangent_is_badly_scaled_and_equilibration_fixes_that(system):
    K = system[0]
    mag = np.abs(K.data)
    assert mag.max() / mag[mag > 0].min() > 1e15
    As, (dr, dc) = equilibrated(K)
    rows = np.abs(As).max(axis=1).toarray().ravel()
    cols = np.abs(As).max(axis=0).toarray().ravel()
    raw = np.abs(K).max(axis=1).toarray().ravel()
    assert raw.max() / raw.min() > 1e20                   # the rows' largest entries: 4e-3 to 6e18
    # three sweeps bring every row's and column's largest entry to within [1e-2, 1] (Ruiz's
    # iteration converges from above; the pressure rows come last)
    assert rows.min() > 1e-2 and cols.min() > 1e-2 and rows.max() <= 1.0 + 1e-12 and cols.max() <= 1.0 + 1e-12
    assert np.all(dr > 0) and np.all(dc > 0)


def test_the_solve_is_accurate_in_displacement_and_pressure(system):
    K, b, exact, n_u = system
    lin = LinearSolver("superlu")
    lin.factor(K)
    eu, ep = errors(lin.solve(b), exact, n_u)
    assert eu < 1e-10 and ep < 1e-10, (eu, ep)


def test_without_equilibration_the_pressure_update_is_lost(system, monkeypatch):
    """The check above tells a good solve from the solver before 2026-12-17 (COLAMD on the raw
    tangent), which lost percent of the pressure update to rounding."""
    K, b, exact, n_u = system
    monkeypatch.setattr(LinearSolver, "equilibrate", False)
    lin = LinearSolver("superlu")
    lin.factor(K)
    assert max(errors(lin.solve(b), exact, n_u)) > 1e-6


def test_equilibration_sweeps_against_plain_numpy():
    """The compiled sweeps (fem2d.stepper._ruiz) against the same sweeps written with numpy, on
    a small matrix with duplicate entries (summed first), an explicit zero and an empty row."""
    import scipy.sparse as sp
    rng = np.random.default_rng(3)
    n = 40
    rows = rng.integers(0, n, 300)
    cols = rng.integers(0, n, 300)
    vals = rng.standard_normal(300) * 10.0 ** rng.uniform(-8, 12, 300)
    rows[rows == 7] = 8                          # row 7 stays empty
    vals[:5] = 0.0
    A = sp.coo_matrix((vals, (rows, cols)), shape=(n, n)).tocsr()
    before = A.copy()
    As, (dr, dc) = equilibrated(A, sweeps=3)
    assert (A != before).nnz == 0                # the caller's matrix is left alone
    D = np.abs(A.toarray())
    er, ec = np.ones(n), np.ones(n)
    for _ in range(3):
        B = D * er[:, None] * ec[None, :]
        rmax, cmax = B.max(axis=1), B.max(axis=0)
        er /= np.sqrt(np.where(rmax > 0, rmax, 1.0))
        ec /= np.sqrt(np.where(cmax > 0, cmax, 1.0))
    assert np.allclose(dr, er, rtol=1e-14) and np.allclose(dc, ec, rtol=1e-14)
    assert dr[7] == 1.0
    assert np.allclose(As.toarray(), A.toarray() * er[:, None] * ec[None, :], rtol=1e-14, atol=0.0)


def test_several_right_hand_sides(system):
    K, b, exact, n_u = system
    lin = LinearSolver("superlu")
    lin.factor(K)
    X = lin.solve(np.column_stack([b, 2.0 * b]))
    assert X.shape == (b.size, 2)
    assert max(errors(X[:, 0], exact, n_u)) < 1e-10 and max(errors(X[:, 1], 2.0 * exact, n_u)) < 1e-10
