"""Save the radial model's answers on every shipped scene (R+, R_final, breakdown time, apex
velocity, steps, and the histories sampled at 33 rows) as tests/data/radial_reference.json,
the pin that tests/test_radial_reference.py holds every later change of the code to.

    python scripts/radial_reference.py [--out tests/data/radial_reference.json] [--full FILE.npz]
    python scripts/radial_reference.py --variant consistent --cells 200 --out tests/data/radial_consistent_reference.json

--full also writes every history column in full (for a bit-for-bit check of a restructuring
against the commit before it; too large to ship)."""
import argparse
import json
import subprocess
from pathlib import Path

import numpy as np

import radial
from radial.scene import scene_names

CELLS = (200, 800)
SAMPLES = 33


def answers(variant="paper", cells=CELLS):
    out, full = {}, {}
    for name in scene_names():
        scene = radial.load_scene(name).replace(**{"model.variant": variant})
        for n in cells:
            r = radial.solve(scene, n, history=True)
            h = r.history
            rows = np.unique(np.linspace(0, len(h["time"]) - 1, SAMPLES).round().astype(int))
            key = f"{name}@{n}"
            out[key] = {"outcome": r.outcome, "crater_radius": r.crater_radius,
                        "crater_radius_final": r.crater_radius_final, "breakdown_time": r.breakdown_time,
                        "apex_velocity": r.apex_velocity, "steps": r.steps, "history_rows": len(h["time"]),
                        "history": {k: [float(x) for x in h[k][rows]] for k in sorted(h)},
                        "sample_rows": [int(i) for i in rows]}
            for k, v in h.items():
                full[f"{key}/{k}"] = v
    return out, full


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="tests/data/radial_reference.json")
    ap.add_argument("--full", default=None)
    ap.add_argument("--variant", default="paper", choices=("paper", "consistent"))
    ap.add_argument("--cells", type=int, nargs="+", default=list(CELLS))
    a = ap.parse_args()
    out, full = answers(a.variant, a.cells)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    Path(a.out).write_text(json.dumps({"commit": commit, "cells": a.cells, "variant": a.variant, "scenes": out},
                                      indent=1) + "\n")
    if a.full:
        np.savez(a.full, **full)
    print(f"wrote {a.out} ({len(out)} runs) from {commit}")
