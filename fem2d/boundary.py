"""Pressure loads on moving boundaries, as derivatives of a volume.

For a boundary piece of the medium traversed with the medium on the left (so the right-hand
normal n = (z', -r') points out of the medium), W = -pi int r^2 dz satisfies
dW = -int n . du dA (dA = 2 pi r ds): a pressure p acting on that piece does the virtual work
p dW. For the cavity W is its volume V1; for the ground surface it is minus the volume of the
dome above z = 0. So the follower load of the cavity gas is p1 dV1/du, its stiffness
p1 d2V1/du2 (+ dp1/dV1 dV1/du dV1/du^T through the adiabat), and the gas work p1 dV1 is exact.

Geometry: quadratic (isoparametric P2) facets, positions x = X + du at the facet's two
vertices and its mid-side node. The integrand r^2 z' is of degree 5 on a quadratic facet: a
3-point Gauss rule integrates it exactly. All values are divided by 2 pi (the forms of the
solver drop the 2 pi consistently).
"""
from __future__ import annotations

import numpy as np


def _quadratic_shapes(s):
    """The quadratic shape functions of a facet's nodes (start, end, middle) at s in [0, 1],
    and their derivatives d/ds: two arrays (3 nodes, len(s))."""
    return (np.array([(1 - s) * (1 - 2 * s), s * (2 * s - 1), 4 * s * (1 - s)]),
            np.array([4 * s - 3, 4 * s - 1, 4 - 8 * s]))


# the facet rule (also fem2d.remesh's): 3-point Gauss-Legendre on [0, 1], the shape functions
# and their derivatives at its points
GAUSS_POINTS = 0.5 + 0.5 * np.array([-np.sqrt(0.6), 0.0, np.sqrt(0.6)])
GAUSS_WEIGHTS = np.array([5.0, 8.0, 5.0]) / 18.0
SHAPE, SHAPE_DS = _quadratic_shapes(GAUSS_POINTS)


def oriented_facets(mesh, facets):
    """The facets' (start, end) vertices ordered so that the medium lies on the left."""
    f = mesh.facets[:, facets]
    tri = mesh.f2t[0, facets]
    third = mesh.t[:, tri]
    other = np.where((third != f[0]) & (third != f[1]), third, -1).max(axis=0)
    p = mesh.p
    a, b, c = p[:, f[0]], p[:, f[1]], p[:, other]
    area = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])
    start = np.where(area > 0, f[0], f[1])
    end = np.where(area > 0, f[1], f[0])
    return start, end


def facet_nodes(basis, mesh, facets):
    """P2 dof numbers (r and z) of each facet's start, end and mid-side node: arrays (3, nf) each."""
    start, end = oriented_facets(mesh, facets)
    nd = basis.nodal_dofs          # (2, nvertices): r and z dof of each vertex
    fd = basis.facet_dofs          # (2, nfacets)
    rdofs = np.array([nd[0, start], nd[0, end], fd[0, facets]])
    zdofs = np.array([nd[1, start], nd[1, end], fd[1, facets]])
    return rdofs, zdofs


def volume_functional(r, z, order=2):
    """W / 2 pi = -(1/2) int r^2 dz summed over quadratic facets; r, z: (3, nf) node coordinates
    (start, end, middle). Returns W, dW (2, 3, nf) [d/dr, d/dz] and, with order=2, the Hessian
    blocks H_rr (3, 3, nf) and H_rz (3, 3, nf) (H_zz = 0)."""
    rq = np.einsum("kq,kf->qf", SHAPE, r)          # r at the Gauss points
    zq = np.einsum("kq,kf->qf", SHAPE_DS, z)       # dz/ds
    W = -0.5 * np.einsum("q,qf->", GAUSS_WEIGHTS, rq * rq * zq)
    dWr = -np.einsum("q,kq,qf->kf", GAUSS_WEIGHTS, SHAPE, rq * zq)
    dWz = -0.5 * np.einsum("q,kq,qf->kf", GAUSS_WEIGHTS, SHAPE_DS, rq * rq)
    if order < 2:
        return W, np.array([dWr, dWz])
    Hrr = -np.einsum("q,kq,lq,qf->klf", GAUSS_WEIGHTS, SHAPE, SHAPE, zq)
    Hrz = -np.einsum("q,kq,lq,qf->klf", GAUSS_WEIGHTS, SHAPE, SHAPE_DS, rq)
    return W, np.array([dWr, dWz]), Hrr, Hrz
