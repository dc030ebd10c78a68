"""Newton's convergence in fem2d's dome stage: the residual history of every Nth step (force
residual / volume residual at each iteration, the factorisations and backtracks of the step)
and, for each fifth of the run, the iterations and factorisations a step and the plastic
fraction (docs/performance.md, "Anderson acceleration").

    python benchmarks/fem2d_newton_history.py [--scene schooner] [--resolution coarse]
                                              [--every 25] [--anderson 5]
"""
import argparse

import numpy as np

import fem2d
from fem2d import stepper


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="schooner")
    ap.add_argument("--resolution", default="coarse")
    ap.add_argument("--every", type=int, default=25)
    ap.add_argument("--anderson", type=int, default=stepper.Setup.anderson)
    a = ap.parse_args(argv)
    rows = []
    orig = stepper.Simulation.step

    def step(sim, dt):                      # the stepper's own step, its report kept
        info = orig(sim, dt)
        rows.append((sim.state.t, info["iterations"], info["factorisations"], float(sim.state.yielding.mean())))
        if len(rows) % a.every == 0:
            print(f"step {len(rows)}, t = {sim.state.t:.3g} s, {info['factorisations']} factorisations, "
                  f"backtracks {info['steps']}:", " ".join(f"{r[0]:.1e}/{r[1]:.0e}" for r in info["residuals"]))
        return info

    stepper.Simulation.step = step
    try:
        r = fem2d.solve(a.scene, a.resolution, progress=False, anderson=a.anderson)
    finally:
        stepper.Simulation.step = orig
    rows = np.array(rows)
    print(f"\n{a.scene} {a.resolution}, anderson = {a.anderson}: {len(rows)} steps taken, R+ {r.crater_radius:.5g}")
    print("| fifth | t [s] | iterations a step | factorisations a step | plastic fraction |")
    print("|---|---|---|---|---|")
    for i, part in enumerate(np.array_split(rows, 5)):
        print(f"| {i + 1} | {part[0, 0]:.3g}-{part[-1, 0]:.3g} | {part[:, 1].mean():.1f} | {part[:, 2].mean():.1f} | "
              f"{part[:, 3].mean():.2f} |")


if __name__ == "__main__":
    main()
