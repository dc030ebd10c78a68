"""Carrying fields from an old (deformed) mesh to a new mesh of the same domain (re-meshing).

Point location (``Locator``). The old mesh is a triangle mesh, straight (MeshTri) or
isoparametric quadratic (MeshTri2: x = F_e(X) = sum_k N_k(X) x_k over the 3 vertices and the 3
mid-side nodes). A point is located in two stages:

1. matplotlib's ``TrapezoidMapTriFinder`` on the straight-sided vertex triangles gives a
   candidate element in O(log n); the reference coordinates X = F_e^-1(x) are then found by
   Newton on the quadratic map, started from the affine inverse of the vertex triangle (exact,
   and no Newton step, when the element's mid-side nodes are at the edge midpoints). The
   candidate is accepted if X is in the reference triangle (to ``tol``).
2. The points that are left (missed by the straight triangles, e.g. in the sliver between a
   chord and a curved edge, in the neighbour across a curved interior edge, or outside the old
   mesh) are tried against the ``k`` (8) elements with the nearest centroids (scipy cKDTree).
   The candidates are first screened with their straight triangles: a curved element lies
   within 4/3 max|mid-side node - chord midpoint| of its vertex triangle, so the candidates that
   cannot be the nearest are dropped without a Newton solve. In each remaining one: Newton, X
   projected onto the reference triangle (xi >= 0, eta >= 0, xi + eta <= 1) in the metric
   J^T J of the element map, then two projected Gauss-Newton steps on |x - F_e(X)| (so the
   result is the nearest point of the physical element: exactly for a straight element, to
   round-off for a curved one near it); the candidate whose F_e(X) is nearest to x wins. A
   point slightly outside the old mesh so gets the nearest element and clamped reference
   coordinates: its value is that of the nearest boundary point (constant extrapolation along
   the normal). For points farther than an element or so the nearest element may be missed
   among the k candidates (then a nearby boundary element, ~1e-4 relative off in distance).
   If the trapezoid map cannot be built (an invalid, overlapping vertex triangulation), or
   misses, stage 2 covers every point.

Every located point ends with reference coordinates inside the reference triangle, so the
values of the P1 hat functions there are in [0, 1] and sum to 1.

Nodal fields (``interpolation_matrix``, ``transfer_nodal``). Values of a field of a Lagrange
basis at points are sum_k phi_k(X) u[dof_k(e)] (the values of H1 Lagrange basis functions do not
depend on the mapping). For a vector basis the rows are stacked by component: first the r
values at all points, then the z values (skfem's ``probes`` layout). A field is carried to a new
basis by interpolating it at the new dof locations, each vector component at its own dofs: it
is exact (to round-off) for every field that both spaces represent on the same geometry, e.g. a
quadratic vector field P2 -> P2 between two straight-edged meshes of one polygonal domain, or a
linear field between isoparametric meshes (new points inside the old mesh).

Quadrature-point data (``QuadratureTransfer``, ``transfer_quadrature``). Two methods:

- 'lumped' (default): lumped L2 projection onto the continuous P1 space of the old mesh,
  p_v = sum_{e,q} psi_v w q / sum_{e,q} psi_v w (psi_v the hat function of vertex v, w the
  quadrature weight |det J| times r, or the area weight only with weight='area'), then the P1
  value at each new quadrature point. The whole transfer is a linear map whose matrix has
  non-negative entries and rows summing to one: every new value is a convex combination of the
  old values of the old elements sharing a vertex with the old element that contains the new
  point, with the same coefficients for every component. Hence constants are kept exactly, no
  value overshoots the old local (so global) min / max, and a tensor state stays in any convex
  set it was in (e.g. a convex yield surface: if sqrt(J2(s)) <= c + k p held at every old point
  it holds at every new one). With weight='r' the projection conserves int q r dA exactly on the
  old mesh (the evaluation step then changes it by O(h^2)). Cost: smoothing on the scale of an
  element; accuracy O(h) at boundary vertices (where the patch is one-sided), typically O(h^2)
  inside on smooth meshes.
- 'linear': element-wise least-squares linear fit (in the reference coordinates, with the
  reference quadrature weights: one fixed 3 x nq matrix for every element; exact for linear data
  on straight elements), limited by a Barth-Jespersen factor phi in [0, 1] per element and per
  component, q_e(X) = m_e + phi (L_e(X) - m_e), so that its values on the whole element stay in
  [lo_e, hi_e], the min / max of the old data over the elements sharing a vertex with e; then
  evaluated at the new points. Second order where the limiter is inactive, bounded by the same
  local bounds, constants exact; but the limiter acts per component, so a convex constraint
  coupling components (a yield surface) is not guaranteed.

Both methods clip the result to the local bounds as a guard against round-off (clip=False
leaves it out: the bounds then hold to round-off, ~1e-16 relative). Flags and other
data that must not be averaged use ``transfer_quadrature_nearest`` (the value of the nearest old
quadrature point, via a cKDTree). ``conserved_remap_check`` compares int f r dA on the old and the
new mesh.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree
from skfem import ElementTriP1, ElementTriP2, ElementVector
from skfem.element import ElementH1

__all__ = [
    "Location",
    "Locator",
    "project_reference",
    "interpolation_matrix",
    "nodal_transfer_matrix",
    "transfer_nodal",
    "QuadratureTransfer",
    "transfer_quadrature",
    "transfer_quadrature_nearest",
    "quadrature_points",
    "integrate_r",
    "conserved_remap_check",
]


# ----------------------------------------------------------------------------- reference triangle


def _outside(X):
    """How far X lies outside the reference triangle (<= 0 inside): max(-xi, -eta, xi + eta - 1)."""
    return np.maximum(np.maximum(-X[0], -X[1]), X[0] + X[1] - 1.0)


def project_reference(X, G=None):
    """Nearest point of the reference triangle to X (2, ...) in the metric G (2, 2, ...) or Euclidean."""
    X = np.asarray(X, float)
    if G is None:
        G = np.broadcast_to(np.eye(2).reshape((2, 2) + (1,) * (X.ndim - 1)), (2, 2) + X.shape[1:])
    inside = _outside(X) <= 0.0
    best, dbest = X.copy(), np.full(X.shape[1:], np.inf)
    for P, Q in (((0.0, 0.0), (1.0, 0.0)), ((0.0, 0.0), (0.0, 1.0)), ((1.0, 0.0), (0.0, 1.0))):
        P = np.reshape(P, (2,) + (1,) * (X.ndim - 1))
        d = np.reshape(Q, P.shape) - P
        Gd = np.einsum("ij...,j...->i...", G, np.broadcast_to(d, X.shape))
        t = np.clip(np.sum((X - P) * Gd, axis=0) / np.sum(d * Gd, axis=0), 0.0, 1.0)
        Cp = P + t * d
        e = X - Cp
        dist = np.einsum("i...,ij...,j...->...", e, G, e)
        better = dist < dbest
        best = np.where(better, Cp, best)
        dbest = np.where(better, dist, dbest)
    return np.where(inside, X, best)


# ----------------------------------------------------------------------------- location


@dataclass
class Location:
    """Where points are: element, reference coordinates, inside flag and distance to the mesh."""

    element: np.ndarray   # (n,) element of each point (the nearest one for points outside)
    ref: np.ndarray       # (2, n) reference coordinates, always in the reference triangle
    inside: np.ndarray    # (n,) bool: the point is in the mesh (to the locator's tol)
    distance: np.ndarray  # (n,) |x - F_e(ref)|: 0 inside, distance to the mesh outside


_P2_COEF = np.array([                 # x(X) = sum_p c_p m_p(X), m = (1, a, b, a^2, a b, b^2), from
    [1, 0, 0, 0, 0, 0],               # the nodes (3 vertices, mid-sides 01, 12, 02) as skfem's
    [-3, -1, 0, 4, 0, 0],             # ElementTriP2 orders them
    [-3, 0, -1, 0, 0, 4],
    [2, 2, 0, -4, 0, 0],
    [4, 0, 0, -4, 4, -4],
    [2, 0, 2, 0, 0, -4],
], float)
_P1_COEF = np.array([[1, 0, 0], [-1, 1, 0], [-1, 0, 1], [0, 0, 0], [0, 0, 0], [0, 0, 0]], float)


class Locator:
    """Finds the element of a MeshTri / MeshTri2 containing points, and their reference coordinates."""

    def __init__(self, mesh, k: int = 8, tol: float = 1e-9, newton_iters: int = 8):
        self.mesh = mesh
        nel = mesh.t.shape[1]
        self.k = int(min(k, nel))
        self.tol = float(tol)
        self.newton_iters = int(newton_iters)
        elem = type(mesh.elem())
        if elem is ElementTriP2:
            quadratic = True
        elif elem is ElementTriP1:
            quadratic = False
        else:
            raise TypeError(f"Locator: triangle meshes of order 1 or 2 only, got {elem.__name__}")
        nodes = mesh.dofs.element_dofs if quadratic else mesh.t
        xe = np.asarray(mesh.doflocs, float)[:, nodes]               # (2, nn, nel)
        self.coef = np.einsum("pk,ike->ipe", _P2_COEF if quadratic else _P1_COEF, xe)
        v = xe[:, :3]                                                 # vertex triangles
        self.v0 = v[:, 0]                                             # (2, nel)
        A = np.stack([v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]], axis=1)  # (2, 2, nel): x = v0 + A X
        self.A = A
        det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
        det = np.where(det == 0.0, np.finfo(float).tiny, det)
        self.Ainv = np.stack([np.stack([A[1, 1], -A[0, 1]]), np.stack([-A[1, 0], A[0, 0]])]) / det
        if quadratic:                                                 # mid-side node offsets
            mids = 0.5 * np.stack([v[:, 0] + v[:, 1], v[:, 1] + v[:, 2], v[:, 0] + v[:, 2]], axis=1)
            dev = np.linalg.norm(xe[:, 3:] - mids, axis=0).max(axis=0)
        else:
            dev = np.zeros(nel)
        self.curved = dev > 1e-13 * np.sqrt(np.abs(det))              # (nel,) not affine
        self.dev = 4.0 / 3.0 * np.where(self.curved, dev, 0.0)        # bound on |F - F_affine|
        cen = self._F(np.full((2, nel), 1.0 / 3.0), np.arange(nel))
        self.tree = cKDTree(cen.T)
        self.trifinder = None
        try:
            import matplotlib.tri as mtri

            nv = mesh.nvertices                                       # (MeshTri2.p has all nodes)
            pv = np.asarray(mesh.doflocs, float)[:, :nv]
            self.trifinder = mtri.Triangulation(pv[0], pv[1], mesh.t.T).get_trifinder()
        except Exception:                                             # invalid triangulation
            self.trifinder = None

    def _F(self, X, E):
        """Physical points F_E(X) (2, ...) for reference points X (2, ...) in elements E (...)."""
        c = self.coef[:, :, E]
        a, b = X[0], X[1]
        return c[:, 0] + a * (c[:, 1] + a * c[:, 3] + b * c[:, 4]) + b * (c[:, 2] + b * c[:, 5])

    def jacobian(self, X, E):
        """Jacobians dx_i / dX_j (2, 2, ...) of the element maps at reference points X (2, ...)."""
        c = self.coef[:, :, E]
        a, b = X[0], X[1]
        return np.stack([c[:, 1] + 2 * a * c[:, 3] + b * c[:, 4],
                         c[:, 2] + a * c[:, 4] + 2 * b * c[:, 5]], axis=1)

    def affine_inverse(self, x, E):
        """Reference coordinates (2, ...) of x (2, ...) for the straight vertex triangles E (...)."""
        return np.einsum("ij...,j...->i...", self.Ainv[:, :, E], x - self.v0[:, E])

    def invert(self, x, E):
        """Reference coordinates (2, ...) of points x (2, ...) in elements E (...), not clamped."""
        X = self.affine_inverse(x, E)
        cur = self.curved[E].ravel()
        if not cur.any():
            return X
        shape = X.shape
        Xf, Ef, xf = X.reshape(2, -1), E.ravel(), np.reshape(x, (2, -1))
        act = np.nonzero(cur)[0]
        c, Xa, xa = self.coef[:, :, Ef[act]], Xf[:, act], xf[:, act]
        for _ in range(self.newton_iters):
            a, b = Xa
            r = xa - (c[:, 0] + a * (c[:, 1] + a * c[:, 3] + b * c[:, 4]) + b * (c[:, 2] + b * c[:, 5]))
            Ja = c[:, 1] + 2 * a * c[:, 3] + b * c[:, 4]              # dx / da
            Jb = c[:, 2] + a * c[:, 4] + 2 * b * c[:, 5]              # dx / db
            det = Ja[0] * Jb[1] - Jb[0] * Ja[1]
            det = np.where(np.abs(det) < 1e-300, 1e-300, det)
            dX = np.stack([(Jb[1] * r[0] - Jb[0] * r[1]) / det, (Ja[0] * r[1] - Ja[1] * r[0]) / det])
            Xa = np.clip(Xa + dX, -1.0, 2.0)
            conv = np.abs(dX).max(axis=0) < 1e-13
            if conv.any():
                Xf[:, act[conv]] = Xa[:, conv]
                keep = ~conv
                act, c, Xa, xa = act[keep], c[:, :, keep], Xa[:, keep], xa[:, keep]
                if act.size == 0:
                    break
        Xf[:, act] = Xa
        return Xf.reshape(shape)

    def _nearest(self, x):
        """Fallback for points x (2, m): the best of the k nearest-centroid elements."""
        m = x.shape[1]
        _, cand = self.tree.query(x.T, k=self.k)
        cand = np.asarray(cand, np.int64).reshape(m, -1).T                      # (k, m)
        xk = np.broadcast_to(x[:, None, :], (2,) + cand.shape)
        # straight triangles first: distance d0 to each; a curved element is within dev of it
        X0 = self.affine_inverse(xk, cand)
        A = self.A[:, :, cand]
        P0 = project_reference(X0, np.einsum("ki...,kj...->ij...", A, A))
        d0 = np.linalg.norm(np.einsum("ij...,j...->i...", A, P0 - X0), axis=0)
        dev = self.dev[cand]
        keep = d0 - dev <= (d0 + dev).min(axis=0) + 1e-14
        ks, ms = np.nonzero(keep)
        Ek, xs = cand[ks, ms], x[:, ms]
        Xs = self.invert(xs, Ek)                                                 # Newton
        ins = _outside(Xs) <= self.tol
        J = self.jacobian(project_reference(Xs), Ek)
        Ps = project_reference(Xs, np.einsum("ki...,kj...->ij...", J, J))      # physical metric
        res = xs - self._F(Ps, Ek)
        ds = np.linalg.norm(res, axis=0)
        for _ in range(2):                       # projected Gauss-Newton on |x - F(X)|, X in T
            J = self.jacobian(Ps, Ek)
            det = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
            det = np.where(np.abs(det) < 1e-300, 1e-300, det)
            step = np.stack([(J[1, 1] * res[0] - J[0, 1] * res[1]) / det,
                             (J[0, 0] * res[1] - J[1, 0] * res[0]) / det])
            P2 = project_reference(Ps + step, np.einsum("ki...,kj...->ij...", J, J))
            r2 = xs - self._F(P2, Ek)
            d2 = np.linalg.norm(r2, axis=0)
            better = d2 < ds
            Ps, res, ds = np.where(better, P2, Ps), np.where(better, r2, res), np.where(better, d2, ds)
        ds = np.where(ins, 0.0, ds)
        alt = P0[:, ks, ms]                                                      # if Newton failed
        da = np.linalg.norm(self._F(alt, Ek) - xs, axis=0)
        use_alt = (da < ds) & ~ins
        Ps = np.where(use_alt, alt, Ps)
        ds = np.where(use_alt, da, ds)
        Xs = np.where(ins, Xs, Ps)
        D = np.full(cand.shape, np.inf)
        D[ks, ms] = ds
        j = np.argmin(D, axis=0)
        pos = np.full(cand.shape, -1)
        pos[ks, ms] = np.arange(ks.size)
        sel = pos[j, np.arange(m)]
        return Ek[sel], Xs[:, sel], ds[sel], ins[sel]

    def locate(self, x) -> Location:
        """Element, clamped reference coordinates, inside flag and distance of points x (2, n)."""
        x = np.asarray(x, float).reshape(2, -1)
        n = x.shape[1]
        E = np.full(n, -1, np.int64)
        if self.trifinder is not None:
            try:
                E = np.asarray(self.trifinder(x[0], x[1]), np.int64)
            except Exception:
                E = np.full(n, -1, np.int64)
        X = np.zeros((2, n))
        found = E >= 0
        if found.any():
            X[:, found] = self.invert(x[:, found], E[found])
        ok = found.copy()
        ok[found] = _outside(X[:, found]) <= self.tol
        inside = ok.copy()
        dist = np.zeros(n)
        bad = np.nonzero(~ok)[0]
        if bad.size:
            E[bad], X[:, bad], dist[bad], inside[bad] = self._nearest(x[:, bad])
        return Location(E, project_reference(X), inside, dist)

    __call__ = locate


# ----------------------------------------------------------------------------- nodal fields


def _locator_for(basis, locator):
    """The given locator, or a new one of the basis's mesh."""
    return locator if locator is not None else Locator(basis.mesh)


