"""A rendered 3D view of each model's dome at breakdown and final crater (pyvista, off screen).

``render_3d(results, H, path)`` revolves two profiles of every result about the vertical axis
and renders them in one image, one row per model:

- left, the dome at breakdown: the ground surface at the end of the dome stage (the radial
  model's rays, x = r2 sin(theta), z = r2 cos(theta) - H, flat ground beyond theta0; fem2d's
  surface nodes of the mesh at breakdown), or, for a result that has neither, its dome
  profile at the largest apex rise;
- right, the final crater and heap: radial.ballistics.final_ground (the cone or the slumped
  cone, then the heap).

Both are drawn out to max(2.5 R_final, 3 H) from the axis, coloured by the height z / H on one
colour scale for all panels, and seen from above at an angle with the same camera everywhere.
Heights are drawn true to scale unless the relief is too flat to see (then every panel is
exaggerated by the same factor and the panel text says so).

pyvista (and VTK) are imported only when the function runs; without them, or without a
working OpenGL (EGL or OSMesa where there is no X server), it raises View3DUnavailable and
writes nothing. The image is written under a temporary name in the same folder and moved
into place; nothing is left behind on any failure.
"""
from __future__ import annotations

import contextlib
import ctypes
import math
import os
from pathlib import Path

import numpy as np

__all__ = ["render_3d", "View3DUnavailable", "dome_profile", "ground_profile"]

ROW_HEIGHT = 430          # pixels per model row (default image size)
TITLE_HEIGHT = 70         # pixels of the title band
WIDTH = 1200
CMAP = "RdBu_r"           # diverging about the initial ground: blue below, red above
ELEVATION_DEG = 28.0      # the camera above the horizontal
AZIMUTH_DEG = -60.0
FLAT = 0.08               # relief below this fraction of the drawn radius is exaggerated


class View3DUnavailable(RuntimeError):
    """pyvista/VTK or a working OpenGL is not available: no 3D view can be rendered."""


# ------------------------------------------------------------------------------ the profiles

def dome_profile(result, H):
    """The ground surface at the end of the dome stage of a result, (x, z, how): the radial
    model's state (rays), fem2d's mesh at breakdown, else the dome profile at the largest rise."""
    state, theta = getattr(result, "state", None), getattr(result, "theta", None)
    if isinstance(state, dict) and "r2" in state and theta is not None:
        th = np.asarray(theta, float)
        r2 = np.asarray(state["r2"], float)
        return r2 * np.sin(th), r2 * np.cos(th) - H, "state"
    mesh = getattr(result, "breakdown_mesh", None)
    if mesh is not None and "surface" in getattr(mesh, "boundaries", {}):
        f = mesh.boundaries["surface"]
        dl = np.asarray(mesh.doflocs, float)
        nv = mesh.nvertices
        idx = np.unique(np.concatenate([mesh.facets[:, f].ravel(), nv + np.asarray(f)])) \
            if dl.shape[1] > nv else np.unique(mesh.facets[:, f].ravel())
        o = np.argsort(dl[0, idx], kind="stable")
        return dl[0, idx][o], dl[1, idx][o], "mesh"
    profiles = list(getattr(result, "profiles", None) or [])
    if profiles:
        p = max(profiles, key=lambda q: (float(q.rise), float(q.time)))
        return np.asarray(p.x, float), np.asarray(p.z, float), f"profile {p.label}"
    raise ValueError("no dome at breakdown: the result has no state, breakdown mesh or dome profiles")


def ground_profile(result, H):
    """The final ground (crater, then heap) of a result: radial.ballistics.final_ground."""
    from radial.ballistics import final_ground
    x, z = final_ground(result, H)
    return np.asarray(x, float), np.asarray(z, float)


