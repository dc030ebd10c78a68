"""Matching the two models one to one: dome profiles, crater radii, histories, heaps."""
from __future__ import annotations


import numpy as np

__all__ = ["profile_difference", "match_profiles", "history_l2", "compare_results", "glasstone_radius",
           "empirical_ejecta", "heap_difference", "heap_at"]


def _sorted(x, z):
    o = np.argsort(x)
    return np.asarray(x, float)[o], np.asarray(z, float)[o]


def profile_difference(pa, pb, H, n=400):
    """Maximum and RMS difference of the surface height over the dome, divided by H.

    The dome is where either surface stands above 1% of the larger apex rise, from the axis
    out; both profiles are interpolated on n points there."""
    xa, za = _sorted(pa.x, pa.z)
    xb, zb = _sorted(pb.x, pb.z)
    rise = max(float(np.max(za)), float(np.max(zb)), 1e-300)
    top = 0.0
    for x, z in ((xa, za), (xb, zb)):
        up = np.flatnonzero(z > 0.01 * rise)
        if up.size:
            top = max(top, float(x[up.max()]))
    top = min(top, float(xa[-1]), float(xb[-1])) if top > 0 else min(float(xa[-1]), float(xb[-1]))
    xs = np.linspace(0.0, top, n)
    d = np.interp(xs, xa, za) - np.interp(xs, xb, zb)
    return dict(max_over_H=float(np.max(np.abs(d)) / H), rms_over_H=float(np.sqrt(np.mean(d * d)) / H),
                extent=top)


def match_profiles(radial_profiles, fem_profiles, H):
    """Pairs of profiles with the same label (H/6, H/3, H/2, t=...) and their differences."""
    fem = {p.label: p for p in fem_profiles}
    out = []
    for p in radial_profiles:
        if p.label in fem:
            q = fem[p.label]
            out.append(dict(label=p.label, radial=p, fem2d=q, **profile_difference(p, q, H),
                            time_radial=p.time, time_fem2d=q.time))
    return out


def history_l2(ta, ya, tb, yb):
    """Relative L2 difference of two histories over their common time span (b the reference)."""
    t0, t1 = max(ta[0], tb[0]), min(ta[-1], tb[-1])
    if t1 <= t0:
        return float("nan")
    ts = np.linspace(t0, t1, 400)
    a = np.interp(ts, ta, ya)
    b = np.interp(ts, tb, yb)
    return float(np.sqrt(np.mean((a - b) ** 2)) / max(np.sqrt(np.mean(b ** 2)), 1e-300))


# Glasstone & Dolan (1977), Fig. 6.72a read by eye (../shared/data/cratering.md): 1 kt,
# depth of burst [ft] -> apparent crater radius [ft]; radius and depth scale as W^0.3
GLASSTONE = {
    "dry soil": ([0, 20, 40, 60, 80, 100, 120, 140, 160, 200], [61, 120, 136, 143, 148, 153, 156, 158, 159, 157]),
    "dry hard rock": ([0, 20, 40, 60, 80, 100, 110, 120, 140, 160, 170, 180, 186],
                      [49, 95, 118, 133, 145, 150, 151, 149, 142, 127, 113, 80, 0]),
    "wet soil": ([0, 40, 80, 120, 160, 200], [82, 155, 192, 208, 202, 193]),
}
# Glasstone & Dolan (1977), Fig. 6.72b read by eye (../shared/data/glasstone-fig6-72b-crater-
# depth.png, +-3 ft; 2026-12-17): 1 kt, depth of burst [ft] -> apparent crater depth [ft]
GLASSTONE_DEPTH = {
    "dry soil": ([0, 20, 40, 60, 80, 100, 120, 140, 160, 180, 200], [28, 57, 71, 82, 92, 97, 99, 95, 89, 77, 67]),
    "dry hard rock": ([0, 20, 40, 60, 80, 100, 120, 140, 160, 170, 180, 186],
                      [22, 50, 66, 75, 82, 86, 86, 80, 66, 50, 25, 0]),
    "wet soil": ([0, 20, 40, 60, 80, 100, 120, 140, 160, 180, 200], [31, 64, 80, 92, 102, 107, 109, 104, 97, 87, 77]),
}
FT = 0.3048
KT = 4.184e12


def glasstone_radius(curve, energy_J, depth_m):
    """The apparent crater radius [m] of Glasstone's curve for a yield and depth, or None."""
    if curve not in GLASSTONE or energy_J <= 0:
        return None
    W = energy_J / KT
    s = W ** 0.3
    d_ft = depth_m / FT / s
    xs, ys = GLASSTONE[curve]
    if d_ft > xs[-1]:
        return None
    return float(np.interp(d_ft, xs, ys)) * s * FT


def glasstone_depth(curve, energy_J, depth_m):
    """The apparent crater depth [m] of Glasstone's Fig. 6.72b for a yield and depth, or None."""
    if curve not in GLASSTONE_DEPTH or energy_J <= 0:
        return None
    s = (energy_J / KT) ** 0.3
    d_ft = depth_m / FT / s
    xs, ys = GLASSTONE_DEPTH[curve]
    if d_ft > xs[-1]:
        return None
    return float(np.interp(d_ft, xs, ys)) * s * FT


