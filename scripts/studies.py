"""The shipped studies (compare/studies/*.toml): run them with `compare sweep`, draw their
figures into docs/figures/ and print the tables of docs/studies.md.

    python scripts/studies.py            # the radial studies (seconds)
    python scripts/studies.py --fem      # and the validity map (fem2d at coarse, minutes)

Runs go to runs/sweeps/<study>/ and are resumed there (a finished study is not run again).
"""
import argparse
import csv
import math
from pathlib import Path

import numpy as np

import radial
from compare.match import FT, GLASSTONE, KT
from compare.sweep import run_sweep, spec_path

FIG = Path("docs/figures")
RUNS = Path("runs/sweeps")


def rows_of(name, **kw):
    run_sweep(spec_path(name), RUNS / name, echo=lambda *a: None, **kw)
    with open(RUNS / name / "results.csv", newline="") as f:
        return list(csv.DictReader(f))


def plt_():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def finish(plt, fig, ax, title, name):
    """Title, layout, save as docs/figures/<name>.png, close."""
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(FIG / f"{name}.png", dpi=120)
    plt.close(fig)


def sensitivity(name, keys_labels):
    rows = rows_of(name)
    base = float(rows[0]["radial_crater_radius"])
    spec = __import__("compare.sweep", fromlist=["load_spec"]).load_spec(spec_path(name))
    bars = []
    for label, key in keys_labels:
        vals = [(float(r[key]), float(r["radial_crater_radius"])) for r in rows[1:]
                if float(r[key]) != spec.base[key] and all(float(r[k]) == spec.base[k] for k in spec.keys if k != key)]
        vals.sort()
        lo, hi = vals[0], vals[-1]
        bars.append((label, key, lo, hi, spec.base[key]))
    bars.sort(key=lambda b: -abs(b[3][1] - b[2][1]))
    print(f"\n{name}: R+ = {base:.5g} m at the scene's values (radial, 200 cells)\n")
    print("| key | scene | low | R+ change | high | R+ change |")
    print("|---|---|---|---|---|---|")
    for label, key, lo, hi, b in bars:
        print(f"| {label} (`{key}`) | {b:g} | {lo[0]:g} | {100 * (lo[1] / base - 1):+.1f}% | {hi[0]:g} | "
              f"{100 * (hi[1] / base - 1):+.1f}% |")
    plt = plt_()
    fig, ax = plt.subplots(figsize=(7, 0.5 * len(bars) + 1.2))
    for i, (label, key, lo, hi, b) in enumerate(bars[::-1]):
        for (x, R), col in ((lo, "#1f77b4"), (hi, "#d62728")):
            ax.barh(i, 100 * (R / base - 1), color=col, alpha=0.8)
        ax.text(0, i + 0.3, f" {label}: {lo[0]:g} / {hi[0]:g}", fontsize=7, va="bottom")
    ax.set_yticks(range(len(bars)))
    ax.set_yticklabels([b[0] for b in bars[::-1]])
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("change of R+ [%] (blue: low value, red: high value)")
    finish(plt, fig, ax, spec.raw.get("title", name), f"study-{name}")


def crater_curves():
    plt = plt_()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    print("\nCrater curves (radial, 200 cells), scaled by W^(1/3.4), W in kt: scaled depth [m] -> "
          "scaled final radius [m]\n")
    print("| medium | scaled depth of the largest crater | its scaled radius | scaled depth of the last ejection "
          "| observed shot: scaled depth, radius (model at that depth) | model / Glasstone at scaled depth 20, 30, 40 m |")
    print("|---|---|---|---|---|---|")
    for name, scene, curve, col in (("crater-curve-schooner", "schooner", "dry hard rock", "#8c564b"),
                                    ("crater-curve-sedan", "sedan", "dry soil", "#2ca02c")):
        rows = rows_of(name)
        s = radial.load_scene(scene)
        W = s["charge.energy"] / KT
        f = W ** (1 / 3.4)
        d = np.array([float(r["charge.depth"]) for r in rows]) / f
        R = np.array([float(r["radial_crater_radius_final"]) for r in rows]) / f
        ej = np.array([r["radial_outcome"] == "ejection" for r in rows])
        ax.plot(d, R, "o-", ms=3, color=col, label=f"radial, {scene}'s medium ({W:.0f} kt)")
        xs, ys = GLASSTONE[curve]
        ax.plot(np.array(xs) * FT, np.array(ys) * FT, "--", color=col, label=f"Glasstone & Dolan, {curve} (1 kt)")
        obs_d, obs_R = s["charge.depth"] / f, s["observed.crater_radius"] / f
        ax.plot([obs_d], [obs_R], "*", ms=12, color=col, mec="k", label=f"{scene} observed")
        k = int(np.argmax(R))
        last = d[ej][-1] if ej.any() else float("nan")
        at = float(np.interp(obs_d, d, R))
        cmp_ = ", ".join(f"{np.interp(x, d, R):.1f} / {np.interp(x / FT, xs, ys) * FT:.1f}" for x in (20, 30, 40))
        print(f"| {scene} ({curve}) | {d[k]:.1f} | {R[k]:.1f} | {last:.1f} | {obs_d:.1f}, {obs_R:.1f} ({at:.1f}) "
              f"| {cmp_} |")
    ax.set_xlabel("depth of burial / W^(1/3.4) [m / kt^(1/3.4)]")
    ax.set_ylabel("final crater radius / W^(1/3.4) [m / kt^(1/3.4)]")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=7)
    finish(plt, fig, ax, "Crater radius against depth of burial", "study-crater-curves")


