"""The stepping kernel of the energy-consistent radial variant (model.variant = "consistent").

The derivation is in docs/theory.md, "The energy-consistent variant"; the equations (C1)-(C8)
are in radial.equations. The same rays, grid, start and ballistic stage as the paper's kernel
(radial.kernel), the same outputs (r1, r2, v0 = 3 Q / S, a mean tau of the half nodes), the same
outcome words; what differs:

- each ray's unknown is its flux Q (q = r1^3 / 3, dq/dt = Q), with the field's inertia
  rho K Q^2 / 2 (C1) and the convective term (C2): the Lagrangian of the field v_r = Q / r^2;
- the deviator has the two modes of that field: the normal mode sigma_n of each ray's own
  stretching, at the ray's points, and the shear tau = s_r_theta between rays, at the half
  nodes' points, both with the elastic rates (C4) of the same flux that they resist, so that the
  forces (C5) are the exact virtual power of the stresses: the inter-ray forces can never do
  more work than the elastic energy they stored;
- one yield condition on the whole deviator (C7), at each point, with the pressure (C6) of the
  ray's radial momentum balance, which holds the overburden rho g depth;
- the points of a ray are material points labelled by their initial radius, uniform in
  log r from r1(0) to r2(0) (midpoints; NQ of them); r^3 - r1^3 is constant for each
  (incompressible), so their volumes never change.

Time: the generalised leapfrog (Stormer-Verlet for a Hamiltonian that is not separable): the
first kick implicit in P^{n+1/2} (a quadratic, solved in closed form), the drift of q by the mean
of the fluxes at both ends, the stresses at the new geometry (elastic trial, then the return to
the yield surface), the second kick explicit. The step obeys the motion limit of the paper's
kernel and the CFL limit of the variant's own shear waves (C8).
"""
import math
from collections import namedtuple

import numpy as np
from numba import njit

from .equations import (SQRT6, adiabat, consistent_wave_speed2, convective_factor, field_inertia,
                        inviscid_acceleration, normal_rate, normal_return, point_pressure, ray_force, shear_rate,
                        sum_squares, yield_scale)
from .kernel import (FAILED, FAST, FLOOR, F_FLOOR, H_DT, I_PARITY, I_STARTED, RUNNING, W_ACC, W_F,
                     W_HELD, W_QH, W_R1H, W_R2H, W_TAULIM, W_VH, W_WINV, _history_row,
                     _interp_state, _load, _outputs_and_end, _save_and_end, _store_start,
                     _thin_history)

__all__ = ["ConsRays", "ConsState", "NQ", "inter_ray_fluxes", "inter_ray_pressure_share", "run_dome_consistent"]

# points along each ray (verified by benchmarks/consistent_points.py: R+ moves < 0.5% from 8 to 32)
NQ = 8

ConsRays = namedtuple("ConsRays", "rinit3 W Wh vol_n vol_h half_geom rho_g_cos r1_0_3")
ConsRays.__doc__ = """The variant's per-point arrays (radial.rays.RaySet.consistent_arrays): the initial
r^3 of each ray's points (n, NQ); their weights W (sum_q W = M / 3, so that the point's volume is
2 pi dc W) and the half nodes' weights Wh (the mean of the neighbours'); the points' volumes at
the nodes and at the half nodes; half_geom (n, 2): (cos theta_j - cos theta_{j+1}) / dtheta_j
and dtheta_j; rho g cos theta; r1(0)^3."""
ConsState = namedtuple("ConsState", "P rq sn tau snt taut Yn")
ConsState.__doc__ = """The variant's state between calls: the rays' momenta P (n,), the points'
radii rq, the normal deviator sn at the nodes' points and tau at the half nodes' points (n, NQ),
and work arrays for the trial stresses and the yield stress."""


@njit(cache=True, fastmath=FAST, error_model="numpy")
def _cbrt_newton(x, guess):
    """x^(1/3) by one Newton step from a close guess (the last step's value; the error is the
    square of the step's relative change, and does not accumulate: r^3 itself is exact)."""
    r = guess
    return r - (r * r * r - x) / (3.0 * r * r)


