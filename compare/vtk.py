"""VTK output for ParaView-like tools: .vtu frames (meshio) and a .pvd index with real times.

Every file is written to a temporary name and moved into place; the .pvd lists only frames
that exist, so an interrupted series is still a valid one.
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
           "write_radial_series", "write_profile"]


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


def _write_vtu(path, mesh):
    import meshio
    path = Path(path)
    tmp = path.with_name(f".{path.name}.part.vtu")
    meshio.write(tmp, mesh, file_format="vtu")
    os.replace(tmp, path)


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


def radial_frame_mesh(theta, state, H, n_radial=8, revolve=0):
    """The radial model's medium as a mesh of rays: each ray from r1 to r2 a strip of cells
    (quads in the (x, z) plane, n_radial along the ray, between the half angles), with v_r at
    the nodes from v_r = Q / r^2 (2.7), tau0 and the linear pressure of (3.5) as fields.
    revolve > 0: revolve about the axis into that many sectors (hexahedra, 3D)."""
    import meshio
    th = np.asarray(theta)
    r1, r2, v0 = state["r1"], state["r2"], state["v0"]
    Q = eq.flux(eq.sum_squares(r1, r2), v0)                        # (2.7)
    s = np.linspace(0.0, 1.0, n_radial + 1)
    R = r1[:, None] + (r2 - r1)[:, None] * s[None, :]           # (n, n_radial + 1)
    X = R * np.sin(th)[:, None]
    Z = R * np.cos(th)[:, None] - H
    vr = eq.field_velocity(Q[:, None] * np.ones_like(R), R)       # (2.7)
    p1 = float(state.get("p1", 0.0))
    p2 = float(state.get("p2", 0.0))
    pres = eq.ray_pressure(p1, p2, s[None, :] * np.ones_like(R))  # (3.5)
    tau_nodes = np.zeros(th.size)
    tau = state["tau0"]
    tau_nodes[1:-1] = 0.5 * (tau[1:] + tau[:-1])
    n, m = R.shape
    idx = np.arange(n * m).reshape(n, m)
    pts2 = np.array([X.ravel(), Z.ravel()])
    fields = {"v_r": vr.ravel(), "tau0": np.repeat(tau_nodes, m), "pressure": pres.ravel(),
              "theta_deg": np.repeat(np.degrees(th), m)}
    quads = np.array([[idx[i, j], idx[i, j + 1], idx[i + 1, j + 1], idx[i + 1, j]]
                      for i in range(n - 1) for j in range(m - 1)])
    if revolve <= 0:
        pts = np.vstack([pts2[0], pts2[1], np.zeros(pts2.shape[1])]).T
        return meshio.Mesh(pts, [("quad", quads)], point_data=fields)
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
    return meshio.Mesh(pts, [("hexahedron", np.vstack(hexes))], point_data=fields3)


def write_radial_series(theta, frames, H, folder, stem="radial", revolve=0):
    """frames: (time, state) pairs of the radial model. Writes stem_NNNN.vtu and stem.pvd."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    entries = []
    for k, (t, st) in enumerate(frames):
        name = f"{stem}_{k:04d}.vtu"
        _write_vtu(folder / name, radial_frame_mesh(theta, st, H, revolve=revolve))
        entries.append((t, name))
        write_pvd(folder / f"{stem}.pvd", entries, "radial model frames")
    if not entries:
        write_pvd(folder / f"{stem}.pvd", entries, "radial model frames")
    return folder / f"{stem}.pvd"


def write_profile(path, x, z, fields=None):
    """A polyline (x, z) with point fields (the crater and heap profile)."""
    import meshio
    x = np.asarray(x, float)
    pts = np.vstack([x, np.asarray(z, float), np.zeros_like(x)]).T
    lines = np.array([[i, i + 1] for i in range(x.size - 1)])
    _write_vtu(path, meshio.Mesh(pts, [("line", lines)], point_data={k: np.asarray(v, float)
                                                                      for k, v in (fields or {}).items()}))
