"""The report's figures (matplotlib's object API, whatever the backend; pyvista off screen for the FEM
field)."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .match import empirical_ejecta

__all__ = ["plot_profiles", "plot_rise", "plot_apex_velocity", "plot_pressure", "plot_craters", "plot_heap",
           "plot_fem_field", "profiles", "histories", "pressure", "craters", "heap", "fem_field", "save"]

RAD, FEM, OBS = "#1f77b4", "#d62728", "#2ca02c"
RADC = "#ff7f0e"                                   # the radial model's consistent variant
COLOURS = {"radial": RAD, "radial_consistent": RADC, "fem2d": FEM}


class _ObjectAPI:
    """The few pyplot calls the figures make, through matplotlib's object API: each figure is
    a matplotlib.figure.Figure that belongs to no backend and is saved by its own canvas, so
    that the process's backend (a notebook's inline plots, a user's GUI) is never switched or
    touched, and no figure is left open in pyplot's registry."""

    @staticmethod
    def subplots(*args, **kw):
        from matplotlib.figure import Figure
        fig = Figure(**{k: kw.pop(k) for k in ("figsize", "dpi", "layout") if k in kw})
        return fig, fig.subplots(*args, **kw)

    @staticmethod
    def get_cmap(name):
        import matplotlib
        return matplotlib.colormaps[name]

    @staticmethod
    def close(fig):
        pass


def pyplot():
    """The figures' drawing calls (subplots, get_cmap, close), through the object API: never
    matplotlib.use(), never pyplot (issue 18)."""
    return _ObjectAPI


def save(fig, path):
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")        # the temporary name of compare.outputs
    try:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format=path.suffix[1:] or "png")
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        pyplot().close(fig)
    return path


def _umask():
    m = os.umask(0)
    os.umask(m)
    return m


