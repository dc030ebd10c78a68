"""The finite-element reference's wall time with the changes of 2026-12-17 against the code
before, run after one another in one process, each answer's error against the fine preset of
docs/verification.md. Now: the linear solver (SuperLU on the equilibrated tangent, symmetric
mode, MMD(A^T+A)) and the residual's contractions as compiled loops; before: SuperLU with
COLAMD on the raw tangent (`LinearSolver.equilibrate = False`) and numpy's einsum
(`fem2d.assembly.COMPILED = False`).

    python benchmarks/fem2d_speed.py [--scenes sand-404,schooner] [--resolutions coarse,medium]
"""
import argparse
import json
from pathlib import Path

import fem2d
from fem2d import assembly
from fem2d.stepper import LinearSolver

# the fine preset's answers (docs/verification.md), as the pins keep them
FINE = {name: e["fine"] for name, e in json.loads(
    (Path(__file__).parents[1] / "tests" / "data" / "fem2d_reference.json").read_text())["scenes"].items()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="sand-404,schooner")
    ap.add_argument("--resolutions", default="coarse")
    a = ap.parse_args(argv)
    print("| scene | preset | solver | wall [s] | ratio | steps | Newton | factorisations | R+ [m] | R+ vs fine "
          "| R_final vs fine | breakdown vs fine | volume drift | energy budget |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for scene in a.scenes.split(","):
        for res in a.resolutions.split(","):
            walls = {}
            for label, eq in (("before (COLAMD, raw; einsum)", False), ("now (equilibrated, MMD; compiled)", True)):
                LinearSolver.equilibrate = assembly.COMPILED = eq
                r = fem2d.solve(scene, res, progress=False)
                walls[eq] = r.wall_time
                f = FINE[scene]
                err = {k: getattr(r, k) / f[k] - 1.0 for k in f}
                print(f"| {scene} | {res} | {label} | {r.wall_time:.1f} | {r.wall_time / walls[False]:.2f} | "
                      f"{r.steps} | {sum(r.history['newton'])} | {sum(r.history['factorisations'])} | "
                      f"{r.crater_radius:.5g} | {err['crater_radius']:+.2%} | {err['crater_radius_final']:+.2%} | "
                      f"{err['breakdown_time']:+.2%} | {r.volume_drift:.1e} | {r.energy_error:.1e} |", flush=True)
    LinearSolver.equilibrate = assembly.COMPILED = True


if __name__ == "__main__":
    main()