LIP_WINDOW = 0.1            # the lip's averaging window, in units of R_final (crater_shape)


def crater_shape(res, H):
    """The crater of a result (either model) as its final ground draws it (radial.ballistics.
    final_ground): the depth of the cone (radial.ballistics.cone_depth), its volume
    pi R_final^2 D / 3 (= pi R+^2 H / 3, the intermediate crater's: slumping moves material, it
    makes none) and the lip: the highest mean heap over a window of LIP_WINDOW R_final centred
    within [R_final, 2 R_final] (a mean, not the highest bin: where the flight distance has a
    caustic, rays of a range of angles land in one bin, a spike of one bin's width that the
    real heap's spreading smooths out; Schooner's consistent variant: 92.7 m in a 0.37 m bin,
    30.3 m over 0.1 R_final: a heap that ends at 150 m). A true crater: no
    model has the fallback that makes the observed (apparent) crater shallower (docs/theory.md,
    "Crater depth and volume"). Zeros without a crater; lip None without a heap."""
    from radial.ballistics import cone_depth
    Rf = float(res.crater_radius_final or 0.0)
    if res.outcome != "ejection" or not Rf > 0:
        return {"crater_depth": 0.0, "crater_volume": 0.0, "lip_height": None}
    D = float(cone_depth(res, H))
    lip = None
    if res.heap_x is not None and len(res.heap_x) > 1:
        w = LIP_WINDOW * Rf
        lip = max(heap_at(res, x, w) for x in np.linspace(Rf, 2 * Rf, 101))
    return {"crater_depth": D, "crater_volume": float(np.pi * Rf ** 2 * D / 3.0), "lip_height": lip}


def empirical_ejecta(r, R, D):
    """Ejecta thickness [m] beyond 1.8 R: 0.9 D (R/r)^3.86 (soil, Glasstone & Dolan; cratering.md)."""
    r = np.asarray(r, float)
    return np.where(r >= 1.8 * R, 0.9 * D * (R / np.maximum(r, 1e-300)) ** 3.86, np.nan)


def heap_at(res, x, width):
    """The mean heap thickness of a result over [x - width/2, x + width/2] (None without a heap)."""
    if res is None or res.heap_x is None or len(res.heap_x) < 2:
        return None
    xs = np.linspace(x - width / 2, x + width / 2, 50)
    return float(np.mean(np.interp(xs, res.heap_x, res.heap_h, left=0.0, right=0.0)))


def heap_difference(rad, fem, R):
    """Relative L2 difference of the heap thickness (radial against fem2d) over R to 3 R, the
    near field that holds most of the ejecta; None without heaps."""
    if rad.heap_x is None or fem.heap_x is None or R <= 0:
        return None
    xs = np.linspace(R, 3 * R, 200)
    a = np.interp(xs, rad.heap_x, rad.heap_h, left=0.0, right=0.0)
    b = np.interp(xs, fem.heap_x, fem.heap_h, left=0.0, right=0.0)
    nb = float(np.sqrt(np.mean(b * b)))
    return float(np.sqrt(np.mean((a - b) ** 2)) / nb) if nb > 0 else None


def compare_results(rad, fem, scene):
    """The comparison block of metrics.json and the tables of the report."""
    H = scene["charge.depth"]
    out = {}
    if fem.crater_radius > 0:
        out["crater_radius_rel_diff"] = rad.crater_radius / fem.crater_radius - 1.0
    if fem.crater_radius_final > 0:
        out["crater_radius_final_rel_diff"] = rad.crater_radius_final / fem.crater_radius_final - 1.0
    out["breakdown_time_rel_diff"] = rad.breakdown_time / fem.breakdown_time - 1.0
    out["apex_velocity_rel_diff"] = rad.apex_velocity / fem.apex_velocity - 1.0 if fem.apex_velocity else None
    pairs = match_profiles(rad.profiles, fem.profiles, H)
    out["profiles"] = {p["label"]: dict(max_over_H=p["max_over_H"], rms_over_H=p["rms_over_H"],
                                        time_radial=p["time_radial"], time_fem2d=p["time_fem2d"]) for p in pairs}
    rises = [p for p in pairs if p["label"].startswith("H/")]
    out["dome_profile_max_diff_over_H"] = max((p["max_over_H"] for p in rises), default=None)
    out["dome_profile_rms_diff_over_H"] = max((p["rms_over_H"] for p in rises), default=None)
    if rad.history is not None and fem.history is not None:
        out["apex_velocity_history_rel_l2"] = history_l2(rad.history["time"], rad.history["apex_velocity"],
                                                         fem.history["time"], fem.history["apex_velocity"])
        out["apex_rise_history_rel_l2"] = history_l2(rad.history["time"], rad.history["apex_rise"],
                                                     fem.history["time"], fem.history["apex_rise"])
    if fem.ejected_mass > 0:
        out["ejected_mass_rel_diff"] = rad.ejected_mass / fem.ejected_mass - 1.0
    R = fem.crater_radius_final
    out["heap_rel_l2"] = heap_difference(rad, fem, R)
    out["speedup"] = fem.wall_time / max(rad.wall_time, 1e-12)
    return out, pairs