@njit(cache=True, fastmath=FAST, error_model="numpy")
def _stresses(N, dt, mu, rho, c, k, p1, p2, M, cr, cs, r1c, r1n, r2n, Kn, Cn, Qh, Qn, Nlag, Nn, F, want):
    """(C4)-(C7) over the step at the new geometry: elastic trials of sigma_n and tau from the
    midpoint flux Qh; the pressure (C6) at each point (the points inside it this step's, the
    ray's totals N and G the last step's, its own share taken in the return); the returns (C7),
    the normal mode first; the forces (C5) into Nn (the normal resistance of each ray) and F
    (F[j + 1] = F_{j+1/2}, F[0] = 0: symmetry). Kn, Cn: (C1) and (C2) of each ray at the new
    geometry. With `want`, also the step's plastic work, the
    elastic energy and the fraction of the points at yield. Returns (plastic work, elastic
    energy, fraction, min dt^2 of (C8))."""
    nq = cr.rinit3.shape[1]
    n = N + 1
    diss = 0.0
    eel = 0.0
    nplast = 0
    a_loc = 2.0 / SQRT6
    # --- the half nodes' points: trial tau, and the last step's partial fluxes -----------------
    for j in range(N):
        dQ = (Qh[j + 1] - Qh[j]) / cr.half_geom[j, 1]
        dm = 0.25 * ((r1c[j] ** 3 + r1n[j] ** 3 + r1c[j + 1] ** 3 + r1n[j + 1] ** 3)
                     - 2.0 * (cr.r1_0_3[j] + cr.r1_0_3[j + 1]))
        for q in range(nq):
            r3m = 0.5 * (cr.rinit3[j, q] + cr.rinit3[j + 1, q]) + dm
            cs.taut[j, q] = cs.tau[j, q] + dt * shear_rate(mu, dQ, r3m)                                               # (C4)
    # --- the nodes' points, from the cavity out -------------------------------------------------
    for i in range(n):
        r1 = r1n[i]
        r2 = r2n[i]
        d_old = r1c[i] * r1c[i] * r1c[i] - cr.r1_0_3[i]
        d_new = r1 * r1 * r1 - cr.r1_0_3[i]
        dmid = 0.5 * (d_old + d_new)
        K = Kn[i]
        inv_K = 1.0 / K
        Qi = Qn[i]
        qd = inviscid_acceleration(p1, p2, rho, K, Cn[i], cr.rho_g_cos[i], r2 - r1, Qi)
        inv_r1 = 1.0 / r1
        rgc = cr.rho_g_cos[i]
        nl = Nlag[i]
        acc = 0.0
        accN = 0.0
        for q in range(nq):
            r3n = cr.rinit3[i, q] + d_new
            rr = _cbrt_newton(r3n, cs.rq[i, q])
            cs.rq[i, q] = rr
            inv_r = 1.0 / rr
            inv3n = inv_r * inv_r * inv_r
            s0 = cs.sn[i, q]
            st = s0 + dt * normal_rate(mu, Qh[i], cr.rinit3[i, q] + dmid)                         # (C4)
            cs.snt[i, q] = st          # the half nodes' returns take it as their partner
            wq = cr.W[i, q] * inv3n                    # int dr / r over the point's cell
            p = point_pressure(p1, rho, qd, Qi, inv_K, r1, inv_r1, rr, inv_r, rgc, nl, acc)              # (C6)
            if i < N:
                if i == 0:
                    t2 = cs.taut[0, q] * cs.taut[0, q]
                else:
                    t2 = 0.5 * (cs.taut[i - 1, q] * cs.taut[i - 1, q] + cs.taut[i, q] * cs.taut[i, q])
                s, y = normal_return(st, t2, c + k * p, k * (a_loc + 0.5 * SQRT6 * wq))                # (C7)
                cs.sn[i, q] = s
                cs.Yn[i, q] = y
                acc += wq * s
                accN += wq * s
                if want:
                    v = cr.vol_n[i, q]
                    # the plastic work of the step with the kicks' trapezoidal stress (docs/theory.md)
                    diss += v * (s0 + s) * (st - s) / (4.0 * mu)
                    eel += v * s * s / (4.0 * mu)
                    if s != st:
                        nplast += 1
            else:
                y = c + k * p
                cs.Yn[i, q] = y if y > 0.0 else 0.0
        Nn[i] = SQRT6 * accN                                                                       # (C5)
    Nn[N] = 0.0
    # --- the shear return (C7), with the nodes' sigma_n and yield stress; the fluxes (C5) --------
    mdt2 = 1e300
    F[0] = 0.0
    for j in range(N):
        dm = 0.5 * (r1n[j] ** 3 + r1n[j + 1] ** 3 - cr.r1_0_3[j] - cr.r1_0_3[j + 1])
        acc = 0.0
        for q in range(nq):
            tt = cs.taut[j, q]
            s2 = 0.5 * (cs.snt[j, q] * cs.snt[j, q] + cs.snt[j + 1, q] * cs.snt[j + 1, q])
            Y = 0.5 * (cs.Yn[j, q] + cs.Yn[j + 1, q])
            b = yield_scale(math.sqrt(s2), tt, Y)
            s = b * tt
            if want:
                v = cr.vol_h[j, q]
                diss += v * (cs.tau[j, q] + s) * (tt - s) / (2.0 * mu)
                eel += v * s * s / (2.0 * mu)
            cs.tau[j, q] = s
            inv3 = 1.0 / (0.5 * (cr.rinit3[j, q] + cr.rinit3[j + 1, q]) + dm)
            acc += cr.Wh[j, q] * s * inv3
        a1 = 0.5 * (r1n[j] + r1n[j + 1])
        a2 = 0.5 * (r2n[j] + r2n[j + 1])
        w2 = consistent_wave_speed2(mu, rho, sum_squares(a1, a2), a1, a2)                          # (C8)
        F[j + 1] = cr.half_geom[j, 0] * acc
        m = cr.half_geom[j, 1] * cr.half_geom[j, 1] / w2
        mdt2 = m if m < mdt2 else mdt2
    return diss, eel, nplast / max(1, N * nq), mdt2