def _clip(x, z, xmax):
    """The profile from the axis out to xmax: points beyond it dropped (the last one
    interpolated at xmax), flat initial ground added out to xmax where the profile ends sooner."""
    x, z = np.asarray(x, float), np.asarray(z, float)
    ok = np.isfinite(x) & np.isfinite(z)
    x, z = x[ok], z[ok]
    if x.size == 0:
        raise ValueError("an empty profile")
    if x[0] > 0.0:
        x, z = np.concatenate([[0.0], x]), np.concatenate([[z[0]], z])
    out = np.flatnonzero(x > xmax)
    if out.size:
        j = int(out[0])
        if j == 0:
            return np.array([0.0, xmax]), np.array([z[0], z[0]])
        zj = z[j - 1] + (z[j] - z[j - 1]) * (xmax - x[j - 1]) / (x[j] - x[j - 1])
        return np.concatenate([x[:j], [xmax]]), np.concatenate([z[:j], [zj]])
    if x[-1] < xmax:
        x, z = np.concatenate([x, [xmax]]), np.concatenate([z, [0.0]])
    return x, z


def _revolve(pv, x, z, sectors, scale):
    """The surface of revolution of the profile (x >= 0, z) about the z axis, as PolyData:
    quads between neighbouring rings, triangles round the axis (one point on it), facing up;
    the point field "height" holds the true z (the geometry's z is multiplied by scale)."""
    keep = np.concatenate([[True], (np.diff(x) != 0) | (np.diff(z) != 0)])     # no repeated points
    x, z = x[keep], z[keep]
    phi = np.linspace(0.0, 2.0 * math.pi, sectors, endpoint=False)
    on_axis = x[0] == 0.0
    xr, zr = (x[1:], z[1:]) if on_axis else (x, z)
    m = xr.size
    pts = np.empty((m, sectors, 3))
    pts[..., 0] = xr[:, None] * np.cos(phi)[None, :]
    pts[..., 1] = xr[:, None] * np.sin(phi)[None, :]
    pts[..., 2] = zr[:, None] * scale
    pts = pts.reshape(-1, 3)
    height = np.repeat(zr, sectors)
    first = 0
    if on_axis:
        pts = np.vstack([[0.0, 0.0, z[0] * scale], pts])
        height = np.concatenate([[z[0]], height])
        first = 1
    ring = first + np.arange(m)[:, None] * sectors + np.arange(sectors)[None, :]      # (m, sectors)
    nxt = np.roll(ring, -1, axis=1)
    a, b, c, d = ring[:-1], ring[1:], nxt[1:], nxt[:-1]                                # outward, then round
    quads = np.stack([np.full(a.shape, 4), a, b, c, d], axis=-1).reshape(-1)
    faces = [quads]
    if on_axis:
        faces.insert(0, np.stack([np.full(sectors, 3), np.zeros(sectors, int), ring[0], nxt[0]], axis=-1).reshape(-1))
    surf = pv.PolyData(pts, np.concatenate(faces).astype(np.int64))
    surf.point_data["height"] = height
    return surf


# ------------------------------------------------------------------------------ the texts

def _ms(t):
    return f"{t * 1e3:.3g} ms" if t < 0.1 else f"{t:.3g} s"


def _dome_text(label, res, H, how):
    outcome = getattr(res, "outcome", "")
    what = "dome at breakdown" if outcome in ("ejection", "fallback") else \
        f"end of the dome stage ({outcome})" if outcome else "dome"
    bits = []
    t, rise = getattr(res, "breakdown_time", None), getattr(res, "apex_rise", None)
    if how.startswith("profile"):
        what = f"dome, {how}"
    elif t is not None and rise is not None:
        bits.append(f"t = {_ms(float(t))}, apex rise {float(rise) / H:.2f} H")
    return "\n".join([f"{label}: {what}"] + bits)


def _ground_text(label, res, H):
    Rf = float(getattr(res, "crater_radius_final", 0.0) or 0.0)
    if Rf > 0:
        from radial.ballistics import cone_depth
        D = cone_depth(res, H)
        line = f"R = {Rf:.3g} m ({Rf / H:.2f} H), depth {D / H:.2f} H"
        if getattr(res, "heap_x", None) is None:
            line += ", no heap computed"
        return f"{label}: final crater and heap\n{line}"
    return f"{label}: no crater ({getattr(res, 'outcome', 'no crater')})"