def _matrix_at(basis, loc: Location):
    """Sparse matrix of the basis's functions at located points (components stacked)."""
    E, X = loc.element, loc.ref
    n = E.size
    edofs = basis.dofs.element_dofs                                   # (Nbfun, nel) full mesh
    elem = basis.elem
    rows, cols, vals = [], [], []
    if isinstance(elem, ElementVector) and isinstance(elem.elem, ElementH1):
        dim, inner = elem.dim, elem.elem
        nrow = dim * n
        for j in range(edofs.shape[0] // dim):
            phi = np.broadcast_to(inner.lbasis(X, j)[0], (n,))
            for c in range(dim):
                rows.append(c * n + np.arange(n))
                cols.append(edofs[j * dim + c, E])
                vals.append(phi)
    elif isinstance(elem, ElementH1):
        nrow = n
        for k in range(edofs.shape[0]):
            rows.append(np.arange(n))
            cols.append(edofs[k, E])
            vals.append(np.broadcast_to(elem.lbasis(X, k)[0], (n,)))
    else:                                                             # general: skfem's gbasis
        pts = X[:, :, None]
        comp = None
        for k in range(edofs.shape[0]):
            v = np.asarray(elem.gbasis(basis.mapping, pts, k, tind=E)[0].value)
            v = v.reshape(-1, n)
            comp = v.shape[0]
            rows.append(np.arange(comp * n))
            cols.append(np.tile(edofs[k, E], comp))
            vals.append(v.ravel())
        nrow = comp * n
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(nrow, basis.N))


