"""`compare convergence SCENE`: speed against error for both models.

The radial model runs at 25 to 800 cells, the finite-element reference at its presets; the
finest FEM run is the reference. For every run: wall time, crater radius R+, breakdown time,
dome profiles at apex rises H/6, H/3, H/2; its error against the reference (crater radius,
largest profile difference / H) and against its own model's finest grid. Written: a table
(convergence.md, convergence.json) and a log-log figure (convergence.png) of wall time against
error.

Each FEM run is kept as fem2d_<preset>.json in the output folder as it finishes, so a long
study that is cut off keeps what it computed; `--reuse` takes those files instead of running
the presets again (the scene must be the same: the file holds the resolved scene and is refused
otherwise). Beside it, fem2d_<preset>_steps.csv has a row for each step (time, step size, Newton
iterations, factorisations, wall time), to read where a long run spent its time.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

import radial

from .match import profile_difference
from .names import RADIAL_CELLS, RESOLUTIONS
from .outputs import OutputError, atomic_write_text
from .timing import median_wall

RISES = ("H/6", "H/3", "H/2")


class _P:
    """A profile read back from JSON."""
    def __init__(self, d):
        self.label, self.time, self.x, self.z = d["label"], d["time"], np.asarray(d["x"]), np.asarray(d["z"])


def _entry(model, level, res, wall):
    return {"model": model, "level": level, "wall_time": float(wall),
            "outcome": res.outcome, "crater_radius": float(res.crater_radius),
            "crater_radius_final": float(res.crater_radius_final), "breakdown_time": float(res.breakdown_time),
            "apex_velocity": float(res.apex_velocity),
            "size": int(getattr(res, "dofs", 0) or getattr(res, "cells", 0) or 0),
            "profiles": [{"label": p.label, "time": float(p.time), "x": np.asarray(p.x).tolist(),
                          "z": np.asarray(p.z).tolist()} for p in res.profiles if p.label in RISES]}


def radial_entry(scene, cells, repeats=5):
    """The radial model at `cells`: the median wall time of `repeats` plain solves (outputs aside,
    after one untimed solve that loads the compiled kernel), profiles from one more solve that
    keeps them."""
    radial.solve(scene, cells=cells)                         # compiled kernel loaded
    wall = median_wall(lambda: radial.solve(scene, cells=cells), repeats)
    res = radial.solve(scene, cells=cells, profiles=True)
    return _entry("radial", f"{cells} cells", res, wall)


def fem_entry(scene, preset, folder, reuse=False, echo=print):
    """The FEM at a preset, from folder/fem2d_<preset>.json when reuse and it matches the scene.
    folder: a compare.outputs.InPlace (or a path, for scripts)."""
    import fem2d
    from .outputs import InPlace
    if not isinstance(folder, InPlace):
        folder = InPlace(folder, "convergence")
    path = folder / f"fem2d_{preset}.json"
    if reuse and path.exists():
        try:
            d = json.loads(path.read_text())
            d["entry"]["wall_time"]
        except (OSError, ValueError, KeyError, TypeError):
            raise OutputError(f"{path}: not a kept fem2d run (truncated or not written by compare); "
                              "run without --reuse to compute it again") from None
        if d.get("resolved_scene") != json.loads(json.dumps(scene.to_dict())):
            raise OutputError(f"{path}: it was computed for another scene (or other values); "
                              f"remove it or run without --reuse")
        echo(f"fem2d {preset}: reused {path.name} (computed in {d['entry']['wall_time']:.0f} s)")
        return d["entry"]
    res = fem2d.solve(scene, resolution=preset)
    e = _entry("fem2d", preset, res, res.wall_time)
    e.update(volume_drift=float(res.volume_drift), energy_error=float(res.energy_error),
             steps=int(res.steps), remeshes=int(res.remeshes))
    folder.write_json(path.name, {"resolved_scene": scene.to_dict(), "entry": e})
    write_steps(folder / f"fem2d_{preset}_steps.csv", res.history)
    folder.register(f"fem2d_{preset}_steps.csv")
    echo(f"fem2d {preset}: R+ {res.crater_radius:.5g} m, breakdown {res.breakdown_time:.5g} s, "
         f"{res.dofs} DOFs, {res.wall_time:.0f} s")
    return e


STEP_COLUMNS = ("time", "dt", "newton", "factorisations", "wall", "apex_rise", "plastic_fraction")


def write_steps(path, history):
    """One row a step of a FEM run (its time, step size, Newton iterations, factorisations, wall
    time since the start, apex rise, yielding fraction), so that a long run's cost can be read
    afterwards; row 0 is the initial state."""
    cols = [c for c in STEP_COLUMNS if c in history]
    rows = zip(*(history[c] for c in cols))
    atomic_write_text(path, ",".join(cols) + "\n" + "".join(",".join(f"{v:.9g}" for v in r) + "\n" for r in rows))


def profile_error(a, b, H):
    """Largest of the max differences / H over the matched rises of two entries (None if none match)."""
    by_label = {p["label"]: _P(p) for p in b["profiles"]}
    d = [profile_difference(_P(p), by_label[p["label"]], H)["max_over_H"] for p in a["profiles"]
         if p["label"] in by_label]
    return max(d) if d else None


def errors(entries, H):
    """Add to every entry its errors against the finest FEM and against its own finest."""
    fems = [e for e in entries if e["model"] == "fem2d"]
    ref = fems[-1] if fems else None
    finest = {}
    for e in entries:
        finest[e["model"]] = e                         # entries are in increasing resolution
    for e in entries:
        for tag, r in (("ref", ref), ("self", finest[e["model"]])):
            if r is None or r is e:
                e[f"R_err_{tag}"] = e[f"profile_err_{tag}"] = e[f"tb_err_{tag}"] = None
                continue
            e[f"R_err_{tag}"] = abs(e["crater_radius"] / r["crater_radius"] - 1.0) if r["crater_radius"] > 0 else None
            e[f"tb_err_{tag}"] = abs(e["breakdown_time"] / r["breakdown_time"] - 1.0)
            e[f"profile_err_{tag}"] = profile_error(e, r, H)
    return ref


def observed_order(values, ratio=2.0):
    """Observed order from the last three of a sequence refined by `ratio` each time."""
    if len(values) < 3:
        return None
    a, b, c = values[-3:]
    if a == b or b == c or (b - a) * (c - b) <= 0:
        return None
    return math.log(abs(b - a) / abs(c - b)) / math.log(ratio)


def _step(values):
    """The last refinement's relative change, '-' where it has no meaning (R+ = 0: no crater)."""
    a, b = values[-2], values[-1]
    return f"{100 * (b / a - 1):+.2f}%" if a != 0 else ("0" if b == 0 else "-")


