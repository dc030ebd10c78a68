"""The hard cases of docs/limits.md, measured: each case with both models where it makes sense.

    python benchmarks/hard_cases.py                 # the radial model, about a minute
    python benchmarks/hard_cases.py --fem           # and fem2d at coarse (about 10 minutes)

For each case: the outcome word, R+ at 200, 800 and 3200 cells (or the stop time of a
camouflet), the 200-cell error against 3200 cells, the steps at 800 cells; with --fem the
fem2d outcome, R+, breakdown time, volume drift, remeshes and wall time.
"""
import argparse
import math
import time


import radial

SAND = radial.load_scene("sand-404")
A = SAND["charge.cavity_radius"]
H = SAND["charge.depth"]
P1 = SAND["charge.cavity_pressure"]

CASES = {
    "sand-404 as shipped": {},
    "theta0 85 deg": {"model.theta_max_deg": 85.0},
    "theta0 89 deg": {"model.theta_max_deg": 89.0},
    "theta0 89.9 deg": {"model.theta_max_deg": 89.9},
    "theta0 89.99 deg": {"model.theta_max_deg": 89.99},
    "thin dome, H = 1.1 r1": {"charge.depth": 1.1 * A},
    "deep, 3 H": {"charge.depth": 3 * H},
    "deep, 10 H": {"charge.depth": 10 * H},
    "strong: c = 1e3 p1, mu = 1e10": {"medium.cohesion": 1e3 * P1, "medium.shear_modulus": 1e10},
    "mu = 1e3 Pa": {"medium.shear_modulus": 1e3},
    "mu = 1e5 Pa": {"medium.shear_modulus": 1e5},
    "mu = 1e7 Pa": {"medium.shear_modulus": 1e7},
    "mu = 1e9 Pa": {"medium.shear_modulus": 1e9},
    "mu = 1e10 Pa": {"medium.shear_modulus": 1e10},
    "mu = 1e11 Pa": {"medium.shear_modulus": 1e11},
    "frictionless, k = c = 0": {"medium.friction": 0.0},
    "k = 1.5": {"medium.friction": 1.5},
    "vacuum, p2 = 0": {"ambient.pressure": 0.0},
    "gamma 1.05": {"charge.gamma": 1.05},
    "gamma 5/3": {"charge.gamma": 5 / 3},
    "p1/p2 = 10": {"ambient.pressure": P1 / 10},
    "p1/p2 = 1e6": {"ambient.pressure": P1 / 1e6},
}
RES = (10, 20, 50, 100, 200, 400, 1000)
FEM_CASES = ("sand-404 as shipped", "thin dome, H = 1.1 r1", "deep, 3 H", "strong: c = 1e3 p1, mu = 1e10",
             "frictionless, k = c = 0", "k = 1.5", "vacuum, p2 = 0")


def radial_row(name, changes):
    s = SAND.replace(**changes)
    rs = [radial.solve(s, n) for n in (200, 800, 3200)]
    word = rs[0].outcome
    if word == "ejection":
        v = [r.crater_radius for r in rs]
        what = "R+ [m]"
    else:
        v = [r.breakdown_time for r in rs]
        what = "stop [s]"
    err = v[0] / v[2] - 1.0 if v[2] else 0.0
    words = {r.outcome for r in rs}
    return (f"| {name} | {'/'.join(sorted(words))} | {what} {v[0]:.5g} / {v[1]:.5g} / {v[2]:.5g} | "
            f"{100 * err:+.2f}% | {rs[1].steps} | {rs[1].apex_rise / s['charge.depth']:.3g} |")


def fem_row(name, changes):
    import fem2d
    s = SAND.replace(**changes)
    t = time.perf_counter()
    try:
        f = fem2d.solve(s, resolution="coarse", progress=False)
    except Exception as e:                      # a hard case must never get here; say so if it does
        return f"| {name} | EXCEPTION {type(e).__name__}: {e} | | | | | |"
    wall = time.perf_counter() - t
    r = radial.solve(s, 200)
    return (f"| {name} | {f.outcome} ({r.outcome}) | {f.crater_radius:.4g} ({r.crater_radius:.4g}) | "
            f"{f.breakdown_time:.4g} ({r.breakdown_time:.4g}) | {f.volume_drift:.1e} | {f.remeshes} | "
            f"{f.min_angle_deg:.3g} | {wall:.0f} s |" + (f" {'; '.join(f.notes)}" if f.notes else ""))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fem", action="store_true", help="also run fem2d (coarse) on the cases it can take")
    ap.add_argument("--only-fem", action="store_true", help="fem2d only")
    a = ap.parse_args()
    if not a.only_fem:
        print("## The radial model (sand-404 changed as said; 200 / 800 / 3200 cells)\n")
        print("| case | outcome | observable at 200 / 800 / 3200 cells | 200 vs 3200 | steps (800) | rise/H |")
        print("|---|---|---|---|---|---|")
        for name, ch in CASES.items():
            print(radial_row(name, ch), flush=True)
        # the CFL limit where it binds: steps per unit time against sqrt(mu)
        rate = {}
        for mu in (1e9, 1e10, 1e11):
            r = radial.solve(SAND.replace(**{"medium.shear_modulus": mu}), 800)
            rate[mu] = (r.steps / r.breakdown_time, r.breakdown_time, r.apex_rise)
        print(f"\nsteps per second of model time, mu 1e11 against 1e9: {rate[1e11][0] / rate[1e9][0]:.3f} "
              f"(sqrt ratio 10); camouflet stop time 1e10 / 1e11: {rate[1e10][1] / rate[1e11][1]:.3f} "
              f"(sqrt(10) = {math.sqrt(10):.3f}); rise 1e10 / 1e11: {rate[1e10][2] / rate[1e11][2]:.3f} (10)")
        print("\n## R+ against 5000 cells\n\n| scene | " + " | ".join(f"{n} cells" for n in RES) + " |")
        print("|---|" + "---|" * len(RES))
        for name in ("sand-404", "schooner"):
            ref = radial.solve(name, 5000).crater_radius
            print(f"| {name} | " + " | ".join(f"{100 * (radial.solve(name, n).crater_radius / ref - 1):+.3f}%"
                                             for n in RES) + " |")
    if a.fem or a.only_fem:
        print("\n## fem2d at coarse (the radial model at 200 cells in brackets)\n")
        print("| case | outcome | R+ [m] | breakdown or stop [s] | volume drift | remeshes | worst angle [deg] "
              "| wall | notes |")
        print("|---|---|---|---|---|---|---|---|---|")
        for name in FEM_CASES:
            print(fem_row(name, CASES[name]), flush=True)


if __name__ == "__main__":
    main()
