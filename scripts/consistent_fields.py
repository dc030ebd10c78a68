"""The consistent variant's stresses along its rays against the continuum held to the same rays
and cone (fem2d coarse, kinematics="radial", cone="scene"), point by point, at the same
material points and times: where does the variant's over-strength at high friction come from
(docs/validation.md, "Over the validity map")?

For each case it runs the variant at 200 cells, keeping its state (the points' radii, sigma_n,
tau and yield stress c + k p) at a few times, then fem2d at the same times, and reads fem2d's
pressure and sqrt(J2) at the variant's material points (located by their initial position in
the mesh's initial configuration X0). It also computes, from the variant's tau, the part of the
radial momentum balance that (C6) leaves out of the pressure, the inter-ray force's share
(`radial.consistent.inter_ray_pressure_share`, at the points' radius and at their label),
without feeding it back; and each ray's flux Q in both (the variant's P / (rho K), fem2d's v_r r^2).
(docs/data/consistent-fields.json and -rise.json were written before the flux rows were added.)

The inter-ray shear ("shear" rows, added 2026-12-22): at the half nodes' points (between two
rays, at the mean of their initial r^3) the variant's tau against fem2d's tau_r_theta, the shear
of its stress deviator on the ray planes about the charge centre (the element's mean deviator,
rotated into the ray's frame); per half node the integral T = int tau dr / r of (C5) with the
variant's quadrature (the inter-ray force is the divergence of sin(theta) T), |tau| / Y (Y the
yield stress c + k p: the variant's half node's, fem2d's with its pressure at the point) and
tau^2 / J2, the shear's share of the deviator (fem2d's J2 from its element's mean deviator).

    python scripts/consistent_fields.py [--out docs/data/consistent-fields.json]
    python scripts/consistent_fields.py --match rise --out docs/data/consistent-fields-rise.json
    python scripts/consistent_fields.py ... --fractions 0.05,0.1,0.15,0.2   # other snapshots (default 0.2,0.4,0.6,0.8)
    python scripts/consistent_fields.py ... --preset medium                 # fem2d on its medium mesh (default coarse)
"""
import argparse
import json
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _study import StudyInputError, check_writable, indices, read_results, run, write_results  # noqa: E402
from validity_map import key, scene_of  # noqa: E402

# (base, H, k, times as fractions of the variant's end): a false camouflet, a sand case where
# both eject, a Schooner false camouflet and Schooner's shipped scene
CASES = [("sand-404", 0.1, 1.0), ("sand-404", 0.078, 1.0), ("sand-404", 0.078, 0.5),
         ("schooner", 135.0, 0.45), ("schooner", 108.0, 0.6)]
FRACTIONS = (0.2, 0.4, 0.6, 0.8)
CELLS = 200


def variant_snapshots(scene, fractions):
    """The variant's state at `fractions` of its end time: one solve to learn the end, a second
    in short chunks (the answer is the same to the bit, radial.solver) copying the state at the
    first chunk end past each time."""
    import radial
    from radial import consistent, solver
    from radial.kernel import F_T
    first = radial.solve(scene, CELLS, history=True)
    t_end = first.breakdown_time
    targets = [f * t_end for f in fractions]
    snaps, keep = [], {}
    original, chunk = consistent.run_dome_consistent, solver.CHUNK_WORK

    def watched(rays, cr, par, outs, state, cs, budget):
        status = original(rays, cr, par, outs, state, cs, budget)
        keep["cr"] = cr
        t = float(state.fs[F_T])
        while len(snaps) < len(targets) and t >= targets[len(snaps)]:
            snaps.append(dict(t=t, rq=cs.rq.copy(), sn=cs.sn.copy(), tau=cs.tau.copy(), Yn=cs.Yn.copy(), P=cs.P.copy()))
        return status
    consistent.run_dome_consistent, solver.CHUNK_WORK = watched, 1
    try:
        res = radial.solve(scene, CELLS)
    finally:
        consistent.run_dome_consistent, solver.CHUNK_WORK = original, chunk
    assert res.breakdown_time == t_end and res.outcome == first.outcome
    h = first.history
    for snap in snaps:
        snap["rise"] = float(np.interp(snap["t"], h["time"], h["apex_rise"]))
    return res, keep["cr"], snaps


def fractions_of(text):
    """--fractions: increasing numbers in (0, 1), comma-separated."""
    try:
        out = [float(x) for x in text.split(",")]
    except ValueError:
        out = None
    if not out or any(not 0.0 < x < 1.0 for x in out) or any(b <= a for a, b in zip(out, out[1:])):
        raise StudyInputError(f"--fractions = {text!r}: it must be increasing numbers between 0 and 1, comma-separated")
    return out