@njit(cache=True, fastmath=FAST, error_model="numpy")
def _mean_tau(N, cr, cs, out):
    """The volume-weighted mean tau of each half node (the outputs' fourth row)."""
    nq = cr.rinit3.shape[1]
    for j in range(N):
        a = 0.0
        b = 0.0
        for q in range(nq):
            a += cr.vol_h[j, q] * cs.tau[j, q]
            b += cr.vol_h[j, q]
        out[j] = a / b if b > 0.0 else 0.0
    out[N] = 0.0


@njit(cache=True, error_model="numpy")
def run_dome_consistent(rays, cr, par, outs, state, cs, budget):
    """The consistent variant's dome stage, with the same calling convention as
    radial.kernel.run_dome (resumable in chunks of `budget` steps; the state lives in the
    arguments). rays: kernel.Rays; cr: ConsRays; par: kernel.Params; outs: kernel.Outputs;
    state: kernel.State; cs: ConsState."""
    M, dc, wm, gcos = rays.M, rays.dc, rays.wm, rays.gcos
    p1_0, V1_0, V_fixed, gamma, p2 = par.p1_0, par.V1_0, par.V_fixed, par.gamma, par.p2
    rho, mu, c, k, H = par.rho, par.mu, par.c, par.k, par.H
    rise_break, t_max, max_steps, cfl, motion = par.rise_break, par.t_max, par.max_steps, par.cfl, par.motion
    has_tau, has_g, want_hist = par.has_tau, par.has_g, par.want_hist
    time_levels, time_out, hist = outs.time_levels, outs.time_out, outs.hist
    r1s, r2s, vs, taus, work, fs, ist = state.r1s, state.r2s, state.vs, state.taus, state.work, state.fs, state.ist
    n = r1s.shape[1]
    N = n - 1
    P = cs.P
    Ph = work[W_VH, :n]        # P^{n+1/2}
    Qh = work[W_QH, :n]        # the drift's mean flux
    Qn = work[W_R1H, :n]       # the flux at the new geometry with P^{n+1/2}
    G = work[W_R2H, :n]        # the inter-ray force per steradian, (F_{i+1/2} - F_{i-1/2}) / dc_i
    Fx = work[W_ACC, :n]       # the generalised force (C3) without the convective term
    Nlag = work[W_TAULIM, :n]  # N of (C5) at the end of the last step, for the pressure (C6)
    Nn = work[W_F, :n]         # N of (C5) of this step
    Fj = work[W_WINV, :n + 1]  # F_{j+1/2} of (C5) of this step
    held_f = work[W_HELD, :n]
    held = np.zeros(n, np.bool_)
    for i in range(n):
        held[i] = held_f[i] != 0.0
    two_pi_3 = 2.0 * math.pi / 3.0
    half_pi_rho = math.pi * rho
    ntime = time_levels.shape[0]
    lim_d = motion * H
    if ist[I_STARTED] == 0:
        for i in range(n):
            r1s[1, i] = r1s[0, i]
            r2s[1, i] = r2s[0, i]
            vs[1, i] = vs[0, i]
            taus[0, i] = 0.0
            taus[1, i] = 0.0
            S = sum_squares(r1s[0, i], r2s[0, i])
            Q = S * vs[0, i] / 3.0
            P[i] = rho * field_inertia(M[i], S, r1s[0, i], r2s[0, i]) * Q if i < N else 0.0        # (C1)
            Qn[i] = Q if i < N else 0.0
            for q in range(cr.rinit3.shape[1]):
                cs.rq[i, q] = np.cbrt(cr.rinit3[i, q])
                cs.sn[i, q] = 0.0
                cs.tau[i, q] = 0.0
        fs[F_FLOOR] = FLOOR * r1s[0, 0]
        ktime = 0
        while ktime < ntime and time_levels[ktime] <= 0.0:
            _interp_state(0.0, r1s[0], r2s[0], vs[0], taus[0], r1s[0], r2s[0], vs[0], taus[0], time_out[ktime])
            ktime += 1
        min_dt2 = 1e300
        for j in range(N):
            a1 = 0.5 * (r1s[0, j] + r1s[0, j + 1])
            a2 = 0.5 * (r2s[0, j] + r2s[0, j + 1])
            m = cr.half_geom[j, 1] ** 2 / consistent_wave_speed2(mu, rho, sum_squares(a1, a2), a1, a2)
            min_dt2 = m if m < min_dt2 else min_dt2
        for i in range(n):
            G[i] = 0.0
            Fx[i] = ray_force(p1_0, p2, cr.rho_g_cos[i], r2s[0, i] - r1s[0, i], 0.0, 0.0)
            Nlag[i] = 0.0
        hrow = 0
        if want_hist:
            _history_row(hist, 0, 0.0, 0.0, H, p1_0, V1_0, r1s[0], r2s[0], vs[0], M, wm, dc, gcos, 0.0, 0.0,
                         0.0, 0.0, half_pi_rho, has_g)
            hrow = 1
        _store_start(fs, ist, p1_0, V1_0, min_dt2, par.dt_first, ktime, hrow)
    par_ = ist[I_PARITY]
    r1c = r1s[par_]
    r2c = r2s[par_]
    vc = vs[par_]
    tc = taus[par_]
    r1n = r1s[1 - par_]
    r2n = r2s[1 - par_]
    vn = vs[1 - par_]
    tn = taus[1 - par_]
    (p1, V1, t, wtau, dplast, min_dt2, dt_free, r1_floor), (status, steps, krise, ktime, hrow, hstride, n_held_steps,
                                                           _) = _load(fs, ist)
    eel = 0.0
    pfrac = 0.0
    stop_at = steps + budget
    # sum_squares, (C1) and (C2) of each ray at the step's start (c) and end (e), each evaluated
    # once a step
    Sc = np.empty(n)
    Kc = np.empty(n)
    Cc = np.empty(n)
    Se = np.empty(n)
    Ke = np.empty(n)
    Ce = np.empty(n)
    for i in range(n):
        S = sum_squares(r1c[i], r2c[i])
        Sc[i] = S
        Kc[i] = field_inertia(M[i], S, r1c[i], r2c[i])
        Cc[i] = convective_factor(M[i], S, r1c[i], r2c[i])
    while status == RUNNING and steps < stop_at:
        dt = dt_free
        if has_tau:
            dt_cfl = cfl * math.sqrt(min_dt2)                                                      # (C8)
            if dt > dt_cfl:
                dt = dt_cfl
        if t + dt > t_max:
            dt = t_max - t
        hit_time = False
        if ktime < ntime and t + dt >= time_levels[ktime]:
            dt = time_levels[ktime] - t
            hit_time = True
        if dt <= 0.0:
            dt = 1e-300
        # --- first kick (implicit in P^{n+1/2}: P_h = b - a P_h^2) and the drift of q ------------
        V = 0.0
        dmax = 0.0
        e1min = 1e300
        for i in range(N):
            a1 = r1c[i]
            a2 = r2c[i]
            K = Kc[i]
            conv = Cc[i]
            b = P[i] + 0.5 * dt * Fx[i]
            a = dt * conv / (4.0 * rho * K * K)
            disc = 1.0 + 4.0 * a * b
            if disc > 0.0:
                ph = 2.0 * b / (1.0 + math.sqrt(disc))
            else:                          # no real root: the explicit kick
                Q0 = P[i] / (rho * K)
                ph = P[i] + 0.5 * dt * (Fx[i] - 0.5 * rho * Q0 * Q0 * conv)
            Ph[i] = ph
            Qa = ph / (rho * K)
            c3 = a1 * a1 * a1 + 3.0 * dt * Qa          # q = r1^3 / 3, dq/dt = Q
            if not c3 > 0.0:
                c3 = 1e-30 * a1 * a1 * a1
            b1 = _cbrt_newton(c3, a1)
            b2 = _cbrt_newton(c3 + M[i], a2)
            Sb = sum_squares(b1, b2)
            Qb = ph / (rho * field_inertia(M[i], Sb, b1, b2))
            c3 = a1 * a1 * a1 + 1.5 * dt * (Qa + Qb)
            if not c3 > 0.0:
                c3 = 1e-30 * a1 * a1 * a1
            e1 = _cbrt_newton(c3, b1)
            e2 = _cbrt_newton(c3 + M[i], b2)
            r1n[i] = e1
            r2n[i] = e2
            Qh[i] = 0.5 * (Qa + Qb)
            V += c3 * dc[i]
            d = abs(e1 - a1)
            dmax = d if d > dmax else dmax
            e1min = e1 if e1 < e1min else e1min
        Ph[N] = 0.0
        Qh[N] = 0.0
        r1n[N] = r1c[N]
        r2n[N] = r2c[N]
        nheld = 0
        if e1min < r1_floor:
            for i in range(N):
                held[i] = False
                if r1n[i] < r1_floor:
                    V += (r1_floor ** 3 - r1n[i] ** 3) * dc[i]
                    r1n[i] = r1_floor
                    r2n[i] = np.cbrt(r1_floor ** 3 + M[i])
                    if Ph[i] < 0.0:
                        Ph[i] = 0.0
                    Qh[i] = 0.0
                    held[i] = True
                    nheld += 1
            n_held_steps += 1
            e1min = r1_floor
        bad = not e1min > 0.0
        V += r1n[N] ** 3 * dc[N]
        V1n = V_fixed + two_pi_3 * V
        p1n = adiabat(p1_0, V1_0, V1n, gamma)                                                      # (3.9)
        if bad or not (V1n > 0.0) or not math.isfinite(p1n):
            status = FAILED
            break
        # --- the flux at the new geometry with P^{n+1/2}, then the stresses (C4)-(C7) ----------
        for i in range(n):
            S = sum_squares(r1n[i], r2n[i])
            Se[i] = S
            Ke[i] = field_inertia(M[i], S, r1n[i], r2n[i])
            Ce[i] = convective_factor(M[i], S, r1n[i], r2n[i])
        for i in range(N):
            Qn[i] = Ph[i] / (rho * Ke[i])
        Qn[N] = 0.0
        if has_tau:
            diss, eel, pfrac, min_dt2 = _stresses(N, dt, mu, rho, c, k, p1n, p2, M, cr, cs, r1c, r1n, r2n,
                                                  Ke, Ce, Qh, Qn, Nlag, Nn, Fj, want_hist)
            dplast += diss
        # --- the new force (C3) and the second kick ------------------------------------------
        wstep = 0.0
        for i in range(N):
            S = Se[i]
            K = Ke[i]
            conv = Ce[i]
            nn = 0.0
            gi = 0.0
            if has_tau:
                nn = Nn[i]
                gi = (Fj[i + 1] - Fj[i]) / dc[i]
            fx = ray_force(p1n, p2, cr.rho_g_cos[i], r2n[i] - r1n[i], nn, gi)   # (C3)
            if want_hist and has_tau:
                # work against the inter-ray forces, trapezoidal in time (the kicks' own rule)
                Qc = P[i] / (rho * Kc[i])
                wstep += dc[i] * (Qc * G[i] + Qn[i] * gi)
            G[i] = gi
            Fx[i] = fx
            Qq = Qn[i]
            pn = Ph[i] + 0.5 * dt * (fx - 0.5 * rho * Qq * Qq * conv)
            if held[i] and nheld > 0 and pn < 0.0:
                pn = 0.0
            P[i] = pn
            if has_tau:
                Nlag[i] = nn
            vn[i] = 3.0 * pn / (rho * K * S)                          # v0 = 3 Q / S, the ray's mean velocity
        vn[N] = 0.0
        P[N] = 0.0
        wtau -= math.pi * dt * wstep
        if has_tau:
            _mean_tau(N, cr, cs, tn)
        else:
            for j in range(n):
                tn[j] = 0.0
        t_old = t
        steps += 1
        # --- outputs, breakdown, stop (as radial.kernel.run_dome) ------------------------------
        status, krise, ktime, t, p1, V1 = _outputs_and_end(
            r1c, r2c, vc, tc, r1n, r2n, vn, tn, H, t_old, dt, p1, p1n, V1, V1n, krise, ktime, hit_time,
            steps, outs, rise_break, t_max, max_steps)
        if want_hist:
            hrow, hstride = _thin_history(hist, hrow, hstride)
            if steps % hstride == 0 or status != RUNNING:
                # the energies are those of the step's end (not interpolated to breakdown)
                _history_row(hist, hrow, t_old + dt, dt, H, p1n, V1n, r1n, r2n, vn, M, wm, dc, gcos, wtau,
                             dplast, eel, pfrac, half_pi_rho, has_g)
                hist[hrow, H_DT] = dt
                hrow += 1
        r1c, r1n = r1n, r1c
        r2c, r2n = r2n, r2c
        Sc, Se = Se, Sc
        Kc, Ke = Ke, Kc
        Cc, Ce = Ce, Cc
        vc, vn = vn, vc
        tc, tn = tn, tc
        par_ = 1 - par_
        est = dt * lim_d / dmax if dmax > 0.0 else 1e300
        dt_free = min(est, 1.25 * dt_free)
    return _save_and_end(state, outs, held, par_, p1, V1, t, wtau, dplast, min_dt2, dt_free, status, steps, krise,
                         ktime, hrow, hstride, n_held_steps, H, r1c, r2c, vc, tc)


