"""`compare run`: both models on one scene, matched one to one; metrics.json (the contract),
report.md with its figures, VTK series for ParaView and the resolved scene.

The run is three steps: compute (the radial model first, whose breakdown time sets the common
output times, then fem2d), metrics (metrics.json's dict, the comparison and the notes), write
(figures, VTK, metrics.json, report.md, scene.toml into the staged folder).

Everything is written into a fresh folder beside the output folder and moved into place when
the run is complete, so a failed run never leaves a half-written output folder (the previous
one, if any, stays as it was). Ctrl-C (or SIGTERM) during the finite-element run keeps what was
computed: the radial outputs, the fem2d frames up to the last finished step with a .pvd
listing only them, and metrics.json with "complete": false; it goes in place of the output
folder, or beside it as <out>.incomplete/ when the folder holds a finished run. A second
interrupt while writing leaves nothing.
"""
from __future__ import annotations

import dataclasses
import platform
import sys
from pathlib import Path

import numpy as np

import radial
from radial import _signals
from radial.ballistics import final_ground

from .errors import UsageError
from .names import DEFAULT_RESOLUTION, MODEL_LABELS, MODELS, RADIAL_VARIANTS, radial_scene
from .timing import median_wall
from .outputs import atomic_write_text, write_json

N_FRAMES = 12


def code_version() -> dict:
    import numba
    import numpy
    return {"ejecta": radial.__version__, "python": platform.python_version(),
            "numpy": numpy.__version__, "numba": numba.__version__}


def _git_commit():
    """(commit, dirty) of the source tree when it is a git checkout, else (None, None)."""
    import subprocess
    here = Path(__file__).resolve().parent.parent
    if not (here / ".git").exists():
        return None, None
    try:
        head = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=10)
        dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None, None
    if head.returncode != 0:
        return None, None
    return head.stdout.strip(), bool(dirty.stdout.strip()) if dirty.returncode == 0 else None


def _cpu() -> dict:
    import os
    model = None
    try:
        for line in open("/proc/cpuinfo", encoding="utf-8", errors="replace"):
            if line.lower().startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = None
    return {"machine": platform.machine(), "model": model or platform.processor() or None,
            "cores": os.cpu_count(), "usable": usable}


def _defaults(fn, skip=()) -> dict:
    import inspect
    return {k: p.default for k, p in inspect.signature(fn).parameters.items()
            if p.default is not inspect.Parameter.empty and k not in skip}


def numerical_options(cells=200, resolution=DEFAULT_RESOLUTION) -> dict:
    """Every numerical option of each model as compare runs them (the solvers' defaults, which
    compare does not change, with cells and the preset): metrics.json's "options"."""
    from fem2d.presets import PRESETS
    from fem2d.stepper import LinearSolver
    rad = _defaults(radial.solve, skip=("history", "profiles", "profile_rises", "profile_times", "frame_times",
                                        "heap", "heap_bins"))
    rad["cells"] = cells
    import fem2d
    fem = _defaults(fem2d.solve, skip=("profile_rises", "profile_times", "frame_times", "progress"))
    fem["resolution"] = resolution
    mesh = dict(PRESETS[resolution])
    fem["reuse_rate"] = mesh.pop("reuse_rate")      # the preset's, which solve's reuse_rate=None takes
    fem["mesh_lines"] = fem.pop("mesh", "conformal")  # fem2d.solve's mesh: how the mesh lines run
    fem["mesh"] = mesh                              # the preset's lines and growth
    ls = LinearSolver()
    fem["linear_solver"] = {"name": ls.name, **({"ordering": ls.ordering, "equilibrate": ls.equilibrate,
                                                 "pivot_threshold": ls.pivot_threshold} if ls.name == "superlu"
                                                else {"keep_ordering": ls.keep_ordering})}
    return {"radial": rad, "fem2d": fem}


