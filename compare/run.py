"""`compare run`: both models on one scene, matched one to one; metrics.json (the contract),
report.md with its figures, VTK series for ParaView and the resolved scene.

Everything is written into a fresh folder beside the output folder and moved into place when
the run is complete, so a failed run never leaves a half-written output folder (the previous
one, if any, stays as it was). Ctrl-C (or SIGTERM) during the finite-element run keeps what was
computed: the radial outputs, the fem2d frames up to the last finished step with a .pvd
listing only them, and metrics.json with "complete": false; it goes in place of the output
folder, or beside it as <out>.incomplete/ when the folder holds a finished run. A second
interrupt while writing leaves nothing.
"""
from __future__ import annotations

import math
import platform
import sys
import time as _time
from pathlib import Path

import numpy as np

import radial
from radial.ballistics import final_ground

from .errors import UsageError
from .outputs import atomic_write_text, write_json

N_FRAMES = 12


def code_version() -> dict:
    import numba
    import numpy
    return {"ejecta": radial.__version__, "python": platform.python_version(),
            "numpy": numpy.__version__, "numba": numba.__version__}


def _have(module: str) -> bool:
    """Can the optional package be imported (not merely found: a broken install counts as absent)?"""
    import importlib
    try:
        importlib.import_module(module)
        return True
    except ImportError:
        return False


def fem2d_available() -> bool:
    """fem2d needs the extra `fem` (scikit-fem, scipy, meshio)."""
    try:
        import fem2d
    except ImportError:
        return False
    return callable(getattr(fem2d, "solve", None))


def run_scene(scene, out: Path, only=None, cells=200, resolution="coarse", echo=print, revolve=0,
              force=False) -> dict:
    """Run the models on a scene, print the summaries, write the outputs; returns metrics.

    The output folder follows the policy of compare.outputs: it must be new, empty or an
    earlier `compare run` output (force: or another compare command's)."""
    from .outputs import Staged, os_errors, signals_held
    want_radial = only in (None, "radial")
    want_fem = only in (None, "fem2d")
    if want_fem and not fem2d_available():
        if only == "fem2d":
            raise UsageError("compare run --only fem2d: the finite-element reference needs scipy, scikit-fem and meshio "
                             "(pip install the project again); use --only radial without them")
        echo("note: the finite-element reference's packages (scipy, scikit-fem, meshio) are missing: "
             "running the radial model only")
        want_fem = False
    staged = Staged(out, "run", force=force)           # refuses a folder that is not ours, before any work
    shown = staged.shown
    try:
        with os_errors(shown, "; the previous outputs are unchanged" if staged.out.exists() else "; nothing was written"):
            metrics = _run(scene, staged.tmp, want_radial, want_fem, cells, resolution, echo, revolve)
            where = staged.commit(complete=metrics["complete"], echo=echo)
    except BaseException as e:
        with signals_held():                           # a second Ctrl-C does not cut the clean-up short
            staged.discard()
        if not isinstance(e, OSError):
            kept = "its previous contents are unchanged" if staged.out.exists() else "nothing was written"
            why = "interrupted" if isinstance(e, KeyboardInterrupt) else "the run did not finish"
            print(f"{shown}: {why}; {kept}", file=sys.stderr)
        raise
    shown = shown if where == staged.out else where
    names = sorted(p.name for p in where.iterdir() if not p.name.startswith("."))
    echo(f"wrote {shown}/: " + ", ".join(n for n in names if not n.endswith(".vtu"))
         + f" and {sum(1 for n in names if n.endswith('.vtu'))} .vtu files")
    if not metrics["complete"]:
        print(f"{shown}: interrupted ({metrics['interrupted']}); the finished frames are kept and metrics.json "
              "says \"complete\": false", file=sys.stderr)
        raise KeyboardInterrupt
    return metrics