def inter_ray_pressure_share(rays, cr, rq, tau, at="radius"):
    """What (C6) leaves out of the pressure at each node point (n, NQ), for diagnosis only
    (scripts/consistent_fields.py; the kernel never uses it): the inter-ray force's share of
    the ray's radial momentum balance (docs/theory.md, "Pressure (C6)"),

        dp(r) = int_r1^r (1 / sin theta) d/dtheta [sin theta tau] dr' / r' - w(r) G,   w = (1/r1 - 1/r) / K,

    from the half nodes' tau (n, NQ; the last row unused) and the points' radii rq of a state
    (ConsState), with the kernel's fluxes F_{j+1/2} = (cos theta_j - cos theta_{j+1}) / dtheta_j
    T_j and the point's own half cell in the partial integral; G is the partial integral's
    total, so that dp(r2) = 0. at: "radius", the theta-derivative at the point's radius (tau of
    the half nodes interpolated there, linearly in log r, as the continuum's balance has it), or
    "label", at the point's label (its q-th point on the neighbouring half nodes; then G is the
    kernel's (C5), which also holds the change of the rays' length with theta). The two agree
    where the rays are equally long. rays: the RaySet of the run (dc)."""
    flux = inter_ray_fluxes(cr, rq, tau, at)
    r1_3 = rq[:, 0] ** 3 - cr.rinit3[:, 0] + cr.r1_0_3          # r^3 - r1^3 is kept (incompressible)
    r1 = np.cbrt(r1_3)
    r2 = np.cbrt(r1_3 + 3.0 * cr.W.sum(axis=1))                 # sum W = M / 3
    Gp = (np.cumsum(flux, axis=1) - 0.5 * flux) / rays.dc[:, None]
    G = flux.sum(axis=1) / rays.dc
    w = (1.0 / r1[:, None] - 1.0 / rq) / (1.0 / r1 - 1.0 / r2)[:, None]
    return Gp - w * G[:, None]


