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
    sp_ = sim.state.space
    theta_s = spec.theta_s
    nu = max(8, int(round(n_rays * theta_s / math.pi)))
    th = np.concatenate([np.linspace(0.0, theta_s, nu + 1), np.linspace(theta_s, math.pi, n_rays - nu + 1)[1:]])
    th[0], th[-1] = 0.0, math.pi
    i_corner = nu
    cav = boundary_samples(sp_, "cavity")
    ang = np.arctan2(cav[0], cav[1] - c[1])
    cav = cav[:, np.argsort(ang)]
    inner = distances_along_rays(c, th, cav, multiple="nearest")
    surf = boundary_samples(sp_, "surface")
    surf = surf[:, np.argsort(np.arctan2(surf[0], surf[1] - c[1]))]
    outer = np.full(th.size, Rf)
    outer[: i_corner + 1] = distances_along_rays(c, th[: i_corner + 1], surf, multiple="farthest")
    outer[i_corner] = Rf
    rm = ray_mesh_from_curves(c, th, inner, outer, preset["n_r"], i_corner=i_corner,
                              n_theta_up=preset["n_up"], n_theta_down=preset["n_down"], far_radius=Rf,
                              max_growth=spec.max_growth)
    return sim.remeshed(rm.quadratic())
