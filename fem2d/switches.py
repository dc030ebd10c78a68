"""Switches that turn the continuum of fem2d into the radial model of Guzhov & Korotkov (1975)
one assumption at a time (fem2d.solve's keyword arguments; docs/fem2d.md, "Switches"):

- kinematics = "free" | "radial": "radial" holds the displacement increment (and so the
  velocity) of every node along the ray from the charge centre through the node's current
  position (the paper's kinematics, section 2: the medium moves along rays, v_r = Q / R^2);
  the unknowns u = T a, a the along-ray component of each node (ray_basis);
- deviator = "full" | "ray-shear": "ray-shear" keeps only the tau_r_theta mode of the stress
  deviator (the paper's (3.4): all normal stresses equal, the tangential stress between the
  rays alone): s = sigma_s e_s with e_s = (e_r e_t + e_t e_r) / sqrt 2 (shear_mode; the return
  map in fem2d.material.return_map);
- cone = None | theta0 (degrees, or "scene" for the scene's model.theta_max_deg): the
  material whose initial angle about the charge centre exceeds theta0 is held fixed (the
  paper's theta0, beyond which the medium is at rest; cone_dofs);
- overburden = True | False: False leaves the lithostatic rho g depth0 out of the pressure of
  the yield condition (the radial model's p0 of (3.5), (3.8) is linear between p1 and p2;
  fem2d.material.yield_limit, fem2d.stepper.Simulation._lithostatic_part);
- initial = "field" | "point-mass": "point-mass" scales each ray's Q of (4.1) by
  sqrt(3 r1 r2 / S) so that its kinetic energy is the radial model's m v0^2 / 2 for the ray
  as one point mass (point_mass_factor; fem2d.dome.initial_velocity).

The defaults are the continuum, and give exactly the answers fem2d gave without them.
"""
from __future__ import annotations

import math
import numbers

import numpy as np
import scipy.sparse as sp

__all__ = ["DEFAULTS", "check_switches", "ray_directions", "ray_basis", "shear_mode", "cone_dofs",
           "angle_from_vertical", "point_mass_factor"]

DEFAULTS = dict(kinematics="free", deviator="full", cone=None, overburden=True, initial="field")
_CHOICES = dict(kinematics=("free", "radial"), deviator=("full", "ray-shear"), initial=("field", "point-mass"))


def check_switches(kinematics="free", deviator="full", cone=None, overburden=True, initial="field",
                   theta_max_deg=None):
    """The switches checked (ValueError naming the argument and what it may be) and resolved:
    a dict of DEFAULTS' keys, cone in degrees (a number) or None; cone = "scene" takes
    theta_max_deg (the scene's model.theta_max_deg)."""
    out = dict(kinematics=kinematics, deviator=deviator, initial=initial)
    for name, allowed in _CHOICES.items():
        if not isinstance(out[name], str) or out[name] not in allowed:
            raise ValueError(f"{name} = {out[name]!r}: it must be one of {', '.join(repr(a) for a in allowed)}")
    if not isinstance(overburden, (bool, np.bool_)):
        raise ValueError(f"overburden = {overburden!r}: it must be True or False")
    out["overburden"] = bool(overburden)
    if cone is None:
        out["cone"] = None
    elif isinstance(cone, str):
        if cone != "scene":
            raise ValueError(f"cone = {cone!r}: it must be None, 'scene' (the scene's model.theta_max_deg) or "
                             f"an angle in degrees, 0 < theta0 <= 180")
        if theta_max_deg is None:
            raise ValueError("cone = 'scene': the scene has no model.theta_max_deg")
        out["cone"] = float(theta_max_deg)
    elif isinstance(cone, numbers.Real) and not isinstance(cone, (bool, np.bool_)) and math.isfinite(cone) \
            and 0.0 < float(cone) <= 180.0:
        out["cone"] = float(cone)
    else:
        raise ValueError(f"cone = {cone!r}: it must be None, 'scene' (the scene's model.theta_max_deg) or "
                         f"an angle in degrees, 0 < theta0 <= 180")
    return out


def angle_from_vertical(r, z, centre):
    """The angle about the charge centre (on the axis) from the upward vertical, in [0, pi] (the
    paper's theta): |r|, so that a position interpolated to r = -1e-18 on the axis below the
    charge is at pi, not -pi."""
    return np.arctan2(np.abs(r - centre[0]), z - centre[1])


def ray_directions(r, z, centre):
    """The unit ray direction e_r = (x - c) / |x - c| from the charge centre c through (r, z):
    (2, ...). Points at the centre itself (never in the medium) get (0, 1)."""
    dr, dz = np.asarray(r, float) - centre[0], np.asarray(z, float) - centre[1]
    n = np.hypot(dr, dz)
    safe = np.where(n > 0, n, 1.0)
    return np.array([np.where(n > 0, dr / safe, 0.0), np.where(n > 0, dz / safe, 1.0)])


