"""A new mesh of the current (deformed) domain of a dome run, with the fields carried over.

The boundaries are taken from the current mesh: the cavity wall and the ground surface as
dense samples of their quadratic (P2) edges, the far circle exactly; the new mesh is the same
structured mesh as at the start (fem2d.mesh.ray_mesh_from_curves: the same numbers of lines
and layers, the curves given as distances along rays from the charge centre, so both must
stay star-shaped about it), and Simulation.remeshed carries the state onto it.
"""
from __future__ import annotations

import math

import numpy as np

from .boundary import facet_nodes
from .mesh import distances_along_rays, ray_mesh_from_curves
from .stepper import dof_positions

PER_EDGE = 6         # samples along each quadratic boundary edge


def boundary_samples(space, name, per_edge=PER_EDGE):
    """Points along the quadratic edges of a boundary (2, m), ordered along it."""
    rd, zd = facet_nodes(space.ub, space.mesh, space.mesh.boundaries[name])
    X = dof_positions(space)
    s = np.linspace(0.0, 1.0, per_edge + 1)[:-1]
    N = np.array([(1 - s) * (1 - 2 * s), s * (2 * s - 1), 4 * s * (1 - s)])      # start, end, middle
    r = np.einsum("kq,kf->fq", N, X[rd]).ravel()
    z = np.einsum("kq,kf->fq", N, X[zd]).ravel()
    ends = np.array([X[rd[1]], X[zd[1]]])
    P = np.concatenate([np.array([r, z]), ends], axis=1)
    return P


def remesh(sim, spec, preset, n_rays=720):
    """A Simulation on a new mesh of sim's current domain (spec: the undeformed RayMeshSpec)."""
    H, Rf = spec.H, spec.Rf
    c = np.array([0.0, -H])
    space = sim.state.space
    theta_s = spec.theta_s
    nu = max(8, int(round(n_rays * theta_s / math.pi)))
    th = np.concatenate([np.linspace(0.0, theta_s, nu + 1), np.linspace(theta_s, math.pi, n_rays - nu + 1)[1:]])
    th[0], th[-1] = 0.0, math.pi
    i_corner = nu
    cav = boundary_samples(space, "cavity")
    ang = np.arctan2(cav[0], cav[1] - c[1])
    cav = cav[:, np.argsort(ang)]
    inner = distances_along_rays(c, th, cav, multiple="nearest")
    surf = boundary_samples(space, "surface")
    surf = surf[:, np.argsort(np.arctan2(surf[0], surf[1] - c[1]))]
    outer = np.full(th.size, Rf)
    outer[: i_corner + 1] = distances_along_rays(c, th[: i_corner + 1], surf, multiple="farthest")
    outer[i_corner] = Rf
    rm = ray_mesh_from_curves(c, th, inner, outer, preset["n_r"], i_corner=i_corner,
                              n_theta_up=preset["n_up"], n_theta_down=preset["n_down"], far_radius=Rf,
                              max_growth=spec.max_growth, method=spec.method)
    m2 = conserve_volume(rm.quadratic(), space, c)
    m2, held = valid_quadratic(rm, m2)
    if held.size:                 # the edges pulled towards their chords keep their shape; the
        m2 = conserve_volume(m2, space, c, held=held)        # others make up their volume
        m2, _ = valid_quadratic(rm, m2)
    return sim.remeshed(m2)


def jacobian_ratio(m2):
    """Per element: min / max of the Jacobian determinant over its quadrature points, signed by
    the element's orientation (negative where a curved element folds over)."""
    import skfem
    b = skfem.Basis(m2, skfem.ElementTriP2(), intorder=4)
    d = b.mapping.detDF(b.X)
    orient = np.sign(d.mean(axis=1))[:, None]
    d = d * orient
    return d.min(axis=1) / d.max(axis=1)


def _edge_volumes(dl, start, end, mid):
    """-(1/2) int r^2 dz along each quadratic edge (start, end, mid node positions), and its
    derivative with respect to the mid node's position (2, nf)."""
    from .boundary import GAUSS_WEIGHTS, SHAPE, SHAPE_DS
    r = np.array([dl[0, start], dl[0, end], dl[0, mid]])
    z = np.array([dl[1, start], dl[1, end], dl[1, mid]])
    rq = np.einsum("kq,kf->qf", SHAPE, r)
    zq = np.einsum("kq,kf->qf", SHAPE_DS, z)
    W = -0.5 * np.einsum("q,qf->f", GAUSS_WEIGHTS, rq * rq * zq)
    dr = -np.einsum("q,q,qf->f", GAUSS_WEIGHTS, SHAPE[2], rq * zq)
    dz = -0.5 * np.einsum("q,q,qf->f", GAUSS_WEIGHTS, SHAPE_DS[2], rq * rq)
    return W, np.array([dr, dz])