def first_time_at(times, rises, rise):
    """The first time at which a rising history reaches `rise` (linear between steps), or None."""
    times, rises = np.asarray(times), np.asarray(rises)
    above = np.nonzero(rises >= rise)[0]
    if above.size == 0:
        return None
    k = int(above[0])
    if k == 0:
        return float(times[0])
    f = (rise - rises[k - 1]) / (rises[k] - rises[k - 1])
    return float(times[k - 1] + f * (times[k] - times[k - 1]))


def initial_triangulation(frame):
    """fem2d's mesh of a frame as vertex triangles in the initial configuration X0 (where the
    variant's material points are located by their initial position), and the vertex count."""
    import matplotlib.tri as mtri
    nv = frame["doflocs"].shape[1] - frame["ub_facet"].shape[1]
    nd = frame["ub_nodal"]
    X0 = frame["X0"]
    return mtri.Triangulation(X0[nd[0]][:nv], X0[nd[1]][:nv], frame["t"].T), nv


def element_values_at(frame, tri, key, x0, z0):
    """A per-element field of a frame (the last axis the elements) at the points (x0, z0) of
    the initial configuration; NaN outside the mesh."""
    e = tri.get_trifinder()(x0, z0)
    return np.where(e >= 0, frame[key][..., np.maximum(e, 0)], np.nan)


def fem_at(frame, H, x0, z0):
    """fem2d's pressure (P1, barycentric) and sqrt(J2) and yielding fraction (the element's
    mean) at the material points whose initial position is (x0, z0); NaN outside the mesh."""
    import matplotlib.tri as mtri
    tri, nv = initial_triangulation(frame)
    p = mtri.LinearTriInterpolator(tri, frame["p"][:nv])(x0, z0).filled(np.nan)
    return p, element_values_at(frame, tri, "tau", x0, z0), element_values_at(frame, tri, "yielding", x0, z0)


def fem_deviator_at(frame, x0, z0):
    """fem2d's stress deviator (the element's mean, Mandel: rr, zz, tt, sqrt 2 rz; (4, npts)) at the
    material points whose initial position is (x0, z0); NaN outside the mesh."""
    return element_values_at(frame, initial_triangulation(frame)[0], "s", x0, z0)


def ray_frame_shear(sdev, theta):
    """The shear s_r_theta and the normal mode s : e_n (e_n = diag(-2, 1, 1) / sqrt 6 in r, theta,
    phi) of a Mandel deviator (rr, zz, tt, sqrt 2 rz in the cylinder's r, z) on the ray at angle
    theta from the upward axis about the charge centre: e_r = (sin, cos), e_theta = (cos, -sin)."""
    srr, szz, srz = sdev[0], sdev[1], sdev[3] / math.sqrt(2.0)
    sn, cs = np.sin(theta), np.cos(theta)
    tau = sn * cs * (srr - szz) + (cs * cs - sn * sn) * srz
    s_rad = sn * sn * srr + 2.0 * sn * cs * srz + cs * cs * szz
    return tau, -3.0 * s_rad / math.sqrt(6.0)


def balance_terms(rays, cr, rq_var, sn_var, tau_var, rq_fem, sn_fem, tau_fem):
    """The terms of the radial momentum balance integrated along each ray from the cavity, at the
    variant's material points (n, NQ each), for both models ("ray" rows; the report takes the
    changes from the innermost point and the inertia as what is left):

        sigma_rr(r) - sigma_rr(r1) = int rho a_r dr + rho g cos(theta) (r - r1)
                                     + sqrt(6) int sigma_n dr/r - int (1/sin theta) d(sin theta tau)/dtheta dr/r

    (the continuum's, docs/theory.md "Virtual power"; (C6) is this without the last term). A:
    gravity; B: the normal deviator's; C: the shear's, at the points' radius (the continuum's
    balance at fixed theta) and, as C_*_label, at their label (the kernel's fluxes (C5), which
    also hold the change of the rays' length with theta; radial.consistent.inter_ray_fluxes).
    Each with the kernel's partial integral (the points inside and half the point's own cell,
    weights W / r^3). Each model on its own radii: the variant's rq_var, fem2d's rq_fem (its
    material points' radius about the charge centre, fem_radius_at). The continuum's sigma_n
    (n, NQ) and tau_r_theta at the half nodes' points (n - 1, NQ) are read at the same material
    points (by their initial position)."""
    from radial import consistent
    n, nq = rq_var.shape

    def partial(x):
        return np.cumsum(x, axis=1) - 0.5 * x
    tau_f = np.zeros((n, nq))
    tau_f[:n - 1] = tau_fem
    out = {}
    for tag, rq, sn, tau in (("var", rq_var, sn_var, tau_var), ("fem", rq_fem, sn_fem, tau_f)):
        wr = cr.W / rq ** 3
        out[f"A_{tag}"] = cr.rho_g_cos[:, None] * (rq - rq[:, :1])
        out[f"B_{tag}"] = math.sqrt(6.0) * partial(wr * sn)
        for form, suffix in (("radius", ""), ("label", "_label")):
            out[f"C_{tag}{suffix}"] = -partial(consistent.inter_ray_fluxes(cr, rq, tau, form)) / rays.dc[:, None]
        for wd in SHEAR_WINDOWS:
            out[f"C_{tag}_wide{wd:g}"] = -partial(wr * shear_divergence_wide(rays, cr, rq, tau[:n - 1], wd))
    return out