# ------------------------------------------------------------------------------ VTK set-up

@contextlib.contextmanager
def _quiet_vtk():
    """VTK's warnings off while the render window is made and rendered: without a display
    VTK tries an X window first and warns "bad X server connection" before it falls back to
    EGL or OSMesa. The previous setting is put back."""
    from vtkmodules.vtkCommonCore import vtkObject
    before = vtkObject.GetGlobalWarningDisplay()
    vtkObject.GlobalWarningDisplayOff()
    try:
        yield
    finally:
        vtkObject.SetGlobalWarningDisplay(before)


def _osmesa_loadable():
    for name in ("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so", "libOSMesa.dylib"):
        try:
            ctypes.CDLL(name)
            return True
        except OSError:
            continue
    return False


def _check_window(plotter):
    """VTK falls back to OSMesa when neither a display nor EGL works, and crashes the process
    on the first render if libOSMesa is missing: refuse that case before rendering."""
    name = type(plotter.ren_win).__name__
    if name == "vtkOSOpenGLRenderWindow" and not _osmesa_loadable():
        raise View3DUnavailable("no OpenGL for off-screen rendering: no display, EGL does not work and "
                                "libOSMesa is not installed (e.g. apt-get install libosmesa6)")


def _import_pyvista():
    try:
        import pyvista as pv
    except ImportError as e:
        raise View3DUnavailable(f"pyvista is not installed (pip install '.[viz]'): {e}") from e
    return pv


# ------------------------------------------------------------------------------ the figure