def ray_basis(X, rdofs, zdofs, free, centre, tol=1e-12):
    """kinematics = "radial" (the paper's section 2: the medium moves along the rays from the
    charge centre): the sparse T (n_free x n_a) with u_free = T a, where a holds one unknown per
    node that can move, its displacement along the ray through its current position (X: the dof
    vector of the positions; rdofs, zdofs: each node's two dofs; free: the free mask of the whole
    system, whose first entries are the displacement dofs), and the identity on every other
    free unknown (pressure, cavity pressure). A node with both dofs free moves along e_r; a
    node with one dof held (the axis roller: r = 0, so e_r = (0, +-1)) keeps the other only if
    the ray lies along it; a node that cannot move along its ray is held. T's columns are
    orthonormal (T^T T = I). Returns T and the number of its displacement columns."""
    free = np.asarray(free, bool)
    red = np.full(free.size, -1, np.int64)
    red[free] = np.arange(int(free.sum()))
    e = ray_directions(X[rdofs], X[zdofs], centre)
    fr, fz = free[rdofs], free[zdofs]
    both = fr & fz
    only_z = fz & ~fr & (np.abs(e[0]) <= tol)
    only_r = fr & ~fz & (np.abs(e[1]) <= tol)
    rows, vals, cols = [], [], []
    k = 0
    nb, nz, nr = int(both.sum()), int(only_z.sum()), int(only_r.sum())
    cb = np.arange(k, k + nb)
    rows += [red[rdofs[both]], red[zdofs[both]]]
    vals += [e[0, both], e[1, both]]
    cols += [cb, cb]
    k += nb
    rows.append(red[zdofs[only_z]])
    vals.append(np.sign(e[1, only_z]))
    cols.append(np.arange(k, k + nz))
    k += nz
    rows.append(red[rdofs[only_r]])
    vals.append(np.sign(e[0, only_r]))
    cols.append(np.arange(k, k + nr))
    k += nr
    n_au = k
    Nu = X.size
    rest = np.flatnonzero(free[Nu:]) + Nu                      # pressure, cavity pressure: identity
    rows.append(red[rest])
    vals.append(np.ones(rest.size))
    cols.append(np.arange(k, k + rest.size))
    k += rest.size
    rows, vals, cols = np.concatenate(rows), np.concatenate(vals), np.concatenate(cols)
    T = sp.csr_matrix((vals, (rows, cols)), shape=(int(free.sum()), k))
    return T, n_au


def shear_mode(r, z, centre):
    """deviator = "ray-shear" (the paper's (3.4): all normal stresses equal, so the deviator is
    the tangential stress tau_r_theta between the rays alone): the unit Mandel 4-vector
    e_s = (e_r e_t + e_t e_r) / sqrt 2, e_r the ray direction from the charge centre through
    (r, z) and e_t = (e_z, -e_r) perpendicular to it in the rz plane; with e_r = (a, b):
    e_s = [sqrt2 a b, -sqrt2 a b, 0, b^2 - a^2] ([rr, zz, tt, sqrt2 rz]). The deviator
    s = sigma_s e_s has tau_r_theta = e_r . s . e_t = sigma_s / sqrt 2 = sqrt(J2)."""
    a, b = ray_directions(r, z, centre)
    ab = math.sqrt(2.0) * a * b
    return np.array([ab, -ab, np.zeros_like(a), b * b - a * a])


def cone_dofs(X0, edofs, vertex_dofs, centre, theta0):
    """cone = theta0 (the paper's theta0: the medium beyond it is at rest): the dofs held, those of
    every element whose initial centroid (the mean of its vertices' initial positions X0, a dof
    vector) lies at an angle about the charge centre, from the upward vertical, beyond theta0
    (radians). The held region is a union of elements, so that its edge runs along element edges
    and is a Dirichlet boundary of the free part: held node by node (each node by its own X0),
    the elements cut by the cone keep a single free node or two, and the pressure dofs at their
    held vertices see only those (on the Schooner coarse mesh with radial kinematics, one
    unknown: the system is singular). edofs: the element dofs (n_dof_per_element, nel);
    vertex_dofs: (2, 3, nel), the r and z dofs of each element's three vertices."""
    cr = X0[vertex_dofs[0]].mean(axis=0)
    cz = X0[vertex_dofs[1]].mean(axis=0)
    beyond = angle_from_vertical(cr, cz, centre) > theta0
    return np.unique(edofs[:, beyond])


def point_mass_factor(r1, r2):
    """initial = "point-mass": the factor on a ray's Q of (4.1) that gives the field v_r = Q / R^2
    between r1 and r2 the kinetic energy of the radial model's point mass m v0^2 / 2 (m = rho M
    / 3 per steradian, M = r2^3 - r1^3, (2.6)): the field's energy rho Q^2 (1 / r1 - 1 / r2) / 2
    = alpha E / (4 pi) with Q = S v0 / 3 (2.7) against the point mass's (3 r1 r2 / S) alpha E /
    (4 pi), so the factor is sqrt(3 r1 r2 / S), S = r1^2 + r1 r2 + r2^2 (radial.equations.sum_squares)."""
    from radial.equations import sum_squares
    return np.sqrt(3.0 * r1 * r2 / sum_squares(r1, r2))
