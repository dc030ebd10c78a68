"""Time-step convergence of the finite-element dome run: crater radius, breakdown time and the
energy budget against the motion limit (the largest move of a surface node per step, as a
fraction of its edge), coarse mesh.

    python benchmarks/fem2d_timestep.py [scene]
"""
import sys

import fem2d.dome as D


def main(name):
    print("| scene | motion | steps | R+ [m] | breakdown [s] | apex velocity [m/s] | energy budget | wall [s] |")
    print("|---|---|---|---|---|---|---|---|")
    for motion in (0.2, 0.1, 0.05, 0.025):
        r = D.solve(name, "coarse", motion=motion, progress=False)
        print(f"| {name} | {motion:g} | {r.steps} | {r.crater_radius:.5g} | {r.breakdown_time:.5g} | "
              f"{r.apex_velocity:.4g} | {r.energy_error:.1e} | {r.wall_time:.0f} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "sand-404")
