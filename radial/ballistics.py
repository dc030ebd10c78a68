"""The ballistic stage (section 5), shared by both solvers.

Input: the medium at breakdown as arrays of launch positions, velocities and masses.
Coordinates: x horizontal distance from the epicentre, z height above the original ground
surface (the charge is at z = -H). ``angle`` orders the material outwards from the axis:
the polar angle, seen from the charge, of each element's initial position.

- (5.1) an element is thrown out if it moves upwards with the kinetic energy to rise to the
  surface: w > 0 and w^2 / 2 >= -g z (w the vertical velocity). For a ray this is the paper's
  (v0 cos theta)^2 / 2 >= g (H - r0 cos theta). An element already above the surface is out.
- (5.2) flight distance L = x + u (w + sqrt(w^2 + 2 g z)) / g, u the horizontal velocity;
  for a ray, L = r0 sin theta + v0 sin theta (v0 cos theta + sqrt((v0 cos theta)^2
  - 2 g (H - r0 cos theta))) / g.
- theta+ is the first angle, going out from the axis, where (5.1) fails (located between the
  last element that passes and the first that fails by linear interpolation of the margin
  w|w|/2 + g z); R+ = H tan(theta+).
- Slope correction (READING.md): the intermediate crater is a cone of half-angle theta+ with
  its apex at the charge; where its wall (90 deg - theta+ from the horizontal) is steeper than
  the friction angle phi = atan(k), it slumps to phi with the volume pi H^3 tan^2(theta+) / 3
  kept: R_final = H (tan^2(theta+) / tan(phi))^(1/3).
- (5.3)-(5.4) heap: mass conservation h = m / (rho1 L |dL/dtheta|); where dL/dtheta changes
  sign the layers that land at the same distance add. Computed without differentiating: the
  material between two neighbouring elements is spread evenly over the annulus between their
  landing points (the limit of which is (5.4)), and all annuli are summed.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = ["BallisticResult", "ejection_margin", "flight_distance", "crater_from_margin",
           "slope_corrected_radius", "heap_from_segments", "heap_from_particles", "ballistic_stage",
           "final_ground", "cone_depth"]


def ejection_margin(z, w, g):
    """(5.1) as a signed energy per unit mass: w|w|/2 + g z; thrown out iff > 0 or z > 0 and w > 0."""
    z = np.asarray(z, float)
    w = np.asarray(w, float)
    return w * np.abs(w) / 2.0 + g * z


def is_ejected(z, w, g):
    """(5.1): the element moves up and reaches the surface (or is above it already)."""
    z = np.asarray(z, float)
    w = np.asarray(w, float)
    return ((w > 0.0) & (ejection_margin(z, w, g) >= 0.0)) | (z > 0.0)


def flight_distance(x, z, u, w, g):
    """(5.2): horizontal distance from the epicentre where an element launched at (x, z) with
    velocity (u, w) comes down on z = 0. Elements that are not thrown out get NaN; with g = 0,
    +inf."""
    x, z, u, w = (np.asarray(a, float) for a in (x, z, u, w))
    out = np.full(np.broadcast(x, z, u, w).shape, np.nan)
    ok = is_ejected(z, w, g)
    if g <= 0.0:
        out[ok] = np.where(u[ok] > 0, np.inf, x[ok])
        return out
    disc = np.maximum(w[ok] ** 2 + 2.0 * g * z[ok], 0.0)
    out[ok] = x[ok] + u[ok] * (w[ok] + np.sqrt(disc)) / g
    return out


def crater_from_margin(angle, margin, ejected):
    """theta+: the first angle, going out from the axis, where (5.1) fails.

    ``angle`` increasing; ``margin`` the signed margin of (5.1) (interpolated to locate the
    crossing); ``ejected`` the test itself. Returns theta+ (0 when the first element fails,
    angle[-1] when none fails)."""
    angle = np.asarray(angle, float)
    fails = np.flatnonzero(~np.asarray(ejected, bool))
    if fails.size == 0:
        return float(angle[-1])
    j = int(fails[0])
    if j == 0:
        return 0.0
    fa, fb = float(margin[j - 1]), float(margin[j])
    if fa >= 0.0 > fb:
        return float(angle[j - 1] + (angle[j] - angle[j - 1]) * fa / (fa - fb))
    return float(angle[j - 1])


def slope_corrected_radius(H, theta_plus, friction):
    """The final crater radius after the wall slumps to the friction angle (READING.md).

    Returns (R_final, applied). With no friction angle (k = 0) no slope can stand and the
    reading gives no finite radius: R+ is returned unchanged and applied is False."""
    tp = math.tan(theta_plus)
    if theta_plus <= 0.0:
        return 0.0, False
    if friction <= 0.0:
        return H * tp, False
    phi = math.atan(friction)
    if math.pi / 2 - theta_plus > phi:                 # wall steeper than phi: it slumps
        return H * (tp * tp / math.tan(phi)) ** (1.0 / 3.0), True
    return H * tp, False


def cone_depth(result, H):
    """The depth [m] of the crater that final_ground draws: the cone's apex at the charge
    depth H, or, where the slope correction applied, the slumped cone of the same volume,
    H^3 tan^2(theta+) / R_final^2 (READING.md). A true-crater depth: neither model has the
    fallback that makes the observed (apparent) crater shallower. 0 without a crater."""
    Rf = result.crater_radius_final
    if not Rf > 0:
        return 0.0
    return H ** 3 * math.tan(result.theta_plus) ** 2 / Rf ** 2 if result.slope_corrected else H


def final_ground(result, H, n=200):
    """The ground after the crater forms, (x, z): the cone of radius R_final with its apex at
    the charge depth or, where the slope correction applied, the slumped cone of the same
    volume (depth H^3 tan^2(theta+) / R_final^2), then the heap beyond R_final (or flat ground
    where no heap was computed). result: a result of either model."""
    Rf = result.crater_radius_final
    xs_in = np.linspace(0.0, Rf, n // 2) if Rf > 0 else np.zeros(0)
    if Rf > 0:
        D = cone_depth(result, H)
        z_in = -D * (1.0 - xs_in / Rf)
    else:
        z_in = np.zeros(0)
    if result.heap_x is not None:
        out = result.heap_x > Rf
        xs_out, z_out = result.heap_x[out], result.heap_h[out]
    else:
        xs_out = np.linspace(Rf, 3 * max(Rf, H), n // 2)
        z_out = np.zeros_like(xs_out)
    return np.concatenate([xs_in, xs_out]), np.concatenate([z_in, z_out])


def heap_from_segments(La, Lb, mass, rho1, edges):
    """(5.3)-(5.4): heap thickness on the bins ``edges`` from pieces of material of mass
    ``mass`` each spread evenly (per unit area) over the annulus between La and Lb.
    Pieces that overlap add (the paper's "two layers at the same distance")."""
    La, Lb, mass = (np.asarray(a, float) for a in (La, Lb, mass))
    lo = np.minimum(La, Lb)
    hi = np.maximum(La, Lb)
    ok = np.isfinite(lo) & np.isfinite(hi) & (mass > 0)
    lo, hi, mass = lo[ok], hi[ok], mass[ok]
    e = np.asarray(edges, float)
    area_bins = np.pi * (e[1:] ** 2 - e[:-1] ** 2)
    h = np.zeros(e.size - 1)
    if lo.size == 0:
        return h
    # overlap area of annulus [lo, hi] with every bin [e_k, e_k+1]
    a = np.clip(e[None, :-1], lo[:, None], hi[:, None])
    b = np.clip(e[None, 1:], lo[:, None], hi[:, None])
    over = np.pi * (b ** 2 - a ** 2)
    seg_area = np.pi * (hi ** 2 - lo ** 2)
    thin = seg_area <= 1e-300 * np.maximum(hi, 1.0) ** 2
    # a piece that lands on one circle goes into the bin that holds it
    frac = np.where(thin[:, None], 0.0, over / np.where(thin, 1.0, seg_area)[:, None])
    if thin.any():
        k = np.clip(np.searchsorted(e, lo[thin], side="right") - 1, 0, e.size - 2)
        frac[np.flatnonzero(thin), k] = 1.0
    vol = (mass[:, None] / rho1) * frac
    h = vol.sum(axis=0) / area_bins
    return h


def heap_from_particles(L, mass, rho1, edges):
    """(5.3)-(5.4) for discrete particles: the mass landing in each annular bin over its area."""
    L = np.asarray(L, float)
    mass = np.asarray(mass, float)
    e = np.asarray(edges, float)
    ok = np.isfinite(L)
    m, _ = np.histogram(L[ok], bins=e, weights=mass[ok])
    return m / rho1 / (np.pi * (e[1:] ** 2 - e[:-1] ** 2))


@dataclasses.dataclass
class BallisticResult:
    """What the ballistic stage gives for one breakdown state (plain arrays and floats)."""

    ejected: np.ndarray          # (5.1) per element
    margin: np.ndarray           # w|w|/2 + g z per element
    flight_distance: np.ndarray  # L per element (NaN where not thrown out)
    theta_plus: float            # rad
    crater_radius: float         # R+ = H tan(theta+)
    crater_radius_final: float   # after the slope correction
    slope_corrected: bool
    ejected_mass: float          # kg, elements inside theta+
    heap_x: np.ndarray | None = None   # bin centres [m]
    heap_h: np.ndarray | None = None   # thickness [m]
    heap_edges: np.ndarray | None = None


def ballistic_stage(angle, x, z, u, w, mass, *, H, g, friction, rho1, heap=False,
                    heap_bins=400, heap_extent=None, segments=True):
    """Section 5 for arrays of elements ordered by ``angle`` (outwards from the axis).

    mass: the mass each element stands for [kg] (a whole cone or ring, 2 pi included).
    With segments=True (rays, as in the radial model) the heap spreads the material between
    neighbouring elements over the annulus between their landing points; otherwise each
    element lands as a particle. heap_extent: outer edge of the heap grid [m] (default: the
    farthest landing point, or 3 R+)."""
    angle, x, z, u, w, mass = (np.asarray(a, float) for a in (angle, x, z, u, w, mass))
    margin = ejection_margin(z, w, g)
    ej = is_ejected(z, w, g)
    theta_plus = crater_from_margin(angle, margin, ej)
    R = H * math.tan(theta_plus) if theta_plus > 0 else 0.0
    Rf, applied = slope_corrected_radius(H, theta_plus, friction)
    L = flight_distance(x, z, u, w, g)
    inside = angle <= theta_plus
    res = BallisticResult(ejected=ej, margin=margin, flight_distance=L, theta_plus=theta_plus,
                          crater_radius=R, crater_radius_final=Rf, slope_corrected=applied,
                          ejected_mass=float(mass[inside].sum()))
    if heap and g > 0 and theta_plus > 0:
        Lin = L[inside & np.isfinite(L)]
        top = heap_extent or (float(Lin.max()) * 1.02 if Lin.size else 3.0 * R)
        top = max(top, 1e-9)
        edges = np.linspace(0.0, top, heap_bins + 1)
        if segments:
            idx = np.flatnonzero(inside)
            if idx.size >= 2:
                # half of each element's mass goes to the piece on either side of it; the
                # outer halves of the first and last element land at their own distance
                a, b = idx[:-1], idx[1:]
                h = heap_from_segments(L[a], L[b], 0.5 * (mass[a] + mass[b]), rho1, edges)
                ends = idx[[0, -1]]
                h += heap_from_particles(L[ends], 0.5 * mass[ends], rho1, edges)
            else:
                h = heap_from_particles(L[inside], mass[inside], rho1, edges)
        else:
            h = heap_from_particles(L[inside], mass[inside], rho1, edges)
        res.heap_edges = edges
        res.heap_x = 0.5 * (edges[1:] + edges[:-1])
        res.heap_h = h
    return res
