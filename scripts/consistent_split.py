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
docs/data/consistent-split-medium.json; `--preset mid`: a mesh between coarse and medium, 34 / 11
lines); the full reference stays the map's (coarse, which moves
by 0.01% for sand-404 and 0.17% for Schooner from coarse to medium, docs/validation.md).

`--cone corner` holds the material beyond the corner angle theta_s = arccos(1 / FAR) (82.8 deg:
the rays beyond it end on fem2d's fixed far circle at FAR H, not on the ground) or beyond the
scene's theta0 if that is smaller, in fem2d and in the consistent variant alike. With the
velocity held along the rays and the medium incompressible, a ray that ends on a fixed boundary
cannot move at all in the continuum limit (v_r = Q / r^2 along the whole ray), and a finite mesh
reaches that limit slowly (docs/validation.md, "The rays that end on the far circle"); with the
cone inside theta_s every moving ray ends on the ground. The variant's own part is then measured
at the same theta0 on both sides, and the variant's part from its own cone (theta0 of the scene
against theta_s) is given apart. Kept in docs/data/consistent-split-corner[-PRESET].json.

`--mesh rays` runs the constrained continuum on meshes whose lines are the straight rays from
the charge centre (fem2d.solve's mesh="rays"), at the start and at every remesh, instead of
fem2d's conformal lines, which cross the rays by up to 62-72 deg (docs/validation.md, "The mesh
lines across the rays"). Kept in docs/data/consistent-split[-corner][-PRESET]-rays.json; each
result records its mesh, and a file of the other mesh is refused.
"""
import argparse
import json
import multiprocessing as mp
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _study import ROOT, StudyInputError, check_writable, pool_worker_signals, read_results, run, variant_results, write_results  # noqa: E402
from validity_map import key, scene_of, variants  # noqa: E402

CASES = list(variants())


def corner_deg():
    """theta_s of fem2d's scene meshes: the angle about the charge centre at which the ground meets
    the far circle of radius FAR H, arccos(1 / FAR), as fem2d.mesh.RayMeshSpec.theta_s with Rf = FAR H."""
    import math
    from fem2d.dome import FAR
    return math.degrees(math.acos(1.0 / FAR))


def cone_of(scene, how):
    """fem2d's cone (degrees, or "scene") and the consistent variant's theta0 for `how`."""
    th0 = float(scene.values["model.theta_max_deg"])
    if how == "scene":
        return "scene", th0
    c = min(th0, corner_deg())
    return c, c


# a mesh between fem2d's coarse and medium presets (34 / 11 lines, the layers' growth 1.44^0.71):
# the intermediate mesh of docs/validation.md ("The mesh lines across the rays")
MID = dict(n_up=34, n_down=11, growth=1.44 ** 0.5 ** 0.5, reuse_rate=0.5)


def fem_one(job):
    import fem2d
    (base, H, k), preset, how, mesh, max_steps = job
    preset = MID if preset == "mid" else preset
    t = time.perf_counter()
    try:
        sc = scene_of(base, H, k)
        r = fem2d.solve(sc, preset, kinematics="radial", cone=cone_of(sc, how)[0], progress=False, mesh=mesh,
                        **({} if max_steps is None else {"max_steps": max_steps}))
    except Exception as e:
        return key(base, H, k), {"outcome": f"error: {e}", "mesh": mesh}
    return key(base, H, k), {"outcome": r.outcome, "crater_radius": r.crater_radius,
                             "breakdown_time": r.breakdown_time, "wall_time": time.perf_counter() - t,
                             "notes": list(r.notes), "mesh": mesh}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--preset", default="coarse",
                    help="fem2d's mesh preset for the constrained continuum (default %(default)s), or mid: "
                         "34 / 11 lines, between coarse and medium")
    ap.add_argument("--cone", default="scene",
                    help="scene: the scene's theta0 (as before); corner: min(theta0, arccos(1 / FAR)), "
                         "in fem2d and the consistent variant alike")
    ap.add_argument("--mesh", default="conformal",
                    help="fem2d's mesh lines for the constrained continuum: conformal (fem2d's default) or "
                         "rays (straight rays from the charge centre)")
    ap.add_argument("--out", default=None,
                    help="kept results (default docs/data/consistent-split[-corner][-PRESET][-rays].json)")
    ap.add_argument("--against", default=None,
                    help="another results file of this script (e.g. the coarse mesh's): a column and a "
                         "summary of the constrained continuum's R+ here against there")
    ap.add_argument("--max-steps", type=int, default=None,
                    help="fem2d's step limit for each constrained run (default fem2d's); a run that reaches it "
                         "ends step_limit, without an answer (a run whose step has shrunk does not end otherwise)")
    ap.add_argument("--only-ejecting", action="store_true",
                    help="run only the variants where the full reference ejects (the others have no "
                         "parts to split: the deep Schooner rows, which take longest)")
    a = ap.parse_args(argv)
    from fem2d.presets import MESH_METHODS, PRESETS
    if a.preset not in (*PRESETS, "mid"):
        raise StudyInputError(f"--preset = {a.preset!r}: allowed are {', '.join(PRESETS)}, mid")
    if a.cone not in ("scene", "corner"):
        raise StudyInputError(f"--cone = {a.cone!r}: allowed are scene, corner")
    if a.mesh not in MESH_METHODS:
        raise StudyInputError(f"--mesh = {a.mesh!r}: allowed are {', '.join(MESH_METHODS)}")
    if a.max_steps is not None and a.max_steps < 1:
        raise StudyInputError(f"--max-steps = {a.max_steps}: give at least 1")
    if a.workers < 1:
        raise StudyInputError(f"--workers = {a.workers}: give at least 1")
    if a.out is None:
        a.out = "docs/data/consistent-split" + ("-corner" if a.cone == "corner" else "") \
            + ("" if a.preset == "coarse" else f"-{a.preset}") + ("-rays" if a.mesh == "rays" else "") + ".json"
    done = read_results(a.out, variant_results) or {}
    other_mesh = sorted({v.get("mesh", "conformal") for v in done.values()} - {a.mesh})
    if other_mesh:
        raise StudyInputError(f"--out {a.out}: its results were made on the {other_mesh[0]} mesh, not "
                              f"--mesh {a.mesh}: give another --out")
    other = None
    if a.against is not None:
        other = read_results(a.against, variant_results)
        if other is None:
            raise StudyInputError(f"--against {a.against}: there is no such file")
    check_writable(a.out)
    import radial
    full = json.loads((ROOT / "docs" / "data" / "validity-map.json").read_text())["fem2d"]
    cases = [c for c in CASES if not a.only_ejecting or full.get(key(*c), {}).get("outcome") == "ejection"]
    # the deepest and strongest cases take longest: start them first so that the workers end together
    todo = sorted((c for c in cases if key(*c) not in done), key=lambda c: (c[0] != "schooner", -c[1], -c[2]))
    if todo:
        with mp.get_context("fork").Pool(a.workers, initializer=pool_worker_signals) as pool:
            for kk, v in pool.imap_unordered(fem_one, [(c, a.preset, a.cone, a.mesh, a.max_steps) for c in todo]):
                done[kk] = v
                write_results(a.out, json.dumps(done, indent=1))
                print(kk, v.get("outcome"), v.get("crater_radius"), f"{v.get('wall_time', 0):.0f} s", flush=True)
    corner = a.cone == "corner"
    print("| scene | H | k | fem2d | fem2d, radial kinematics + cone | consistent"
          + (" at fem2d's cone | consistent at the scene's theta0" if corner else "")
          + " | the rays' part | the variant's own part" + (" | the variant's cone part" if corner else "")
          + (f" | held, against {os.path.basename(a.against)}" if other is not None else "") + " |")
    print("|---" * (8 + 2 * corner + (other is not None)) + "|")

    def f(x, outcome):
        return f"{x:.4g} m" if outcome == "ejection" else str(outcome)

    def rel(a, b):
        return a / b - 1 if a and b else None

    def ejected(res):
        return res.crater_radius if res.outcome == "ejection" else None

    rays, own, cone_part, mesh, camouflets = [], [], [], [], []
    pct = (lambda x: f"{x:+.1%}" if x is not None else "-")
    for base, H, k in cases:
        kk = key(base, H, k)
        ref, c = full.get(kk, {}), done[kk]
        sc = scene_of(base, H, k).replace(**{"model.variant": "consistent"})
        th_var = cone_of(sc, a.cone)[1]
        rc = radial.solve(sc.replace(**{"model.theta_max_deg": th_var}), 200)
        r_ref = ref.get("crater_radius") if ref.get("outcome") == "ejection" else None
        r_con = c.get("crater_radius") if c.get("outcome") == "ejection" else None
        r_var = ejected(rc)
        row = [pct(rel(r_con, r_ref)), pct(rel(r_var, r_con))]
        if (x_rays := rel(r_con, r_ref)) is not None:
            rays.append((base, x_rays))
        if (x_own := rel(r_var, r_con)) is not None:
            own.append((base, x_own))
        if r_con and not r_var:
            camouflets.append(kk)
        extra = ""
        if corner:
            rs = radial.solve(sc, 200)        # the variant at the scene's own theta0
            cp = rel(ejected(rs), r_var)
            if cp is not None:
                cone_part.append((base, cp))
            extra = f" | {f(rs.crater_radius, rs.outcome)}"
            row.append(pct(cp))
        if other is not None:
            o = other.get(kk, {})
            mv = rel(r_con, o.get("crater_radius") if o.get("outcome") == "ejection" else None)
            if mv is not None:
                mesh.append((base, mv))
            row.append(pct(mv))
        print(f"| {base} | {H:g} | {k:g} | {f(ref.get('crater_radius', float('nan')), ref.get('outcome'))} | "
              f"{f(c.get('crater_radius', float('nan')), c.get('outcome'))} | {f(rc.crater_radius, rc.outcome)}{extra} | "
              + " | ".join(row) + " |")
    import numpy as np
    parts = [("the rays (constrained / full fem2d - 1)", rays), ("the variant's own (consistent / constrained - 1)", own)]
    if corner:
        parts.append(("the variant's cone (consistent at the scene's theta0 / at fem2d's cone - 1)", cone_part))
    if other is not None:
        parts.append((f"the constrained continuum here / in {os.path.basename(a.against)} - 1", mesh))
    for label, xs in parts:
        for base in ("sand-404", "schooner", None):
            v = np.array([x for b_, x in xs if base in (None, b_)])
            if v.size:
                print(f"{label}, {base or 'all'}: n {v.size}, mean {v.mean():+.1%}, mean |.| {np.abs(v).mean():.1%}, "
                      f"range {v.min():+.1%} to {v.max():+.1%}")
    print("the constrained continuum ejects, the consistent variant does not:", ", ".join(camouflets) or "none")


if __name__ == "__main__":
    run(main)