def _run(scene, tmp, want_radial, want_fem, cells, resolution, echo, revolve):
    from . import figures as figs
    from .match import compare_results, empirical_ejecta, glasstone_radius, heap_at
    from .report import render
    from .vtk import write_profile, write_radial_series
    v = scene.values
    H = v["charge.depth"]
    metrics = {"scene": scene.name}
    results = {}
    notes = []
    # the radial model first (fast): its breakdown time sets the common output times
    radial.solve(scene, cells=cells)                     # loads the compiled kernel
    probes = [radial.solve(scene, cells=cells) for _ in range(5)]
    probe = sorted(probes, key=lambda r: r.wall_time)[2]  # the median wall time of five plain solves
    tb = probe.breakdown_time
    profile_times = [round(f * tb, 12) for f in (0.25, 0.5, 0.75)]
    frame_times = list(np.linspace(0.0, tb, N_FRAMES))
    if want_radial:
        t0 = _time.perf_counter()
        r = radial.solve(scene, cells=cells, history=True, profiles=True, profile_times=profile_times,
                         frame_times=frame_times, heap=True)
        r.wall_time = probe.wall_time            # the speed of the plain solve (median of 5), outputs aside
        echo(r.summary())
        metrics["radial"] = r.metrics()
        results["radial"] = r
        if r.state is not None and (not r.frames or r.frames[-1][0] < r.breakdown_time * (1 - 1e-9)):
            st = r.state                                 # the medium at the end of the dome stage
            r.frames.append((r.breakdown_time, {k: st[k].copy() for k in ("r1", "r2", "v0", "tau0")}))
        for t, st in r.frames:
            st["p1"] = float(np.interp(t, r.history["time"], r.history["cavity_pressure"]))
            st["p2"] = v["ambient.pressure"]
    interrupted = None
    if want_fem:
        import fem2d
        try:
            f = fem2d.solve(scene, resolution=resolution, profile_times=profile_times,
                            frame_times=list(np.linspace(0.0, 1.5 * tb, N_FRAMES)))
        except fem2d.Interrupted as e:          # keep what was computed, marked incomplete
            f = e.result
            interrupted = f"fem2d stopped at t = {f.breakdown_time:.6g} s after {f.steps} steps"
            echo(f"interrupted: {interrupted}; writing what was computed")
        echo(f.summary())
        metrics["fem2d"] = f.metrics()
        results["fem2d"] = f
        notes += [f"fem2d: {n}" for n in f.notes]
    if want_radial:
        notes += [f"radial: {n}" for n in results["radial"].notes]
    obs = v["observed.crater_radius"]
    if obs is not None:
        metrics["observed"] = {k.split(".", 1)[1]: v[k] for k in v if k.startswith("observed.") and v[k] is not None}
    comp = {}
    pairs = []
    for name in ("radial", "fem2d"):
        if name in metrics and obs and not (name == "fem2d" and interrupted):
            comp[f"{name}_vs_observed_rel_diff"] = metrics[name]["crater_radius_final"] / obs - 1.0
    curve = v.get("medium.glasstone_curve")
    gl = glasstone_radius(curve, v["charge.energy"], H) if curve else None
    if gl is not None:
        comp["glasstone_radius"] = gl
    if interrupted:
        notes.insert(0, f"INCOMPLETE: interrupted ({interrupted}); no fem2d crater, heap or comparison")
    if "radial" in results and "fem2d" in results and not interrupted:
        c, pairs = compare_results(results["radial"], results["fem2d"], scene)
        comp.update(c)
    # the heap at twice the crater radius against the empirical ejecta law (where the scene
    # has an observed crater radius and depth)
    D_obs = v["observed.crater_depth"]
    if obs and D_obs:
        comp["empirical_heap_at_2R"] = float(empirical_ejecta(2 * obs, obs, D_obs))
        for name, res in results.items():
            if name == "fem2d" and interrupted:
                continue
            comp[f"{name}_heap_at_2R"] = heap_at(res, 2 * obs, 0.2 * obs)
    if comp:
        metrics["comparison"] = comp
    metrics["complete"] = interrupted is None
    if interrupted:
        metrics["interrupted"] = interrupted
    metrics["code_version"] = code_version()
    metrics["scene_file"] = scene.path
    metrics["resolved_scene"] = scene.to_dict()
    # -- figures ---------------------------------------------------------------------------
    rr, ff = results.get("radial"), results.get("fem2d")
    ff_done = None if interrupted else ff        # an unfinished fem2d run has no crater or heap
    title = f"{scene.name}: {scene.title}"
    fig = {}
    if _have("matplotlib"):
        if pairs:
            fig["profiles"] = (figs.profiles(pairs, H, tmp / "profiles.png", title).name,
                               "Dome profiles of both models at apex rises H/6, H/3, H/2 over the initial ground")
        fig["histories"] = (figs.histories(rr, ff, H, tmp / "histories.png", title).name,
                            "Apex rise and apex velocity against time")
        fig["pressure"] = (figs.pressure(rr, ff, tmp / "pressure.png", title).name, "Cavity pressure against time")
        bars = []
        for res, col, name in ((rr, figs.RAD, "radial"), (ff_done, figs.FEM, "fem2d")):
            if res is not None:
                bars += [(f"{name} R+", res.crater_radius, col), (f"{name} final", res.crater_radius_final, col)]
        if obs:
            bars.append(("observed", obs, figs.OBS))
        if gl is not None:
            bars.append((f"Glasstone ({curve})", gl, "#7f7f7f"))
        fig["craters"] = (figs.craters(bars, tmp / "craters.png", title).name, "Crater radii")
        D_ref = v["observed.crater_depth"]
        fig["heap"] = (figs.heap(rr, ff_done, obs or (rr or ff).crater_radius_final, D_ref, tmp / "heap.png", title).name,
                       "Ejecta heap thickness against distance, with the empirical law 0.9 D (R/r)^3.86 beyond 1.8 R "
                       "(observed R and D where the scene has them)")
        if ff_done is not None and ff.breakdown_fields is not None:
            p, how = figs.fem_field(ff, tmp / "fem2d_breakdown.png", f"{scene.name}: fem2d at breakdown", H)
            fig["fem_field"] = (p.name, f"The finite-element medium at breakdown, coloured by the accumulated plastic "
                                        f"shear strain on a log scale ({how})")
    else:
        notes.append("figures not drawn: matplotlib is not installed (pip install '.[viz]')")
        echo(f"note: {notes[-1]}")
    # -- VTK -------------------------------------------------------------------------------
    if _have("meshio"):
        if rr is not None:
            write_radial_series(rr.theta, rr.frames, H, tmp, "radial", revolve=revolve)
            x, z = final_ground(rr, H)
            write_profile(tmp / "radial_crater.vtu", x, z, {"height": z})
        if ff is not None:
            ff.write_vtk(tmp, "fem2d")                  # interrupted: the frames up to the last finished step
            if ff_done is not None:
                x, z = final_ground(ff, H)
                write_profile(tmp / "fem2d_crater.vtu", x, z, {"height": z})
    else:
        notes.append("VTK not written: meshio is not installed (pip install '.[viz]')")
        echo(f"note: {notes[-1]}")
    # -- metrics, report, scene ----------------------------------------------------------------
    write_json(tmp / "metrics.json", metrics)
    atomic_write_text(tmp / "report.md", render(metrics, fig, notes))
    atomic_write_text(tmp / "scene.toml", f"# resolved scene, ejecta {radial.__version__}\n" + scene.to_toml())
    return metrics
