"""The finite-element reference's answers at the coarse preset on sand-404 and Schooner, and
the tolerances tests/test_fem2d_reference.py holds them to, as tests/data/fem2d_reference.json.

What the test asks: the coarse R+, R_final and breakdown time lie within a tolerance of the
fine preset's (the mesh-convergence table of docs/verification.md, `compare convergence
SCENE`), and the apex rise at ten times within a tolerance of this commit's coarse run. Each
tolerance is what the measurements justify, written down beside it:

    tolerance = |coarse - fine| of the convergence table + the solver-path spread

the spread being max - min of the quantity over four runs of this commit that differ only in
how Newton gets to the same tolerance (the kept factorisation refreshed when the residual falls
by less than 0.5 (the default), 0.1 or 0.01 an iteration, and a fresh tangent every
iteration). The spread is how much a machine's round-off, a BLAS or a solver change may move
the answer without changing the physics or the discretisation (a different sequence of
accepted steps and remeshes: Schooner's R+ moves by about 0.4%); the table's term is the
discretisation error the coarse preset has against fine. For the apex rise the table's term is
the dome-profile difference of coarse against fine (in units of H).

    python scripts/fem2d_reference.py [--out tests/data/fem2d_reference.json]   (about 6 min)"""
import argparse
import json
import subprocess
from pathlib import Path

import numpy as np

import fem2d
from fem2d import dome
from radial import load_scene

SCENES = ("sand-404", "schooner")
ANSWERS = ("crater_radius", "crater_radius_final", "breakdown_time")
RISE_FRACTIONS = tuple(np.round(np.linspace(0.1, 1.0, 10), 2))   # of the breakdown time

# docs/verification.md, "Mesh convergence" (`compare convergence sand-404`, `compare convergence
# schooner`): the fine preset (56179 and 60807 DOFs) and the coarse run of the same table, and
# the coarse dome profile's largest difference against fine (H/6, H/3, H/2), in H
CONVERGENCE_TABLE = {
    "sand-404": {"fine": {"crater_radius": 0.10908, "crater_radius_final": 0.10908, "breakdown_time": 0.021112},
                 "coarse": {"crater_radius": 0.10892, "crater_radius_final": 0.10892, "breakdown_time": 0.021137},
                 "profile_coarse_vs_fine": 1.39e-3},
    "schooner": {"fine": {"crater_radius": 83.685, "crater_radius_final": 108.02, "breakdown_time": 1.5937},
                 "coarse": {"crater_radius": 83.215, "crater_radius_final": 107.62, "breakdown_time": 1.5937},
                 "profile_coarse_vs_fine": 2.01e-3},
}

# the solver paths of the spread: Setup fields set on the scene's setup
PATHS = {"default": {}, "reuse_rate=0.1": {"reuse_rate": 0.1}, "reuse_rate=0.01": {"reuse_rate": 0.01},
         "fresh tangent": {"reuse_factor": False}}


def run(name, setup_fields):
    """fem2d.solve(name, "coarse") with the given Setup fields."""
    original = dome.scene_setup

    def scene_setup(*a, **k):
        setup, p1_0 = original(*a, **k)
        for key, value in setup_fields.items():
            setattr(setup, key, value)
        return setup, p1_0

    dome.scene_setup = scene_setup
    try:
        return fem2d.solve(name, resolution="coarse", progress=False)
    finally:
        dome.scene_setup = original


def rises(f, t_break, H):
    """The apex rise / H at RISE_FRACTIONS of t_break (linear between the history's rows)."""
    h = f.history
    return [float(np.interp(q * t_break, h["time"], h["apex_rise"]) / H) for q in RISE_FRACTIONS]


def scene_entry(name):
    table = CONVERGENCE_TABLE[name]
    runs = {label: run(name, fields) for label, fields in PATHS.items()}
    f = runs["default"]
    H = load_scene(name).values["charge.depth"]
    t_break = f.breakdown_time
    rise = {label: rises(r, t_break, H) for label, r in runs.items()}
    spread = {k: float(np.ptp([getattr(r, k) for r in runs.values()]) / table["fine"][k]) for k in ANSWERS}
    spread["apex_rise"] = float(np.max(np.ptp(np.array(list(rise.values())), axis=0)))
    tolerance = {k: abs(table["coarse"][k] / table["fine"][k] - 1.0) + spread[k] for k in ANSWERS}
    tolerance["apex_rise"] = table["profile_coarse_vs_fine"] + spread["apex_rise"]
    return {"outcome": f.outcome, "dofs": f.dofs, "steps": f.steps, "remeshes": f.remeshes,
            **{k: getattr(f, k) for k in ANSWERS}, "apex_velocity": f.apex_velocity,
            "volume_drift": f.volume_drift, "energy_error": f.energy_error,
            "rise_fractions": list(RISE_FRACTIONS), "apex_rise_over_H": rise["default"],
            "fine": table["fine"], "table_coarse": table["coarse"],
            "profile_coarse_vs_fine": table["profile_coarse_vs_fine"],
            "paths": {label: {**{k: getattr(r, k) for k in ANSWERS}, "steps": r.steps, "remeshes": r.remeshes,
                              "newton": int(sum(r.history["newton"])), "wall_time": r.wall_time}
                      for label, r in runs.items()},
            "spread": spread, "tolerance": tolerance}


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="tests/data/fem2d_reference.json")
    a = ap.parse_args()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    from compare.outputs import to_jsonable
    scenes = {}
    for name in SCENES:
        scenes[name] = scene_entry(name)
        e = scenes[name]
        print(name, "R+", e["crater_radius"], "tolerances", {k: f"{v:.2%}" for k, v in e["tolerance"].items()
                                                             if k != "apex_rise"},
              f"apex rise {e['tolerance']['apex_rise']:.2e} H")
    Path(a.out).write_text(json.dumps(to_jsonable({
        "commit": commit, "resolution": "coarse", "method": __doc__.split("\n\n")[1],
        "scenes": scenes}), indent=1) + "\n")
    print(f"wrote {a.out} from {commit}")