# deg: the half-widths over which the shear's divergence is fitted (C_*_wide<w>); the report's
# inertia of fem2d takes SHEAR_WINDOW's
SHEAR_WINDOWS = (2.5, 5.0, 7.5, 10.0)
SHEAR_WINDOW = 5.0


def shear_divergence_wide(rays, cr, rq, tau_h, window_deg):
    """(1 / sin theta) d(sin theta tau)/dtheta = -d(sin theta tau)/d(cos theta) at each node point
    (n, NQ), as the slope of a straight line fitted to sin(theta) tau over the half nodes within
    window_deg of the ray, each half node's tau taken at the point's radius (linear in log r
    between its points). The kernel's difference over one cell (C5) is what the variant feels;
    fem2d's shear is an element mean, constant over an element of about 4 deg on the coarse
    mesh, so that its difference over a cell of 0.45 deg is either zero or a jump: the wide fit
    reads both models' shear at the mesh's scale, alike."""
    n, nq = rq.shape
    th = rays.theta
    thh = 0.5 * (th[:-1] + th[1:])
    r1_3 = rq[:, 0] ** 3 - cr.rinit3[:, 0] + cr.r1_0_3
    dm = 0.5 * (r1_3[:-1] + r1_3[1:] - cr.r1_0_3[:-1] - cr.r1_0_3[1:])
    lh = np.log(0.5 * (cr.rinit3[:-1] + cr.rinit3[1:]) + dm[:, None]) / 3.0     # log r of the half nodes' points
    w = math.radians(window_deg)
    out = np.full((n, nq), np.nan)
    lr = np.log(rq)
    for i in range(n - 1):
        js = np.nonzero(np.abs(thh - th[i]) <= w)[0]
        if js.size < 3:
            continue
        F = np.array([np.sin(thh[j]) * np.interp(lr[i], lh[j], tau_h[j]) for j in js])   # (len(js), nq)
        mu = np.cos(thh[js])
        ok = np.all(np.isfinite(F), axis=0)
        mc = mu - mu.mean()
        out[i, ok] = -(mc @ (F[:, ok] - F[:, ok].mean(axis=0))) / (mc @ mc)
    return out


def inertia_fit(r, D):
    """The inertia left in a ray's balance, D(r) - D(r_0) at its points, as rho Qdot (1/r_0 - 1/r)
    - rho Q^2 (1/r_0^4 - 1/r^4) / 2 (the field v_r = Q / r^2, whose radial kinematics both models
    have here): the least-squares (rho Qdot, rho Q^2 / 2) and the largest misfit, for telling
    the field's inertia from what the two-parameter form cannot hold."""
    r, D = np.asarray(r, float), np.asarray(D, float)
    ok = np.isfinite(D)
    X = np.stack([1.0 / r[0] - 1.0 / r, -(1.0 / r[0] ** 4 - 1.0 / r ** 4)], axis=1)
    coef = np.linalg.lstsq(X[ok], D[ok], rcond=None)[0]
    return coef, float(np.max(np.abs(X[ok] @ coef - D[ok]))) if ok.any() else float("nan")


def _vertex_fields_at(frame, x0, z0, *fields):
    """Vertex fields of a frame (each indexed by vertex), linear in each triangle, at the points
    whose initial position is (x0, z0); NaN outside the mesh."""
    import matplotlib.tri as mtri
    tri, nv = initial_triangulation(frame)
    return [mtri.LinearTriInterpolator(tri, f[:nv])(x0, z0).filled(np.nan) for f in fields]


def fem_radius_at(frame, H, x0, z0):
    """fem2d's material points' radius about the charge centre now, for the points whose initial
    position is (x0, z0); NaN outside the mesh."""
    x, z = _vertex_fields_at(frame, x0, z0, frame["doflocs"][0], frame["doflocs"][1])
    return np.hypot(x, z + H)


