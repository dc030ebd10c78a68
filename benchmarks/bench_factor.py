"""The sparse factorisation of fem2d's Newton tangent: what a factorisation costs on the
Schooner meshes and how accurate its solve is, for SciPy's SuperLU as fem2d uses it now (the
tangent equilibrated, symmetric mode on MMD(A^T+A): fem2d.stepper.LinearSolver) and as it did
before 2026-12-17 (COLAMD on the raw tangent), and, where pypardiso is installed, pypardiso's
full factorisation (ordering + numerical, phase 12) and a numerical refactorisation on the kept
ordering (phase 22), which LinearSolver uses while the sparsity pattern stays.

The tangent is that of the first step of the dome stage. The accuracy is the relative error of
the displacement and the pressure parts of the solve against the solution refined in extended
precision (five sweeps of iterative refinement with the residual in long double). The
refactorised pardiso matrix gets values perturbed by 1% (as the tangents of later Newton
iterations differ), and its solve is checked against a fresh factorisation of the same matrix.
Times are the median of `--repeat` calls, in one process, one after the other. With --steps N
(pypardiso), also the first N steps of the dome stage with the ordering kept and redone every
time (LinearSolver.keep_ordering), one after the other.

    python benchmarks/bench_factor.py [--resolution coarse|medium|fine] [--repeat 5] [--steps 80]
"""
import argparse
import importlib.util

import numpy as np
import scipy.sparse.linalg as spla

import fem2d
from compare.timing import median_wall as median_time
from fem2d import dome
from fem2d.stepper import LinearSolver, Simulation
from radial import load_scene


def tangent(scene, resolution):
    scene = load_scene(scene)
    setup, _ = dome.scene_setup(scene)
    rm, spec, _ = dome.scene_mesh(scene, resolution)
    sim = Simulation(rm.quadratic(), setup, velocity=dome.initial_velocity(scene, spec.Rf))
    st = sim.state
    x = np.concatenate([np.zeros(st.pattern.Nu), st.p, [st.p1]])
    ev = sim._evaluate(st, x, 1e-4, tangent=True)
    n_u = st.pattern.n_red - st.pattern.Np - 1         # the free displacements, then p, then p1
    return ev["K"].tocsr(), -ev["R"][st.pattern.free], n_u


def refined(K, b, sweeps=5):
    """The solution of K x = b refined with residuals in extended precision (long double)."""
    lu = spla.splu(K.tocsc(), permc_spec="COLAMD")
    x = lu.solve(b)
    Kl, bl = K.astype(np.longdouble), b.astype(np.longdouble)
    for _ in range(sweeps):
        x = x + lu.solve((bl - Kl @ x.astype(np.longdouble)).astype(float))
    return x


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="schooner")
    ap.add_argument("--resolution", default="fine")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--steps", type=int, default=0)
    a = ap.parse_args(argv)
    K, b, n_u = tangent(a.scene, a.resolution)
    print(f"{a.scene} {a.resolution}: {K.shape[0]} unknowns, {K.nnz} non-zeros")
    exact = refined(K, b)

    def errors(x):
        return tuple(np.linalg.norm(x[s] - exact[s]) / np.linalg.norm(exact[s]) for s in (slice(0, n_u), slice(n_u, None)))

    t_slu = None
    for label, eq in (("SuperLU before (COLAMD, raw)", False), ("SuperLU now (equilibrated, MMD)", True)):
        LinearSolver.equilibrate = eq
        lin = LinearSolver("superlu")
        t = median_time(lambda: lin.factor(K), a.repeat)
        t_slu = t_slu or t
        eu, ep = errors(lin.solve(b))
        print(f"{label:34s} factorisation {t:8.3f} s ({t / t_slu:.2f}), solve error: displacement {eu:.1e}, "
              f"pressure {ep:.1e}")
    LinearSolver.equilibrate = True
    if importlib.util.find_spec("pypardiso") is None:
        print("pypardiso is not installed: its lines left out")
        return
    rng = np.random.default_rng(1)
    K2 = K.copy()
    K2.data *= 1.0 + 0.01 * rng.standard_normal(K2.nnz)
    lin = LinearSolver("pardiso")
    t12 = median_time(lambda: (lin.drop(), lin.factor(K)), a.repeat)   # ordering redone each time
    lin.factor(K)
    t22 = median_time(lambda: lin.factor(K2), a.repeat)
    x22 = lin.solve(b)
    fresh = LinearSolver("pardiso")
    fresh.factor(K2)
    x12 = fresh.solve(b)
    t_solve = median_time(lambda: lin.solve(b), a.repeat)
    rel = np.linalg.norm(x22 - x12) / np.linalg.norm(x12)
    res = np.linalg.norm(K2 @ x22 - b) / np.linalg.norm(b)
    print(f"pypardiso ordering + factorisation:   {t12:8.3f} s  ({t_slu / t12:.2f} x SuperLU before)")
    print(f"pypardiso refactorisation (ordering kept): {t22:8.3f} s  ({t12 / t22:.2f} x faster than a full one)")
    print(f"pypardiso solve:                      {t_solve:8.3f} s")
    print(f"refactorised solve against a fresh factorisation: {rel:.1e} relative; residual {res:.1e}")
    if a.steps:
        walls = {}
        for keep in (False, True):
            LinearSolver.keep_ordering = keep
            r = fem2d.solve(a.scene, a.resolution, progress=False, max_steps=a.steps)
            walls[keep] = r.wall_time
            h = r.history
            print(f"{a.steps} steps, ordering {'kept' if keep else 'redone'}: {r.wall_time:.1f} s, "
                  f"{sum(h['newton'])} iterations, {sum(h['factorisations'])} factorisations, "
                  f"apex rise {r.apex_rise:.6g} m at t = {h['time'][-1]:.6g} s")
        LinearSolver.keep_ordering = True
        print(f"kept / redone: {walls[True] / walls[False]:.2f}")


if __name__ == "__main__":
    main()