def _f(x, spec=".3g"):
    return "-" if x is None else format(x, spec)


def table(scene, entries, ref):
    H = scene["charge.depth"]
    L = [f"# Speed against error: {scene.name}", "",
         f"Reference: fem2d {ref['level'] if ref else '-'}. Errors are relative (crater radius R+, breakdown "
         f"time) or the largest difference of the surface height over the dome at apex rises H/6, H/3, H/2, "
         f"divided by H = {H:g} m. 'own' is against the same model's finest grid.", "",
         "| model | resolution | size | wall time [s] | R+ [m] | breakdown [s] | R+ error | profile error / H | "
         "breakdown error | R+ error, own | profile error, own |",
         "|---|---|---|---|---|---|---|---|---|---|---|"]
    for e in entries:
        L.append(f"| {e['model']} | {e['level']} | {e['size']} | {e['wall_time']:.3g} | {e['crater_radius']:.5g} | "
                 f"{e['breakdown_time']:.5g} | {_f(e['R_err_ref'])} | {_f(e['profile_err_ref'])} | "
                 f"{_f(e['tb_err_ref'])} | {_f(e['R_err_self'])} | {_f(e['profile_err_self'])} |")
    L.append("")
    for model in ("radial", "fem2d"):
        es = [e for e in entries if e["model"] == model]
        if len(es) >= 2:
            R = [e["crater_radius"] for e in es]
            tb = [e["breakdown_time"] for e in es]
            oR, ot = observed_order(R), observed_order(tb)
            words = sorted({e["outcome"] for e in es})
            L.append(f"- {model}: R+ {' -> '.join(f'{x:.5g}' for x in R)} m (last step {_step(R)}, "
                     f"observed order {_f(oR, '.2f')}); breakdown time {' -> '.join(f'{x:.5g}' for x in tb)} s "
                     f"(last step {_step(tb)}, observed order {_f(ot, '.2f')})"
                     + (f"; outcome {', '.join(words)}" if words != ["ejection"] else ""))
    fems = [e for e in entries if e["model"] == "fem2d"]
    if fems:
        L.append("- fem2d runs: " + "; ".join(f"{e['level']}: {e.get('steps')} steps, {e.get('remeshes')} remeshes, "
                                            f"volume drift {_f(e.get('volume_drift'), '.1e')}, energy budget "
                                            f"{_f(e.get('energy_error'), '.1e')}" for e in fems))
    return "\n".join(L) + "\n"


