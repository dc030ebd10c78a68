"""VTK output for ParaView-like tools: .vtu frames (meshio) and a .pvd index with real times.

Every file is written to a temporary name and moved into place; the .pvd lists only frames
that exist, so an interrupted series is still a valid one.

The radial frames are drawn within a window about the dome: each ray ends where it crosses
the distance VIEW_WINDOW * H (4 H) from the axis, if it reaches that far. The rays near
theta0 graze the ground and reach far past the dome (sand-404, theta0 = 89.5 deg: to 115 H =
8.9 m from the axis for a charge 7.8 cm deep), so that with the whole rays ParaView's first
view (fitted to the data's bounds) showed the dome as a sliver; now the bounds are
x in [0, 4 H], z in [-H, the dome's top]. Nothing is cut silently: on every node and cell of
a ray cut there the field "clipped" is 1 (0 elsewhere), "ray_r2" is the whole ray's outer
radius r2 and "drawn_fraction" the part of r2 - r1 drawn; the fields at the drawn nodes are
those of the whole ray (v_r = Q / r^2, the pressure of (3.5) with s over r1..r2). Each
frame's FieldData (ParaView: the Information panel) has view_window_H, view_window_m,
rays_clipped and rays, the .vtu and .pvd a comment saying the same. The cut part is the
medium beyond the window (the far ends of the grazing rays), whose state follows from r1, r2,
v0 there; the whole rays are written with window=None (radial_frame_mesh,
write_radial_series), and the crater profiles, figures and metrics are never windowed. The
window was chosen over "whole rays plus a flag" because ParaView fits its first view to all
the data, flagged or not: only geometry inside the window gives a first view of the dome.

write_paraview_script writes open_in_paraview.py beside the .pvd files: a pvpython/pvbatch
script that opens the series side by side on linked cameras looking at the dome (pvbatch:
and saves paraview_view.png).
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from radial import equations as eq

from .outputs import atomic_write_text

__all__ = ["write_pvd", "fem_frame_mesh", "write_fem_series", "write_fem_result", "radial_frame_mesh",
           "write_radial_series", "write_profile", "write_paraview_script", "VIEW_WINDOW", "PARAVIEW_SCRIPT",
           "PARAVIEW_FIELDS", "PARAVIEW_SERIES"]

# the radial frames: rays drawn to this distance from the axis at most, in units of H (module docstring)
VIEW_WINDOW = 4.0


def write_pvd(path, entries, comment=""):
    """A .pvd collection: entries of (time, file name relative to the .pvd)."""
    lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">']
    if comment:
        lines.append(f"<!-- {comment.replace('--', '- -')} -->")
    lines.append("  <Collection>")
    for t, name in entries:
        lines.append(f'    <DataSet timestep="{float(t)!r}" group="" part="0" file={quoteattr(str(name))}/>')
    lines += ["  </Collection>", "</VTKFile>", ""]
    atomic_write_text(path, "\n".join(lines))


def _write_vtu(path, mesh, comment=""):
    """meshio's .vtu, with mesh.field_data as the file's FieldData (meshio's writer leaves it
    out) and comment as an XML comment."""
    import meshio
    path = Path(path)
    tmp = path.with_name(f".{path.name}.part.vtu")
    meshio.write(tmp, mesh, file_format="vtu")
    extra = _field_data_xml(getattr(mesh, "field_data", None) or {})
    if comment:
        extra = f"<!-- {comment.replace('--', '- -')} -->\n" + extra
    if extra:
        text = tmp.read_bytes()
        tag = b"<UnstructuredGrid>"
        at = text.index(tag) + len(tag)
        tmp.write_bytes(text[:at] + b"\n" + extra.encode("utf-8").rstrip(b"\n") + text[at:])
    os.replace(tmp, path)


def _field_data_xml(field_data):
    """<FieldData> of numeric arrays, in ascii (VTK reads it beside meshio's binary arrays)."""
    if not field_data:
        return ""
    out = ["<FieldData>"]
    for name, val in field_data.items():
        a = np.atleast_1d(np.asarray(val))
        if a.dtype.kind in "iub":
            typ, txt = "Int64", " ".join(str(int(v)) for v in a.ravel())
        else:
            typ, txt = "Float64", " ".join(repr(float(v)) for v in a.ravel())
        out.append(f'<DataArray type="{typ}" Name={quoteattr(str(name))} NumberOfTuples="{a.size}" '
                   f'format="ascii">{txt}</DataArray>')
    out.append("</FieldData>")
    return "\n".join(out) + "\n"


def fem_frame_mesh(frame):
    """A meshio mesh of a fem2d frame: quadratic triangles (all P2 nodes), point fields velocity,
    initial position, pressure; cell fields sqrt(J2), plastic strain and the yielding fraction."""
    import meshio
    dl = frame["doflocs"]
    nv = dl.shape[1] - frame["ub_facet"].shape[1]
    t = frame["t"]
    # triangle6 connectivity: the 3 vertices, then the mid-side nodes of edges (0,1), (1,2), (2,0)
    from skfem import MeshTri
    m = MeshTri(np.ascontiguousarray(dl[:, :nv]), np.ascontiguousarray(t), sort_t=False)
    t2f = m.t2f                        # facets of each element, in skfem's local order
    f = m.facets
    mids = np.empty((3, t.shape[1]), dtype=np.int64)
    for k, (a, b) in enumerate(((0, 1), (1, 2), (2, 0))):
        va, vb = t[a], t[b]
        for j in range(3):
            fj = t2f[j]
            same = ((f[0, fj] == va) & (f[1, fj] == vb)) | ((f[0, fj] == vb) & (f[1, fj] == va))
            mids[k, same] = nv + fj[same]
    cells = np.vstack([t, mids]).T
    pts = np.vstack([dl, np.zeros((1, dl.shape[1]))]).T
    nd, fd = frame["ub_nodal"], frame["ub_facet"]

    def nodal(vec):
        out = np.zeros((dl.shape[1], 3))
        out[:nv, 0], out[:nv, 1] = vec[nd[0]], vec[nd[1]]
        out[nv:, 0], out[nv:, 1] = vec[fd[0]], vec[fd[1]]
        return out
    p = frame["p"]
    pv = np.zeros(dl.shape[1])
    pv[:nv] = p[:nv]
    pv[nv:] = 0.5 * (p[f[0]] + p[f[1]])
    X0 = nodal(frame["X0"])
    return meshio.Mesh(pts, [("triangle6", cells)],
                       point_data={"velocity": nodal(frame["v"]), "initial_position": X0, "pressure": pv},
                       cell_data={"sqrtJ2": [frame["tau"]], "plastic_strain": [frame["gp"]],
                                  "yielding": [frame["yielding"]]})


def write_fem_series(frames, folder, stem="fem2d"):
    """frames: fem2d frames (FemResult.frames, plus breakdown_fields). Writes stem_NNNN.vtu and stem.pvd."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    entries = []
    for k, fr in enumerate(frames):
        name = f"{stem}_{k:04d}.vtu"
        _write_vtu(folder / name, fem_frame_mesh(fr))
        entries.append((fr["time"], name))
        write_pvd(folder / f"{stem}.pvd", entries, "fem2d frames")
    if not entries:
        write_pvd(folder / f"{stem}.pvd", entries, "fem2d frames")
    return folder / f"{stem}.pvd"


def write_fem_result(result, folder, stem="fem2d"):
    """A fem2d result's frames (the asked frame_times, then the state at breakdown) as
    folder/stem_NNNN.vtu with velocity, pressure, sqrt(J2), plastic strain, the yielding flag
    and the initial position, and folder/stem.pvd with their times; returns the .pvd. An
    interrupted run has the frames up to its last finished step."""
    frames = list(result.frames) + ([result.breakdown_fields] if result.breakdown_fields is not None else [])
    frames.sort(key=lambda fr: fr["time"])
    return write_fem_series(frames, folder, stem)


def _ray_extent(theta, r1, r2, H, window):
    """Where each ray's drawing ends: r2, or the radius at which the ray crosses the window's
    edge x = W (W = window * H, widened to 1.25 times the cavity's reach if the cavity itself
    reaches past it); returns (r_end, W or inf, a bool per ray: cut at the window)."""
    if window is None or not math.isfinite(window):
        return np.array(r2, float), math.inf, np.zeros(np.shape(r2), bool)
    if not window > 0:
        raise ValueError(f"window = {window!r}: it must be a number of H > 0 (or None: the whole rays)")
    sin = np.sin(theta)
    W = max(float(window) * H, 1.25 * float(np.max(r1 * sin)))
    with np.errstate(divide="ignore"):
        r_edge = np.where(sin > 0, W / np.where(sin > 0, sin, 1.0), np.inf)
    cut = r2 > r_edge
    return np.where(cut, r_edge, r2), W, cut


def radial_frame_mesh(theta, state, H, n_radial=8, revolve=0, window=VIEW_WINDOW):
    """The radial model's medium as a mesh of rays: each ray from r1 to r2 a strip of cells
    (quads in the (x, z) plane, n_radial along the ray, between the half angles), with v_r at
    the nodes from v_r = Q / r^2 (2.7), tau0 and the linear pressure of (3.5) as fields.
    revolve > 0: revolve about the axis into that many sectors (hexahedra, 3D).

    window: each ray is drawn out to the distance window * H from the axis at most (the module
    docstring says why); None draws the whole rays. The fields say what was cut: "clipped" (1
    on the nodes and cells of a ray cut at the window), "ray_r2" (the whole ray's outer radius
    r2, m) and "drawn_fraction" (the part of r2 - r1 drawn); mesh.field_data holds
    view_window_H and view_window_m (the window; widened past window * H only if the cavity
    reaches beyond it), rays_clipped and rays (written as the .vtu's FieldData)."""
    import meshio
    th = np.asarray(theta)
    r1, r2, v0 = state["r1"], state["r2"], state["v0"]
    Q = eq.flux(eq.sum_squares(r1, r2), v0)                        # (2.7)
    r_end, W, cut = _ray_extent(th, r1, r2, H, window)
    s = np.linspace(0.0, 1.0, n_radial + 1)
    R = r1[:, None] + (r_end - r1)[:, None] * s[None, :]        # (n, n_radial + 1)
    X = R * np.sin(th)[:, None]
    Z = R * np.cos(th)[:, None] - H
    if np.isfinite(W):
        X = np.minimum(X, W)                                     # exactly on the edge, not 1 ulp past it
    vr = eq.field_velocity(Q[:, None] * np.ones_like(R), R)       # (2.7)
    p1 = float(state.get("p1", 0.0))
    p2 = float(state.get("p2", 0.0))
    span = r2 - r1
    s_ray = (R - r1[:, None]) / np.where(span > 0, span, 1.0)[:, None]   # s of (3.5) on the whole ray
    pres = eq.ray_pressure(p1, p2, s_ray)                         # (3.5)
    tau_nodes = np.zeros(th.size)
    tau = state["tau0"]
    tau_nodes[1:-1] = 0.5 * (tau[1:] + tau[:-1])
    n, m = R.shape
    idx = np.arange(n * m).reshape(n, m)
    pts2 = np.array([X.ravel(), Z.ravel()])
    drawn = np.where(span > 0, (r_end - r1) / np.where(span > 0, span, 1.0), 1.0)
    fields = {"v_r": vr.ravel(), "tau0": np.repeat(tau_nodes, m), "pressure": pres.ravel(),
              "theta_deg": np.repeat(np.degrees(th), m), "clipped": np.repeat(cut.astype(np.int32), m),
              "ray_r2": np.repeat(np.asarray(r2, float), m), "drawn_fraction": np.repeat(drawn, m)}
    quads = np.array([[idx[i, j], idx[i, j + 1], idx[i + 1, j + 1], idx[i + 1, j]]
                      for i in range(n - 1) for j in range(m - 1)])
    cell_cut = np.repeat((cut[:-1] | cut[1:]).astype(np.int32), m - 1)   # a cell beside a cut ray
    info = {"rays": np.array([n]), "rays_clipped": np.array([int(cut.sum())])}
    if np.isfinite(W):
        info.update(view_window_H=np.array([W / H]), view_window_m=np.array([W]))
    if revolve <= 0:
        pts = np.vstack([pts2[0], pts2[1], np.zeros(pts2.shape[1])]).T
        return meshio.Mesh(pts, [("quad", quads)], point_data=fields, cell_data={"clipped": [cell_cut]},
                           field_data=info)
    phis = np.linspace(0.0, 2 * math.pi, revolve + 1)[:-1]
    P = []
    for ph in phis:
        P.append(np.vstack([pts2[0] * math.cos(ph), pts2[0] * math.sin(ph), pts2[1]]).T)
    pts = np.vstack(P)
    npt = pts2.shape[1]
    hexes = []
    for k in range(revolve):
        a, b = k * npt, ((k + 1) % revolve) * npt
        hexes.append(np.hstack([quads + a, quads + b]))
    fields3 = {key: np.tile(val, revolve) for key, val in fields.items()}
    return meshio.Mesh(pts, [("hexahedron", np.vstack(hexes))], point_data=fields3,
                       cell_data={"clipped": [np.tile(cell_cut, revolve)]}, field_data=info)


def _frame_note(mesh):
    """The .vtu comment of a radial frame: what the window cut."""
    fd = mesh.field_data
    if "view_window_m" not in fd:
        return "radial model frame: the whole rays (no view window)"
    return (f"radial model frame drawn within {float(fd['view_window_H'][0]):.4g} H = "
            f"{float(fd['view_window_m'][0]):.6g} m of the axis: {int(fd['rays_clipped'][0])} of "
            f"{int(fd['rays'][0])} rays cut at that distance (fields clipped = 1, ray_r2 = their whole "
            "outer radius, drawn_fraction)")


def write_radial_series(theta, frames, H, folder, stem="radial", revolve=0, window=VIEW_WINDOW):
    """frames: (time, state) pairs of the radial model. Writes stem_NNNN.vtu and stem.pvd.
    window: see radial_frame_mesh (None: the whole rays)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    entries = []
    note = "radial model frames" + ("" if window is None else
                                    f"; rays drawn to {window:g} H from the axis at most (field 'clipped')")
    for k, (t, st) in enumerate(frames):
        name = f"{stem}_{k:04d}.vtu"
        mesh = radial_frame_mesh(theta, st, H, revolve=revolve, window=window)
        _write_vtu(folder / name, mesh, comment=_frame_note(mesh))
        entries.append((t, name))
        write_pvd(folder / f"{stem}.pvd", entries, note)
    if not entries:
        write_pvd(folder / f"{stem}.pvd", entries, note)
    return folder / f"{stem}.pvd"


def write_profile(path, x, z, fields=None):
    """A polyline (x, z) with point fields (the crater and heap profile)."""
    import meshio
    x = np.asarray(x, float)
    pts = np.vstack([x, np.asarray(z, float), np.zeros_like(x)]).T
    lines = np.array([[i, i + 1] for i in range(x.size - 1)])
    _write_vtu(path, meshio.Mesh(pts, [("line", lines)], point_data={k: np.asarray(v, float)
                                                                      for k, v in (fields or {}).items()}))


# what write_paraview_script colours each series by when not told: (association, field)
PARAVIEW_FIELDS = {"radial": ("POINTS", "v_r"), "radial_consistent": ("POINTS", "v_r"),
                   "fem2d": ("CELLS", "plastic_strain")}
# the series write_paraview_script looks for when not given any: label -> .pvd file name
PARAVIEW_SERIES = {"radial": "radial.pvd", "radial_consistent": "radial_consistent.pvd", "fem2d": "fem2d.pvd"}


def write_paraview_script(folder, series=None, H=None, fields=None, *, name="open_in_paraview.py",
                          screenshot="paraview_view.png", focal_point=(1.4, -0.35), view_height=3.0,
                          image=(600, 600), window=VIEW_WINDOW):
    """folder/open_in_paraview.py: a pvpython / pvbatch script (paraview.simple) that opens the
    .pvd series side by side, one render view each on linked cameras in the r-z plane
    (parallel projection, the focal point `focal_point` (r, z) and the view's height
    `view_height`, both in units of H), each coloured by its field, and under pvbatch or
    pvpython saves folder/`screenshot` (image: the size of each view in pixels). It finds its
    files relative to its own location (the current directory where __file__ is undefined).

    series: {label: .pvd file name relative to folder}; None: those of PARAVIEW_SERIES that
    exist. A file that does not exist is left out (the script names only existing ones).
    H: the charge depth [m]. fields: {label: (association "POINTS"/"CELLS", field name)}
    over PARAVIEW_FIELDS (radial: v_r at the nodes; fem2d: the plastic strain of the cells).
    window: the radial frames' view window in H, for the script's docstring. Returns the
    script's path, or None (and writes nothing) if no series exists."""
    from .names import MODEL_LABELS
    if H is None or not H > 0:
        raise ValueError(f"H = {H!r}: the charge depth [m] is needed to frame the views")
    folder = Path(folder)
    if series is None:
        series = PARAVIEW_SERIES
    chosen = dict(PARAVIEW_FIELDS)
    for label, spec in (fields or {}).items():
        chosen[label] = ("POINTS", spec) if isinstance(spec, str) else tuple(spec)
    rows = []
    for label, pvd in series.items():
        if not (folder / pvd).is_file():
            continue
        if label not in chosen:
            raise ValueError(f"no field to colour the series {label!r} by: give fields={{{label!r}: "
                             "('POINTS' or 'CELLS', field name)}")
        association, field = chosen[label]
        if association not in ("POINTS", "CELLS"):
            raise ValueError(f"fields[{label!r}] = {chosen[label]!r}: the association is 'POINTS' or 'CELLS'")
        rows.append((str(pvd), MODEL_LABELS.get(label, label), association, field))
    if not rows:
        return None
    config = [f"H = {float(H)!r}                     # the charge depth [m]: the views are framed in units of H",
              "SERIES = [                  # (.pvd file beside this script, title, field association, field)"]
    config += [f"    {row!r}," for row in rows]
    config += ["]",
               f"VIEW = {{'focal_point_H': {[float(v) for v in focal_point]!r}, 'height_H': {float(view_height)!r}}}"
               "   # camera: focal point (r, z) / H, view height / H",
               f"IMAGE = {[int(v) for v in image]!r}            # the size of each view in the picture [pixels]",
               f"SCREENSHOT = {screenshot!r}           # saved beside this script (pvbatch, pvpython)",
               f"SCRIPT_NAME = {name!r}",
               f"VIEW_WINDOW_H = {window!r}           # the radial frames' window (compare/vtk.py)"]
    text = PARAVIEW_SCRIPT.replace("#@CONFIG@", "\n".join(config))
    path = folder / name
    atomic_write_text(path, text)
    return path


PARAVIEW_SCRIPT = r'''
"""Open the ejecta `compare` outputs in ParaView: the models' frames side by side.

Written by ejecta's compare (compare/vtk.py, write_paraview_script) beside the .pvd files
it names; it finds them relative to its own location (where a script runner leaves __file__
undefined: in the current directory, and it says so).

    pvbatch open_in_paraview.py              no GUI: sets up the views and saves
                                             paraview_view.png beside this file
    pvpython open_in_paraview.py             the same
    paraview --script=open_in_paraview.py    the GUI: sets up the views (no picture);
                                             or View > Python Shell > Run Script

Without a display (a server, CI): `xvfb-run -a pvbatch open_in_paraview.py`, or a ParaView
built for offscreen rendering: `pvbatch --force-offscreen-rendering open_in_paraview.py`.
Options after the script's name: --screenshot / --no-screenshot (force or skip the
picture), --time T (show the frames at T seconds; default: the end of the shortest series,
the radial model's breakdown).

One render view a series, side by side on the same axes: the r-z plane (x = the distance r
from the axis, y = the height z over the initial ground, the charge at z = -H), in parallel
projection, the cameras linked so that the views pan and zoom together. Radial frames are
drawn to VIEW_WINDOW_H x H from the axis at most: their field 'clipped' is 1 on the rays cut
there ('ray_r2' the whole ray's outer radius). A series revolved into 3D (compare run
--revolve N) is shown by its meridian section (a slice through the axis).
"""
import os
import sys

# ---- written by compare; edit freely ------------------------------------------------------
#@CONFIG@
# --------------------------------------------------------------------------------------------

from paraview import simple
import paraview


def _script_path():
    """This script's path: __file__, else (Linux: paraview --script=..., which leaves __file__
    undefined) the argument of this process's command line that names it; or None."""
    try:
        return os.path.abspath(__file__)
    except NameError:
        pass
    try:
        with open("/proc/self/cmdline", "rb") as f:
            args = f.read().decode("utf-8", "replace").split("\0")
    except OSError:
        return None
    for arg in args:
        arg = arg.split("=", 1)[1] if arg.startswith("--") and "=" in arg else arg
        if os.path.basename(arg) == SCRIPT_NAME and os.path.isfile(arg):
            return os.path.abspath(arg)
    return None


def _folder():
    """The folder of the .pvd files: this script's own, else the current directory."""
    names = [s[0] for s in SERIES]
    path = _script_path()
    if path is None:
        print("open_in_paraview: note: __file__ is not defined in this script runner; "
              "looking for the .pvd files in the current directory " + os.getcwd())
    else:
        here = os.path.dirname(path)
        if any(os.path.isfile(os.path.join(here, n)) for n in names):
            return here
        print("open_in_paraview: note: none of the .pvd files is beside this script (" + here +
              "); looking in the current directory " + os.getcwd())
    return os.getcwd()


def _in_gui():
    """Run by the ParaView GUI (paraview --script, View > Python Shell > Run Script)? pvbatch
    is a batch process; the GUI, like pvpython, a client, whose Python has sys.argv == ['']
    (pvpython: the script's path) and, on Linux, the program paraview."""
    if getattr(paraview, "fromGUI", False):
        return True
    try:
        from paraview import servermanager
        pm = servermanager.vtkProcessModule.GetProcessModule()
        if pm.GetProcessType() == pm.PROCESS_BATCH:
            return False
    except Exception:
        pass
    if list(getattr(sys, "argv", None) or [""]) == [""]:
        return True
    try:
        return os.path.basename(os.path.realpath("/proc/self/exe")).lower().startswith("paraview")
    except OSError:
        return False


def _option(argv, name, default=None):
    if name in argv:
        k = argv.index(name)
        if k + 1 < len(argv):
            return argv[k + 1]
    return default


def _times(reader):
    ts = reader.TimestepValues
    if ts is None:
        return []
    return [float(t) for t in ts] if hasattr(ts, "__len__") else [float(ts)]


def _range(src, association, field):
    data = src.CellData if association == "CELLS" else src.PointData
    arr = data[field] if field in data.keys() else None
    return tuple(arr.GetRange()) if arr is not None else None


def _place(layout, cell, views):
    """views side by side in the layout's cell: split off the first one's share, recurse."""
    if len(views) == 1:
        layout.AssignView(cell, views[0])
        return
    layout.SplitHorizontal(cell, 1.0 / len(views))
    layout.AssignView(2 * cell + 1, views[0])
    _place(layout, 2 * cell + 2, views[1:])


def _corner(display, *names):
    """A window location (its names changed between ParaView versions)."""
    for name in names:
        try:
            display.WindowLocation = name
            return
        except Exception:
            pass


def main(argv):
    folder = _folder()
    shown = []
    for name, title, association, field in SERIES:
        path = os.path.join(folder, name)
        if os.path.isfile(path):
            shown.append((path, title, association, field))
        else:
            print("open_in_paraview: note: %s is not in %s: not shown" % (name, folder))
    if not shown:
        raise SystemExit("open_in_paraview: none of %s is in %s" % (", ".join(s[0] for s in SERIES), folder))
    screenshot = ("--screenshot" in argv or not _in_gui()) and "--no-screenshot" not in argv

    simple._DisableFirstRenderCameraReset()
    readers = []
    for path, title, association, field in shown:
        readers.append(simple.PVDReader(registrationName=os.path.basename(path), FileName=path))
    scene = simple.GetAnimationScene()
    scene.UpdateAnimationUsingDataTimeSteps()
    ends = [max(_times(r)) for r in readers if _times(r)]
    t_show = float(_option(argv, "--time", min(ends) if ends else 0.0))

    layout = simple.CreateLayout("ejecta: models side by side")
    simple.SetActiveView(None)
    annotate = simple.AnnotateTime(registrationName="time")
    annotate.Format = "t = {time:.5g} s" if "{" in str(annotate.Format) else "t = %.5g s"
    views, ranges, luts = [], {}, {}
    for (path, title, association, field), reader in zip(shown, readers):
        view = simple.CreateView("RenderView")
        view.ViewSize = IMAGE
        view.OrientationAxesVisibility = 0
        view.ViewTime = t_show
        reader.UpdatePipeline(t_show)
        src = reader
        bounds = reader.GetDataInformation().GetBounds()
        if bounds[5] - bounds[4] > 1e-9 * H:           # revolved into 3D: the meridian, z up as y
            cut = simple.Slice(registrationName=os.path.basename(path) + " meridian", Input=reader)
            cut.SliceType = "Plane"
            cut.SliceType.Origin = [0.0, 0.0, 0.0]
            cut.SliceType.Normal = [0.0, 1.0, 0.0]
            src = simple.Transform(registrationName=os.path.basename(path) + " r-z", Input=cut)
            src.Transform = "Transform"
            src.Transform.Rotate = [-90.0, 0.0, 0.0]    # (x, y, z) -> (x, z, -y)
            src.UpdatePipeline(t_show)
        display = simple.Show(src, view)
        display.Representation = "Surface"
        simple.ColorBy(display, (association, field))
        lut = simple.GetColorTransferFunction(field)
        luts[field] = lut
        r = _range(src, association, field)
        if r is not None:
            lo, hi = ranges.get(field, r)
            ranges[field] = (min(lo, r[0]), max(hi, r[1]))
        display.SetScalarBarVisibility(view, True)
        bar = simple.GetScalarBar(lut, view)
        bar.Title = field
        bar.ComponentTitle = ""
        label = simple.Text(registrationName=title, Text=title)
        label_display = simple.Show(label, view)
        _corner(label_display, "Upper Left Corner", "UpperLeftCorner")
        time_display = simple.Show(annotate, view)
        _corner(time_display, "Upper Right Corner", "UpperRightCorner")
        views.append(view)
    for field, (lo, hi) in ranges.items():
        luts[field].RescaleTransferFunction(lo, hi if hi > lo else lo + 1.0)
    _place(layout, 0, views)

    x, z = VIEW["focal_point_H"]
    for view in views:
        view.CameraParallelProjection = 1
        view.CameraFocalPoint = [x * H, z * H, 0.0]
        view.CameraPosition = [x * H, z * H, 20.0 * H]
        view.CameraViewUp = [0.0, 1.0, 0.0]
        view.CameraParallelScale = 0.5 * VIEW["height_H"] * H
    for k, view in enumerate(views[1:]):
        simple.AddCameraLink(views[0], view, "ejecta camera %d" % (k + 1))
    scene.AnimationTime = t_show
    simple.SetActiveView(views[0])
    for view in views:
        simple.Render(view)
    print("open_in_paraview: %s at t = %.6g s" % (
        ", ".join("%s (%s)" % (os.path.basename(p), f) for p, _, _, f in shown), t_show))
    if screenshot:
        out = os.path.join(folder, SCREENSHOT)
        simple.SaveScreenshot(out, layout, ImageResolution=[IMAGE[0] * len(views), IMAGE[1]])
        print("open_in_paraview: wrote " + out)


main(list(getattr(sys, "argv", None) or [""])[1:])
'''