def fem_flux_at(frame, H, x0, z0):
    """fem2d's flux v_r r^2 about the charge centre at the material points whose initial position
    is (x0, z0) (the vertices' velocity and position, linear in each triangle; NaN outside)."""
    nd, v = frame["ub_nodal"], frame["v"]
    x, z, vx, vz = _vertex_fields_at(frame, x0, z0, frame["doflocs"][0], frame["doflocs"][1], v[nd[0]], v[nd[1]])
    z = z + H
    return (vx * x + vz * z) * np.hypot(x, z)


def load_out(path, must_exist=False):
    """The results kept so far in --out: a JSON object of this script's cases (each with "rows"),
    {} when there is no such file yet; anything else there is refused, never overwritten."""
    d = read_results(path, lambda d: isinstance(d, dict) and all(isinstance(v, dict) and "rows" in v
                                                                 for v in d.values()))
    if d is None and must_exist:
        raise StudyInputError(f"--out {path}: there is no such file to report")
    return {} if d is None else d


def rounded(x, digits=5):
    """x with every float to `digits` significant digits (the files stay a tenth of the size;
    the tables print 2-4)."""
    if isinstance(x, float):
        return float(f"{x:.{digits}g}") if math.isfinite(x) else x
    if isinstance(x, dict):
        return {k: rounded(v, digits) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [rounded(v, digits) for v in x]
    return x


def save_out(path, out, probe=False):
    """Write the results whole (_study.write_results). probe: only see that a file can be made
    there, and write nothing."""
    if probe:
        check_writable(path)
    else:
        write_results(path, json.dumps(rounded(out), separators=(",", ":")))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/data/consistent-fields.json")
    ap.add_argument("--cases", default=None, help="indices into CASES, comma-separated (default all)")
    ap.add_argument("--report", action="store_true", help="print the tables of --out without running")
    ap.add_argument("--match", choices=("time", "rise"), default="time",
                    help="compare at the same time (default) or at the same apex rise (fem2d run twice)")
    ap.add_argument("--fractions", default=",".join(f"{f:g}" for f in FRACTIONS),
                    help="the snapshots, as fractions of the variant's end time, comma-separated (default %(default)s)")
    ap.add_argument("--preset", default="coarse", help="fem2d's mesh preset (default %(default)s)")
    a = ap.parse_args(argv)
    fractions = fractions_of(a.fractions)
    from fem2d.presets import PRESETS
    if a.preset not in PRESETS:
        raise StudyInputError(f"--preset = {a.preset!r}: allowed are {', '.join(PRESETS)}")
    if a.report:
        for kk, d in load_out(a.out, must_exist=True).items():
            report(kk, d)
        return
    import fem2d
    from radial import consistent
    from radial.rays import RaySet
    cases = CASES if a.cases is None else [CASES[i] for i in indices(a.cases, len(CASES), "--cases")]
    out = load_out(a.out)
    save_out(a.out, out, probe=True)                  # can it be written? before minutes of runs
    for base, H, k in cases:
        kk = key(base, H, k)
        scene = scene_of(base, H, k).replace(**{"model.variant": "consistent"})
        c = scene.values["medium.cohesion"]
        res, cr, snaps = variant_snapshots(scene, fractions)
        rays = RaySet.build(scene, CELLS, "uniform")
        t0 = time.perf_counter()
        if a.match == "rise":                          # fem2d's times at the variant's apex rises
            f0 = fem2d.solve(scene_of(base, H, k), a.preset, kinematics="radial", cone="scene", progress=False)
            for s in snaps:
                s["t_fem"] = first_time_at(f0.history["time"], f0.history["apex_rise"], s["rise"])
            snaps = [s for s in snaps if s["t_fem"] is not None]
        else:
            for s in snaps:
                s["t_fem"] = s["t"]
        fr = fem2d.solve(scene_of(base, H, k), a.preset, kinematics="radial", cone="scene", progress=False,
                         frame_times=[s["t_fem"] for s in snaps])
        wall = time.perf_counter() - t0
        th = rays.theta
        r0 = np.cbrt(cr.rinit3)                        # the points' initial radii
        x0 = np.maximum((r0 * np.sin(th)[:, None]).ravel(), 1e-7 * H)   # the axis points just inside the mesh
        z0 = (-H + r0 * np.cos(th)[:, None]).ravel()
        rows = []
        for s in snaps:
            f = min(fr.frames, key=lambda f: abs(f["time"] - s["t_fem"])) if fr.frames else None
            if f is None or abs(f["time"] - s["t_fem"]) > 1e-9 * max(1.0, s["t_fem"]):
                print(f"{kk}: no fem2d frame at t = {s['t_fem']:.4g} s (it ended at {fr.breakdown_time:.4g} s)")
                continue
            pf, Jf, yf = fem_at(f, H, x0, z0)
            n, nq = s["sn"].shape
            pv = ((s["Yn"] - c) / k).ravel()           # c + k p of the return (C7); k > 0 in every case
            t2 = np.zeros((n, nq))
            t2[0] = s["tau"][0] ** 2
            t2[1:n - 1] = 0.5 * (s["tau"][:n - 2] ** 2 + s["tau"][1:n - 1] ** 2)
            Jv = np.sqrt(0.5 * s["sn"] ** 2 + t2).ravel()
            dp = consistent.inter_ray_pressure_share(rays, cr, s["rq"], s["tau"], "radius").ravel()
            dpl = consistent.inter_ray_pressure_share(rays, cr, s["rq"], s["tau"], "label").ravel()
            vol = cr.vol_n.ravel()
            ang = np.repeat(th, nq)
            for lo, hi in ((0.0, 30.0), (30.0, 60.0), (60.0, 85.0)):
                m = (ang >= math.radians(lo)) & (ang < math.radians(hi)) & np.isfinite(pf)
                if not m.any():
                    continue
                w = vol[m] / vol[m].sum()

                def mean(x):
                    return float(np.sum(w * x[m]))
                rows.append(dict(t=s["t"], t_fem=s["t_fem"], rise=s["rise"], band=f"{lo:g}-{hi:g}",
                                 p_var=mean(pv), p_fem=mean(pf),
                                 dp_share=mean(dp), dp_label=mean(dpl), J_var=mean(Jv), J_fem=mean(Jf),
                                 Y_var=mean(c + k * np.maximum(pv, 0)), Y_fem=mean(c + k * np.maximum(pf, 0)),
                                 yielding_fem=mean(yf)))
            # the flux Q of each ray: the variant's P / (rho K) (C1), fem2d's v_r r^2 averaged over the ray's points
            Qf = fem_flux_at(f, H, x0, z0).reshape(n, nq)
            w_q = cr.vol_n / cr.vol_n.sum(axis=1, keepdims=True)
            Q_fem = np.nansum(w_q * Qf, axis=1) / np.maximum(np.sum(w_q * np.isfinite(Qf), axis=1), 1e-300)
            r1_3 = s["rq"][:, 0] ** 3 - cr.rinit3[:, 0] + cr.r1_0_3
            K = 1.0 / np.cbrt(r1_3) - 1.0 / np.cbrt(r1_3 + 3.0 * cr.W.sum(axis=1))
            Q_var = s["P"] / (rays.rho * K)
            rows.append(dict(t=s["t"], band="flux", theta_deg=np.degrees(th).tolist(), Q_var=Q_var.tolist(),
                             Q_fem=Q_fem.tolist(), dc=rays.dc.tolist()))
            # the inter-ray shear at the half nodes' points: the variant's tau against fem2d's tau_r_theta
            N = n - 1
            thh = 0.5 * (th[:N] + th[1:])
            r3h0 = 0.5 * (cr.rinit3[:N] + cr.rinit3[1:])                     # (N, nq) initial r^3
            r0h = np.cbrt(r3h0)
            xh = np.maximum((r0h * np.sin(thh)[:, None]).ravel(), 1e-7 * H)
            zh = (-H + r0h * np.cos(thh)[:, None]).ravel()
            sd = fem_deviator_at(f, xh, zh)
            tau_f, sn_f = (a_.reshape(N, nq) for a_ in ray_frame_shear(sd, np.repeat(thh, nq)))
            J2_f = 0.5 * np.einsum("ip,ip->p", sd, sd).reshape(N, nq)
            p_h = fem_at(f, H, xh, zh)[0].reshape(N, nq)
            Y_f = np.maximum(c + k * p_h, 0.0)
            tau_v = s["tau"][:N]
            Y_v = 0.5 * (s["Yn"][:N] + s["Yn"][1:])
            snt_v = np.sqrt(0.5 * (s["sn"][:N] ** 2 + s["sn"][1:] ** 2))   # the partner of the shear return
            J2_v = 0.5 * snt_v ** 2 + tau_v ** 2
            r3h = 0.5 * (s["rq"][:N] ** 3 + s["rq"][1:] ** 3)                # the half nodes' r^3 now
            wt = cr.Wh[:N] / r3h                                              # int dr / r of each point
            ok = np.isfinite(tau_f) & np.isfinite(Y_f)

            def hmean(x):
                """The volume-weighted mean over each half node's points where x is defined (a zero
                Y or J2 leaves the point out, rather than counting it as zero)."""
                w_ = cr.vol_h[:N] * (ok & np.isfinite(x))
                ws = w_.sum(axis=1)
                with np.errstate(invalid="ignore", divide="ignore"):
                    return np.where(ws > 0, np.nansum(w_ * np.where(w_ > 0, x, 0.0), axis=1) / ws, np.nan).tolist()
            with np.errstate(invalid="ignore", divide="ignore"):
                rows.append(dict(
                    t=s["t"], band="shear", theta_deg=np.degrees(thh).tolist(),
                    T_var=np.sum(wt * tau_v, axis=1).tolist(),
                    T_fem=np.nansum(wt * np.where(ok, tau_f, 0.0), axis=1).tolist(),
                    complete=ok.all(axis=1).tolist(),
                    tauY_var=hmean(np.abs(tau_v) / np.where(Y_v > 0, Y_v, np.nan)),
                    tauY_fem=hmean(np.abs(tau_f) / np.where(Y_f > 0, Y_f, np.nan)),
                    share_var=hmean(tau_v ** 2 / np.where(J2_v > 0, J2_v, np.nan)),
                    share_fem=hmean(tau_f ** 2 / np.where(J2_f > 0, J2_f, np.nan)),
                    sn_var=hmean(0.5 * (s["sn"][:N] + s["sn"][1:])), sn_fem=hmean(sn_f)))
            # the innermost point of some rays near the axis: where the excess of p forms
            pick = [i for i in (0, 2, 4, 6, 8, 10, 12, 16, 20, 30, 45, 60) if i < n - 1]
            rows.append(dict(t=s["t"], band="inner points", ray=pick, theta_deg=np.degrees(th[pick]).tolist(),
                             p_var=pv.reshape(n, nq)[pick, 0].tolist(), p_fem=pf.reshape(n, nq)[pick, 0].tolist(),
                             sigma_n=s["sn"][pick, 0].tolist(), tau=s["tau"][pick, 0].tolist()))
            # the rays nearest 30, 45, 50, ..., 75 deg, point by point from the cavity to the ground: where
            # along an off-axis ray the pressure departs (sigma_n of fem2d from its element's mean deviator)
            sd_n = fem_deviator_at(f, x0, z0)
            sn_fn = ray_frame_shear(sd_n, np.repeat(th, nq))[1].reshape(n, nq)
            # sigma_rr = -p + s_rr, s_rr = -2 sigma_n / sqrt 6 (e_n = diag(-2, 1, 1) / sqrt 6); the
            # variant's is -p2 at the ground by (C6), the continuum's ground carries sigma . e_z = -p2 e_z
            srr_v = -pv.reshape(n, nq) - 2.0 * s["sn"] / math.sqrt(6.0)
            srr_f = -pf.reshape(n, nq) - 2.0 * sn_fn / math.sqrt(6.0)
            rq_f = fem_radius_at(f, H, x0, z0).reshape(n, nq)
            terms = balance_terms(rays, cr, s["rq"], s["sn"], s["tau"], rq_f, sn_fn, tau_f)
            Q_pts = Qf                                 # fem2d's v_r r^2 at every point (the flux rows' Qf)
            for deg in (30.0, 45.0, 50.0, 55.0, 60.0, 65.0, 70.0, 75.0):
                i = int(np.argmin(abs(np.degrees(th) - deg)))
                rows.append(dict(t=s["t"], band="ray", theta_deg=float(np.degrees(th[i])), r=s["rq"][i].tolist(),
                                 p_var=pv.reshape(n, nq)[i].tolist(), p_fem=pf.reshape(n, nq)[i].tolist(),
                                 sn_var=s["sn"][i].tolist(), sn_fem=sn_fn[i].tolist(),
                                 srr_var=srr_v[i].tolist(), srr_fem=srr_f[i].tolist(),
                                 p2=float(scene.values["ambient.pressure"]),
                                 dp_share=dp.reshape(n, nq)[i].tolist(),
                                 r_fem=rq_f[i].tolist(), Q_fem=Q_pts[i].tolist(),
                                 clipped=bool(np.any(s["Yn"][i] <= 0.0)),
                                 **{name: x[i].tolist() for name, x in terms.items()}))
            # the axis ray, point by point
            rows.append(dict(t=s["t"], band="axis", r=s["rq"][0].tolist(), p_var=pv[:nq].tolist(),
                             p_fem=pf[:nq].tolist(), dp_share=dp[:nq].tolist(), dp_label=dpl[:nq].tolist(),
                             J_var=Jv[:nq].tolist(),
                             J_fem=Jf[:nq].tolist()))
        out[kk] = dict(variant=dict(outcome=res.outcome, crater_radius=res.crater_radius, end=res.breakdown_time),
                       fem=dict(outcome=fr.outcome, crater_radius=fr.crater_radius, end=fr.breakdown_time,
                                wall_time=wall), rows=rows)
        save_out(a.out, out)
        report(kk, out[kk])


def balance_lines(r):
    """A "ray" row's balance term by term, each as its change from the innermost point [kPa],
    variant / fem2d at each point from the cavity to the ground: sigma_rr, the normal deviator's
    term B, the shear's C (at the radius; left out of the variant's (C6)), gravity A, and the
    inertia D that is left; then D as the field's two terms (inertia_fit). For the variant D is
    that of (C6) (dQ*/dt less the last step's N / (rho K): no inter-ray force), and exactly of the
    two-parameter form; fem2d's also holds what its discretisation leaves (its flux v_r r^2 is not
    quite constant along the ray: the spread is printed) and the shear at the label (C_label)."""
    def d(x):
        x = np.asarray(x, float)
        return x - x[0]
    srr_v, srr_f = d(r["srr_var"]), d(r["srr_fem"])
    Av, Af, Bv, Bf = d(r["A_var"]), d(r["A_fem"]), d(r["B_var"]), d(r["B_fem"])
    Cv, Cf, Cvl, Cfl = d(r["C_var"]), d(r["C_fem"]), d(r["C_var_label"]), d(r["C_fem_label"])
    Cvw, Cfw = d(r[f"C_var_wide{SHEAR_WINDOW:g}"]), d(r[f"C_fem_wide{SHEAR_WINDOW:g}"])
    Dv, Df = srr_v - Av - Bv, srr_f - Af - Bf - Cfw
    if r["clipped"]:                                   # a yield stress clipped at zero: (Yn - c) / k is not p
        Dv = np.full_like(Dv, np.nan)

    def row(name, a, b):
        return f"{name}: " + " ".join(f"{x / 1e3:+.2f}/{y / 1e3:+.2f}" for x, y in zip(a, b))
    (qv, mv), (qf, mf) = inertia_fit(r["r"], Dv), inertia_fit(r["r_fem"], Df)
    Q = np.asarray(r["Q_fem"], float)
    return "\n".join([
        row("d sigma_rr variant/fem2d [kPa]", srr_v, srr_f),
        row("B (normal deviator)", Bv, Bf),
        row("C (shear at the radius; the variant leaves it out)", Cv, Cf),
        row("C at the label", Cvl, Cfl),
        row(f"C fitted over +-{SHEAR_WINDOW:g} deg (fem2d's D takes this one)", Cvw, Cfw),
        row("A (gravity)", Av, Af),
        row("D (inertia: what is left)", Dv, Df),
        f"D as a (1/r0 - 1/r) - b (1/r0^4 - 1/r^4): a {qv[0]:.4g} / {qf[0]:.4g} Pa m, b {qv[1]:.4g} / {qf[1]:.4g} "
        f"Pa m^4, largest misfit {mv / 1e3:.3f} / {mf / 1e3:.3f} kPa; fem2d's v_r r^2 along the ray "
        f"{np.nanmin(Q):.3g} to {np.nanmax(Q):.3g} m^3/s"])


def report(kk, d):
    v, f = d["variant"], d["fem"]
    print(f"\n{kk}: variant {v['outcome']} at {v['end']:.4g} s (R+ {v['crater_radius']:.4g}); "
          f"fem2d radial + cone {f['outcome']} at {f['end']:.4g} s (R+ {f['crater_radius']:.4g}), {f['wall_time']:.0f} s")
    print("| t [s] (variant / fem2d at the same apex rise) | theta [deg] | p variant [Pa] | p fem2d [Pa] | p variant / p fem2d | the left-out share [Pa] | "
          "(p variant + share) / p fem2d | the same, the share at the label | sqrt(J2): variant / fem2d | "
          "fem2d yielding |\n|---|---|---|---|---|---|---|---|---|---|")
    bands = {}
    for r in d["rows"]:
        if r["band"] in ("axis", "inner points", "flux", "shear", "ray"):
            continue
        a, b = r["p_var"] / r["p_fem"], (r["p_var"] + r["dp_share"]) / r["p_fem"]
        bands.setdefault(r["band"], []).append((abs(a - 1), abs(b - 1)))
        when = f"{r['t']:.4g}" if r.get("t_fem", r["t"]) == r["t"] else \
            f"{r['t']:.4g} / {r['t_fem']:.4g} (rise {r['rise']:.3g} m)"
        print(f"| {when} | {r['band']} | {r['p_var']:.4g} | {r['p_fem']:.4g} | {a:.2f} | {r['dp_share']:+.3g} | "
              f"{b:.2f} | {(r['p_var'] + r['dp_label']) / r['p_fem']:.2f} | {r['J_var']:.4g} / {r['J_fem']:.4g} | "
              f"{r['yielding_fem']:.2f} |")
    for r in d["rows"]:
        if r["band"] == "inner points":
            print(f"t = {r['t']:.4g} s, the innermost point of rays " + ", ".join(
                f"{th:.1f} deg: p {pv:.3g} / {pf:.3g} Pa (variant / fem2d), sigma_n {sn:.3g}, tau {ta:.3g}"
                for th, pv, pf, sn, ta in zip(r["theta_deg"], r["p_var"], r["p_fem"], r["sigma_n"], r["tau"])))
    for r in d["rows"]:
        if r["band"] == "flux":
            th, qv, qf, dc = (np.array(r[k]) for k in ("theta_deg", "Q_var", "Q_fem", "dc"))
            ok = np.isfinite(qf)
            total = np.sum((qv * dc)[ok]) / np.sum((qf * dc)[ok])
            picks = [int(np.argmin(abs(th - a))) for a in (0, 15, 30, 45, 60, 75)]
            print(f"t = {r['t']:.4g} s, the flux: in all, variant / fem2d {total:.2f}; Q / Q on the axis, "
                  "variant / fem2d: " + ", ".join(f"{th[i]:.0f} deg {qv[i] / qv[0]:.2f} / {qf[i] / qf[0]:.2f}"
                                                   for i in picks))
    for r in d["rows"]:
        if r["band"] == "shear":
            th = np.array(r["theta_deg"])
            Tv, Tf = np.array(r["T_var"]), np.array(r["T_fem"])
            picks = [int(np.argmin(abs(th - a))) for a in (5, 15, 30, 45, 60, 75)]
            print(f"t = {r['t']:.4g} s, the inter-ray shear, variant / fem2d: " + "; ".join(
                f"{th[i]:.0f} deg T {Tv[i]:.3g} / {Tf[i]:.3g}, |tau|/Y {r['tauY_var'][i]:.2f} / {r['tauY_fem'][i]:.2f}, "
                f"tau^2/J2 {r['share_var'][i]:.2f} / {r['share_fem'][i]:.2f}, sigma_n {r['sn_var'][i]:.3g} / "
                f"{r['sn_fem'][i]:.3g}" for i in picks))
            sw = np.sin(np.radians(th))             # a half node's solid angle (uniform grid)

            def band(key, m):
                x = np.array(r[key], float)
                g = m & np.isfinite(x)
                return np.sum(sw[g] * x[g]) / np.sum(sw[g]) if g.any() else float("nan")
            for lo, hi in ((0.0, 30.0), (30.0, 60.0), (60.0, 85.0)):
                m = (th >= lo) & (th < hi) & np.array(r["complete"])
                if m.any():
                    print(f"    {lo:g}-{hi:g} deg: sum sin(theta) |T| variant / fem2d "
                          f"{np.sum(sw[m] * np.abs(Tv[m])) / np.sum(sw[m] * np.abs(Tf[m])):.2f}, "
                          f"mean |tau|/Y {band('tauY_var', m):.2f} / {band('tauY_fem', m):.2f}, "
                          f"mean tau^2/J2 {band('share_var', m):.2f} / {band('share_fem', m):.2f}")
    for r in d["rows"]:
        if r["band"] == "ray":
            pv_, pf_ = np.array(r["p_var"]), np.array(r["p_fem"])
            pv_ = np.where(pv_ != 0, pv_, np.nan)          # a point at zero pressure: no ratio
            print(f"t = {r['t']:.4g} s, the ray at {r['theta_deg']:.1f} deg from the cavity to the ground: "
                  f"p variant / fem2d " + " ".join(f"{x:.2f}" for x in pv_ / pf_) + "; sigma_n variant / fem2d [Pa] "
                  + " ".join(f"{a_:.3g}/{b_:.3g}" for a_, b_ in zip(r["sn_var"], r["sn_fem"]))
                  + "; the left-out share / p variant " + " ".join(f"{x:+.2f}" for x in np.array(r["dp_share"]) / pv_)
                  + ("; sigma_rr + p2 variant / fem2d [Pa] " + " ".join(
                      f"{a_ + r['p2']:.3g}/{b_ + r['p2']:.3g}" for a_, b_ in zip(r["srr_var"], r["srr_fem"]))
                     if "srr_var" in r else ""))
            if "B_var" in r:
                print("    " + balance_lines(r).replace("\n", "\n    "))
    for band, xs in bands.items():
        x = np.array(xs)
        print(f"theta {band} deg: mean |p / p_fem2d - 1| {x[:, 0].mean():.0%} as the variant has it, "
              f"{x[:, 1].mean():.0%} with the left-out share added ({len(xs)} times)")


if __name__ == "__main__":
    run(main)
