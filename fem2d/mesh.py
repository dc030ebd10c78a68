"""Structured triangle meshes of the axisymmetric half-plane around a buried charge.

Geometry. Coordinates are x = (r, z), x[0] = r >= 0, z up; the ground is z = 0 and the charge
centre is c = (0, -H). The spherical cavity of radius a (a < H) is, in the half-plane, a
half-disk hole about c. The medium fills the part of the far disk |x - c| <= Rf (Rf > H) below
the ground, minus the cavity. Its boundary has four pieces, the mesh's named boundaries:

- 'cavity':  the cavity wall |x - c| = a (a half circle);
- 'surface': the ground z = 0 from the axis to the corner (sqrt(Rf^2 - H^2), 0);
- 'far':     the far circle |x - c| = Rf from that corner down to the axis;
- 'axis':    r = 0.0, two pieces: from the cavity top (0, -H + a) up to (0, 0), and from the
             cavity bottom (0, -H - a) down to (0, -H - Rf).

Angles theta about c are measured from the upward vertical, direction d(theta) = (sin theta,
cos theta); the ray at theta leaves the medium through the ground for theta < theta_s and
through the far circle beyond, cos(theta_s) = H / Rf. A deformed geometry is described the
same way: an inner curve (the cavity wall) and an outer curve (surface, then far circle, with
a corner between them) each given as the distance from c along the rays, i.e. star-shaped
about c.

Structure. The mesh is an (n_theta, n_r + 1) grid of vertices, `index[i, j]`: line i runs from
the cavity (j = 0) to the outer boundary (j = n_r); i = 0 is the upper axis piece, i = n_theta - 1
the lower one, and line i_corner = n_theta_up ends exactly at the corner, so the surface
carries n_theta_up boundary segments and the far circle n_theta_down. Each quad is split into
two counter-clockwise triangles along its shorter diagonal (the other one if that one would
make a non-positive triangle).

Two constructions (``method``):

- 'rays': the lines are straight rays from c, at equal angular steps in [0, theta_s] and in
  [theta_s, pi], their layers geometric with the first one about the local cavity arc length
  (a * dtheta), the ratio solved per ray and capped at ``max_growth``. Simple, but a ray meets
  the ground at 90 deg - theta, about 13 deg near the corner for H/Rf = 0.22: the cells there
  are slivers (min angle ~6 deg for the typical spec), and nothing in the splitting can cure it.
- 'conformal' (default): the same grid laid on the discrete harmonic coordinates of the
  domain: eta solves Laplace's equation (planar, in (r, z)) with eta = 0 on the cavity, 1 on
  the outer boundary, zero normal derivative on the axis; xi solves it with xi = 0 on the upper
  axis, 1 on the lower one, zero normal derivative on the cavity and the outer boundary. xi and
  eta are conjugate up to the factor M (the conformal modulus: the flux of eta), so their level
  lines cross at right angles and meet every boundary at right angles; for a circular annulus
  they are exactly the rays (xi = theta / pi) and log-spaced circles. The lines of the mesh
  are the level lines xi = xi_i: n_theta_up equal steps in [0, xi_c] and n_theta_down in
  [xi_c, 1], xi_c = xi at the corner (the 'angle' of a line is pi * xi); they leave the cavity
  normally like rays but bend so as to land normally on the ground, the corner line along the
  bisector of the corner. The layers are the level lines eta = G_j, G_j those of an annulus of
  the same modulus (outer/inner radius exp(pi / M)) whose layers are geometric with first layer
  a * pi * dxi_up (square cells at the cavity in the upper part), ratio capped at max_growth.
  The fields are computed with P1 elements on a finer 'rays' mesh of the same domain
  (``oversample`` times the lines), the grid found by interpolating along its rays and then
  along the level lines of eta, and the boundary vertices are put back exactly on the curves.
  For the typical spec (H, a, Rf = 0.078, 0.033, 0.35) xi_c = 0.77: the corner line starts on
  the cavity at ~122 deg, the part of the cavity facing the ground belongs to the dome lines.
  Cost: one auxiliary mesh and two sparse solves, ~0.15 s for ~1600 vertices.
  Known limit: the map is singular at the corner (interior angle alpha = pi - theta_s), so the
  cells touching it are ~2x their neighbours, the layer ratio there exceeds max_growth (~2.3),
  and the far-circle chord error converges as h^(3 alpha / pi) (1.7 for the typical spec)
  instead of h^2.

``ray_mesh_from_curves`` is the general builder (the re-meshing path: curves from
``distances_along_rays`` on the deformed boundaries; its boundary vertices lie on the
polylines through the samples, or on the exact far circle with ``far_radius``); ``ray_mesh``
is the undeformed geometry with exact circles and ground. ``RayMesh.quadratic()`` gives the
same triangles as a skfem.MeshTri2 whose boundary edges are curved onto the curves, which
removes most of the chord error.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import skfem

from .presets import MESH_METHODS

__all__ = [
    "BOUNDARY_NAMES",
    "RayMeshSpec",
    "RayMesh",
    "ray_angles",
    "ray_mesh",
    "ray_mesh_from_curves",
    "boundary_facets_by_vertices",
    "distances_along_rays",
    "signed_areas",
    "triangle_angles",
    "quality",
]

#: The boundary names set on every mesh made here.
BOUNDARY_NAMES = ("axis", "cavity", "surface", "far")
_METHODS = MESH_METHODS


# ----------------------------------------------------------------------------- specification


@dataclass(frozen=True)
class RayMeshSpec:
    """Parameters of the undeformed mesh (lengths in metres, angles in radians)."""

    H: float  # depth of the charge centre below the ground
    a: float  # cavity radius, 0 < a < H
    Rf: float  # far-circle radius about the charge centre, Rf > H
    n_theta_up: int  # line steps between the upper axis and the corner line (surface segments)
    n_theta_down: int  # line steps between the corner line and the lower axis (far segments)
    n_r: int  # layers along every line, cavity to outer boundary
    max_growth: float = 1.25  # cap on the ratio of neighbouring layer thicknesses
    first_layer_factor: float = 1.0  # first layer thickness / local cavity arc length
    method: str = "conformal"  # 'conformal' (harmonic coordinates) or 'rays' (straight rays)
    oversample: int = 4  # 'conformal': rays of the auxiliary mesh per line of the result

    def __post_init__(self):
        def bad(name, why):
            raise ValueError(f"RayMeshSpec.{name} {why}, got {getattr(self, name)!r}")

        for name in ("H", "a", "Rf", "max_growth", "first_layer_factor"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                bad(name, "must be a real number")
            if not math.isfinite(v):
                bad(name, "must be finite")
        for name in ("n_theta_up", "n_theta_down", "n_r", "oversample"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                bad(name, "must be an integer")
        if self.H <= 0:
            bad("H", "must be > 0")
        if not 0 < self.a < self.H:
            bad("a", f"must satisfy 0 < a < H = {self.H}")
        if self.Rf <= self.H:
            bad("Rf", f"must be > H = {self.H}")
        if self.n_theta_up < 2:
            bad("n_theta_up", "must be >= 2")
        if self.n_theta_down < 2:
            bad("n_theta_down", "must be >= 2")
        if self.n_r < 1:
            bad("n_r", "must be >= 1")
        if self.max_growth < 1.0:
            bad("max_growth", "must be >= 1")
        if self.first_layer_factor <= 0:
            bad("first_layer_factor", "must be > 0")
        if self.method not in _METHODS:
            bad("method", f"must be one of {_METHODS}")
        if self.oversample < 1:
            bad("oversample", "must be >= 1")

    @property
    def theta_s(self) -> float:
        """Angle about the centre of the corner (ground meets far circle): arccos(H / Rf)."""
        return math.acos(self.H / self.Rf)

    @property
    def corner(self) -> tuple[float, float]:
        """The corner point (sqrt(Rf^2 - H^2), 0)."""
        return (math.sqrt(self.Rf ** 2 - self.H ** 2), 0.0)

    @classmethod
    def from_angular_size(cls, H: float, a: float, Rf: float, dtheta_up: float,
                          dtheta_down: float, n_r: int, **kw) -> "RayMeshSpec":
        """Spec whose line steps are at most dtheta_up / dtheta_down (as angles pi * dxi).

        For 'conformal' this needs xi at the corner, from a coarse auxiliary solve.
        """
        for name, v in (("dtheta_up", dtheta_up), ("dtheta_down", dtheta_down)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or not 0 < v < math.pi:
                raise ValueError(f"RayMeshSpec.from_angular_size: {name} must be in (0, pi), "
                                 f"got {v!r}")
        probe = cls(H, a, Rf, 2, 2, n_r, **kw)  # validates every field
        if probe.method == "rays":
            split = probe.theta_s
        else:
            c, inner, outer = _spec_curves(probe)
            split = math.pi * _xi_corner(c, inner, outer, probe.theta_s, 64, 24)
        n_up = max(2, math.ceil(split / dtheta_up - 1e-9))
        n_dn = max(2, math.ceil((math.pi - split) / dtheta_down - 1e-9))
        return cls(H, a, Rf, n_up, n_dn, n_r, **kw)


@dataclass
class RayMesh:
    """A structured mesh: the skfem mesh plus its (line, layer) structure and diagnostics."""

    mesh: skfem.MeshTri  # P1 triangles; boundaries 'axis', 'cavity', 'surface', 'far'
    index: np.ndarray  # (n_theta, n_r + 1) vertex number of (line i, layer j); j = 0: cavity
    centre: np.ndarray  # (2,) the charge centre c
    i_corner: int  # line ending at the surface / far corner (= n_theta_up)
    theta: np.ndarray  # (n_theta,) angle about c of each line's cavity vertex
    theta_outer: np.ndarray  # (n_theta,) angle about c of each line's outer vertex
    method: str  # 'conformal' or 'rays'
    xi: np.ndarray | None = None  # (n_theta,) conformal coordinate of the lines ('conformal')
    levels: np.ndarray | None = None  # (n_r + 1,) eta of the layers ('conformal')
    modulus: float | None = None  # conformal modulus M = flux of eta ('conformal')
    growth: np.ndarray = field(default=None, repr=False)  # (n_theta,) max layer ratio per line
    first_layer: np.ndarray = field(default=None, repr=False)  # (n_theta,) first-layer length
    first_layer_aspect: np.ndarray = field(default=None, repr=False)  # first layer / cavity arc
    inner_curve: Callable | None = field(default=None, repr=False)  # phi -> (2, n) cavity points
    outer_curve: Callable | None = field(default=None, repr=False)  # phi -> (2, n) outer points

    @property
    def n_r(self) -> int:
        """Number of layers along each line."""
        return self.index.shape[1] - 1

    @property
    def n_theta(self) -> int:
        """Number of lines (axis to axis)."""
        return self.index.shape[0]

    @property
    def inner_vertices(self) -> np.ndarray:
        """Vertex numbers on the cavity wall, ordered from the top of the axis down."""
        return self.index[:, 0]

    @property
    def outer_vertices(self) -> np.ndarray:
        """Vertex numbers on the outer boundary (surface, then far), from the axis top down."""
        return self.index[:, -1]

    @property
    def corner_vertex(self) -> int:
        """Vertex number of the surface / far corner."""
        return int(self.index[self.i_corner, -1])

    def quadratic(self, curved: bool = True) -> skfem.MeshTri2:
        """The same triangles as a skfem.MeshTri2 (same t, facets and boundaries), its
        cavity / surface / far edge midpoints moved radially onto the curves if curved."""
        m2 = skfem.MeshTri2.from_mesh(self.mesh)
        if not np.array_equal(m2.facets, self.mesh.facets):
            raise RuntimeError("internal: MeshTri2 renumbered the facets")
        dl = m2.doflocs.copy()
        nv = self.mesh.p.shape[1]
        if curved and self.inner_curve is not None:
            c = self.centre
            for names, curve in ((("cavity",), self.inner_curve),
                                 (("surface", "far"), self.outer_curve)):
                fac = np.concatenate([self.mesh.boundaries[k] for k in names])
                mid = dl[:, nv + fac]
                phi = np.arctan2(mid[0], mid[1] - c[1])
                dl[:, nv + fac] = curve(phi)
        dl[0, dl[0] <= 0.0] = 0.0
        return skfem.MeshTri2(dl, m2.t, _boundaries=dict(self.mesh.boundaries),
                              sort_t=False)


# ----------------------------------------------------------------------------- public helpers


def ray_angles(theta_s: float, n_up: int, n_down: int) -> np.ndarray:
    """Angles: n_up equal steps on [0, theta_s], n_down on [theta_s, pi] (ends exact)."""
    if not 0 < theta_s < math.pi:
        raise ValueError(f"theta_s must be in (0, pi), got {theta_s!r}")
    if n_up < 1 or n_down < 1:
        raise ValueError(f"n_up and n_down must be >= 1, got {n_up!r}, {n_down!r}")
    th = np.concatenate((np.linspace(0.0, theta_s, n_up + 1),
                         np.linspace(theta_s, math.pi, n_down + 1)[1:]))
    th[0], th[n_up], th[-1] = 0.0, theta_s, math.pi
    return th


def signed_areas(p: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Signed areas of triangles t (3, nt) over points p (2, np); positive = counter-clockwise."""
    x0, x1, x2 = p[:, t[0]], p[:, t[1]], p[:, t[2]]
    return 0.5 * ((x1[0] - x0[0]) * (x2[1] - x0[1]) - (x2[0] - x0[0]) * (x1[1] - x0[1]))


