"""Save the finite-element reference's answers at the coarse preset on sand-404 and Schooner
(R+, R_final, breakdown time, apex velocity, steps, remeshes, volume drift, energy budget, and
the histories sampled at 33 rows) as tests/data/fem2d_reference.json: the pin that
tests/test_fem2d_reference.py holds a restructuring or a speed-up to.

    python scripts/fem2d_reference.py [--out tests/data/fem2d_reference.json]"""
import argparse
import json
import subprocess
from pathlib import Path

import numpy as np

import fem2d

SCENES = ("sand-404", "schooner")
SAMPLES = 33
COLUMNS = ("time", "apex_rise", "cavity_pressure", "volume", "kinetic_energy")


def answers():
    out = {}
    for name in SCENES:
        f = fem2d.solve(name, resolution="coarse", progress=False)
        h = f.history
        rows = np.unique(np.linspace(0, len(h["time"]) - 1, SAMPLES).round().astype(int))
        out[name] = {"outcome": f.outcome, "crater_radius": f.crater_radius,
                     "crater_radius_final": f.crater_radius_final, "breakdown_time": f.breakdown_time,
                     "apex_velocity": f.apex_velocity, "steps": f.steps, "remeshes": f.remeshes, "dofs": f.dofs,
                     "volume_drift": f.volume_drift, "energy_error": f.energy_error,
                     "history_rows": len(h["time"]), "sample_rows": [int(i) for i in rows],
                     "history": {k: [float(x) for x in np.asarray(h[k])[rows]] for k in COLUMNS}}
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="tests/data/fem2d_reference.json")
    a = ap.parse_args()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    from compare.outputs import to_jsonable
    Path(a.out).write_text(json.dumps(to_jsonable({"commit": commit, "resolution": "coarse", "scenes": answers()}),
                                      indent=1) + "\n")
    print(f"wrote {a.out} from {commit}")
