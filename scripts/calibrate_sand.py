"""Calibrate the sand's shear modulus mu and the edge of the moving region theta0.

Table 1 of Guzhov & Korotkov (1975) gives neither. Both sand rows share one sand, so one pair
(mu, theta0) must serve both: this script minimises the sum of squared relative misfits of
the radial model's R+/H against the paper's *calculated* values (1.93 and 1.54) at the
production resolution (200 cells), by a grid search refined with Nelder-Mead. It then prints
how R+/H depends on theta0 and on mu around the optimum (docs/calibration.md).

    python scripts/calibrate_sand.py            # about a minute on one core
    python scripts/calibrate_sand.py --variant consistent --theta-range 80 89.9   # issue 15
"""
from __future__ import annotations

import argparse
import math

import numpy as np

import radial

TARGET = {"sand-404": 1.93, "sand-230": 1.54}      # Table 1, "calc." column
MEASURED = {"sand-404": 1.85, "sand-230": 1.48}    # Table 1, "exp." column


def ratios(scenes, mu, theta0, cells):
    out = {}
    for name, s in scenes.items():
        r = radial.solve(s.replace(**{"medium.shear_modulus": mu, "model.theta_max_deg": theta0}), cells)
        out[name] = r.crater_radius / s["charge.depth"]
    return out


def misfit(scenes, x, cells):
    mu, theta0 = 10.0 ** x[0], x[1]
    if not (0.0 < theta0 < 89.95):
        return 1e3
    r = ratios(scenes, mu, theta0, cells)
    return sum((r[n] / TARGET[n] - 1.0) ** 2 for n in TARGET)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    ap.add_argument("--cells", type=int, default=200)
    ap.add_argument("--theta-range", type=float, nargs=2, default=(80.0, 89.5))
    ap.add_argument("--logmu-range", type=float, nargs=2, default=(4.5, 6.0))
    ap.add_argument("--variant", choices=("paper", "consistent"), default="paper")
    ap.add_argument("--theta-step", type=float, default=0.5)
    args = ap.parse_args()
    scenes = {n: radial.load_scene(n).replace(**{"model.variant": args.variant}) for n in TARGET}
    best = (math.inf, None)
    for th in np.arange(args.theta_range[0], args.theta_range[1] + 1e-9, args.theta_step):
        for lm in np.arange(args.logmu_range[0], args.logmu_range[1] + 1e-9, 0.05):
            f = misfit(scenes, (lm, th), args.cells)
            if f < best[0]:
                best = (f, (lm, th))
    from scipy.optimize import minimize
    res = minimize(lambda x: misfit(scenes, x, args.cells), best[1], method="Nelder-Mead",
                   options=dict(xatol=1e-3, fatol=1e-12))
    lm, th = res.x
    mu = 10 ** lm
    # round to the values shipped in the scenes
    mu_s = float(f"{mu:.2g}")
    th_s = round(th * 2) / 2
    print(f"optimum: mu = {mu:.4g} Pa, theta0 = {th:.3f} deg, misfit {res.fun:.3g}")
    print(f"shipped (rounded): mu = {mu_s:.3g} Pa, theta0 = {th_s:.1f} deg")
    r = ratios(scenes, mu_s, th_s, args.cells)
    print("\n| scene | R+/H paper calc. | R+/H this model | residual | R+/H measured |")
    print("|---|---|---|---|---|")
    for n in TARGET:
        print(f"| {n} | {TARGET[n]:.2f} | {r[n]:.4f} | {100 * (r[n] / TARGET[n] - 1):+.2f}% | {MEASURED[n]:.2f} |")
    print(f"\nR+/H against theta0 at mu = {mu_s:.3g} Pa ({args.cells} cells):")
    print("| theta0 [deg] | " + " | ".join(TARGET) + " |")
    print("|---|---|---|")
    for t in (60, 70, 75, 80, 85, 87, 88, 89, 89.5, 89.9):
        rr = ratios(scenes, mu_s, t, args.cells)
        print(f"| {t:g} | " + " | ".join(f"{rr[n]:.3f}" for n in TARGET) + " |")
    print(f"\nR+/H against mu at theta0 = {th_s:g} deg:")
    print("| mu [Pa] | " + " | ".join(TARGET) + " |")
    print("|---|---|---|")
    for m in (1e4, 3e4, 1e5, 2.5e5, 1e6, 3e6, 1e7, 1e8):
        rr = ratios(scenes, m, th_s, args.cells)
        print(f"| {m:.3g} | " + " | ".join(f"{rr[n]:.3f}" for n in TARGET) + " |")


if __name__ == "__main__":
    main()