def provenance() -> dict:
    """What makes a run reproducible (issue 18): the commit (from a git checkout) or the
    installed version, every dependency that changes a number, the CPU, the platform and the
    command line."""
    import importlib.metadata as md
    import sys
    commit, dirty = _git_commit()
    versions = {}
    for dist in ("ejecta", "numpy", "numba", "llvmlite", "scipy", "scikit-fem", "meshio", "pypardiso", "matplotlib",
                 "pyvista", "vtk"):
        try:
            versions[dist] = md.version(dist)
        except md.PackageNotFoundError:
            pass
    return {"commit": commit, "dirty": dirty, "version": radial.__version__, "python": platform.python_version(),
            "versions": versions, "cpu": _cpu(), "platform": platform.platform(), "command": list(sys.argv)}


def _have(module: str) -> bool:
    """Can the optional package be imported (not merely found: a broken install counts as absent)?"""
    import importlib
    try:
        importlib.import_module(module)
        return True
    except ImportError:
        return False


def run_scene(scene, out: Path, only=None, cells=200, resolution=DEFAULT_RESOLUTION, echo=print, revolve=0,
              force=False, timing=1) -> dict:
    """Run the models on a scene, print the summaries, write the outputs; returns metrics.

    only: "radial" (the paper variant), "radial_consistent" or "fem2d" (default all three: both
    radial variants and fem2d); resolution: fem2d's preset; timing: plain radial solves timed
    for each variant's wall time (the median; 1 by default, after an untimed first solve).
    The output folder follows the policy of compare.outputs: it must be new, empty or an
    earlier `compare run` output (force: or another compare command's)."""
    from .outputs import Staged, os_errors, signals_held
    if only not in (None,) + MODELS:
        raise UsageError(f"compare run --only {only!r}: it must be one of {', '.join(MODELS)}")
    staged = Staged(out, "run", force=force)           # refuses a folder that is not ours, before any work
    shown = staged.shown
    where = None
    try:
        run = compute(scene, only, cells, resolution, echo, timing)
        metrics = make_metrics(scene, run)
        with os_errors(shown, "; the previous outputs are unchanged" if staged.out.exists() else "; nothing was written"):
            write_outputs(staged.tmp, scene, run, metrics, revolve, echo)
            where = staged.commit(complete=metrics["complete"], echo=echo)
    except BaseException as e:
        with signals_held():                           # a second Ctrl-C cuts neither the clean-up nor its line short
            staged.discard()
            if not isinstance(e, OSError):
                if where is not None:                  # the stop came after the commit: the outputs are whole
                    kept = f"the outputs are complete in {where}"
                else:
                    kept = "its previous contents are unchanged" if staged.out.exists() else "nothing was written"
                why = "interrupted" if _signals.is_interrupt(e) else "the run did not finish"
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


@dataclasses.dataclass
class Run:
    """What `compare run` computed: each model's result, the notes, and whether fem2d was
    interrupted (then its result holds the frames up to the last finished step)."""

    results: dict
    notes: list
    interrupted: str | None = None
    pairs: list = dataclasses.field(default_factory=list)     # matched profiles (compare.match): radial, fem2d
    pairs_consistent: list = dataclasses.field(default_factory=list)   # radial_consistent, fem2d
    cells: int = 200                        # the radial resolution and the fem2d preset asked for
    resolution: str = DEFAULT_RESOLUTION

    @property
    def fem_done(self):
        """fem2d's result if it finished (an interrupted run has no crater, heap or comparison)."""
        return None if self.interrupted else self.results.get("fem2d")


