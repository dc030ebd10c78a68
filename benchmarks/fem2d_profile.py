"""Where fem2d's time goes: one run under cProfile, the inclusive time of its parts.

    python benchmarks/fem2d_profile.py [--scene schooner] [--resolution coarse] [--max-steps N]

Parts (inclusive: a part's time contains the calls it makes): the factorisations
(LinearSolver.factor, of which SuperLU's gstrf and the equilibration's sweeps), the solves, the
tangent's assembly (Simulation._tangent), the residual evaluations (Simulation._evaluate; a
first evaluation of a step that asks for the tangent contains that tangent's assembly too), of
them the return map, the acceptance of the steps (moving the mesh, the energies), remeshing."""
import argparse
import cProfile
import pstats

import fem2d

PARTS = (("factorisations", "stepper.py", "factor"), ("  SuperLU gstrf", "~", "<built-in method scipy.sparse.linalg._dsolve._superlu.gstrf>"),
         ("  equilibration sweeps", "stepper.py", "_ruiz"), ("solves", "stepper.py", "solve"),
         ("tangent assembly", "stepper.py", "_tangent"), ("residual evaluations", "stepper.py", "_evaluate"),
         ("  return map", "material.py", "return_map"), ("step acceptance", "stepper.py", "_accept"),
         ("remeshing", "dome.py", "_remesh"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="schooner")
    ap.add_argument("--resolution", default="coarse")
    ap.add_argument("--max-steps", type=int, default=20000)
    a = ap.parse_args(argv)
    prof = cProfile.Profile()
    prof.enable()
    r = fem2d.solve(a.scene, a.resolution, progress=False, max_steps=a.max_steps)
    prof.disable()
    stats = pstats.Stats(prof).stats
    total = r.wall_time
    h = r.history
    print(f"{a.scene} {a.resolution}: {r.steps} steps, {sum(h['newton'])} Newton iterations, "
          f"{sum(h['factorisations'])} factorisations, {r.wall_time:.1f} s (under the profiler)")
    print("| part | calls | time [s] | share |\n|---|---|---|---|")
    for label, file, name in PARTS:
        hits = [(v[1], v[3]) for (f, _, fn), v in stats.items() if fn == name and (file == "~" or f.endswith(file))]
        if hits:
            calls, cum = sum(c for c, _ in hits), sum(t for _, t in hits)
            print(f"| {label} | {calls} | {cum:.1f} | {cum / total:.0%} |")


if __name__ == "__main__":
    main()