def interpolation_matrix(basis, x, locator=None) -> sp.csr_matrix:
    """CSR P: P @ u = values of a field u of basis at points x (2, n) (vector: all r, then all z)."""
    loc = _locator_for(basis, locator).locate(x)
    return _matrix_at(basis, loc)


def _components(basis):
    """Component number (N,) of each dof of a basis (0 for a scalar basis)."""
    comp = np.zeros(basis.N, np.int64)
    if isinstance(basis.elem, ElementVector):
        for c, idx in enumerate(basis.split_indices()):
            comp[idx] = c
    return comp


def nodal_transfer_matrix(old_basis, new_basis, locator=None) -> sp.csr_matrix:
    """CSR T (N_new, N_old): a field of old_basis interpolated at new_basis's dof locations."""
    if type(old_basis.elem) is not type(new_basis.elem):
        raise TypeError("nodal transfer needs the same element on both meshes")
    x = np.asarray(new_basis.doflocs, float)
    xu, inv = np.unique(x.T, axis=0, return_inverse=True)             # vector dofs share points
    inv = np.asarray(inv).ravel()
    P = interpolation_matrix(old_basis, xu.T, locator)
    rows = _components(new_basis) * xu.shape[0] + inv
    return P[rows]


def transfer_nodal(old_basis, new_basis, field, locator=None):
    """A field (N_old, ...) of old_basis carried to new_basis by interpolation at its dofs."""
    return nodal_transfer_matrix(old_basis, new_basis, locator) @ np.asarray(field)


