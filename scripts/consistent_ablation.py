"""Where the consistent variant's step goes: the kernel timed as it is and with one piece of
its point loop taken out at a time (each in a copy of the package in a temporary folder, its
own numba cache; the answers of the cut copies are wrong, only their time is read). Sand-404,
200 cells, the first 250 steps, best of 3 x 10 solves; also the step counts of the whole solve
with and without friction (docs/limits.md, "The consistent radial variant").

    python scripts/consistent_ablation.py
    python scripts/consistent_ablation.py --modes    # R+ with one mode or term cut (docs/validation.md)

With --modes, the same cut copies give R+ where the variant ends as a camouflet or far from the
continuum held to its own rays (docs/validation.md, "Over the validity map"): which of its
stresses stops the dome.
"""
import argparse
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _study import patched_package, run  # noqa: E402

CUTS = {
    "as it is": None,
    "no normal return (C7) (sigma_n = its trial)": (
        "s, y = normal_return(st, t2, c + k * p, k * (a_loc + 0.5 * SQRT6 * wq))", "s, y = st, c + k * p"),
    "no point pressure (C6)": (
        "p = point_pressure(p1, rho, qd, Qi, inv_K, r1, inv_r1, rr, inv_r, rgc, nl, acc)", "p = p1 + acc"),
    "no shear return (C7)": ("b = yield_scale(math.sqrt(s2), tt, Y)", "b = 1.0"),
    "no cube root of the points": ("rr = _cbrt_newton(r3n, cs.rq[i, q])", "rr = cs.rq[i, q]"),
}
MODES = {
    "as it is": None,
    "no shear mode (tau = 0)": ("            s = b * tt\n", "            s = 0.0 * tt\n"),
    "no normal mode (sigma_n = 0)": ("s, y = normal_return(st, t2, c + k * p, k * (a_loc + 0.5 * SQRT6 * wq))",
                                     "s, y = 0.0, max(c + k * p, 0.0)"),
    "no own share of the pressure in the return": ("k * (a_loc + 0.5 * SQRT6 * wq))", "0.0)"),
    "the pressure without the normal deviator": ("rr, inv_r, rgc, nl, acc)", "rr, inv_r, rgc, 0.0, 0.0)"),
}
CASES = (("sand-404", 0.1, 1.0), ("sand-404", 0.078, 1.0), ("sand-404", 0.078, 0.5), ("schooner", 135.0, 0.45),
         ("schooner", 108.0, 0.6))
RADII = """
import radial
for base, H, k in %r:
    sc = radial.load_scene(base).replace(**{"charge.depth": H, "medium.friction": k, "model.variant": "consistent"})
    r = radial.solve(sc, 200)
    print(f"{r.crater_radius:.4g} m" if r.outcome == "ejection" else f"{r.outcome} at {r.breakdown_time:.3g} s")
""" % (CASES,)
TIMER = """
import time, radial
sc = radial.load_scene("sand-404").replace(**{"model.variant": "consistent"})
radial.solve(sc, 200, max_steps=250)
best = 1e9
for _ in range(3):
    t0 = time.perf_counter()
    for _ in range(10):
        r = radial.solve(sc, 200, max_steps=250)
    best = min(best, (time.perf_counter() - t0) / 10 / r.steps)
print(best)
"""


def timed(cut, code=None):
    with patched_package([cut] if cut else ()) as (tmp, env):
        out = subprocess.run([sys.executable, "-c", code or TIMER], cwd=tmp, env=env, capture_output=True, text=True,
                             check=True)
        return out.stdout.strip().splitlines() if code else float(out.stdout.split()[-1])


def modes():
    print("| the variant | " + " | ".join(f"{b} H {h:g}, k {k:g}" for b, h, k in CASES) + " |")
    print("|---" * (len(CASES) + 1) + "|")
    for name, cut in MODES.items():
        print(f"| {name} | " + " | ".join(timed(cut, RADII)) + " |", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", action="store_true", help="which of the variant's stresses stops the dome")
    if ap.parse_args(argv).modes:
        return modes()
    import radial
    base = None
    print("| the point loop | us a step | share of the step |\n|---|---|---|")
    for name, cut in CUTS.items():
        t = timed(cut)
        base = t if base is None else base
        print(f"| {name} | {t * 1e6:.1f} | {'' if cut is None else f'{1 - t / base:.0%} saved'} |", flush=True)
    sc = radial.load_scene("sand-404").replace(**{"model.variant": "consistent"})
    free = sc.replace(**{"medium.friction": 0.0, "medium.cohesion": 0.0})
    for label, s in (("with friction", sc), ("frictionless (no stresses, no CFL limit of (C8))", free)):
        radial.solve(s, 200)
        import time
        t0 = time.perf_counter()
        for _ in range(10):
            r = radial.solve(s, 200)
        print(f"whole solve, {label}: {r.steps} steps, {(time.perf_counter() - t0) / 10 * 1e3:.2f} ms")


if __name__ == "__main__":
    run(main)
