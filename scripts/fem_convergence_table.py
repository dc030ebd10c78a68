"""The mesh-convergence table of docs/verification.md from `compare convergence` outputs.

    compare convergence sand-404 && compare convergence schooner
    python scripts/fem_convergence_table.py runs/sand-404/convergence runs/schooner/convergence
"""
import json
import math
import sys
from pathlib import Path

from compare.convergence import observed_order as order


def main(folders):
    print("| scene | preset | DOFs | steps | remeshes | R+ [m] | R_final [m] | breakdown [s] | apex velocity [m/s] | "
          "dome profile vs fine / H | volume drift | energy budget | wall [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    summary = []
    for f in folders:
        d = json.loads((Path(f) / "convergence.json").read_text())
        fe = [e for e in d["entries"] if e["model"] == "fem2d"]
        for e in fe:
            print(f"| {d['scene']} | {e['level']} | {e['size']} | {e['steps']} | {e['remeshes']} | "
                  f"{e['crater_radius']:.5g} | {e['crater_radius_final']:.5g} | {e['breakdown_time']:.5g} | "
                  f"{e['apex_velocity']:.4g} | {'-' if e.get('profile_err_ref') is None else format(e['profile_err_ref'], '.2e')} | "
                  f"{e['volume_drift']:.1e} | {e['energy_error']:.1e} | "
                  f"{e['wall_time']:.0f} |")
        for key, name in (("crater_radius", "R+"), ("crater_radius_final", "R_final"),
                          ("breakdown_time", "breakdown time")):
            v = [e[key] for e in fe]
            o = order(v)
            mf = 100 * (v[-2] / v[-1] - 1) if len(v) >= 2 else float("nan")
            summary.append(f"- {d['scene']}, {name}: medium vs fine {mf:+.2f}%, coarse vs fine "
                           f"{100 * (v[0] / v[-1] - 1):+.2f}%, observed order "
                           f"{'-' if o is None else f'{o:.2f}'}")
        pe = [e.get("profile_err_ref") for e in fe[:-1]]
        if len(pe) == 2 and all(pe) and pe[1] > 0 and pe[0] > 2 * pe[1]:
            # against the finest of three halvings, e_coarse / e_medium = 2^p + 1
            summary.append(f"- {d['scene']}, dome profile (largest difference at H/6, H/3, H/2 against fine): "
                           f"{pe[0]:.2e} H -> {pe[1]:.2e} H, observed order "
                           f"{math.log(pe[0] / pe[1] - 1) / math.log(2):.2f} (from e_coarse / e_medium = 2^p + 1)")
    print()
    print("\n".join(summary))


if __name__ == "__main__":
    main(sys.argv[1:])