def compute(scene, only, cells, resolution, echo=print, timing=1) -> Run:
    """Solve the models. The radial models first (the paper variant, then the consistent one):
    the breakdown time of the paper variant (of the consistent one with --only
    radial_consistent) sets the output times (profiles at 1/4, 1/2, 3/4 of it; frames over
    [0, tb] and, for fem2d, [0, 1.5 tb])."""
    radials = [m for m in RADIAL_VARIANTS if only in (None, m)]
    probe = radial.solve(radial_scene(scene, radials[0] if radials else "radial"), cells=cells)   # loads the kernel
    tb = probe.breakdown_time
    profile_times = [round(f * tb, 12) for f in (0.25, 0.5, 0.75)]
    run = Run(results={}, notes=[], cells=cells, resolution=resolution)
    for k, model in enumerate(radials):
        if k > 0:                  # its kernel's first call (compiling or loading it) is not timed: the probe was
            radial.solve(radial_scene(scene, model), cells=cells)      # the first variant's
        run.results[model] = _radial_run(radial_scene(scene, model), model, cells, tb, profile_times, timing, echo)
    if only in (None, "fem2d"):
        import fem2d
        try:
            f = fem2d.solve(scene, resolution=resolution, profile_times=profile_times,
                            frame_times=list(np.linspace(0.0, 1.5 * tb, N_FRAMES)))
        except fem2d.Interrupted as e:          # keep what was computed, marked incomplete
            _signals.acted()                    # errors while writing it are errors again (radial._signals)
            f = e.result
            run.interrupted = f"fem2d stopped at t = {f.breakdown_time:.6g} s after {f.steps} steps"
            echo(f"interrupted: {run.interrupted}; writing what was computed")
        echo(f.summary())
        run.results["fem2d"] = f
        run.notes += [f"fem2d: {n}" for n in f.notes]
    for model in radials:
        run.notes += [f"{model}: {n}" for n in run.results[model].notes]
    if scene["model.variant"] != "paper" and "radial" in run.results:
        run.notes.append(f"the scene sets model.variant = {scene['model.variant']!r}: the column 'radial' is the "
                         "paper variant all the same, 'radial_consistent' the consistent one")
    if run.interrupted:
        run.notes.insert(0, f"INCOMPLETE: interrupted ({run.interrupted}); no fem2d crater, heap or comparison")
    return run


def _radial_run(scene, model, cells, tb, profile_times, timing, echo):
    """One radial variant with its outputs: the wall time of `timing` plain solves, then a solve
    that keeps the histories, profiles, frames (over [0, tb], and the state at its own
    breakdown) and the heap."""
    values = scene.values
    wall = median_wall(lambda: radial.solve(scene, cells=cells), timing)
    r = radial.solve(scene, cells=cells, history=True, profiles=True, profile_times=profile_times,
                     frame_times=list(np.linspace(0.0, tb, N_FRAMES)), heap=True)
    r.wall_time = wall                    # the speed of the plain solve, outputs aside
    text = r.summary()
    echo(text.replace("radial model,", f"{MODEL_LABELS[model]} model,", 1) if model != "radial" else text)
    if not r.frames or r.frames[-1][0] < r.breakdown_time * (1 - 1e-9):
        st = r.state                                 # the medium at the end of the dome stage
        r.frames.append((r.breakdown_time, {k: st[k].copy() for k in ("r1", "r2", "v0", "tau0")}))
    for t, st in r.frames:
        st["p1"] = float(np.interp(t, r.history["time"], r.history["cavity_pressure"]))
        st["p2"] = values["ambient.pressure"]
    return r


