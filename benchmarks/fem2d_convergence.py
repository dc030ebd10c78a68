"""Mesh convergence of the finite-element dome run: crater radius and breakdown time at the
coarse, medium and fine presets (each halves every element of the last), the observed order
and the medium-to-fine difference.

    python benchmarks/fem2d_convergence.py SCENE [coarse medium fine]
    (fine takes about an hour on this machine; set MKL_NUM_THREADS to share the cores)
"""
import json
import math
import sys

import fem2d


def main(name, levels):
    rows = []
    print("| scene | preset | DOFs | steps | remeshes | R+ [m] | R_final [m] | breakdown [s] | apex velocity [m/s] | "
          "volume drift | energy budget | wall [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for lv in levels:
        r = fem2d.solve(name, lv, progress=False)
        rows.append(r)
        print(f"| {name} | {lv} | {r.dofs} | {r.steps} | {r.remeshes} | {r.crater_radius:.5g} | "
              f"{r.crater_radius_final:.5g} | {r.breakdown_time:.5g} | {r.apex_velocity:.4g} | "
              f"{r.volume_drift:.1e} | {r.energy_error:.1e} | {r.wall_time:.0f} |", flush=True)
        with open(f"fem2d_convergence_{name}_{lv}.json", "w") as f:
            json.dump(r.metrics(), f, indent=1)
    if len(rows) >= 2:
        for key in ("crater_radius", "breakdown_time"):
            v = [getattr(r, key) for r in rows]
            d = [abs(v[i + 1] - v[i]) for i in range(len(v) - 1)]
            txt = f"{key}: {' -> '.join(f'{x:.5g}' for x in v)}; last difference {100 * (v[-1] / v[-2] - 1):+.2f}%"
            if len(d) == 2 and d[1] > 0:
                txt += f"; observed order {math.log(d[0] / d[1]) / math.log(2):.2f}"
            print(txt)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:] or ["coarse", "medium", "fine"])
