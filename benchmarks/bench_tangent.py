"""What a Newton iteration of fem2d costs outside the linear solver: a residual, a residual with
its tangent, and the element stiffness int B^T A B r dA, on the first state of the Schooner
dome stage (a displacement increment of 1 mm of noise, so that the material and the geometry
terms are all exercised).

Also what a residual no longer repeats on the same geometry (the gravity load, built once a
Space since 2026-12-22) and the P1 basis that a new geometry's Space no longer builds.

Baselines measured in the same run: the element stiffness as the single einsum
"ajeq,abeq,bkeq,eq->jke" (which fem2d used before 82cdf86) against `Space.stiffness_local`
(batched matmuls on element-major copies), with the largest difference of the two; and a
residual that also builds the derivatives of the return map and of the Piola stress (what every
residual did before 82cdf86, with the tangent matrix itself left for later as now) against a
residual alone (`tangent=False`, which now leaves them out). Times are the median of
`--repeat` calls in one process.

    python benchmarks/bench_tangent.py [--resolution fine] [--repeat 7]
"""
import argparse

import numpy as np

from compare.timing import timed as median_time

from fem2d import dome, stepper
from fem2d.material import piola, return_map
from fem2d.stepper import Simulation
from radial import load_scene


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="schooner")
    ap.add_argument("--resolution", default="fine")
    ap.add_argument("--repeat", type=int, default=7)
    a = ap.parse_args(argv)
    scene = load_scene(a.scene)
    setup, _ = dome.scene_setup(scene)
    rm, spec, _ = dome.scene_mesh(scene, a.resolution)
    sim = Simulation(rm.quadratic(), setup, velocity=dome.initial_velocity(scene, spec.Rf))
    st = sim.state
    pat = st.pattern
    du = 1e-3 * np.random.default_rng(0).standard_normal(pat.Nu)
    du[~pat.free[:pat.Nu]] = 0.0
    x = np.concatenate([du, st.p, [st.p1]])
    dt = 1e-4
    sp_ = st.space
    print(f"{a.scene} {a.resolution}: {sp_.w.shape[0]} elements x {sp_.w.shape[1]} points, {pat.n_red} unknowns")

    # the element stiffness: one einsum against batched matmuls, on the same A
    g = sp_.g_of(du)
    pq = sp_.p_of(st.p)
    mat = setup.material
    m = return_map(st.s, g, pq, mat.shear_modulus, mat.cohesion, mat.friction)
    _, dPds, dPdg = piola(m["s"], g)
    A = np.einsum("abeq,bceq,cdeq->adeq", dPds, m["D"], m["E"], optimize=True) + dPdg
    t_ein, K_ein = median_time(lambda: np.einsum("ajeq,abeq,bkeq,eq->jke", sp_.B, A, sp_.B, sp_.w,
                                                 optimize=True), a.repeat)
    At = np.ascontiguousarray(np.moveaxis(A, (0, 1), (2, 3)))
    t_mm, K_mm = median_time(lambda: sp_.stiffness_local(At), a.repeat)
    diff = float(np.abs(K_mm - K_ein).max() / np.abs(K_ein).max())
    print(f"element stiffness, einsum:              {t_ein:7.3f} s")
    print(f"element stiffness, batched matmul:      {t_mm:7.3f} s  ({t_ein / t_mm:.2f} x faster; "
          f"largest difference {diff:.1e} of the largest entry)")

    # a residual that builds the derivatives too (before) and one alone (now), and the tangent
    # built after it; the same residual both ways
    t_res, ev = median_time(lambda: sim._evaluate(st, x, dt, tangent=False), a.repeat)
    stepper.return_map = lambda *args, tangent=True: return_map(*args)
    stepper.piola = lambda sigma, g, derivatives=True: piola(sigma, g)
    try:
        t_old, ev_old = median_time(lambda: sim._evaluate(st, x, dt, tangent=False), a.repeat)
    finally:
        stepper.return_map, stepper.piola = return_map, piola
    t_tan, K = median_time(ev["tangent"], a.repeat)
    same_R = float(np.abs(ev["R"] - ev_old["R"]).max())
    same_K = float(abs(K - sim._evaluate(st, x, dt, tangent=True)["K"]).max())
    print(f"residual building the derivatives too:  {t_old:7.3f} s")
    print(f"residual alone:                         {t_res:7.3f} s  ({t_old / t_res:.2f} x faster)")
    print(f"tangent asked for afterwards:           {t_tan:7.3f} s")
    print(f"residuals, largest difference: {same_R:.1e}; tangent built later against with the residual: {same_K:.1e}")

    # the residual's contractions over the basis: numpy's einsum (before 2026-12-17) against the
    # compiled element-major loops of Space.g_of and Space.forces_of
    sp_.g_of(du), sp_.forces_of(A[0], A[1])                       # compiled before timing
    t_g0, g0 = median_time(lambda: np.einsum("ajeq,je->aeq", sp_.B, du[sp_.edofs]), a.repeat)
    t_g1, g1 = median_time(lambda: sp_.g_of(du), a.repeat)
    P1, P2 = A[0], A[1]                                              # two (5, nel, nq) fields
    t_f0, f0 = median_time(lambda: [np.einsum("ajeq,aeq,eq->je", sp_.B, P, sp_.w, optimize=True) for P in (P1, P2)],
                           a.repeat)
    t_f1, f1 = median_time(lambda: sp_.forces_of(P1, P2), a.repeat)
    dg = float(np.abs(g1 - g0).max() / np.abs(g0).max())
    df = max(float(np.abs(x1 - x0).max() / np.abs(x0).max()) for x0, x1 in zip(f0, f1))
    print(f"g-vectors, einsum {t_g0 * 1e3:.3f} ms, compiled {t_g1 * 1e3:.3f} ms ({t_g0 / t_g1:.1f} x; difference {dg:.1e})")
    print(f"element forces of two fields, einsum {t_f0 * 1e3:.3f} ms, compiled {t_f1 * 1e3:.3f} ms "
          f"({t_f0 / t_f1:.1f} x; difference {df:.1e})")

    # what a residual no longer repeats on the same geometry (2026-12-22): the gravity load
    # (now kept on the Space) and, of a new geometry's Space, the P1 basis (now built on demand)
    from skfem import ElementTriP1
    from fem2d.assembly import Space
    from fem2d.stepper import moved_mesh
    b = np.zeros((2,) + sp_.r.shape)
    b[1] = mat.density * setup.gravity
    t_gr, _ = median_time(lambda: sp_.load_vector(b), a.repeat)
    mm = moved_mesh(sp_, du)
    t_sp, _ = median_time(lambda: Space(mm), a.repeat)
    t_p1, _ = median_time(lambda: sp_.ub.with_element(ElementTriP1()), a.repeat)
    print(f"the gravity load built: {t_gr * 1e3:.3f} ms (of a residual's {t_res * 1e3:.3f} ms); a new geometry's "
          f"Space {t_sp * 1e3:.3f} ms; the P1 basis it no longer builds {t_p1 * 1e3:.3f} ms")

if __name__ == "__main__":
    main()