def legend(ax, **kw):
    """ax.legend(**kw) where something is labelled (a camouflet's figure may have no curve:
    matplotlib would warn "No artists with labels found")."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kw)


def _series(results):
    """[(result, colour, label)] of a mapping {label: result} (the model names radial,
    radial_consistent and fem2d get the models' colours and labels) or of such triples."""
    from .names import MODEL_LABELS
    if isinstance(results, dict):
        out, spare = [], iter(["#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22"])
        for name, r in results.items():
            out.append((r, COLOURS.get(name) or next(spare, "k"), MODEL_LABELS.get(name, name)))
        return out
    return list(results)


def _axes(ax, figsize):
    """The Axes to draw into: the caller's, or a new figure's. Where the caller's process has
    imported pyplot (a notebook, a script that uses it), the new figure is pyplot's, so that
    it shows as the user's other figures do (inline in a notebook), on the backend as it is;
    elsewhere a figure of the object API that belongs to no backend."""
    if ax is None:
        import sys
        plt = sys.modules.get("matplotlib.pyplot")
        fig, ax = (plt or pyplot()).subplots(figsize=figsize)
    return ax


def plot_profiles(results, H, ax=None, labels=None):
    """Dome profiles of each result at the apex rises H/6, H/3, H/2 over the initial ground
    (the results' `profiles`, x and z in units of H). results: {label: result}; labels: the
    rises to draw (default all H/n ones). Returns the Axes (a new figure's when ax is None)."""
    return _draw_profiles(_axes(ax, (8, 4.2)), [(name, col, r.profiles) for r, col, name in _series(results)],
                          H, labels)


def _draw_profiles(ax, series, H, labels=None):
    styles = ["-", "--", ":"]
    rises = sorted({p.label for _, _, ps in series for p in ps if p.label.startswith("H/")
                    and (labels is None or p.label in labels)}, key=lambda lab: -int(lab[2:]))
    xmax = 0.0
    for k, lab in enumerate(rises):
        ls = styles[k % 3]
        for name, col, ps in series:
            for pr in (q for q in ps if q.label == lab):
                o = np.argsort(pr.x)
                x, z = np.asarray(pr.x, float)[o], np.asarray(pr.z, float)[o]
                ax.plot(x / H, z / H, ls, color=col,
                        label=f"{name}, rise {lab} (t = {pr.time * 1e3:.3g} ms)" if pr.time < 0.1 else
                        f"{name}, rise {lab} (t = {pr.time:.3g} s)")
                up = np.flatnonzero(z > 0.01 * max(float(np.max(z)), 1e-300))
                if up.size:
                    xmax = max(xmax, float(x[up.max()]))
    ax.axhline(0.0, color="k", lw=0.8)
    ax.text(0.02, 0.01, "initial ground", transform=ax.get_yaxis_transform(), fontsize=8)
    ax.set_xlim(0, max(1.2 * xmax / H, 1.0))
    ax.set_xlabel("distance from the axis x / H")
    ax.set_ylabel("surface height z / H")
    legend(ax, fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    return ax


def profiles(series, H, path, title, labels=None):
    """profiles.png: series [(name, colour, profiles)] (plot_profiles)."""
    fig, ax = pyplot().subplots(figsize=(8, 4.2))
    _draw_profiles(ax, series, H, labels)
    ax.set_title(title)
    return save(fig, path)


def plot_rise(results, H, ax=None):
    """Apex rise / H against time of each result with a history (dotted: its breakdown).
    results: {label: result}; returns the Axes."""
    ax = _axes(ax, (5, 3.8))
    for r, col, name in _series(results):
        if r is not None and r.history is not None:
            ax.plot(r.history["time"], np.asarray(r.history["apex_rise"]) / H, color=col, label=name)
            ax.axvline(r.breakdown_time, color=col, ls=":", lw=0.8)
    return _finish(ax, "apex rise / H")


def plot_apex_velocity(results, ax=None):
    """Apex velocity [m/s] against time of each result with a history (dotted: its breakdown)."""
    ax = _axes(ax, (5, 3.8))
    for r, col, name in _series(results):
        if r is not None and r.history is not None:
            ax.plot(r.history["time"], r.history["apex_velocity"], color=col, label=name)
            ax.axvline(r.breakdown_time, color=col, ls=":", lw=0.8)
    return _finish(ax, "apex velocity [m/s]")


def _finish(ax, ylabel):
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    legend(ax, fontsize=8)
    return ax


def histories(curves, H, path, title):
    """histories.png: apex rise and apex velocity; curves [(result or None, colour, name)]."""
    fig, ax = pyplot().subplots(1, 2, figsize=(10, 3.8))
    plot_rise(curves, H, ax=ax[0])
    plot_apex_velocity(curves, ax=ax[1])
    fig.suptitle(title + " (dotted: breakdown)", fontsize=10)
    return save(fig, path)


def _log_axes(ax, xlabel, ylabel, plain=False):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_yscale("log")
    if plain:                                       # 2, 3, 5, 10, 20 rather than 2 x 10^0 ...
        from matplotlib.ticker import FuncFormatter
        f = FuncFormatter(lambda y, _: f"{y:g}")
        ax.yaxis.set_major_formatter(f)
        ax.yaxis.set_minor_formatter(f)
        ax.tick_params(axis="y", which="minor", labelsize=7)
    ax.grid(alpha=0.3, which="both")
    legend(ax, fontsize=8)
    return ax


def plot_pressure(results, ax=None):
    """Cavity pressure [kPa] against time (log scale) of each result with a history."""
    ax = _axes(ax, (6, 3.8))
    for r, col, name in _series(results):
        if r is not None and r.history is not None:
            ax.plot(r.history["time"], np.asarray(r.history["cavity_pressure"]) / 1e3, color=col, label=name)
    return _log_axes(ax, "time [s]", "cavity pressure [kPa]", plain=True)


def pressure(curves, path, title):
    """pressure.png; curves [(result or None, colour, name)]."""
    fig, ax = pyplot().subplots(figsize=(6, 3.8))
    plot_pressure(curves, ax=ax)
    ax.set_title(title, fontsize=10)
    return save(fig, path)


def plot_craters(results, observed=None, glasstone=None, ax=None):
    """Bars of each result's crater radius R+ and final radius, with the observed radius and
    Glasstone's (if given, m). results: {label: result}; returns the Axes."""
    bars = []
    for r, col, name in _series(results):
        if r is not None:
            bars += [(f"{name} R+", r.crater_radius, col), (f"{name} final", r.crater_radius_final, col)]
    if observed:
        bars.append(("observed", observed, OBS))
    if glasstone:
        bars.append(("Glasstone", glasstone, "#7f7f7f"))
    return _draw_bars(_axes(ax, (7, 3.6)), bars)


def _draw_bars(ax, entries):
    vals = [e[1] for e in entries]
    ax.bar(range(len(vals)), vals, color=[e[2] for e in entries])
    for i, v in enumerate(vals):
        ax.text(i, v, f"{v:.3g}", ha="center", va="bottom", fontsize=8)
    ax.set_xticks(range(len(vals)))
    ax.set_xticklabels([e[0] for e in entries], rotation=20, ha="right", fontsize=8)
    ax.set_ylabel("crater radius [m]")
    ax.grid(alpha=0.3, axis="y")
    return ax


def craters(entries, path, title):
    """craters.png: bars of entries (label, value [m], colour)."""
    fig, ax = pyplot().subplots(figsize=(7, 3.6))
    _draw_bars(ax, entries)
    ax.set_title(title, fontsize=10)
    return save(fig, path)


def plot_heap(results, R=None, D=None, ax=None):
    """Ejecta heap thickness against distance of each result with a heap (solved with
    heap=True), with the empirical law 0.9 D (R/r)^3.86 beyond 1.8 R where the crater radius R
    and depth D are given (m). Returns the Axes."""
    ax = _axes(ax, (7, 3.8))
    top = 0.0
    for r, col, name in _series(results):
        if r is None or r.heap_x is None:
            continue
        ax.plot(r.heap_x, r.heap_h, color=col, label=name)
        top = max(top, float(r.heap_x[-1]))
    if R and D:
        xs = np.linspace(1.8 * R, max(top, 4 * R), 200)
        ax.plot(xs, empirical_ejecta(xs, R, D), color=OBS, ls="--",
                label=f"0.9 D (R/r)^3.86 (R = {R:.3g} m, D = {D:.3g} m)")
    return _log_axes(ax, "distance from the epicentre [m]", "heap thickness [m]")


def heap(curves, R_ref, D_ref, path, title):
    """heap.png; curves [(result or None, colour, name)]."""
    fig, ax = pyplot().subplots(figsize=(7, 3.8))
    plot_heap(curves, R_ref, D_ref, ax=ax)
    ax.set_title(title, fontsize=10)
    return save(fig, path)


def fem_field(fem, path, title, H):
    """The FEM medium at breakdown around the dome (r < 3 H, z > -2.5 H) coloured by the
    plastic strain: pyvista off screen, or matplotlib where no OpenGL is at hand.
    Returns (path, how)."""
    fr = fem.breakdown_fields
    try:
        return _fem_field_pyvista(fr, path, title, H), "pyvista"
    except Exception as e:       # no EGL / OSMesa on this machine
        reason = f"{type(e).__name__}: {e}"
    return _fem_field_mpl(fr, path, title, H), f"matplotlib (pyvista unavailable: {reason[:80]})"


def _fem_field_pyvista(fr, path, title, H):
    from .view3d import _check_window, _import_pyvista, _quiet_vtk
    pv = _import_pyvista()
    from .vtk import fem_frame_mesh
    grid = pv.from_meshio(fem_frame_mesh(fr)).clip_box([3 * H, 1e9, -1e9, 1e9, -1, 1], invert=True)
    grid = grid.clip_box([-1e9, 1e9, -1e9, -2.5 * H, -1, 1], invert=True)
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")        # the temporary name of compare.outputs
    with _quiet_vtk():                       # the X-server probe before EGL; VTK's setting put back after
        p = pv.Plotter(off_screen=True, window_size=(1100, 800))
        try:
            _check_window(p)
            # a log scale: the strain runs from 1e-3 at the edge of the plastic zone to a few at the
            # cavity wall; the elastic material (no plastic strain) takes the lowest colour
            gp = np.asarray(grid.cell_data["plastic_strain"], float)
            grid.cell_data["log10 plastic strain"] = np.log10(np.maximum(gp, 1e-3))
            top = float(np.log10(max(np.max(gp), 1e-2))) if gp.size else 0.0
            p.add_mesh(grid, scalars="log10 plastic strain", cmap="viridis", show_edges=grid.n_cells < 3000,
                       edge_color="#444444", line_width=0.3, clim=(-3.0, top),
                       scalar_bar_args=dict(title="log10 plastic strain\n(-3: elastic)", vertical=True,
                                            position_x=0.86, position_y=0.2, height=0.6, width=0.05,
                                            title_font_size=14, label_font_size=12, fmt="%.2g"))
            p.add_text(title, font_size=9)
            p.show_bounds(xtitle="r [m]", ytitle="z [m]", ztitle="", location="outer", ticks="outside",
                          font_size=10, n_zlabels=0, fmt="%.3g")
            p.view_xy()
            p.reset_camera()
            p.screenshot(str(tmp))
            os.replace(tmp, path)
        finally:
            p.close()
            tmp.unlink(missing_ok=True)
    return path


def plot_fem_field(fem, H, ax=None):
    """The finite-element medium at breakdown around the dome (r < 3 H, z > -2.5 H), coloured
    by the accumulated plastic shear strain on a log scale (matplotlib). fem: a fem2d result
    with breakdown_fields. Returns the Axes."""
    if getattr(fem, "breakdown_fields", None) is None:
        raise ValueError("plot_fem_field: the result has no breakdown fields (an interrupted or failed run)")
    return _draw_fem_field(_axes(ax, (9, 5)), fem.breakdown_fields, H)


def _draw_fem_field(ax, fr, H):
    from matplotlib.tri import Triangulation
    dl = fr["doflocs"]
    nv = dl.shape[1] - fr["ub_facet"].shape[1]
    tri = Triangulation(dl[0, :nv], dl[1, :nv], fr["t"].T)
    c = ax.tripcolor(tri, facecolors=np.log10(np.maximum(fr["gp"], 1e-3)), cmap="viridis", vmin=-3.0)
    ax.figure.colorbar(c, ax=ax, label="log10 accumulated plastic shear strain (below -3: elastic)")
    ax.set_aspect("equal")
    ax.set_xlim(0, 3 * H)
    ax.set_ylim(-2.5 * H, 0.8 * H)
    ax.set_xlabel("r [m]")
    ax.set_ylabel("z [m]")
    return ax


def _fem_field_mpl(fr, path, title, H):
    fig, ax = pyplot().subplots(figsize=(9, 5))
    _draw_fem_field(ax, fr, H)
    ax.set_title(title, fontsize=10)
    return save(fig, path)
