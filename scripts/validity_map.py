"""The validity map of issue 15: R+ of both radial variants against fem2d over depth of burial x
friction for two media (sand-404 and Schooner), 4 x 4 each.

    python scripts/validity_map.py [--resolution coarse] [--workers 1] [--out docs/data/validity-map.json]

fem2d's answers are kept in the output file as they finish (a rerun computes only what is
missing); the radial variants are recomputed each time (milliseconds). Prints the table of
docs/validation.md, "Validity map", and the per-variant largest and mean |R+ / R+_fem2d - 1|
and dome profile difference at the apex rise H/3 (over H).
"""
import argparse
import json
import multiprocessing as mp
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _study import StudyInputError, check_writable, pool_worker_signals, read_results, run, variant_results, write_results  # noqa: E402

MAP = {
    "sand-404": {"charge.depth": [0.06, 0.078, 0.1, 0.12], "medium.friction": [0.3, 0.5, 0.78, 1.0]},
    "schooner": {"charge.depth": [81.0, 108.0, 135.0, 160.0], "medium.friction": [0.3, 0.45, 0.6, 0.8]},
}
RISE = 1 / 3


def variants():
    for base, axes in MAP.items():
        for H in axes["charge.depth"]:
            for k in axes["medium.friction"]:
                yield base, H, k


def key(base, H, k):
    return f"{base}|{H:g}|{k:g}"


def scene_of(base, H, k):
    import radial
    return radial.load_scene(base).replace(**{"charge.depth": H, "medium.friction": k})


def profile_at(res, H):
    for p in res.profiles:
        if abs(p.rise - RISE * H) < 1e-6 * H + 1e-9 or p.label == "H/3":
            return p
    return None


def fem_one(args):
    base, H, k, resolution = args
    import time
    import fem2d
    t = time.perf_counter()
    try:
        r = fem2d.solve(scene_of(base, H, k), resolution, profile_rises=(RISE,), progress=False)   # the script prints a line a variant
    except Exception as e:           # a failed variant is recorded, not hidden
        return key(base, H, k), {"outcome": f"error: {e}"}
    p = profile_at(r, H)
    return key(base, H, k), {"outcome": r.outcome, "crater_radius": r.crater_radius,
                             "breakdown_time": r.breakdown_time, "wall_time": time.perf_counter() - t,
                             "profile": None if p is None else [list(map(float, p.x)), list(map(float, p.z))]}


def profile_diff(pa, pb, H):
    """max |z_a - z_b| / H over the common range of x (pb given as [x, z] lists)."""
    xa, za = np.asarray(pa.x), np.asarray(pa.z)
    xb, zb = np.asarray(pb[0]), np.asarray(pb[1])
    oa, ob = np.argsort(xa), np.argsort(xb)
    xa, za, xb, zb = xa[oa], za[oa], xb[ob], zb[ob]
    hi = min(xa[-1], xb[-1], 2.0 * H)
    x = np.linspace(0.0, hi, 200)
    return float(np.max(np.abs(np.interp(x, xa, za) - np.interp(x, xb, zb))) / H)


def load_out(path, resolution):
    """The map kept so far in --out (a new one when there is no such file yet): this script's JSON
    ({"resolution": ..., "fem2d": {"scene|H|k": {"outcome": ...}}, ...}) at the same resolution;
    anything else there is refused, never overwritten (_study.read_results)."""
    d = read_results(path, lambda d: isinstance(d, dict) and variant_results(d.get("fem2d")))
    if d is None:
        return {"resolution": resolution, "fem2d": {}}
    if d.get("resolution") != resolution:
        raise StudyInputError(f"--out {path}: it holds a map at resolution {d.get('resolution')!r}; give "
                              f"--resolution {d.get('resolution')} or a new path")
    return d


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--resolution", default="coarse")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", default="docs/data/validity-map.json")
    a = ap.parse_args()
    from fem2d.presets import PRESETS
    if a.resolution not in PRESETS:
        raise StudyInputError(f"--resolution = {a.resolution!r}: allowed are {', '.join(PRESETS)}")
    if a.workers < 1:
        raise StudyInputError(f"--workers = {a.workers}: give at least 1")
    data = load_out(a.out, a.resolution)
    check_writable(a.out)
    todo = [(b, H, k, a.resolution) for b, H, k in variants() if key(b, H, k) not in data["fem2d"]]
    if todo:
        with mp.get_context("fork").Pool(a.workers, initializer=pool_worker_signals) as pool:
            for kk, v in pool.imap_unordered(fem_one, todo):
                data["fem2d"][kk] = v
                write_results(a.out, json.dumps(data, indent=1))
                print(f"fem2d {kk}: {v.get('outcome')} R+ {v.get('crater_radius', float('nan')):.4g} "
                      f"({v.get('wall_time', 0):.0f} s)", file=sys.stderr, flush=True)
    import radial
    rows = []
    for b, H, k in variants():
        f = data["fem2d"][key(b, H, k)]
        row = {"scene": b, "H": H, "k": k, "fem2d": f.get("crater_radius"), "fem2d_outcome": f.get("outcome")}
        for v in ("paper", "consistent"):
            r = radial.solve(scene_of(b, H, k).replace(**{"model.variant": v}), 200, profiles=True,
                             profile_rises=(RISE,))
            row[v] = r.crater_radius
            row[v + "_outcome"] = r.outcome
            p = profile_at(r, H)
            row[v + "_profile"] = (profile_diff(p, f["profile"], H)
                                   if p is not None and f.get("profile") else float("nan"))
        rows.append(row)
    data["rows"] = rows
    write_results(a.out, json.dumps(data, indent=1))
    print("| scene | H | k | fem2d R+ | paper R+ (rel) | consistent R+ (rel) | profile diff / H paper, consistent |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        fr = r["fem2d"] or float("nan")
        print(f"| {r['scene']} | {r['H']:g} | {r['k']:g} | {fr:.4g} ({r['fem2d_outcome']}) | "
              f"{r['paper']:.4g} ({r['paper'] / fr - 1:+.1%}) | {r['consistent']:.4g} ({r['consistent'] / fr - 1:+.1%}) | "
              f"{r['paper_profile']:.3f}, {r['consistent_profile']:.3f} |")
    print("\nPer variant, over the variants where fem2d ejects (n): how many the variant ejects too, the")
    print("largest and mean |R+ / R+_fem2d - 1| over those both eject, the dome profile difference at H/3;")
    print("and over the variants where fem2d ends otherwise (camouflet, failed): how many the variant ejects.")
    for v in ("paper", "consistent"):
        for b in list(MAP) + [None]:
            sel = [r for r in rows if (b is None or r["scene"] == b)]
            ej = [r for r in sel if r["fem2d_outcome"] == "ejection"]
            both = [r for r in ej if r[v + "_outcome"] == "ejection"]
            e = np.array([abs(r[v] / r["fem2d"] - 1) for r in both])
            pd = np.array([r[v + "_profile"] for r in both])
            other = [r for r in sel if r["fem2d_outcome"] != "ejection"]
            print(f"{v:10s} {b or 'all':9s} fem2d ejects {len(ej)}: the variant too in {len(both)}; "
                  f"max {e.max():.1%}, mean {e.mean():.1%}; profile diff/H max {np.nanmax(pd):.3f}, mean "
                  f"{np.nanmean(pd):.3f} | fem2d does not eject {len(other)}: the variant ejects in "
                  f"{sum(r[v + '_outcome'] == 'ejection' for r in other)}")


if __name__ == "__main__":
    run(main)