def conserve_volume(m2, old_space, centre, names=("surface", "cavity"), per_edge=24, held=()):
    """Move the mid-side node of every new edge on the named boundaries along its ray from the
    charge centre so that the edge bounds, with the rays to its ends, the same (axisymmetric)
    volume as the old boundary between the same ends: the new mesh then holds the medium's
    volume to the sampling of the old curve. (Without it the coarse new edges of the flat
    outer surface, where the rays graze it, cut the old curve's bends: a jump of 1e-5 to 1e-4
    of the volume at each remesh of a high dome.) Edges in `held` (facet numbers) keep their
    mid nodes; the volume they miss is shared among the other edges of their boundary by length."""
    import skfem
    from .boundary import oriented_facets
    dl = m2.doflocs.copy()
    nv = m2.t.max() + 1
    for name in names:
        P = boundary_samples(old_space, name, per_edge)
        ang = np.arctan2(P[0], P[1] - centre[1])
        o = np.argsort(ang)
        P, ang = P[:, o], ang[o]
        r0, r1, z0, z1 = P[0, :-1], P[0, 1:], P[1, :-1], P[1, 1:]
        G = np.concatenate([[0.0], np.cumsum(-0.5 * (z1 - z0) * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0)])
        fac = m2.boundaries[name]
        start, end = oriented_facets(m2, fac)
        mid = nv + fac

        def G_at(i):
            return np.interp(np.arctan2(dl[0, i], dl[1, i] - centre[1]), ang, G)
        target = G_at(end) - G_at(start)
        h = np.linalg.norm(dl[:, end] - dl[:, start], axis=0)
        keep = np.isin(fac, np.asarray(held, dtype=np.int64))
        if keep.any():
            W, _ = _edge_volumes(dl, start, end, mid)
            miss = float(np.sum(target[keep] - W[keep]))
            free = ~keep
            target = np.where(keep, W, target + miss * h / max(float(np.sum(h[free])), 1e-300) * free)
        e = dl[:, mid] - np.asarray(centre, float)[:, None]
        e /= np.linalg.norm(e, axis=0)
        base = dl[:, mid].copy()
        s_ = np.zeros(fac.size)
        for _ in range(4):                            # Newton; W is cubic in s
            W, dW = _edge_volumes(dl, start, end, mid)
            slope = np.einsum("if,if->f", dW, e)
            step = np.where(np.abs(slope) > 0, (target - W) / np.where(slope != 0, slope, 1.0), 0.0)
            s_ = np.where(keep, 0.0, np.clip(s_ + step, -0.1 * h, 0.1 * h))
            dl[:, mid] = base + s_ * e
    dl[0, dl[0] <= 0.0] = 0.0
    return skfem.MeshTri2(dl, m2.t, _boundaries=dict(m2.boundaries), sort_t=False)


def valid_quadratic(rm, m2=None, ratio_min=0.2, rounds=4):
    """rm.quadratic() (or m2) with its curved boundary edges; where bending an edge's mid node
    onto the curve folds or badly distorts a thin element (the roof of a high dome), that
    element's boundary mid nodes are pulled half-way towards the chord, up to `rounds` times
    (the last onto it). Returns the mesh and the facets so pulled; raises RuntimeError if an
    element stays folded."""
    import skfem
    m2 = rm.quadratic() if m2 is None else m2
    nv = rm.mesh.p.shape[1]
    bfacets = m2.boundary_facets()
    pulled = np.zeros(0, dtype=np.int64)
    for k in range(rounds):
        ratio = jacobian_ratio(m2)
        bad = np.flatnonzero(ratio < ratio_min)
        if bad.size == 0:
            return m2, pulled
        bfac = np.intersect1d(m2.t2f[:, bad].ravel(), bfacets)
        if bfac.size == 0:
            break
        dl = m2.doflocs.copy()
        ends = m2.facets[:, bfac]
        chord = 0.5 * (dl[:, ends[0]] + dl[:, ends[1]])
        f = 0.0 if k == rounds - 1 else 0.5
        dl[:, nv + bfac] = chord + f * (dl[:, nv + bfac] - chord)
        pulled = np.union1d(pulled, bfac)
        m2 = skfem.MeshTri2(dl, m2.t, _boundaries=dict(m2.boundaries), sort_t=False)
    ratio = jacobian_ratio(m2)
    if np.min(ratio) <= 0.0:
        raise RuntimeError(f"the new mesh has {int(np.sum(ratio <= 0))} folded elements")
    return m2, pulled
