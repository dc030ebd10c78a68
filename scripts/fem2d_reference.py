"""The finite-element reference's answers at the coarse preset on sand-404 and Schooner, and
the tolerances tests/test_fem2d_reference.py holds them to, as tests/data/fem2d_reference.json.

What the test asks, each tolerance written down beside the measurements that justify it:

- against the fine preset (the mesh-convergence table of docs/verification.md, `compare
  convergence SCENE`): the coarse R+, R_final and breakdown time within

      tolerance_fine = max over the paths of |path / fine - 1| + spread

  the coarse preset's measured error against fine on every Newton path measured, plus the
  spread as the margin for a path not measured;
- against this commit's coarse run (a restructuring or a speed-up must not change the answer):
  the same three and the apex rise at ten times within

      tolerance_run = 2 x spread

the spread being max - min of the quantity (relative to fine; the apex rise in H) over four
runs of this commit that differ only in how Newton gets to the same tolerance (the kept
factorisation refreshed when the residual falls by less than 0.5 (the default), 0.1 or 0.01 an
iteration, and a fresh tangent every iteration). The spread is how much a machine's
round-off, a BLAS or a solver change may move the answer without changing the physics or the
discretisation (another sequence of accepted steps and remeshes: Schooner's R+ moves by 0.36%);
the factor 2 allows for paths the four do not cover.

    python scripts/fem2d_reference.py [--out tests/data/fem2d_reference.json]   (about 6 min)"""
import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import fem2d
from fem2d import dome
from radial import load_scene

SCENES = ("sand-404", "schooner")
ANSWERS = ("crater_radius", "crater_radius_final", "breakdown_time")
RISE_FRACTIONS = tuple(np.round(np.linspace(0.1, 1.0, 10), 2))   # of the breakdown time

# docs/verification.md, "Mesh convergence" (`compare convergence sand-404`, `compare convergence
# schooner`): the fine preset (56179 and 60807 DOFs; tests/test_fem2d_reference.py reads them
# back from that table)
CONVERGENCE_TABLE = {
    "sand-404": {"fine": {"crater_radius": 0.10908, "crater_radius_final": 0.10908, "breakdown_time": 0.021112}},
    "schooner": {"fine": {"crater_radius": 83.685, "crater_radius_final": 108.02, "breakdown_time": 1.5937}},
}

# the solver paths of the spread: Setup fields set on the scene's setup
PATHS = {"default": {}, "reuse_rate=0.1": {"reuse_rate": 0.1}, "reuse_rate=0.01": {"reuse_rate": 0.01},
         "fresh tangent": {"reuse_factor": False}}


def run(name, setup_fields):
    """fem2d.solve(name, "coarse") with the given Setup fields (reuse_rate through solve's
    keyword: the preset's value would replace a Setup field)."""
    original = dome.scene_setup
    fields = dict(setup_fields)
    reuse_rate = fields.pop("reuse_rate", None)

    def scene_setup(*a, **k):
        setup, p1_0 = original(*a, **k)
        for key, value in fields.items():
            setattr(setup, key, value)
        return setup, p1_0

    dome.scene_setup = scene_setup
    try:
        return fem2d.solve(name, resolution="coarse", progress=False, reuse_rate=reuse_rate)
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
    paths = {label: {**{k: getattr(r, k) for k in ANSWERS}, "steps": r.steps, "remeshes": r.remeshes,
                     "newton": int(sum(r.history["newton"])), "wall_time": r.wall_time, "apex_rise_over_H": rise[label]}
             for label, r in runs.items()}
    return {"outcome": f.outcome, "dofs": f.dofs, "steps": f.steps, "remeshes": f.remeshes,
            **{k: getattr(f, k) for k in ANSWERS}, "apex_velocity": f.apex_velocity,
            "volume_drift": f.volume_drift, "energy_error": f.energy_error,
            "rise_fractions": list(RISE_FRACTIONS), "apex_rise_over_H": rise["default"],
            "fine": table["fine"], "paths": paths, "spread": spread, **tolerances(table["fine"], paths, spread)}


def tolerances(fine, paths, spread):
    """The two tolerances of the module docstring from the paths' answers and their spread."""
    return {"tolerance_fine": {k: max(abs(p[k] / fine[k] - 1.0) for p in paths.values()) + spread[k] for k in ANSWERS},
            "tolerance_run": {k: 2.0 * spread[k] for k in (*ANSWERS, "apex_rise")}}


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="tests/data/fem2d_reference.json")
    ap.add_argument("--force", action="store_true", help="replace an --out file that is not the project's pin")
    a = ap.parse_args()
    out = Path(a.out)
    if out.exists() and out.resolve() != (Path(__file__).parents[1] / "tests" / "data" / "fem2d_reference.json").resolve() \
            and not a.force:
        ap.error(f"--out {out} exists and is not the project's pin: name a new file or add --force")
    if not out.parent.is_dir():
        ap.error(f"--out {out}: the folder {out.parent} does not exist")
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    from compare.outputs import to_jsonable
    scenes = {}
    for name in SCENES:
        try:
            scenes[name] = scene_entry(name)
        except KeyboardInterrupt:
            print("fem2d_reference.py: interrupted; nothing written", file=sys.stderr)
            raise SystemExit(130) from None
        e = scenes[name]
        print(name, "R+", e["crater_radius"], "against fine", {k: f"{v:.2%}" for k, v in e["tolerance_fine"].items()},
              "against this run", {k: f"{v:.2%}" for k, v in e["tolerance_run"].items() if k != "apex_rise"},
              f"apex rise {e['tolerance_run']['apex_rise']:.2e} H")
    tmp = Path(tempfile.mkstemp(dir=out.parent, prefix=f".{out.name}.", suffix=".part")[1])
    try:
        tmp.write_text(json.dumps(to_jsonable({
            "commit": commit, "resolution": "coarse", "method": "\n\n".join(__doc__.split("\n\n")[1:3]),
            "scenes": scenes}), indent=1) + "\n")
        tmp.replace(out)                      # whole or not at all
    except OSError as e:
        tmp.unlink(missing_ok=True)
        print(f"fem2d_reference.py: cannot write {out}: {e.strerror}", file=sys.stderr)
        raise SystemExit(2) from None
    print(f"wrote {a.out} from {commit}")
