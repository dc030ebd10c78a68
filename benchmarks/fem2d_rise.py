"""The finite-element dome run past the paper's breakdown: the scene asks for breakdown at a rise
of 1.0 H (twice the default). Reports remeshes, the worst element met, the volume drift and the
energy budget: the run must survive with no inverted element.

    python benchmarks/fem2d_rise.py [scene ...] [--rise 1.0]      # a few minutes per scene (coarse)
"""
import sys

import fem2d
from radial import load_scene


def main(names, rise):
    print("| scene | breakdown rise / H | outcome | time [s] | steps | remeshes | worst angle [deg] | "
          "worst Jacobian ratio | volume drift | energy budget | R+ [m] | wall [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name in names:
        s = load_scene(name).replace(**{"model.breakdown_rise": rise})
        r = fem2d.solve(s, "coarse", progress=False)
        print(f"| {name} | {rise:g} | {r.outcome} | {r.breakdown_time:.5g} | {r.steps} | {r.remeshes} | "
              f"{r.min_angle_deg:.3g} | {r.min_jacobian_ratio:.3g} | {r.volume_drift:.1e} | {r.energy_error:.1e} | "
              f"{r.crater_radius:.4g} | {r.wall_time:.0f} |", flush=True)
        for n in r.notes:
            print(f"  note: {n}")


if __name__ == "__main__":
    args = sys.argv[1:]
    rise = 1.0
    if "--rise" in args:
        i = args.index("--rise")
        rise = float(args[i + 1])
        del args[i:i + 2]
    main(args or ["sand-404", "schooner"], rise)
