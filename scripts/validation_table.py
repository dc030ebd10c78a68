"""The validation table of docs/validation.md from the metrics.json of `compare run` outputs.

    compare run schooner && compare run sand-404 && compare run sand-230
    python scripts/validation_table.py runs/schooner runs/sand-404 runs/sand-230

prints the radii table, then the depth table (the depth and volume of each model).
"""
import json
import sys
from pathlib import Path


def pct(x):
    return "-" if x is None else f"{100 * x:+.1f}%"


def g(x, d=4):
    return "-" if x is None else f"{x:.{d}g}"


def main(folders):
    print("| scene | fem2d preset (DOFs) | observed R [m] | radial R+ / final [m] | fem2d R+ / final [m] | "
          "radial vs fem2d (final) | radial vs observed | fem2d vs observed | breakdown radial / fem2d [s] | "
          "dome profile max / RMS diff / H | apex velocity history L2 | wall radial / fem2d [s] | speed-up | "
          "depth observed / radial / fem2d [m] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for f in folders:
        m = json.loads((Path(f) / "metrics.json").read_text())
        r, e, c = m["radial"], m["fem2d"], m.get("comparison", {})
        obs = m.get("observed", {}).get("crater_radius")
        print(f"| {m['scene']} | {e['resolution']} ({e['dofs']}) | {g(obs)} | "
              f"{g(r['crater_radius'])} / {g(r['crater_radius_final'])} | "
              f"{g(e['crater_radius'])} / {g(e['crater_radius_final'])} | {pct(c.get('crater_radius_final_rel_diff'))} | "
              f"{pct(c.get('radial_vs_observed_rel_diff'))} | {pct(c.get('fem2d_vs_observed_rel_diff'))} | "
              f"{g(r['breakdown_time'])} / {g(e['breakdown_time'])} | "
              f"{g(c.get('dome_profile_max_diff_over_H'), 3)} / {g(c.get('dome_profile_rms_diff_over_H'), 3)} | "
              f"{g(c.get('apex_velocity_history_rel_l2'), 3)} | {g(r['wall_time'], 3)} / {g(e['wall_time'], 4)} | "
              f"{g(c.get('speedup'), 3)} | {g(m.get('observed', {}).get('crater_depth'))} / "
              f"{g(r.get('crater_depth'))} / {g(e.get('crater_depth'))} |")


def depth(folders):
    """The depth table: each model's crater depth (compare.match.crater_shape: the final
    ground's lowest point below the original surface) and volume, against the observed
    (apparent) depth and Glasstone's Fig. 6.72b."""
    models = ("radial", "radial_consistent", "fem2d")
    print("| scene | observed D [m] | Glasstone D [m] | radial (paper) D [m] | radial (consistent) D [m] | "
          "fem2d D [m] | volume paper / consistent / fem2d [m^3] |")
    print("|---|---|---|---|---|---|---|")
    for f in folders:
        m = json.loads((Path(f) / "metrics.json").read_text())
        obs = m.get("observed", {}).get("crater_depth")
        gl = m.get("comparison", {}).get("glasstone_depth")

        def d(name):
            b = m.get(name)
            if not b or b.get("crater_depth") is None:
                return "-"
            x = b["crater_depth"]
            return f"{g(x)}" + (f" ({pct(x / obs - 1)})" if obs else "")
        vols = " / ".join(g(m[n].get("crater_volume"), 3) if n in m else "-" for n in models)
        print(f"| {m['scene']} | {g(obs)} | {g(gl)}" + (f" ({pct(gl / obs - 1)})" if gl and obs else "")
              + f" | {d('radial')} | {d('radial_consistent')} | {d('fem2d')} | {vols} |")


if __name__ == "__main__":
    main(sys.argv[1:])
    print()
    depth(sys.argv[1:])