# ----------------------------------------------------------------------------- quadrature data


def quadrature_points(basis):
    """Quadrature points of a basis, flattened element by element: (2, nel * nq)."""
    return np.asarray(basis.global_coordinates()).reshape(2, -1)


def _patch_bounds(t, qmin, qmax):
    """Min / max of element values (M, nel) over the elements sharing a vertex with each element."""
    nv = int(t.max()) + 1                                             # vertices are numbered first
    tv = t.ravel()                                                    # vertex of (k, e)
    te = np.tile(np.arange(t.shape[1]), t.shape[0])
    order = np.argsort(tv, kind="stable")
    starts = np.concatenate([[0], np.nonzero(np.diff(tv[order]))[0] + 1])
    verts = tv[order][starts]
    vmin = np.full(qmin.shape[:-1] + (nv,), np.inf)
    vmax = np.full(qmax.shape[:-1] + (nv,), -np.inf)
    vmin[..., verts] = np.minimum.reduceat(qmin[..., te[order]], starts, axis=-1)
    vmax[..., verts] = np.maximum.reduceat(qmax[..., te[order]], starts, axis=-1)
    lo = np.minimum(np.minimum(vmin[..., t[0]], vmin[..., t[1]]), vmin[..., t[2]])
    hi = np.maximum(np.maximum(vmax[..., t[0]], vmax[..., t[1]]), vmax[..., t[2]])
    return lo, hi


