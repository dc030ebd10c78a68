"""The rays that end on the fixed far circle, with fem2d's velocity held along the rays
(`kinematics="radial"`): a static check of how the constrained continuum converges.

With the medium incompressible and every node moving along its ray from the charge centre,
div(a e_r) = 0 makes r^2 a constant along each ray, so a ray that ends on a fixed boundary
cannot move at all in the continuum limit; only the rays that end on the free ground can. The
P1 pressure tests span several rays, so a finite mesh lets those rays move near the cavity,
less on each refinement (docs/fem2d.md, "the leak"). This script shows it on the elastic deep
cavity of `python -m fem2d.verify` (a = 1, depth d = 10 a, far circle fixed at 12 d, so the
ground meets the far circle at theta_s = arccos(1/12) = 85.2 deg), on four meshes from the
verify's "fast" (24, 10, 24) halved to doubled twice: the cavity wall's radial displacement at a
few angles from the upward vertical, divided by Lame's p a / (4 mu), for the free continuum,
the velocity held along the rays, and held along the rays with the material beyond a cone
held too (85 deg, inside theta_s; 88 deg, beyond it).

    python benchmarks/fem2d_ray_leak.py [--levels 1,2,4,8] [--angles 0,45,80,100,135,180]
"""
import argparse
import math
import sys
import time

import numpy as np

from fem2d import references as ref
from fem2d.mesh import RayMeshSpec, ray_mesh
from fem2d.stepper import Material, Setup, Simulation, dof_positions

A, D, MU, P = 1.0, 10.0, 1.0, 1e-4
FAR = 12.0


def wall_displacement(level, kinematics="free", cone_deg=None):
    """(angles [deg], u_r / (p a / 4 mu)) of the cavity wall's nodes, sorted by angle, on the
    deep-cavity mesh (12, 5, 12) x level."""
    n = (int(12 * level), int(5 * level), int(12 * level))
    spec = RayMeshSpec(H=D, a=A, Rf=FAR * D, n_theta_up=n[0], n_theta_down=n[1], n_r=n[2], max_growth=1.3)
    kw = {}
    if kinematics != "free" or cone_deg is not None:
        kw = dict(kinematics=kinematics, centre=(0.0, -D), cone=None if cone_deg is None else math.radians(cone_deg))
    su = Setup(Material(1.0, MU, 1e9, 0.0), pressures={"cavity": P, "surface": 0.0}, fixed=("far",),
               dynamic=False, **kw)
    sim = Simulation(ray_mesh(spec).quadratic(), su)
    sim.step(1.0)
    st = sim.state
    U = dof_positions(st.space) - st.X0
    d = st.space.ub.get_dofs("cavity")
    cr, cz = d.all("u^1"), d.all("u^2")
    rr, zz = st.X0[cr], st.X0[cz] + D
    ur = (U[cr] * rr + U[cz] * zz) / np.hypot(rr, zz)
    th = np.degrees(np.arctan2(rr, zz))
    o = np.argsort(th)
    return th[o], ur[o] / ref.cavity_wall_displacement_infinite(A, P, MU), n


def numbers(text, what, lo, hi=math.inf):
    """Comma-separated numbers in [lo, hi]; anything else is one line on stderr and exit 2."""
    try:
        out = [float(x) for x in text.split(",")]
    except ValueError:
        out = []
    if not out or not all(lo <= x <= hi for x in out):
        print(f"fem2d_ray_leak.py: {what} = {text!r}: give comma-separated numbers from {lo:g}"
              + ("" if hi == math.inf else f" to {hi:g}"), file=sys.stderr)
        sys.exit(2)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", default="1,2,4,8")
    ap.add_argument("--angles", default="0,45,80,100,135,180")
    a = ap.parse_args(argv)
    levels, angles = numbers(a.levels, "--levels", 0.5), numbers(a.angles, "--angles", 0.0, 180.0)
    print(f"deep cavity d/a = {D:g}, far circle fixed at {FAR:g} d: the ground meets it at "
          f"theta_s = {math.degrees(math.acos(1 / FAR)):.1f} deg")
    print("| kinematics | cone | mesh (n_up, n_down, n_r) | " + " | ".join(f"{t:g} deg" for t in angles) + " | wall [s] |")
    print("|---|---|---|" + "---|" * len(angles) + "---|")
    for kin, cone in (("free", None), ("radial", None), ("radial", 85.0), ("radial", 88.0)):
        for lv in levels:
            t0 = time.perf_counter()
            th, u, n = wall_displacement(lv, kin, cone)
            cells = " | ".join(f"{u[np.argmin(np.abs(th - t))]:.3f}" for t in angles)
            print(f"| {kin} | {'-' if cone is None else f'{cone:g} deg'} | {n} | {cells} | "
                  f"{time.perf_counter() - t0:.1f} |", flush=True)


if __name__ == "__main__":
    try:
        main()
    except KeyboardInterrupt:
        print("fem2d_ray_leak.py: interrupted", file=sys.stderr)
        sys.exit(130)