def inter_ray_fluxes(cr, rq, tau, at="radius"):
    """(F_{i+1/2} - F_{i-1/2}) of (C5) point by point (n, NQ), for inter_ray_pressure_share: its
    sum over a ray's points divided by dc_i is the ray's inter-ray force G_i (with at="label",
    the kernel's own)."""
    if at not in ("radius", "label"):
        raise ValueError(f"at = {at!r}: it must be 'radius' or 'label'")
    n, nq = rq.shape
    r1_3 = rq[:, 0] ** 3 - cr.rinit3[:, 0] + cr.r1_0_3
    dm = 0.5 * (r1_3[:-1] + r1_3[1:] - cr.r1_0_3[:-1] - cr.r1_0_3[1:])
    r3h = 0.5 * (cr.rinit3[:-1] + cr.rinit3[1:]) + dm[:, None]   # the half nodes' points, r^3
    h = cr.half_geom[:-1, 0]
    wr = cr.W / rq ** 3                                         # int dr / r over each node point's cell
    if at == "label":
        f = h[:, None] * cr.Wh[:-1] * tau[:-1] / r3h                 # (n - 1, nq): F_{j+1/2} by point
        g = np.zeros((n + 1, nq))
        g[1:n] = f
        flux = g[1:] - g[:-1]                                   # (F_{i+1/2} - F_{i-1/2}) by point
    else:
        lr = np.log(rq)
        lh = np.log(r3h) / 3.0
        flux = np.zeros((n, nq))
        for j in range(n - 1):                                  # tau of half node j at the radii of rays j and j + 1
            for i, sign in ((j, 1.0), (j + 1, -1.0)):
                flux[i] += sign * h[j] * np.interp(lr[i], lh[j], tau[j]) * wr[i]
    return flux