class QuadratureTransfer:
    """Reusable transfer of quadrature data (..., nel_old, nq_old) to new_basis's points."""

    def __init__(self, old_basis, new_basis, method: str = "lumped", weight: str = "r",
                 locator=None, clip: bool = True):
        if method not in ("lumped", "linear"):
            raise ValueError(f"method must be 'lumped' or 'linear', got {method!r}")
        if weight not in ("r", "area"):
            raise ValueError(f"weight must be 'r' or 'area', got {weight!r}")
        self.method, self.weight, self.clip = method, weight, clip
        mesh = old_basis.mesh
        self.t = mesh.t
        self.nel_old, self.nq_old = np.asarray(old_basis.dx).shape
        xq_new = np.asarray(new_basis.global_coordinates())
        self.new_shape = xq_new.shape[1:]
        self.loc = _locator_for(old_basis, locator).locate(xq_new.reshape(2, -1))
        Xq = np.asarray(old_basis.X)                                  # (2, nq) reference qp
        if method == "lumped":
            psi = np.stack([1.0 - Xq[0] - Xq[1], Xq[0], Xq[1]])       # (3, nq) hat functions
            w = np.asarray(old_basis.dx)
            if weight == "r":
                w = w * np.asarray(old_basis.global_coordinates())[0]
            nv = mesh.nvertices
            data = psi[:, None, :] * w[None]                          # (3, nel, nq)
            rows = np.broadcast_to(self.t[:, :, None], data.shape)
            cols = np.broadcast_to(np.arange(data[0].size).reshape(data[0].shape), data.shape)
            M = np.bincount(rows.ravel(), weights=data.ravel(), minlength=nv)
            if np.any(M <= 0):
                raise ValueError("lumped projection: a vertex has no positive weight "
                                 "(weight='r' with r <= 0?)")
            self.projection = sp.csr_matrix(
                ((data / M[rows]).ravel(), (rows.ravel(), cols.ravel())),
                shape=(nv, data[0].size))
            X = self.loc.ref
            bary = np.stack([1.0 - X[0] - X[1], X[0], X[1]])          # (3, n) in [0, 1]
            n = bary.shape[1]
            self.evaluation = sp.csr_matrix(
                (bary.T.ravel(), (np.repeat(np.arange(n), 3), self.t[:, self.loc.element].T.ravel())),
                shape=(n, nv))
        else:
            A = np.stack([np.ones(Xq.shape[1]), Xq[0], Xq[1]], axis=1)  # (nq, 3)
            W = np.asarray(old_basis.W)
            self.fit = np.linalg.solve(A.T @ (W[:, None] * A), A.T * W)  # (3, nq)

    def __call__(self, q):
        """The data q (..., nel_old, nq_old) at the new quadrature points: (..., nel_new, nq_new)."""
        q = np.asarray(q, float)
        if q.shape[-2:] != (self.nel_old, self.nq_old):
            raise ValueError(f"expected (..., {self.nel_old}, {self.nq_old}), got {q.shape}")
        lead = q.shape[:-2]
        Q = q.reshape((-1, self.nel_old, self.nq_old))
        E, X = self.loc.element, self.loc.ref
        lo, hi = _patch_bounds(self.t, Q.min(-1), Q.max(-1))          # (M, nel_old)
        if self.method == "lumped":
            out = (self.evaluation @ (self.projection @ Q.reshape(Q.shape[0], -1).T)).T
        else:
            c = np.einsum("kq,meq->mke", self.fit, Q)                 # (M, 3, nel) coefficients
            m = c[:, 0] + (c[:, 1] + c[:, 2]) / 3.0                   # value at the centroid
            phi = np.ones_like(m)
            for a, b in ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0)):        # extremes at the vertices
                d = c[:, 0] + a * c[:, 1] + b * c[:, 2] - m
                with np.errstate(divide="ignore", invalid="ignore"):
                    lim = np.where(d > 0, (hi - m) / d, np.where(d < 0, (lo - m) / d, 1.0))
                phi = np.minimum(phi, np.where(np.abs(d) > 0, lim, 1.0))
            phi = np.clip(phi, 0.0, 1.0)
            ce = c[:, :, E]                                           # (M, 3, n)
            lin = ce[:, 0] + X[0] * ce[:, 1] + X[1] * ce[:, 2]
            me = m[:, E]
            out = me + phi[:, E] * (lin - me)
        if self.clip:                                                 # round-off guard
            out = np.clip(out, lo[:, E], hi[:, E])
        return out.reshape(lead + tuple(self.new_shape))