def table1():
    rows = rows_of("table1")
    print("\nTable 1 (radial, 200 cells)\n")
    print("| row | p1 [Pa] | H [m] | R+/H measured | R+/H paper's model | R+/H this model | against measured |")
    print("|---|---|---|---|---|---|---|")
    got = []
    for r, meas, calc in zip(rows, (1.85, 1.48), (1.93, 1.54)):
        H = float(r["charge.depth"])
        x = float(r["radial_crater_radius"]) / H
        got.append((meas, calc, x))
        print(f"| {int(r['variant']) + 1} | {float(r['charge.cavity_pressure']):.6g} | {H:g} | {meas} | {calc} | "
              f"{x:.3f} | {100 * (x / meas - 1):+.1f}% |")
    plt = plt_()
    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    w = 0.25
    for j, (lab, col) in enumerate((("measured", "#7f7f7f"), ("the paper's model", "#9467bd"),
                                    ("this radial model", "#1f77b4"))):
        ax.bar([i + (j - 1) * w for i in range(len(got))], [g[j] for g in got], w, color=col, label=lab)
    ax.set_xticks(range(len(got)))
    ax.set_xticklabels(["row 1: p1 = 404 mm Hg", "row 2: p1 = 230 mm Hg"])
    ax.set_ylabel("R+ / H")
    ax.legend(fontsize=8)
    finish(plt, fig, ax, "Table 1 of Guzhov & Korotkov (1975), sand in a vacuum chamber", "study-table1")


def validity_map():
    rows = rows_of("validity-map", workers=2)
    a = radial.load_scene("sand-404")["charge.cavity_radius"]
    depths = sorted({float(r["charge.depth"]) for r in rows})
    ks = sorted({float(r["medium.friction"]) for r in rows})
    M = np.full((len(ks), len(depths)), np.nan)
    print("\nValidity map: R+ radial / R+ fem2d - 1 (fem2d coarse; outcome words where not both ejection)\n")
    print("| k \\ H/r1 | " + " | ".join(f"{d / a:.2f}" for d in depths) + " |")
    print("|---|" + "---|" * len(depths))
    for i, k in enumerate(ks):
        cells = []
        for j, d in enumerate(depths):
            r = next(r for r in rows if float(r["charge.depth"]) == d and float(r["medium.friction"]) == k)
            if r["radial_outcome"] == r["fem2d_outcome"] == "ejection":
                M[i, j] = float(r["radial_crater_radius"]) / float(r["fem2d_crater_radius"]) - 1
                cells.append(f"{100 * M[i, j]:+.0f}% ({float(r['radial_crater_radius']):.3g} / "
                             f"{float(r['fem2d_crater_radius']):.3g} m)")
            else:
                cells.append(f"{r['radial_outcome']} / {r['fem2d_outcome']}")
        print(f"| {k:g} | " + " | ".join(cells) + " |")
    plt = plt_()
    fig, ax = plt.subplots(figsize=(5.5, 4))
    im = ax.imshow(100 * M, origin="lower", cmap="viridis", aspect="auto",
                   extent=(0.5, len(depths) + 0.5, 0.5, len(ks) + 0.5))
    for i in range(len(ks)):
        for j in range(len(depths)):
            if math.isfinite(M[i, j]):
                ax.text(j + 1, i + 1, f"{100 * M[i, j]:+.0f}%", ha="center", va="center", color="w", fontsize=9)
    ax.set_xticks(range(1, len(depths) + 1))
    ax.set_xticklabels([f"{d / a:.2f}" for d in depths])
    ax.set_yticks(range(1, len(ks) + 1))
    ax.set_yticklabels([f"{k:g}" for k in ks])
    ax.set_xlabel("depth of burial H / r1")
    ax.set_ylabel("friction coefficient k")
    fig.colorbar(im, label="R+ radial / R+ fem2d - 1 [%]")
    finish(plt, fig, ax, "Validity map around sand-404 (fem2d coarse)", "study-validity-map")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fem", action="store_true", help="also the validity map (fem2d)")
    a = ap.parse_args()
    FIG.mkdir(parents=True, exist_ok=True)
    sensitivity("sensitivity-sand-404", [("theta0", "model.theta_max_deg"), ("mu", "medium.shear_modulus"),
                                         ("c", "medium.cohesion"), ("k", "medium.friction"),
                                         ("gamma", "charge.gamma"), ("p1", "charge.cavity_pressure")])
    sensitivity("sensitivity-schooner", [("theta0", "model.theta_max_deg"), ("mu", "medium.shear_modulus"),
                                         ("c", "medium.cohesion"), ("k", "medium.friction"),
                                         ("alpha", "charge.kinetic_fraction"), ("beta", "charge.gas_fraction"),
                                         ("gamma", "charge.gamma")])
    crater_curves()
    table1()
    if a.fem:
        validity_map()


if __name__ == "__main__":
    main()
