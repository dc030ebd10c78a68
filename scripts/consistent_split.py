"""The validity map's variants (docs/studies.md: 4 depths x 4 frictions, sand-404 and Schooner),
each with fem2d (coarse) under the consistent variant's own kinematic assumptions, the velocity held along the
rays and the material beyond theta0 held (kinematics="radial", cone="scene", the row "fem2d,
radial kinematics + cone" of docs/validation.md), beside the full reference (from
docs/data/validity-map.json) and both radial variants (200 cells). It splits the consistent
variant's difference from the reference into the rays' part (the constrained continuum against
the full one) and the variant's own part (the variant against the constrained continuum): the
assumption that is left where the variant misses the goal of issue 15.

    python scripts/consistent_split.py [--workers 2] [--preset coarse] [--out docs/data/consistent-split.json]

`--preset medium` runs the constrained continuum on fem2d's medium mesh (kept by default in
docs/data/consistent-split-medium.json); the full reference stays the map's (coarse, which moves
by 0.01% for sand-404 and 0.17% for Schooner from coarse to medium, docs/validation.md).
"""
import argparse
import json
import multiprocessing as mp
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from validity_map import key, scene_of, variants  # noqa: E402

CASES = list(variants())


PRESETS = ("coarse", "medium", "fine")


def fem_one(job):
    import fem2d
    (base, H, k), preset = job
    t = time.perf_counter()
    try:
        r = fem2d.solve(scene_of(base, H, k), preset, kinematics="radial", cone="scene", progress=False)
    except Exception as e:
        return key(base, H, k), {"outcome": f"error: {e}"}
    return key(base, H, k), {"outcome": r.outcome, "crater_radius": r.crater_radius,
                             "breakdown_time": r.breakdown_time, "wall_time": time.perf_counter() - t,
                             "notes": list(r.notes)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--preset", default="coarse",
                    help="fem2d's mesh for the constrained continuum: " + ", ".join(PRESETS))
    ap.add_argument("--out", default=None,
                    help="kept results (default docs/data/consistent-split.json, "
                         "or consistent-split-PRESET.json for another preset)")
    a = ap.parse_args(argv)
    if a.preset not in PRESETS:
        ap.error(f"--preset {a.preset!r}: allowed are {', '.join(PRESETS)}")
    if a.out is None:
        a.out = "docs/data/consistent-split.json" if a.preset == "coarse" else f"docs/data/consistent-split-{a.preset}.json"
    import radial
    done = json.load(open(a.out)) if os.path.exists(a.out) else {}
    # the deepest and strongest cases take longest: start them first so that the workers end together
    todo = sorted((c for c in CASES if key(*c) not in done), key=lambda c: (c[0] != "schooner", -c[1], -c[2]))
    if todo:
        with mp.get_context("fork").Pool(a.workers) as pool:
            for kk, v in pool.imap_unordered(fem_one, [(c, a.preset) for c in todo]):
                done[kk] = v
                with open(a.out + ".part", "w") as f:
                    json.dump(done, f, indent=1)
                os.replace(a.out + ".part", a.out)
                print(kk, v.get("outcome"), v.get("crater_radius"), f"{v.get('wall_time', 0):.0f} s", flush=True)
    full = json.load(open("docs/data/validity-map.json"))["fem2d"]
    print("| scene | H | k | fem2d | fem2d, radial kinematics + cone | consistent | the rays' part | the variant's own part |\n"
          "|---|---|---|---|---|---|---|---|")

    def f(x, outcome):
        return f"{x:.4g} m" if outcome == "ejection" else str(outcome)

    def rel(a, b):
        return a / b - 1 if a and b else None

    rays, own, camouflets = [], [], []
    for base, H, k in CASES:
        kk = key(base, H, k)
        ref, c = full.get(kk, {}), done[kk]
        rc = radial.solve(scene_of(base, H, k).replace(**{"model.variant": "consistent"}), 200)
        r_ref = ref.get("crater_radius") if ref.get("outcome") == "ejection" else None
        r_con = c.get("crater_radius") if c.get("outcome") == "ejection" else None
        r_var = rc.crater_radius if rc.outcome == "ejection" else None
        a, b = rel(r_con, r_ref), rel(r_var, r_con)
        if a is not None:
            rays.append((base, a))
        if b is not None:
            own.append((base, b))
        if r_con and not r_var:
            camouflets.append(kk)
        pct = (lambda x: f"{x:+.1%}" if x is not None else "-")
        print(f"| {base} | {H:g} | {k:g} | {f(ref.get('crater_radius', float('nan')), ref.get('outcome'))} | "
              f"{f(c.get('crater_radius', float('nan')), c.get('outcome'))} | {f(rc.crater_radius, rc.outcome)} | "
              f"{pct(a)} | {pct(b)} |")
    import numpy as np
    for label, xs in (("the rays (constrained / full fem2d - 1)", rays), ("the variant's own (consistent / constrained - 1)", own)):
        for base in ("sand-404", "schooner", None):
            v = np.array([x for b_, x in xs if base in (None, b_)])
            if v.size:
                print(f"{label}, {base or 'all'}: n {v.size}, mean {v.mean():+.1%}, mean |.| {np.abs(v).mean():.1%}, "
                      f"range {v.min():+.1%} to {v.max():+.1%}")
    print("the constrained continuum ejects, the consistent variant does not:", ", ".join(camouflets) or "none")

if __name__ == "__main__":
    main()