def transfer_quadrature(old_basis, new_basis, q, method: str = "lumped", weight: str = "r",
                        locator=None, clip: bool = True):
    """Quadrature data q (..., nel_old, nq) carried to new_basis's quadrature points (bounded)."""
    return QuadratureTransfer(old_basis, new_basis, method, weight, locator, clip)(q)


def transfer_quadrature_nearest(old_basis, new_basis, q):
    """Quadrature data (..., nel_old, nq) of any dtype (flags) from the nearest old point."""
    q = np.asarray(q)
    xo = quadrature_points(old_basis)
    xn = np.asarray(new_basis.global_coordinates())
    _, idx = cKDTree(xo.T).query(xn.reshape(2, -1).T)
    flat = q.reshape(q.shape[:-2] + (-1,))
    if flat.shape[-1] != xo.shape[1]:
        raise ValueError(f"expected (..., nel, nq) with nel * nq = {xo.shape[1]}, got {q.shape}")
    return flat[..., idx].reshape(q.shape[:-2] + xn.shape[1:])


# ----------------------------------------------------------------------------- checks


def integrate_r(basis, f):
    """int f r dA (2 pi dropped) of quadrature data f (nel, nq) or a scalar basis's dof vector."""
    f = np.asarray(f, float)
    dx = np.asarray(basis.dx)
    if f.shape != dx.shape:
        f = np.asarray(basis.interpolate(f))
    return float(np.sum(f * dx * np.asarray(basis.global_coordinates())[0]))


def conserved_remap_check(old_basis, old_field, new_basis, new_field) -> dict:
    """int f r dA of a scalar field on the old and the new mesh, and their (relative) difference."""
    a = integrate_r(old_basis, old_field)
    b = integrate_r(new_basis, new_field)
    scale = max(abs(a), abs(b), np.finfo(float).tiny)
    return {"old": a, "new": b, "difference": b - a, "relative": (b - a) / scale,
            "volume_old": integrate_r(old_basis, np.ones_like(np.asarray(old_basis.dx))),
            "volume_new": integrate_r(new_basis, np.ones_like(np.asarray(new_basis.dx)))}