def triangle_angles(p: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The three angles (deg) of each triangle t (3, n) of the points p (2, m): (3, n)."""
    x = [p[:, t[k]] for k in range(3)]
    ang = []
    for k in range(3):
        u, v = x[(k + 1) % 3] - x[k], x[(k + 2) % 3] - x[k]
        ang.append(np.degrees(np.arctan2(np.abs(u[0] * v[1] - u[1] * v[0]),
                                         u[0] * v[0] + u[1] * v[1])))
    return np.array(ang)


def quality(mesh) -> dict:
    """Triangle quality: min/max angle (deg), max aspect ratio, min signed area, inverted count.

    The aspect ratio is the longest edge over the shortest altitude, scaled so that an
    equilateral triangle gives 1 (a right isosceles one gives sqrt(3) = 1.73).
    """
    p, t = mesh.p, mesh.t
    A = signed_areas(p, t)
    x = [p[:, t[k]] for k in range(3)]
    L = np.array([np.hypot(*(x[(k + 2) % 3] - x[(k + 1) % 3])) for k in range(3)])
    ang = triangle_angles(p, t)
    with np.errstate(divide="ignore"):
        aspect = np.where(A != 0, L.max(axis=0) ** 2 / (2.0 * np.abs(A)) * (math.sqrt(3) / 2),
                          np.inf)
    return {
        "n_vertices": int(p.shape[1]),
        "n_elements": int(t.shape[1]),
        "min_angle_deg": float(ang.min()),
        "max_angle_deg": float(ang.max()),
        "max_aspect": float(aspect.max()),
        "min_area": float(A.min()),
        "n_inverted": int(np.count_nonzero(A <= 0.0)),
        "min_edge": float(L.min()),
        "max_edge": float(L.max()),
    }


def boundary_facets_by_vertices(mesh, pred: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """Boundary facets whose two end vertices both satisfy pred (called on p, (2, N) -> (N,))."""
    ok = np.asarray(pred(mesh.p), dtype=bool)
    if ok.shape != (mesh.p.shape[1],):
        raise ValueError(f"pred must return one bool per vertex, got shape {ok.shape}")
    bf = mesh.boundary_facets()
    f = mesh.facets[:, bf]
    return bf[ok[f[0]] & ok[f[1]]]


def distances_along_rays(centre, theta, points, *, missing: str = "raise",
                         multiple: str = "raise") -> np.ndarray:
    """Distance from centre along each ray theta to where it crosses the polyline points (2, m).

    The polyline is open as given (repeat the first point to close it) and should be
    star-shaped about the centre. missing='nan' gives NaN for rays that miss it (default:
    ValueError); multiple='nearest' / 'farthest' chooses among distinct crossings (default:
    ValueError).
    """
    if missing not in ("raise", "nan"):
        raise ValueError(f"missing must be 'raise' or 'nan', got {missing!r}")
    if multiple not in ("raise", "nearest", "farthest"):
        raise ValueError(f"multiple must be 'raise', 'nearest' or 'farthest', got {multiple!r}")
    c = np.asarray(centre, dtype=float).reshape(2)
    th = np.atleast_1d(np.asarray(theta, dtype=float))
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[0] != 2 or P.shape[1] < 2:
        raise ValueError(f"points must have shape (2, m) with m >= 2, got {P.shape}")
    d = np.stack((np.sin(th), np.cos(th)))
    a, e = P[:, :-1], np.diff(P, axis=1)
    w = a - c[:, None]
    scale = max(float(np.abs(w).max()), np.finfo(float).tiny)
    # c + s d = a + u e   <=>   [d, -e] (s, u) = w
    det = e[0][None, :] * d[1][:, None] - d[0][:, None] * e[1][None, :]
    good = np.abs(det) > 1e-14 * np.hypot(e[0], e[1])[None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (e[0][None, :] * w[1][None, :] - w[0][None, :] * e[1][None, :]) / det
        u = (d[0][:, None] * w[1][None, :] - d[1][:, None] * w[0][None, :]) / det
    tol = 1e-10
    hit = good & (u >= -tol) & (u <= 1 + tol) & (s > tol * scale)
    s_min = np.where(hit, s, np.inf).min(axis=1)
    s_max = np.where(hit, s, -np.inf).max(axis=1)
    nohit = ~hit.any(axis=1)
    if nohit.any() and missing == "raise":
        raise ValueError(f"{int(nohit.sum())} ray(s) miss the polyline, e.g. theta = "
                         f"{th[nohit][0]!r}")
    multi = ~nohit & (s_max - s_min > 1e-9 * scale)
    if multi.any() and multiple == "raise":
        raise ValueError(f"{int(multi.sum())} ray(s) cross the polyline more than once (not "
                         f"star-shaped about the centre), e.g. theta = {th[multi][0]!r}")
    out = s_min if multiple == "nearest" else s_max
    return np.where(nohit, np.nan, out)


# ----------------------------------------------------------------------------- curves


class _Curve:
    """A curve star-shaped about c: points(phi) (2, n) on it at angles phi about c."""

    def __init__(self, c, points_fn):
        self.c = c
        self._points = points_fn

    def points(self, phi) -> np.ndarray:
        """Points of the curve at angles phi (r = 0.0 exactly at phi = 0 and pi)."""
        phi = np.atleast_1d(np.asarray(phi, dtype=float))
        X = np.array(self._points(phi), dtype=float)
        X[0, (phi == 0.0) | (phi == math.pi)] = 0.0
        return X

    @classmethod
    def from_samples(cls, c, theta, dist):
        """The polyline through c + dist_k d(theta_k)."""
        X = c[:, None] + dist[None, :] * _dirs(theta)
        X[0, 0] = X[0, -1] = 0.0

        def pts(phi):
            s = distances_along_rays(c, phi, X, multiple="farthest")
            out = c[:, None] + s[None, :] * _dirs(phi)
            # sample angles give the sample points exactly
            k = np.searchsorted(theta, phi)
            kk = np.minimum(k, theta.size - 1)
            same = theta[kk] == phi
            out[:, same] = X[:, kk[same]]
            return out

        return cls(c, pts)


def _with_far_circle(curve, c, theta_corner, R):
    """curve, but the exact circle |x - c| = R at angles beyond theta_corner."""
    def pts(phi):
        X = curve.points(phi)
        far = phi > theta_corner
        X[:, far] = c[:, None] + R * _dirs(phi[far])
        return X

    return _Curve(c, pts)


def _dirs(th) -> np.ndarray:
    """Unit directions (sin th, cos th), exactly (0, +-1) at th = 0 and pi."""
    d = np.stack((np.sin(th), np.cos(th)))
    d[0, (th == 0.0) | (th == math.pi)] = 0.0
    d[1, th == 0.0] = 1.0
    d[1, th == math.pi] = -1.0
    return d


def _spec_curves(spec: RayMeshSpec):
    """Centre and exact cavity / outer curves of the undeformed geometry of spec."""
    H, a, Rf = float(spec.H), float(spec.a), float(spec.Rf)
    ts = spec.theta_s
    c = np.array([0.0, -H])
    rs = math.sqrt(Rf * Rf - H * H)

    def inner(phi):
        return c[:, None] + a * _dirs(phi)

    def outer(phi):
        X = c[:, None] + Rf * _dirs(phi)
        up = phi < ts
        X[0, up] = H * np.tan(phi[up])
        X[1, up] = 0.0
        X[:, phi == ts] = [[rs], [0.0]]
        return X

    return c, _Curve(c, inner), _Curve(c, outer)


# ----------------------------------------------------------------------------- construction


def _growth_ratio(L: float, h1: float, n: int, qmax: float) -> tuple[float, float]:
    """Geometric ratio q in [1, qmax] and first step h so that n steps sum to L (h = h1 if
    possible; uniform if L <= n h1)."""
    if n == 1 or L <= n * h1 or qmax == 1.0:
        return 1.0, L / n

    def total(q):
        return h1 * (q ** n - 1.0) / (q - 1.0)

    if total(qmax) <= L:
        q = qmax
    else:
        lo, hi = 1.0, qmax
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            if total(mid) < L:
                lo = mid
            else:
                hi = mid
        q = 0.5 * (lo + hi)
    return q, L * (q - 1.0) / (q ** n - 1.0)


def _straight_grid(A, B, n_r, max_growth, first_layer_factor):
    """Grid (nt, 2, n_r + 1) on the segments A_i -> B_i, geometric layers per segment."""
    nt = A.shape[1]
    chord = B - A
    L = np.hypot(chord[0], chord[1])
    seg = np.hypot(*np.diff(A, axis=1))
    arc = np.empty(nt)
    arc[0], arc[-1] = seg[0], seg[-1]
    arc[1:-1] = 0.5 * (seg[:-1] + seg[1:])
    jj = np.arange(n_r + 1)
    u = np.empty((nt, n_r + 1))
    for i in range(nt):
        q, _ = _growth_ratio(L[i], first_layer_factor * arc[i], n_r, max_growth)
        u[i] = jj / n_r if q == 1.0 else (q ** jj - 1.0) / (q ** n_r - 1.0)
    u[:, 0], u[:, -1] = 0.0, 1.0
    P = A.T[:, :, None] + chord.T[:, :, None] * u[:, None, :]
    P[:, :, 0], P[:, :, -1] = A.T, B.T
    return P


def _triangulate(P):
    """Points (2, N), CCW triangles (3, nt) and index grid of the structured grid P."""
    nt, _, m = P.shape
    index = np.arange(nt * m).reshape(nt, m)
    p = np.ascontiguousarray(P.transpose(1, 0, 2).reshape(2, -1))
    v00, v10 = index[:-1, :-1].ravel(), index[1:, :-1].ravel()
    v11, v01 = index[1:, 1:].ravel(), index[:-1, 1:].ravel()
    tA1, tA2 = np.stack((v00, v10, v11)), np.stack((v00, v11, v01))  # diagonal 00-11
    tB1, tB2 = np.stack((v00, v10, v01)), np.stack((v10, v11, v01))  # diagonal 10-01
    okA = np.minimum(signed_areas(p, tA1), signed_areas(p, tA2)) > 0
    okB = np.minimum(signed_areas(p, tB1), signed_areas(p, tB2)) > 0
    dA = np.hypot(*(p[:, v11] - p[:, v00]))
    dB = np.hypot(*(p[:, v01] - p[:, v10]))
    useA = np.where(okA & okB, dA <= dB, okA)
    t = np.hstack((np.where(useA, tA1, tB1), np.where(useA, tA2, tB2))).astype(np.int32)
    return p, t, index


def _facet_numbers(mesh, v0, v1) -> np.ndarray:
    """skfem facet numbers of the edges (v0[k], v1[k])."""
    n = mesh.p.shape[1]
    f = np.sort(mesh.facets, axis=0).astype(np.int64)
    keys = f[0] * n + f[1]
    order = np.argsort(keys)
    q = np.minimum(v0, v1).astype(np.int64) * n + np.maximum(v0, v1).astype(np.int64)
    pos = np.minimum(np.searchsorted(keys, q, sorter=order), keys.size - 1)
    found = order[pos]
    if not np.all(keys[found] == q):
        raise RuntimeError("internal: a structured boundary edge is not a mesh facet")
    return found


def _p1_stiffness(p, t):
    """P1 stiffness matrix of the planar Laplacian (cotangent formula)."""
    x = [p[:, t[k]] for k in range(3)]
    A2 = (x[1][0] - x[0][0]) * (x[2][1] - x[0][1]) - (x[2][0] - x[0][0]) * (x[1][1] - x[0][1])
    rows, cols, vals = [], [], []
    for k in range(3):
        i, j, o = (k + 1) % 3, (k + 2) % 3, k
        u, v = x[i] - x[o], x[j] - x[o]
        w = 0.5 * (u[0] * v[0] + u[1] * v[1]) / A2  # cot(angle at o) / 2
        rows += [t[i], t[j], t[i], t[j]]
        cols += [t[j], t[i], t[i], t[j]]
        vals += [-w, -w, w, w]
    n = p.shape[1]
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(n, n))


def _dirichlet_solve(K, D, values):
    """Solve K u = 0 with u[D] = values."""
    n = K.shape[0]
    u = np.zeros(n)
    u[D] = values
    free = np.setdiff1d(np.arange(n), D)
    Kff = K[free][:, free].tocsc()
    rhs = -K[free][:, D] @ u[D]
    u[free] = spla.spsolve(Kff, rhs)
    return u


def _aux_grid(c, inner, outer, theta_corner, n_rays, n_layers):
    """Auxiliary 'rays' grid: (P, index, i_corner) with n_rays rays of uniform density."""
    n_up = max(2, int(round(n_rays * theta_corner / math.pi)))
    n_dn = max(2, n_rays - n_up)
    th = ray_angles(theta_corner, n_up, n_dn)
    A, B = inner.points(th), outer.points(th)
    P = _straight_grid(A, B, n_layers, 1.12, 1.0)
    return P, n_up


def _harmonic_fields(P, i_corner):
    """eta, xi on the auxiliary grid P (as (nt', m') arrays), the modulus and xi at the corner."""
    p, t, index = _triangulate(P)
    K = _p1_stiffness(p, t)
    inner, outer = index[:, 0], index[:, -1]
    eta = _dirichlet_solve(K, np.concatenate((inner, outer)),
                           np.concatenate((np.zeros(inner.size), np.ones(outer.size))))
    M = float((K @ eta)[outer].sum())  # flux of eta through the outer boundary
    top, bot = index[0], index[-1]
    xi = _dirichlet_solve(K, np.concatenate((top, bot)),
                          np.concatenate((np.zeros(top.size), np.ones(bot.size))))
    return eta[index], xi[index], M, float(xi[index[i_corner, -1]])


def _xi_corner(c, inner, outer, theta_corner, n_rays, n_layers) -> float:
    """xi at the corner from a coarse auxiliary solve."""
    P, ic = _aux_grid(c, inner, outer, theta_corner, n_rays, n_layers)
    return _harmonic_fields(P, ic)[3]


def _levels(a, M, dxi, n_r, max_growth, first_layer_factor):
    """eta levels: the log-spaced circles of an annulus of modulus M with geometric layers."""
    logR = math.pi / M
    R = a * math.exp(logR)
    q, h1 = _growth_ratio(R - a, first_layer_factor * a * math.pi * dxi, n_r, max_growth)
    jj = np.arange(n_r + 1)
    s = a + (h1 * jj if q == 1.0 else h1 * (q ** jj - 1.0) / (q - 1.0))
    G = np.log(s / a) / logR
    G[0], G[-1] = 0.0, 1.0
    return G


def _conformal_grid(c, inner, outer, theta_corner, n_up, n_dn, n_r, max_growth,
                    first_layer_factor, oversample, a_ref):
    """Grid (nt, 2, n_r + 1) on the harmonic coordinates (see the module docstring)."""
    n_rays = max(32, oversample * (n_up + n_dn))
    n_layers = max(2 * n_r, 24)
    P, ic = _aux_grid(c, inner, outer, theta_corner, n_rays, n_layers)
    E, X, M, xic = _harmonic_fields(P, ic)
    if not 0.0 < xic < 1.0 or not M > 0:
        raise ValueError("harmonic coordinates failed (curves not star-shaped about the centre?)")
    xis = np.concatenate((np.linspace(0.0, xic, n_up + 1), np.linspace(xic, 1.0, n_dn + 1)[1:]))
    xis[n_up] = xic
    G = _levels(a_ref, M, xic / n_up, n_r, max_growth, first_layer_factor)
    # 1) along each auxiliary ray: the points where eta = G_j, and xi there
    nr_aux = P.shape[0]
    Q = np.empty((2, nr_aux, n_r + 1))
    XQ = np.empty((nr_aux, n_r + 1))
    for i in range(nr_aux):
        e = np.maximum.accumulate(E[i])
        Q[0, i] = np.interp(G, e, P[i, 0])
        Q[1, i] = np.interp(G, e, P[i, 1])
        XQ[i] = np.interp(G, e, X[i])
    # 2) along each level line: the points where xi = xi_i
    out = np.empty((xis.size, 2, n_r + 1))
    for j in range(n_r + 1):
        x = np.maximum.accumulate(XQ[:, j])
        out[:, 0, j] = np.interp(xis, x, Q[0, :, j])
        out[:, 1, j] = np.interp(xis, x, Q[1, :, j])
    # boundary vertices exactly on the curves, the axis exactly at r = 0, the corner exact
    for j, curve in ((0, inner), (n_r, outer)):
        phi = np.arctan2(out[:, 0, j], out[:, 1, j] - c[1])
        phi[0], phi[-1] = 0.0, math.pi
        if j == n_r:
            phi[n_up] = theta_corner
        out[:, :, j] = curve.points(phi).T
    out[0, 0, :] = 0.0
    out[-1, 0, :] = 0.0
    return out, xis, G, M


def _finish(P, c, i_corner, method, check, xi=None, levels=None, M=None, inner=None,
            outer=None) -> RayMesh:
    """Triangulate the grid P, tag its boundaries, and collect the diagnostics."""
    p, t, index = _triangulate(P)
    if check:
        sa = signed_areas(p, t)
        if np.any(sa <= 0):
            raise ValueError(f"mesh has {np.count_nonzero(sa <= 0)} non-positive triangles "
                             "(curves not star-shaped about the centre?)")
    mesh = skfem.MeshTri(p, t, sort_t=False)  # sort_t=True would destroy the orientation
    ic = int(i_corner)
    mesh = mesh.with_boundaries({
        "axis": _facet_numbers(mesh, np.concatenate((index[0, :-1], index[-1, :-1])),
                               np.concatenate((index[0, 1:], index[-1, 1:]))),
        "cavity": _facet_numbers(mesh, index[:-1, 0], index[1:, 0]),
        "surface": _facet_numbers(mesh, index[:ic, -1], index[1:ic + 1, -1]),
        "far": _facet_numbers(mesh, index[ic:-1, -1], index[ic + 1:, -1]),
    })
    th_in = np.arctan2(P[:, 0, 0], P[:, 1, 0] - c[1])
    th_out = np.arctan2(P[:, 0, -1], P[:, 1, -1] - c[1])
    th_in[0] = th_out[0] = 0.0
    th_in[-1] = th_out[-1] = math.pi
    dl = np.hypot(*np.diff(P, axis=2).transpose(1, 0, 2))  # (nt, n_r) layer lengths
    growth = (dl[:, 1:] / dl[:, :-1]).max(axis=1) if dl.shape[1] > 1 else np.ones(len(dl))
    seg = np.hypot(*np.diff(P[:, :, 0].T, axis=1))
    arc = np.concatenate(([seg[0]], 0.5 * (seg[:-1] + seg[1:]), [seg[-1]]))
    return RayMesh(mesh=mesh, index=index, centre=np.array(c, dtype=float), i_corner=ic,
                   theta=th_in, theta_outer=th_out, method=method, xi=xi, levels=levels,
                   modulus=M, growth=growth, first_layer=dl[:, 0],
                   first_layer_aspect=dl[:, 0] / arc,
                   inner_curve=None if inner is None else inner.points,
                   outer_curve=None if outer is None else outer.points)


def _build(c, inner, outer, theta_corner, n_up, n_dn, n_r, *, max_growth, first_layer_factor,
           method, oversample, check, a_ref, rays=None) -> RayMesh:
    """Common path of ray_mesh and ray_mesh_from_curves."""
    if method == "rays":
        th = ray_angles(theta_corner, n_up, n_dn) if rays is None else rays
        P = _straight_grid(inner.points(th), outer.points(th), n_r, max_growth,
                           first_layer_factor)
        P[0, 0, :] = 0.0
        P[-1, 0, :] = 0.0
        return _finish(P, c, n_up, method, check, inner=inner, outer=outer)
    P, xis, G, M = _conformal_grid(c, inner, outer, theta_corner, n_up, n_dn, n_r, max_growth,
                                   first_layer_factor, oversample, a_ref)
    return _finish(P, c, n_up, method, check, xi=xis, levels=G, M=M, inner=inner, outer=outer)


def ray_mesh(spec: RayMeshSpec) -> RayMesh:
    """The undeformed mesh of spec (flat ground, circular cavity and far circle, exact)."""
    c, inner, outer = _spec_curves(spec)
    return _build(c, inner, outer, spec.theta_s, spec.n_theta_up, spec.n_theta_down, spec.n_r,
                  max_growth=spec.max_growth, first_layer_factor=spec.first_layer_factor,
                  method=spec.method, oversample=spec.oversample, check=True,
                  a_ref=float(spec.a))


def ray_mesh_from_curves(centre, theta, inner, outer, n_r: int, *, i_corner: int,
                         n_theta_up: int | None = None, n_theta_down: int | None = None,
                         max_growth: float = 1.25, first_layer_factor: float = 1.0,
                         method: str = "conformal", oversample: int = 4,
                         far_radius: float | None = None, check: bool = True) -> RayMesh:
    """Mesh between an inner and an outer curve given as distances along the rays theta.

    theta increases from exactly 0.0 to exactly pi; the curves are the polylines through
    centre + distance * d(theta); theta[i_corner] is the surface / far corner. The mesh has
    n_theta_up lines steps above the corner line and n_theta_down below (defaults: i_corner
    and len(theta) - 1 - i_corner; with method='rays' and the defaults the rays are theta).
    far_radius, if given, makes the outer curve beyond the corner the exact circle of that
    radius about the centre (the samples there are then ignored). With check, a non-positive
    triangle raises ValueError.
    """
    c = np.asarray(centre, dtype=float).reshape(2)
    th = np.asarray(theta, dtype=float)
    if th.ndim != 1 or th.size < 5:
        raise ValueError(f"theta must be 1-D with at least 5 rays, got shape {th.shape}")
    if th[0] != 0.0 or th[-1] != math.pi or np.any(np.diff(th) <= 0):
        raise ValueError("theta must increase strictly from exactly 0.0 to exactly pi")
    if c[0] != 0.0:
        raise ValueError(f"centre must be on the axis (r = 0.0), got {c!r}")
    if isinstance(n_r, bool) or not isinstance(n_r, (int, np.integer)) or n_r < 1:
        raise ValueError(f"n_r must be an integer >= 1, got {n_r!r}")
    if isinstance(i_corner, bool) or not isinstance(i_corner, (int, np.integer)) \
            or not 0 < i_corner < th.size - 1:
        raise ValueError(f"i_corner must be an integer in [1, {th.size - 2}], got {i_corner!r}")
    if method not in _METHODS:
        raise ValueError(f"method must be one of {_METHODS}, got {method!r}")
    if not max_growth >= 1.0:
        raise ValueError(f"max_growth must be >= 1, got {max_growth!r}")
    if not first_layer_factor > 0:
        raise ValueError(f"first_layer_factor must be > 0, got {first_layer_factor!r}")
    if isinstance(oversample, bool) or not isinstance(oversample, (int, np.integer)) \
            or oversample < 1:
        raise ValueError(f"oversample must be an integer >= 1, got {oversample!r}")
    n_up = int(i_corner) if n_theta_up is None else int(n_theta_up)
    n_dn = th.size - 1 - int(i_corner) if n_theta_down is None else int(n_theta_down)
    if n_up < 2 or n_dn < 2:
        raise ValueError(f"n_theta_up and n_theta_down must be >= 2, got {n_up}, {n_dn}")
    s_in = np.asarray(inner, dtype=float)
    s_out = np.asarray(outer, dtype=float)
    for name, s in (("inner", s_in), ("outer", s_out)):
        if s.shape != th.shape:
            raise ValueError(f"{name} must have shape {th.shape}, got {s.shape}")
        if not np.all(np.isfinite(s)) or np.any(s <= 0):
            raise ValueError(f"{name} distances must be finite and > 0")
    if np.any(s_out <= s_in):
        raise ValueError("outer distances must exceed inner distances on every ray")
    inner_c = _Curve.from_samples(c, th, s_in)
    outer_c = _Curve.from_samples(c, th, s_out)
    if far_radius is not None:
        if not (isinstance(far_radius, (int, float)) and math.isfinite(far_radius)
                and far_radius > s_in.max()):
            raise ValueError(f"far_radius must be a finite number beyond the inner curve, got "
                             f"{far_radius!r}")
        outer_c = _with_far_circle(outer_c, c, float(th[i_corner]), float(far_radius))
    rays = th if (method == "rays" and n_up == i_corner and n_dn == th.size - 1 - i_corner) \
        else None
    # reference cavity radius for the layer levels: the radius of a circle of equal arc length
    X = c[:, None] + s_in[None, :] * _dirs(th)
    a_ref = float(np.hypot(*np.diff(X, axis=1)).sum() / math.pi)
    return _build(c, inner_c, outer_c, float(th[i_corner]), n_up, n_dn, n_r,
                  max_growth=max_growth, first_layer_factor=first_layer_factor, method=method,
                  oversample=oversample, check=check, a_ref=a_ref, rays=rays)


# ------------------------------------------------------------------ meshes of the benchmarks


def annulus_mesh(a: float, b: float, n_r: int, n_theta: int) -> skfem.MeshTri2:
    """The half annulus a <= |x| <= b, r >= 0 (a spherical shell in axisymmetry): rays at equal
    angles, log-spaced circles, quads split along alternating diagonals, curved (P2) boundary
    edges. Boundaries 'axis', 'cavity' (|x| = a) and 'far' (|x| = b)."""
    if not (0 < a < b):
        raise ValueError(f"annulus_mesh needs 0 < a < b, got a = {a!r}, b = {b!r}")
    R = a * (b / a) ** np.linspace(0.0, 1.0, n_r + 1)
    th = np.linspace(0.0, math.pi, n_theta + 1)
    TT, RR = np.meshgrid(th, R, indexing="ij")
    P = np.array([RR * np.sin(TT), RR * np.cos(TT)]).reshape(2, -1)
    P[0, np.isclose(TT.ravel(), 0.0) | np.isclose(TT.ravel(), math.pi)] = 0.0
    idx = np.arange(P.shape[1]).reshape(n_theta + 1, n_r + 1)
    tris = []
    for i in range(n_theta):
        for j in range(n_r):
            v00, v01, v10, v11 = idx[i, j], idx[i, j + 1], idx[i + 1, j], idx[i + 1, j + 1]
            if (i + j) % 2 == 0:
                tris += [(v00, v01, v11), (v00, v11, v10)]
            else:
                tris += [(v00, v01, v10), (v01, v11, v10)]
    t = np.ascontiguousarray(np.array(tris).T)
    sa = signed_areas(P, t)
    t[1:, sa < 0] = t[2:0:-1, sa < 0]
    m = skfem.MeshTri(P, t, sort_t=False)
    bnd = {
        "axis": boundary_facets_by_vertices(m, lambda x: x[0] == 0.0),
        "cavity": boundary_facets_by_vertices(m, lambda x: np.hypot(x[0], x[1]) < a * (1 + 1e-9)),
        "far": boundary_facets_by_vertices(m, lambda x: np.hypot(x[0], x[1]) > b * (1 - 1e-9)),
    }
    m2 = skfem.MeshTri2.from_mesh(m)
    dl = m2.doflocs.copy()
    nv = P.shape[1]
    for name, rad in (("cavity", a), ("far", b)):
        mid = dl[:, nv + bnd[name]]
        dl[:, nv + bnd[name]] = mid * (rad / np.hypot(mid[0], mid[1]))
    dl[0, dl[0] <= 0.0] = 0.0
    return skfem.MeshTri2(dl, np.ascontiguousarray(m2.t), _boundaries=bnd, sort_t=False)


def block_mesh(width: float, depth: float, n_x: int, n_z: int) -> skfem.MeshTri2:
    """The rectangle 0 <= r <= width, -depth <= z <= 0 (a cylinder of the medium). Boundaries
    'axis' (r = 0), 'surface' (z = 0), 'far' (the side r = width and the bottom z = -depth)."""
    m = skfem.MeshTri.init_tensor(np.linspace(0.0, width, n_x + 1), np.linspace(-depth, 0.0, n_z + 1))
    bnd = {
        "axis": boundary_facets_by_vertices(m, lambda x: x[0] == 0.0),
        "surface": boundary_facets_by_vertices(m, lambda x: x[1] == 0.0),
        "far": boundary_facets_by_vertices(m, lambda x: (x[0] == width) | (x[1] == -depth)),
    }
    m2 = skfem.MeshTri2.from_mesh(m)
    return skfem.MeshTri2(np.ascontiguousarray(m2.doflocs), np.ascontiguousarray(m2.t), _boundaries=bnd,
                          sort_t=False)
