"""How fast fem2d.transfer.Locator finds 100k points in a curved mesh (moved here from the test
suite, where a wall-clock assert depends on the machine and its load).

The mesh is tests/test_fem2d_transfer.py's half annulus, 40 x 60 cells (4800 isoparametric P2
elements, every edge curved), with 100k random points of the annulus. Timed: building the
locator, and locating the points with matplotlib's trapezoid map (stage 1) and the
nearest-centroid fallback for what it misses (stage 2). Baseline, in the same run: the same
points with the trapezoid map switched off, so that the fallback locates every point (what a
machine without matplotlib does); the ratio is the speed-up of stage 1. Times are the median
of `--repeat` runs in one process. The test suite had `locate < 3.0 s` for the first number.

    python benchmarks/bench_locate.py [--points 100000] [--repeat 5]
"""
import argparse

import numpy as np

from compare.timing import timed as median_time
import skfem

from fem2d.transfer import Locator

C = np.array([0.0, -0.5])
A_IN, R_OUT = 0.3, 1.0


def polar_mesh(n_rho, n_theta, a=A_IN, R=R_OUT):
    """The half annulus a <= |x - c| <= R, r >= 0, every node of the P2 mesh mapped from a
    (rho, theta) tensor grid (the curved polar_mesh of tests/test_fem2d_transfer.py)."""
    m = skfem.MeshTri.init_tensor(np.linspace(a, R, n_rho + 1), np.linspace(0.0, np.pi, n_theta + 1))
    m2 = skfem.MeshTri2.from_mesh(m)
    q = m2.doflocs
    dl = np.stack([q[0] * np.sin(q[1]), C[1] - q[0] * np.cos(q[1])])
    dl[0, np.abs(dl[0]) < 1e-14] = 0.0
    return skfem.MeshTri2(dl, m2.t, sort_t=False)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args(argv)
    mesh = polar_mesh(40, 60)
    rng = np.random.default_rng(4)
    rho = np.sqrt(rng.uniform(A_IN ** 2, R_OUT ** 2, a.points))
    th = rng.uniform(0, np.pi, a.points)
    x = np.stack([rho * np.sin(th), C[1] - rho * np.cos(th)])
    t_build, loc = median_time(lambda: Locator(mesh), a.repeat)
    if loc.trifinder is None:
        print("matplotlib is not available: the locator uses the fallback for every point")
    t_loc, res = median_time(lambda: loc.locate(x), a.repeat)
    bare = Locator(mesh)
    bare.trifinder = None
    t_bare, res_bare = median_time(lambda: bare.locate(x), a.repeat)
    same = np.mean(res.element == res_bare.element)
    print(f"{mesh.t.shape[1]} curved elements, {a.points} points, median of {a.repeat}")
    print(f"build the locator:                     {t_build:7.3f} s")
    print(f"locate, trapezoid map + fallback:      {t_loc:7.3f} s  ({np.mean(~res.inside):.4f} of the points "
          "outside the mesh)")
    print(f"locate, fallback only (no matplotlib): {t_bare:7.3f} s  ({t_bare / t_loc:.1f} x slower; "
          f"{100 * same:.2f}% the same elements)")


if __name__ == "__main__":
    main()