def figure(scene, entries, path):
    from .figures import FEM, RAD, pyplot, save
    from .figures import legend as figs_legend
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, key, label in ((axes[0], "R_err", "crater radius R+: relative error"),
                           (axes[1], "profile_err", "dome profile: max difference / H")):
        for model, col in (("radial", RAD), ("fem2d", FEM)):
            for tag, ls, what in (("ref", "-", "vs finest fem2d"), ("self", ":", "vs own finest")):
                pts = [(e["wall_time"], e[f"{key}_{tag}"]) for e in entries
                       if e["model"] == model and e[f"{key}_{tag}"] is not None and e[f"{key}_{tag}"] > 0]
                if model == "fem2d" and tag == "self":
                    continue                                  # the same as vs finest fem2d
                if pts:
                    x, y = zip(*pts)
                    ax.plot(x, y, ls=ls, marker="o", color=col, label=f"{model} {what}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, which="both")
        figs_legend(ax, fontsize=7)
    fig.suptitle(f"{scene.name}: speed against error", fontsize=10)
    return save(fig, path)


def run_convergence(scene, out: Path, cells=RADIAL_CELLS, presets=RESOLUTIONS, reuse=False, echo=print, force=False):
    """Speed against error into the folder out (the policy of compare.outputs: new, empty or an
    earlier `compare convergence` output; force: or another compare command's)."""
    from .outputs import InPlace
    from .run import _have
    folder = InPlace(out, "convergence", force=force)     # refuses a folder that is not ours, before any work
    H = scene["charge.depth"]
    entries = []
    for n in cells:
        e = radial_entry(scene, n)
        entries.append(e)
        echo(f"radial {n:5d} cells: R+ {e['crater_radius']:.5g} m, breakdown {e['breakdown_time']:.5g} s, "
             f"{1e3 * e['wall_time']:.3g} ms" + (f" ({e['outcome']})" if e["outcome"] != "ejection" else ""))
    for p in presets:
        entries.append(fem_entry(scene, p, folder, reuse=reuse, echo=echo))
    ref = errors(entries, H)
    text = table(scene, entries, ref)
    folder.write_json("convergence.json", {"scene": scene.name, "reference": ref["level"] if ref else None,
                                           "entries": [{k: v for k, v in e.items() if k != "profiles"}
                                                       for e in entries]})
    written = ["convergence.md", "convergence.json"]
    if _have("matplotlib"):
        figure(scene, entries, folder / "convergence.png")
        folder.register("convergence.png")
        written.append("convergence.png")
        fig_line = "\n![speed against error](convergence.png)\n"
    else:
        fig_line = "\n(no figure: matplotlib is not installed, pip install '.[viz]')\n"
        echo("note: the figure convergence.png is not drawn: matplotlib is not installed (pip install '.[viz]')")
    folder.write_text("convergence.md", text + fig_line)
    echo(text)
    echo(f"wrote {folder.shown}/: {', '.join(written)}"
         + (", fem2d_<preset>.json, fem2d_<preset>_steps.csv" if presets else ""))
    return entries