def make_metrics(scene, run: Run) -> dict:
    """metrics.json: each model's block, the observations, the comparison (between the models,
    with the observed crater, Glasstone's curve and the empirical heap), provenance.

    "comparison" is the paper variant's (radial) against fem2d, with what belongs to no pair
    (Glasstone, the empirical heap, fem2d against the observed crater); "comparison_consistent"
    holds the same numbers for the consistent variant (radial_consistent against fem2d and the
    observed crater)."""
    from .match import compare_results, crater_shape, empirical_ejecta, glasstone_depth, glasstone_radius, heap_at
    values = scene.values
    H = values["charge.depth"]
    metrics = {"scene": scene.name}
    for name, res in run.results.items():
        metrics[name] = res.metrics()
        if name in RADIAL_VARIANTS:
            metrics[name]["variant"] = RADIAL_VARIANTS[name]
        if not (name == "fem2d" and run.interrupted):
            metrics[name].update(crater_shape(res, H))
    obs = values["observed.crater_radius"]
    if obs is not None:
        metrics["observed"] = {k.split(".", 1)[1]: values[k] for k in values
                               if k.startswith("observed.") and values[k] is not None}
    comp, cons = {}, {}
    done = {name: res for name, res in run.results.items() if not (name == "fem2d" and run.interrupted)}
    block = {"radial": comp, "fem2d": comp, "radial_consistent": cons}
    D_obs = values["observed.crater_depth"]
    for name in MODELS:
        if name in done and obs:
            block[name][f"{name}_vs_observed_rel_diff"] = metrics[name]["crater_radius_final"] / obs - 1.0
        if name in done and D_obs:
            block[name][f"{name}_depth_vs_observed_rel_diff"] = metrics[name]["crater_depth"] / D_obs - 1.0
    curve = values.get("medium.glasstone_curve")
    gl = glasstone_radius(curve, values["charge.energy"], H) if curve else None
    if gl is not None:
        comp["glasstone_radius"] = gl
    gd = glasstone_depth(curve, values["charge.energy"], H) if curve else None
    if gd is not None:
        comp["glasstone_depth"] = gd
    run.pairs, run.pairs_consistent = [], []
    if "radial" in done and "fem2d" in done:
        c, run.pairs = compare_results(done["radial"], done["fem2d"], scene)
        comp.update(c)
    if "radial_consistent" in done and "fem2d" in done:
        c, run.pairs_consistent = compare_results(done["radial_consistent"], done["fem2d"], scene)
        cons.update(c)
    # the heap at twice the crater radius against the empirical ejecta law (where the scene
    # has an observed crater radius and depth)
    if obs and D_obs:
        comp["empirical_heap_at_2R"] = float(empirical_ejecta(2 * obs, obs, D_obs))
        for name, res in done.items():
            block[name][f"{name}_heap_at_2R"] = heap_at(res, 2 * obs, 0.2 * obs)
    if comp:
        metrics["comparison"] = comp
    if cons:
        metrics["comparison_consistent"] = cons
    metrics["complete"] = run.interrupted is None
    if run.interrupted:
        metrics["interrupted"] = run.interrupted
    metrics["code_version"] = code_version()
    metrics["provenance"] = provenance()
    opts = numerical_options(run.cells, run.resolution)
    metrics["options"] = {m: opts["fem2d" if m == "fem2d" else "radial"] for m in run.results}
    metrics["scene_file"] = scene.path
    metrics["resolved_scene"] = scene.to_dict()
    return metrics


def write_outputs(folder: Path, scene, run: Run, metrics, revolve=0, echo=print):
    """Figures, VTK, metrics.json, report.md and scene.toml into folder (the staged one)."""
    from .report import render
    notes = list(run.notes)
    if run.interrupted:
        # Ctrl-C: the frames, metrics and report within 2 s; the figures (most of the writing
        # time: 7.6 of 8.2 s of a whole sand-404 run under cProfile) wait for a finished run
        fig = {}
        notes.append("figures not drawn: the run was interrupted")
    elif _have("matplotlib"):
        fig = _figures(folder, scene, run, metrics)
        fig.update(_view3d(folder, scene, run, notes, echo))
    else:
        fig = {}
        notes.append("figures not drawn: matplotlib is not installed (pip install '.[viz]')")
        echo(f"note: {notes[-1]}")
    if _have("meshio"):
        _vtk(folder, scene, run, revolve)
    else:
        notes.append("VTK not written: meshio is not installed (pip install '.[viz]')")
        echo(f"note: {notes[-1]}")
    write_json(folder / "metrics.json", metrics)
    atomic_write_text(folder / "report.md", render(metrics, fig, notes))
    atomic_write_text(folder / "scene.toml", f"# resolved scene, ejecta {radial.__version__}\n" + scene.to_toml())


