"""The finite-element reference's wall time with the changes since 2026-12-17 against the code
before, run after one another in one process, each answer's error against the fine preset of
docs/verification.md. The codes:

- "before": the code of e1f1e8d (issue 16's baseline): SuperLU with COLAMD on the raw tangent
  (`LinearSolver.equilibrate = False`), numpy's einsum (`fem2d.assembly.COMPILED = False`),
  plain modified Newton (`fem2d.solve(..., anderson=0)`);
- "12-17": SuperLU on the equilibrated tangent (symmetric mode, MMD(A^T+A)) and the residual's
  contractions as compiled loops, still plain modified Newton;
- "anderson": that with the kept factorisation's iterations Anderson-accelerated
  (Setup.anderson, the default), reuse_rate 0.5;
- "now": that with the preset's reuse_rate (fem2d.presets: 0.85 on medium, 0.5 on coarse and
  fine, so "now" and "anderson" are the same code on coarse).

The three are today's code with those switches, so each has what no switch undoes: since
6deeccd the line search's fix (its last step, x + dx/16, with the evaluation of that iterate),
which moves every code's Newton path (docs/performance.md), and since 868d3e7 what a residual
repeated on the same geometry is kept (the same answers to all digits; every code is faster by
it, so the ratios against "before" are a little larger than against the code of e1f1e8d itself:
benchmarks/fem2d_against_commit.py measures the change against the commit before it).

    python benchmarks/fem2d_speed.py [--scenes sand-404,schooner] [--resolutions coarse,medium]
                                     [--codes before,12-17,anderson,now]
"""
import argparse
import json
from pathlib import Path

import fem2d
from fem2d import assembly
from fem2d.stepper import LinearSolver, Setup

# the fine preset's answers (docs/verification.md), as the pins keep them
FINE = {name: e["fine"] for name, e in json.loads(
    (Path(__file__).parents[1] / "tests" / "data" / "fem2d_reference.json").read_text())["scenes"].items()}
# (equilibrated solver and compiled contractions, Anderson's depth, reuse_rate: None = the preset's)
CODES = {"before": (False, 0, 0.5), "12-17": (True, 0, 0.5), "anderson": (True, Setup.anderson, 0.5),
         "now": (True, Setup.anderson, None)}
LABELS = {"before": "before (COLAMD, raw; einsum)", "12-17": "12-17 (equilibrated, MMD; compiled)",
          "anderson": "12-17 + Anderson", "now": "now (+ the preset's reuse_rate)"}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="sand-404,schooner")
    ap.add_argument("--resolutions", default="coarse")
    ap.add_argument("--codes", default="before,12-17,now")
    a = ap.parse_args(argv)
    codes = a.codes.split(",")
    bad = [c for c in codes if c not in CODES]
    if bad:
        ap.error(f"--codes: {', '.join(bad)} unknown; allowed: {', '.join(CODES)}")
    print("| scene | preset | code | wall [s] | ratio | steps | Newton | factorisations | R+ [m] | R+ vs fine "
          "| R_final vs fine | breakdown vs fine | volume drift | energy budget |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for scene in a.scenes.split(","):
        for res in a.resolutions.split(","):
            first = None
            for code in codes:
                eq, depth, rate = CODES[code]
                LinearSolver.equilibrate = assembly.COMPILED = eq
                try:
                    r = fem2d.solve(scene, res, progress=False, anderson=depth, reuse_rate=rate)
                finally:
                    LinearSolver.equilibrate = assembly.COMPILED = True
                first = first or r.wall_time
                f = FINE[scene]
                err = {k: getattr(r, k) / f[k] - 1.0 for k in f}
                print(f"| {scene} | {res} | {LABELS[code]} | {r.wall_time:.1f} | {r.wall_time / first:.2f} | "
                      f"{r.steps} | {sum(r.history['newton'])} | {sum(r.history['factorisations'])} | "
                      f"{r.crater_radius:.5g} | {err['crater_radius']:+.2%} | {err['crater_radius_final']:+.2%} | "
                      f"{err['breakdown_time']:+.2%} | {r.volume_drift:.1e} | {r.energy_error:.1e} |", flush=True)


if __name__ == "__main__":
    main()
