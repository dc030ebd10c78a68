"""The chain of fem2d's switches towards the radial model (docs/fem2d.md, "Switches"), one
assumption at a time: R+, breakdown time and wall time of each link, with the radial model's
answer for comparison.

    python benchmarks/fem2d_switches.py [--resolution coarse] [scene ...]   # ~10 min per scene

(a) defaults (free / full), (b) kinematics = radial, (c) + deviator = ray-shear, (d) + cone =
the scene's theta0, (e) + overburden = False, (f) + initial = point-mass.
"""
import argparse
import math
import time

import fem2d
import radial

CHAIN = [
    ("a", "defaults", dict()),
    ("b", "kinematics=radial", dict(kinematics="radial")),
    ("c", "+ deviator=ray-shear", dict(kinematics="radial", deviator="ray-shear")),
    ("d", "+ cone=scene", dict(kinematics="radial", deviator="ray-shear", cone="scene")),
    ("e", "+ overburden=False", dict(kinematics="radial", deviator="ray-shear", cone="scene", overburden=False)),
    ("f", "+ initial=point-mass", dict(kinematics="radial", deviator="ray-shear", cone="scene", overburden=False,
                                       initial="point-mass")),
]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenes", nargs="*", default=["sand-404", "schooner"])
    ap.add_argument("--resolution", default="coarse")
    args = ap.parse_args(argv)
    print("| scene | link | switches | outcome | R+ [m] | breakdown [s] | KE(0) [J] | steps | remeshes | "
          "energy error | volume drift | wall [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name in args.scenes:
        scene = radial.load_scene(name)
        for key, label, kw in CHAIN:
            t0 = time.perf_counter()
            f = fem2d.solve(scene, resolution=args.resolution, progress=False, **kw)
            wall = time.perf_counter() - t0
            run_ke0 = _initial_kinetic_energy(scene, args.resolution, kw)
            print(f"| {name} | ({key}) | {label} | {f.outcome} | {f.crater_radius:.4g} | {f.breakdown_time:.4g} | "
                  f"{run_ke0:.3g} | {f.steps} | {f.remeshes} | {f.energy_error:.3g} | {f.volume_drift:.1e} | "
                  f"{wall:.0f} |", flush=True)
        r = radial.solve(scene, 400, history=True)
        print(f"| {name} | radial model | 400 cells | {r.outcome} | {r.crater_radius:.4g} | {r.breakdown_time:.4g} | "
              f"{r.history['kinetic_energy'][0]:.3g} | | | | | {r.wall_time:.2g} |", flush=True)


def _initial_kinetic_energy(scene, resolution, kw):
    """The kinetic energy of the run's initial state (the incompressible projection of the
    initial field), J."""
    from fem2d.dome import DomeRun
    sim = DomeRun(scene, resolution, progress=False, **kw).sim
    return 2 * math.pi * sim._potentials(sim.state)["kinetic"]


if __name__ == "__main__":
    main()