def _figures(folder, scene, run, metrics) -> dict:
    """The report's figures: {key: (file name, caption)}. A curve for each model that ran:
    radial (paper), radial (consistent), fem2d."""
    from . import figures as figs
    values = scene.values
    H = values["charge.depth"]
    ff, ff_done = run.results.get("fem2d"), run.fem_done
    obs = values["observed.crater_radius"]
    title = f"{scene.name}: {scene.title}"
    ran = [m for m in MODELS if m in run.results]
    curves = [(run.results[m], figs.COLOURS[m], MODEL_LABELS[m]) for m in ran]
    done = [(ff_done if m == "fem2d" else run.results[m], figs.COLOURS[m], MODEL_LABELS[m]) for m in ran]
    fig = {}
    if run.pairs or run.pairs_consistent:
        matched = {p["label"] for p in run.pairs + run.pairs_consistent}
        series = [(MODEL_LABELS[m], figs.COLOURS[m], run.results[m].profiles) for m in ran]
        fig["profiles"] = (figs.profiles(series, H, folder / "profiles.png", title, labels=matched).name,
                           "Dome profiles of the models at apex rises H/6, H/3, H/2 over the initial ground")
    fig["histories"] = (figs.histories(curves, H, folder / "histories.png", title).name,
                        "Apex rise and apex velocity against time")
    fig["pressure"] = (figs.pressure(curves, folder / "pressure.png", title).name, "Cavity pressure against time")
    bars = []
    for res, col, name in done:
        if res is not None:
            bars += [(f"{name} R+", res.crater_radius, col), (f"{name} final", res.crater_radius_final, col)]
    if obs:
        bars.append(("observed", obs, figs.OBS))
    gl = metrics.get("comparison", {}).get("glasstone_radius")
    if gl is not None:
        bars.append((f"Glasstone ({values['medium.glasstone_curve']})", gl, "#7f7f7f"))
    fig["craters"] = (figs.craters(bars, folder / "craters.png", title).name, "Crater radii")
    first = next(r for r, _, _ in curves)
    fig["heap"] = (figs.heap(done, obs or first.crater_radius_final, values["observed.crater_depth"],
                             folder / "heap.png", title).name,
                   "Ejecta heap thickness against distance, with the empirical law 0.9 D (R/r)^3.86 beyond 1.8 R "
                   "(observed R and D where the scene has them)")
    if ff_done is not None and ff.breakdown_fields is not None:
        p, how = figs.fem_field(ff, folder / "fem2d_breakdown.png", f"{scene.name}: fem2d at breakdown", H)
        fig["fem_field"] = (p.name, f"The finite-element medium at breakdown, coloured by the accumulated plastic "
                                    f"shear strain on a log scale ({how})")
    return fig


def _view3d(folder, scene, run, notes, echo) -> dict:
    """view3d.png: the dome at breakdown and the final crater with its heap of each model,
    revolved about the axis (compare.view3d, pyvista off screen); a note where it cannot be
    drawn (no pyvista, no OpenGL)."""
    from .view3d import render_3d
    done = {MODEL_LABELS[m]: run.results[m] for m in MODELS if m in run.results}
    try:
        p = render_3d(done, scene["charge.depth"], folder / "view3d.png", f"{scene.name}: {scene.title}")
    except Exception as e:                 # no pyvista or no OpenGL: the numbers and the other figures stand
        notes.append(f"3D view not drawn: {e}")
        echo(f"note: {notes[-1]}")
        return {}
    return {"view3d": (p.name, "The dome at breakdown and the final crater with its ejecta heap, each model's "
                               "profiles revolved about the charge's axis, coloured by height / H (pyvista)")}


def _vtk(folder, scene, run, revolve):
    """The frames of each radial variant (radial.pvd, radial_consistent.pvd; revolved into 3D
    if asked), fem2d's frames (an interrupted run: up to the last finished step) and the final
    ground of each finished model (<model>_crater.vtu)."""
    from .vtk import write_fem_result, write_profile, write_radial_series
    H = scene["charge.depth"]
    ff = run.results.get("fem2d")
    for model in RADIAL_VARIANTS:
        rr = run.results.get(model)
        if rr is not None:
            write_radial_series(rr.theta, rr.frames, H, folder, model, revolve=revolve)
            x, z = final_ground(rr, H)
            write_profile(folder / f"{model}_crater.vtu", x, z, {"height": z})
    if ff is not None:
        write_fem_result(ff, folder, "fem2d")
        if run.fem_done is not None:
            x, z = final_ground(ff, H)
            write_profile(folder / "fem2d_crater.vtu", x, z, {"height": z})
    from .vtk import write_paraview_script      # the series side by side in ParaView (pvpython / pvbatch)
    write_paraview_script(folder, {m: f"{m}.pvd" for m in (*RADIAL_VARIANTS, "fem2d") if m in run.results}, H)