def render_3d(results: dict, H: float, path, title: str = "", sectors: int = 72, *,
              size: tuple[int, int] | None = None) -> Path:
    """Render each model's dome at breakdown and final crater and heap as surfaces of
    revolution into one PNG at path: one row per model (results: an ordered mapping
    {model label: result of radial.solve or fem2d.solve}), two columns, a title and a common
    colour scale of the height z / H. sectors: the divisions of the revolution; size: (width,
    height) in pixels (default 1200 x (70 + 430 per model)). Returns the path.

    Raises View3DUnavailable without pyvista or a working OpenGL, ValueError for results
    that give no profile; in every failure nothing is left at path's temporary name (and an
    existing file at path is left as it was)."""
    path = Path(path)
    if not isinstance(results, dict) or not results:
        raise ValueError("render_3d: results must be a non-empty mapping {model label: result}")
    if not (isinstance(H, (int, float)) and H > 0 and math.isfinite(H)):
        raise ValueError(f"render_3d: H = {H!r} must be a positive depth")
    if isinstance(sectors, bool) or not isinstance(sectors, int) or sectors < 8:
        raise ValueError(f"render_3d: sectors = {sectors!r} must be an integer >= 8")
    H = float(H)

    # the profiles (before any VTK: a bad result fails here)
    rows = []
    for label, res in results.items():
        try:
            dome = dome_profile(res, H)
            ground = ground_profile(res, H)
        except (AttributeError, TypeError, ValueError, KeyError) as e:
            raise ValueError(f"render_3d: no dome or final ground in results[{label!r}] "
                             f"({type(res).__name__}): {e}") from e
        rows.append((str(label), res, dome, ground))
    Rmax = max(float(getattr(r, "crater_radius_final", 0.0) or 0.0) for _, r, _, _ in rows)
    xmax = max(2.5 * Rmax, 3.0 * H)
    clipped = [(_clip(d[0], d[1], xmax), _clip(*g, xmax)) for _, _, d, g in rows]
    zs = np.concatenate([np.concatenate([a[1], b[1]]) for a, b in clipped])
    zlim = max(float(np.max(np.abs(zs))) / H, 0.05)
    relief = float(np.max(zs) - np.min(zs))
    scale = 1.0
    if relief < FLAT * xmax:                      # too flat to see from the camera's angle
        want = 2.5 * FLAT * xmax / max(relief, 1e-12 * xmax)
        scale = float(max([s for s in (2, 5, 10, 20, 50, 100) if s <= want], default=2))
    exag = f" (heights x{scale:g})" if scale != 1.0 else ""

    pv = _import_pyvista()
    n = len(rows)
    width, height = size if size is not None else (WIDTH, TITLE_HEIGHT + ROW_HEIGHT * n)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")   # compare.outputs' temporary name
    plotter = None
    try:
        with _quiet_vtk():
            plotter = pv.Plotter(off_screen=True, window_size=(int(width), int(height)), shape=(n + 1, 2),
                                 groups=[(0, np.s_[:])], row_weights=[TITLE_HEIGHT] + [ROW_HEIGHT] * n,
                                 border=False, lighting="three lights")
            _check_window(plotter)
            plotter.set_background("white")
            mapper = None
            for i, ((label, res, dome, _), (dxz, gxz)) in enumerate(zip(rows, clipped)):
                texts = (_dome_text(label, res, H, dome[2]) + exag, _ground_text(label, res, H) + exag)
                for j, (xz, text) in enumerate(((dxz, texts[0]), (gxz, texts[1]))):
                    plotter.subplot(i + 1, j)
                    surf = _revolve(pv, xz[0], xz[1], sectors, scale)
                    surf.point_data["height"] = surf.point_data["height"] / H
                    actor = plotter.add_mesh(surf, scalars="height", cmap=CMAP, clim=(-zlim, zlim),
                                             smooth_shading=True, show_scalar_bar=False)
                    mapper = actor.mapper
                    plotter.add_text(text, position="upper_left", font_size=10, color="black")
                    _camera(plotter, xmax, 0.25 * (float(np.min(zs)) + float(np.max(zs))) * scale)
            plotter.subplot(0, 0)
            head = title or "3D view"
            import textwrap                      # left of the colour bar (62% of the width), three lines at most
            text = textwrap.wrap(f"{head}: surfaces of revolution about the charge's axis, out to "
                                 f"{xmax / H:.2g} H{exag}", width=int(0.6 * width / 9))
            plotter.add_text("\n".join(text[:3]), position="upper_left", font_size=10, color="black")
            plotter.add_scalar_bar(title="height z / H", mapper=mapper, n_labels=5, fmt="%.2f", color="black",
                                   vertical=False, position_x=0.62, position_y=0.12, width=0.34, height=0.7,
                                   title_font_size=13, label_font_size=11)
            bar = plotter.scalar_bars["height z / H"]
            bar.SetTextPositionToPrecedeScalarBar()          # the labels under the bar, the title above
            img = plotter.screenshot(None, return_img=True)
        img = np.asarray(img)
        if img.ndim != 3 or img.shape[0] * img.shape[1] == 0 or np.all(img == img.reshape(-1, img.shape[-1])[0]):
            raise View3DUnavailable("the off-screen render gave a blank image (no working OpenGL?)")
        from PIL import Image
        Image.fromarray(np.ascontiguousarray(img)).save(tmp, format="PNG")
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    finally:
        if plotter is not None:
            plotter.close()
    return path


def _camera(plotter, xmax, zc):
    """The same view in every panel: from above at ELEVATION_DEG, looking at the axis at the
    height zc (a little below the ground when the crater is deeper than the dome is high)."""
    el, az = math.radians(ELEVATION_DEG), math.radians(AZIMUTH_DEG)
    d = 2.95 * xmax
    cam = plotter.camera
    cam.focal_point = (0.0, 0.0, zc)
    cam.position = (d * math.cos(el) * math.cos(az), d * math.cos(el) * math.sin(az), zc + d * math.sin(el))
    cam.up = (0.0, 0.0, 1.0)
    cam.view_angle = 30.0
    plotter.renderer.ResetCameraClippingRange()
