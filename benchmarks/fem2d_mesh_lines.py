"""How far fem2d's mesh lines run from the rays of the charge centre, and what the straight-ray
mesh costs in element quality (docs/fem2d.md, "Mesh"; docs/validation.md, "The mesh lines
across the rays").

    python benchmarks/fem2d_mesh_lines.py [--scenes sand-404,schooner] [--presets coarse,medium,fine]

For each scene, preset and method (fem2d.solve's mesh: "conformal", "rays"), on the undeformed
mesh: the angle between each segment of a mesh line (layer j to j + 1) and the ray from the
charge centre through its midpoint, over the segments above the corner angle arccos(1 / FAR)
(the ones that reach the ground), as the median, the 90th percentile and the largest; and the
smallest element angle with where the cells under 10 deg lie. A second.
"""
import argparse
import math
import sys

import numpy as np


def line_angles(rm, H):
    """Angles [deg] between the line segments of a RayMesh and the rays through their midpoints
    (about (0, -H)), and the midpoints' angles from the upward vertical [deg]."""
    p = rm.mesh.p
    P0, P1 = p[:, rm.index[:, :-1]], p[:, rm.index[:, 1:]]
    d = P1 - P0
    mid = 0.5 * (P0 + P1) - np.array([0.0, -H])[:, None, None]
    cos = (d * mid).sum(axis=0) / (np.hypot(*d) * np.hypot(*mid))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))), np.degrees(np.arctan2(mid[0], mid[1]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="sand-404,schooner")
    ap.add_argument("--presets", default="coarse,medium,fine")
    a = ap.parse_args(argv)
    import radial
    from fem2d import dome
    from fem2d.mesh import triangle_angles
    from fem2d.presets import MESH_METHODS, PRESETS
    presets = a.presets.split(",")
    bad = [p for p in presets if p not in PRESETS]
    if bad:
        print(f"fem2d_mesh_lines.py: --presets: {bad[0]!r} is not a preset; allowed are {', '.join(PRESETS)}",
              file=sys.stderr)
        return 2
    try:
        scenes = [radial.load_scene(s) for s in a.scenes.split(",")]
    except radial.SceneError as e:
        print(f"fem2d_mesh_lines.py: --scenes: {e}", file=sys.stderr)
        return 2
    corner = math.degrees(math.acos(1.0 / dome.FAR))
    print("| scene | preset | mesh | lines off the rays above the corner: median / 90% / max [deg] "
          "| smallest element angle [deg] | cells under 10 deg (at theta, R/H) |")
    print("|---|---|---|---|---|---|")
    for sc in scenes:
        H = sc.values["charge.depth"]
        for preset in presets:
            for method in MESH_METHODS:
                rm, spec, _ = dome.scene_mesh(sc, preset, method=method)
                off, th = line_angles(rm, H)
                up = off[th < corner]
                amin, cen = triangle_angles(rm.mesh.p, rm.mesh.t).min(axis=0), rm.mesh.p[:, rm.mesh.t].mean(axis=1)
                thc = np.degrees(np.arctan2(cen[0], cen[1] + H))
                R = np.hypot(cen[0], cen[1] + H) / H
                b = amin < 10.0
                where = (f"{b.sum()} ({thc[b].min():.0f}-{thc[b].max():.0f} deg, {R[b].min():.1f}-{R[b].max():.1f})"
                         if b.any() else "0")
                print(f"| {sc.values['name']} | {preset} | {method} | {np.median(up):.1f} / "
                      f"{np.percentile(up, 90):.1f} / {up.max():.1f} | {amin.min():.1f} | {where} |", flush=True)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        print("fem2d_mesh_lines.py: interrupted", file=sys.stderr)
        sys.exit(130)
