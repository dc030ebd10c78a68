"""The stepping kernel of the radial model: one jitted function over plain arrays and floats.

Grid (section 6 of the paper): nodes theta_i = i * dtheta, i = 0..N, theta_N = theta0, carry
r1, r2 and v0; half nodes theta_{i+1/2} carry tau0. Node i stands for the cone between
theta_{i-1/2} and theta_{i+1/2} (theta_{-1/2} = 0, theta_{N+1/2} = theta0): its solid angle is
2 pi dc_i with dc_i = cos theta_{i-1/2} - cos theta_{i+1/2}. The tangential term of (3.6) is
written in flux form,

    3 / (2 rho M sin theta) d/dtheta[F],   F = (r2^2 - r1^2) tau0 sin theta
    ->  ftau_i (F_{i+1/2} - F_{i-1/2}),     ftau_i = 3 / (2 rho M_i dc_i),

so that the inter-ray forces cancel in the sum over rays (F_{-1/2} = 0: symmetry, (4)).
Node N is the edge of the moving region: v0 = 0 there (section 4).

Time: kick-drift-kick leapfrog. v^{n+1/2} = v^n + dt/2 a^n; r1, r2 move by (2.7) with the
midpoint flux; tau0 moves by (3.7) with the midpoint flux and geometry, then is clipped to
[-tau*0, tau*0] by (3.8) at the new geometry; p1 follows (3.9); a^{n+1} from (3.6);
v^{n+1} = v^{n+1/2} + dt/2 a^{n+1}. The step obeys the CFL limit of (3.10),
dt <= cfl * dtheta / max sqrt(mu / (rho r1 r2)), and moves the cavity wall by at most
`motion` * H a step.

Physics the scene switches off is skipped outright: no tangential stress at all when
c = k = 0 (tau*0 = 0, so tau0 = 0 and the CFL limit does not apply), no gravity term when
g = 0; histories are summed only when asked for.
"""
import math
from collections import namedtuple

import numpy as np
from numba import njit

from .equations import (accel_pressure, adiabat, centre_of_mass, flux, shear_rate_and_mean_pressure,
                        sum_squares, surface_speed, tau_limit)

# fast-math flags: reassociation lets the compiler vectorise the reductions; no flag
# assumes finite numbers, so the checks for NaN and infinity stay.
FAST = {"reassoc", "contract", "arcp", "nsz"}

# a ray's cavity wall is held at FLOOR x the initial cavity radius (see _hold_at_floor)
FLOOR = 0.5

# status codes returned by run_dome (words in radial.solver.OUTCOMES)
RUNNING, BREAKDOWN, STOPPED, TIMEOUT, STEP_LIMIT, FAILED = 0, 1, 2, 3, 4, 5

# history columns
(H_T, H_RISE, H_VAPEX, H_P1, H_V1, H_KE, H_KEFIELD, H_PEG, H_WTAU, H_PLASTIC, H_DT, H_DPLAST,
 H_EEL) = range(13)
N_HIST = 13


@njit(cache=True, error_model="numpy")
def _interp_state(s, r1a, r2a, va, ta, r1b, r2b, vb, tb, out):
    """out[0..3] = (1 - s) * a + s * b for r1, r2, v0, tau0."""
    n = r1a.shape[0]
    for i in range(n):
        out[0, i] = r1a[i] + s * (r1b[i] - r1a[i])
        out[1, i] = r2a[i] + s * (r2b[i] - r2a[i])
        out[2, i] = va[i] + s * (vb[i] - va[i])
    for j in range(n - 1):
        out[3, j] = ta[j] + s * (tb[j] - ta[j])
    out[3, n - 1] = 0.0


@njit(cache=True, error_model="numpy")
def _history_row(hist, row, t, dt, H, p1, V1, r1, r2, v, M, wm, dc, gcos, wtau, dplast, eel, pfrac,
                 half_pi_rho, has_g):
    """Append one row of scalar diagnostics (only when histories were asked for); eel, the
    elastic energy of the deviator, and pfrac, the fraction of the medium at yield, come from
    the variant's own stresses (_shear_state for the paper's)."""
    n = r1.shape[0]
    ke = 0.0
    kef = 0.0
    peg = 0.0
    for i in range(n - 1):
        S = sum_squares(r1[i], r2[i])
        ke += 0.5 * wm[i] * v[i] * v[i]
        Q = flux(S, v[i])
        # energy of the implied field v_r = Q / r^2: 2 pi dc rho Q^2 (r2 - r1) / (2 r1 r2)
        kef += half_pi_rho * dc[i] * Q * Q * (M[i] / S) / (r1[i] * r2[i])
        if has_g:
            peg += wm[i] * gcos[i] * centre_of_mass(r1[i], r2[i])
    S0 = sum_squares(r1[0], r2[0])
    hist[row, H_T] = t
    hist[row, H_RISE] = r2[0] - H
    hist[row, H_VAPEX] = surface_speed(r2[0], S0, v[0])
    hist[row, H_P1] = p1
    hist[row, H_V1] = V1
    hist[row, H_KE] = ke
    hist[row, H_KEFIELD] = kef
    hist[row, H_PEG] = peg
    hist[row, H_WTAU] = wtau
    hist[row, H_PLASTIC] = pfrac
    hist[row, H_DT] = dt
    hist[row, H_DPLAST] = dplast
    hist[row, H_EEL] = eel


@njit(cache=True, error_model="numpy")
def _shear_state(tau, taulim, vol_half, mu):
    """The paper variant's elastic energy of the shear stress, sum V_j tau0^2 / (2 mu), and the
    fraction of the half nodes at the Coulomb limit (3.8)."""
    n = tau.shape[0]
    eel = 0.0
    for j in range(n - 1):
        eel += vol_half[j] * tau[j] * tau[j]
    eel /= 2.0 * mu
    nplast = 0
    for j in range(n - 1):
        if taulim[j] > 0.0 and abs(tau[j]) >= taulim[j] * (1.0 - 1e-12):
            nplast += 1
        elif taulim[j] == 0.0:
            nplast += 1
    return eel, nplast / (n - 1)


@njit(cache=True, fastmath=FAST, error_model="numpy")
def _kick_drift(N, dt, vc, acc, r1c, r2c, M, dc, winv, vh, r1h, r2h, Qh, r1n, r2n):
    """First kick v^{n+1/2} = v^n + dt/2 a^n, then the drift of r1 and r2 by (2.7) with the
    flux at the midpoint geometry. Returns sum r1^3 dc (the loop has no max or min in it, so
    that the compiler vectorises it; see _extremes)."""
    V = 0.0
    for i in range(N):
        vhi = vc[i] + 0.5 * dt * acc[i]
        vh[i] = vhi
        a1 = r1c[i]
        a2 = r2c[i]
        a11 = a1 * a1
        a22 = a2 * a2
        # (2.7) over dt/2 for the midpoint geometry; 1/(r1^2 r2^2) from the last step's
        # midpoint is accurate enough for a predictor (its error is O(dt^3) a step)
        hq = 0.5 * dt * flux(sum_squares(a1, a2), vhi) * winv[i]
        b1 = a1 + hq * a22
        b2 = a2 + hq * a11
        b11 = b1 * b1
        b22 = b2 * b2
        Qm = flux(sum_squares(b1, b2), vhi)
        r1h[i] = b1
        r2h[i] = b2
        Qh[i] = Qm
        inv = 1.0 / (b11 * b22)
        winv[i] = inv
        dq = dt * Qm * inv                                                 # (2.7), midpoint
        d1 = dq * b22
        e1 = a1 + d1
        e2 = a2 + dq * b11
        # keep r2^3 - r1^3 = M exactly (2.6): one Newton step from the kinematic value
        e2 -= (e2 * e2 * e2 - e1 * e1 * e1 - M[i]) * (b11 * inv) / 3.0
        r1n[i] = e1
        r2n[i] = e2
        V += e1 * e1 * e1 * dc[i]
    return V


@njit(cache=True, fastmath=FAST, error_model="numpy")
def _extremes(N, r1c, r1n, r2n, dth2, want_cfl):
    """Largest move of the cavity wall, smallest cavity radius and, for the CFL limit (3.10),
    min_j dtheta_j^2 r1 r2 at the half nodes. Kept apart from the other loops, which a max
    or min would keep from being vectorised; four running extremes shorten the chains."""
    d0 = d1 = d2 = d3 = 0.0
    e0 = e1 = e2 = e3 = 1e300
    m0 = m1 = m2 = m3 = 1e300
    n4 = N - N % 4
    for i in range(0, n4, 4):
        a0 = abs(r1n[i] - r1c[i])
        a1 = abs(r1n[i + 1] - r1c[i + 1])
        a2 = abs(r1n[i + 2] - r1c[i + 2])
        a3 = abs(r1n[i + 3] - r1c[i + 3])
        d0 = a0 if a0 > d0 else d0
        d1 = a1 if a1 > d1 else d1
        d2 = a2 if a2 > d2 else d2
        d3 = a3 if a3 > d3 else d3
        e0 = r1n[i] if r1n[i] < e0 else e0
        e1 = r1n[i + 1] if r1n[i + 1] < e1 else e1
        e2 = r1n[i + 2] if r1n[i + 2] < e2 else e2
        e3 = r1n[i + 3] if r1n[i + 3] < e3 else e3
    for i in range(n4, N):
        a0 = abs(r1n[i] - r1c[i])
        d0 = a0 if a0 > d0 else d0
        e0 = r1n[i] if r1n[i] < e0 else e0
    if want_cfl:
        for j in range(0, n4, 4):
            q0 = (r1n[j] + r1n[j + 1]) * (r2n[j] + r2n[j + 1]) * dth2[j]
            q1 = (r1n[j + 1] + r1n[j + 2]) * (r2n[j + 1] + r2n[j + 2]) * dth2[j + 1]
            q2 = (r1n[j + 2] + r1n[j + 3]) * (r2n[j + 2] + r2n[j + 3]) * dth2[j + 2]
            q3 = (r1n[j + 3] + r1n[j + 4]) * (r2n[j + 3] + r2n[j + 4]) * dth2[j + 3]
            m0 = q0 if q0 < m0 else m0
            m1 = q1 if q1 < m1 else m1
            m2 = q2 if q2 < m2 else m2
            m3 = q3 if q3 < m3 else m3
        for j in range(n4, N):
            q0 = (r1n[j] + r1n[j + 1]) * (r2n[j] + r2n[j + 1]) * dth2[j]
            m0 = q0 if q0 < m0 else m0
    dmax = max(max(d0, d1), max(d2, d3))
    e1min = min(min(e0, e1), min(e2, e3))
    mdt2 = 0.25 * min(min(m0, m1), min(m2, m3))
    return dmax, e1min, mdt2


@njit(cache=True, fastmath=FAST, error_model="numpy")
def _shear(N, dt, mu, rho, c, k, p1n, p2, visc, r1h, r2h, r1n, r2n, Qh, tc, tn, taulim, F, inv_dth,
           vfac, sin_half, vol_half, want_diss, hyper, dtheta_half):
    """tau0 at the half nodes by (3.7), clipped by (3.8); the fluxes F = (r2^2 - r1^2) sin tau.

    With want_diss, returns the work of the Coulomb limit in this step: the return from the
    elastic trial stress removes the plastic strain (trial - tau0) / mu under the stress tau0,
    sum_j V_j tau0 (trial - tau0) / mu >= 0 (V_j the volume between the rays)."""
    diss = 0.0
    for j in range(N):
        r1m = 0.5 * (r1h[j] + r1h[j + 1])
        r2m = 0.5 * (r2h[j] + r2h[j + 1])
        q1 = 0.5 * (r1n[j] + r1n[j + 1])
        q2 = 0.5 * (r2n[j] + r2n[j + 1])
        # (3.7) at the midpoint geometry, p0 of (3.5) at the new one
        A, p0 = shear_rate_and_mean_pressure(mu, r1m, r2m, p1n, p2, q1, q2)
        dQ = Qh[j + 1] - Qh[j]
        trial = tc[j] + dt * A * dQ * inv_dth[j]
        lim = tau_limit(c, k, p0)                                                 # (3.8)
        taulim[j] = lim
        tj = min(max(trial, -lim), lim)
        tn[j] = tj
        if want_diss:
            diss += vol_half[j] * tj * (trial - tj)
        if visc > 0.0:
            # numerical viscosity: tau_v = visc * (dtheta / c0) * A dQ/dtheta, with c0 the
            # speed (3.10) of the initial state (a travel time across the cell); the stress
            # that acts, tau0 + tau_v, obeys the Coulomb limit (3.8) too, so the viscosity
            # damps elastic ringing and leaves plastic flow alone
            tj = min(max(tj + visc * vfac[j] * A * dQ, -lim), lim)
        if hyper > 0.0 and 0 < j < N - 1 and abs(trial) > lim:
            # grid-scale viscosity where the medium yields (docs/theory.md): a linear viscous
            # stress rho U w, U the rays' speed |Q| / S and w the velocity jump of the part of
            # the shear rate that differs from its neighbours' mean (zero for smooth flow to
            # O(dtheta^2)); not held to the Coulomb limit, so it damps grid-scale noise in
            # plastic flow, where nothing else does, and it does not scale with mu
            sa = (Qh[j] - Qh[j - 1]) * inv_dth[j - 1]
            sj = dQ * inv_dth[j]
            sb = (Qh[j + 2] - Qh[j + 1]) * inv_dth[j + 1]
            Sm = q1 * q1 + q1 * q2 + q2 * q2
            U = 0.5 * (abs(Qh[j]) + abs(Qh[j + 1])) / Sm
            tj += hyper * rho * U * (sj - 0.5 * (sa + sb)) * dtheta_half[j] / Sm * 3.0
        F[j + 1] = (q2 * q2 - q1 * q1) * sin_half[j] * tj
    tn[N] = 0.0
    return diss / mu


@njit(cache=True, error_model="numpy")
def _hold_at_floor(N, floor, r1n, r2n, M, dc, vh, Qh, held):
    """Rays whose cavity wall would pass below ``floor`` are held there: r1 = floor, r2 from
    (2.6), no inward velocity. Returns the change of sum r1^3 dc and the number of rays held.
    (Long, nearly horizontal rays with a slow inward v0 move their inner end fast by (2.7):
    without this the cavity would close along them; see docs/limits.md.)"""
    dV = 0.0
    nh = 0
    for i in range(N):
        held[i] = False
        if r1n[i] < floor:
            dV += (floor ** 3 - r1n[i] ** 3) * dc[i]
            r1n[i] = floor
            r2n[i] = np.cbrt(floor ** 3 + M[i])
            if vh[i] < 0.0:
                vh[i] = 0.0
            Qh[i] = 0.0
            held[i] = True
            nh += 1
    return dV, nh


@njit(cache=True, fastmath=FAST, error_model="numpy")
def _kick(N, dt, p1n, p2, r1n, r2n, inv_rho_M, F, ftau, gcos, vh, acc, vn, atau, has_tau, has_g):
    """a^{n+1} by (3.6) and the second kick v^{n+1} = v^{n+1/2} + dt/2 a^{n+1}."""
    for i in range(N):
        ai = accel_pressure(p1n, p2, sum_squares(r1n[i], r2n[i]), inv_rho_M[i])
        if has_tau:
            at = ftau[i] * (F[i + 1] - F[i])
            atau[i] = at
            ai += at
        if has_g:
            ai -= gcos[i]
        acc[i] = ai
        vn[i] = vh[i] + 0.5 * dt * ai


@njit(cache=True, error_model="numpy")
def _outputs_and_end(r1c, r2c, vc, tc, r1n, r2n, vn, tn, H, t_old, dt, p1_old, p1n, V1_old, V1n, krise, ktime,
                     hit_time, steps, outs, rise_break, t_max, max_steps):
    """After a step (of either radial variant): the states at the apex rises and output times
    passed in it (interpolated), then the end of the dome stage: breakdown at the breakdown rise,
    a stop when the apex velocity changes sign (both interpolated within the step), t_max or
    max_steps. Returns (status, krise, ktime, t, p1, V1)."""
    rise_levels, rise_out, rise_time, time_out, final = (outs.rise_levels, outs.rise_out, outs.rise_time,
                                                         outs.time_out, outs.final)
    nrise = rise_levels.shape[0]
    t = t_old + dt
    p1 = p1n
    V1 = V1n
    status = RUNNING
    rise_c = r2c[0] - H
    rise_n = r2n[0] - H
    while krise < nrise and rise_n >= rise_levels[krise] and rise_n > rise_c:
        s = (rise_levels[krise] - rise_c) / (rise_n - rise_c)
        s = min(max(s, 0.0), 1.0)
        _interp_state(s, r1c, r2c, vc, tc, r1n, r2n, vn, tn, rise_out[krise])
        rise_time[krise] = t_old + s * dt
        krise += 1
    if hit_time:
        _interp_state(1.0, r1c, r2c, vc, tc, r1n, r2n, vn, tn, time_out[ktime])
        ktime += 1
    v_apex_c = surface_speed(r2c[0], sum_squares(r1c[0], r2c[0]), vc[0])
    v_apex_n = surface_speed(r2n[0], sum_squares(r1n[0], r2n[0]), vn[0])
    if rise_n >= rise_break:
        s = (rise_break - rise_c) / (rise_n - rise_c) if rise_n > rise_c else 1.0
        s = min(max(s, 0.0), 1.0)
        _interp_state(s, r1c, r2c, vc, tc, r1n, r2n, vn, tn, final)
        t = t_old + s * dt
        p1 = p1_old + s * (p1n - p1_old)
        V1 = V1_old + s * (V1n - V1_old)
        status = BREAKDOWN
    elif v_apex_n <= 0.0:
        s = v_apex_c / (v_apex_c - v_apex_n) if v_apex_c > v_apex_n else 1.0
        s = min(max(s, 0.0), 1.0)
        _interp_state(s, r1c, r2c, vc, tc, r1n, r2n, vn, tn, final)
        t = t_old + s * dt
        p1 = p1_old + s * (p1n - p1_old)
        V1 = V1_old + s * (V1n - V1_old)
        status = STOPPED
    elif t >= t_max:
        status = TIMEOUT
    elif steps >= max_steps:
        status = STEP_LIMIT
    return status, krise, ktime, t, p1, V1


@njit(cache=True, error_model="numpy")
def _thin_history(hist, hrow, hstride):
    """A full history buffer keeps every other row and records half as often from then on."""
    hcap = hist.shape[0]
    if hrow >= hcap:
        for q in range(hcap // 2):
            for col in range(N_HIST):
                hist[q, col] = hist[2 * q, col]
        hrow = hcap // 2
        hstride *= 2
    return hrow, hstride


@njit(cache=True, error_model="numpy")
def _save_and_end(state, outs, held, par, p1, V1, t, wtau, dplast, min_dt2, dt_free, status, steps, krise, ktime,
                  hrow, hstride, n_held_steps, H, r1c, r2c, vc, tc):
    """Keep the persistent scalars between calls (State.fs, State.ist); at the end of the dome
    stage, the last good state into final (a failed step was not taken into the current
    buffers) and the scalars of End into scal. Returns the status."""
    fs, ist, final, scal = state.fs, state.ist, outs.final, outs.scal
    held_f = state.work[W_HELD]
    ist[I_PARITY] = par
    fs[F_P1] = p1
    fs[F_V1] = V1
    fs[F_T] = t
    fs[F_WTAU] = wtau
    fs[F_DPLAST] = dplast
    fs[F_MINDT2] = min_dt2
    fs[F_DTFREE] = dt_free
    ist[I_STATUS] = status
    ist[I_STEPS] = steps
    ist[I_KRISE] = krise
    ist[I_KTIME] = ktime
    ist[I_HROW] = hrow
    ist[I_HSTRIDE] = hstride
    ist[I_NHELD] = n_held_steps
    for i in range(held.shape[0]):
        held_f[i] = 1.0 if held[i] else 0.0
    if status == RUNNING:
        return status
    if status == TIMEOUT or status == STEP_LIMIT or status == FAILED:
        _interp_state(0.0, r1c, r2c, vc, tc, r1c, r2c, vc, tc, final)
    S0 = sum_squares(final[0, 0], final[1, 0])
    scal[0] = t
    scal[1] = p1
    scal[2] = V1
    scal[3] = final[1, 0] - H
    scal[4] = surface_speed(final[1, 0], S0, final[2, 0])
    scal[5] = steps
    scal[6] = hrow
    scal[7] = krise
    scal[8] = n_held_steps
    return status


# the persistent scalars of run_dome between calls (fs: floats, ist: integers)
F_P1, F_V1, F_T, F_WTAU, F_DPLAST, F_MINDT2, F_DTFREE, F_FLOOR = range(8)
N_FS = 8
I_STARTED, I_STATUS, I_STEPS, I_KRISE, I_KTIME, I_HROW, I_HSTRIDE, I_NHELD, I_PARITY = range(9)
N_IST = 9


@njit(cache=True, error_model="numpy")
def _store_start(fs, ist, p1, V1, min_dt2, dt_first, ktime, hrow):
    """The persistent scalars at t = 0 (State.fs, State.ist)."""
    fs[F_P1] = p1
    fs[F_V1] = V1
    fs[F_T] = 0.0
    fs[F_WTAU] = 0.0
    fs[F_DPLAST] = 0.0
    fs[F_MINDT2] = min_dt2
    fs[F_DTFREE] = dt_first     # the step the motion limit allows
    ist[I_STARTED] = 1
    ist[I_STATUS] = RUNNING
    ist[I_STEPS] = 0
    ist[I_KRISE] = 0
    ist[I_KTIME] = ktime
    ist[I_HROW] = hrow
    ist[I_HSTRIDE] = 1
    ist[I_NHELD] = 0
    ist[I_PARITY] = 0


@njit(cache=True, error_model="numpy")
def _load(fs, ist):
    """The persistent scalars of the last call: (p1, V1, t, wtau, dplast, min_dt2, dt_free, r1_floor),
    (status, steps, krise, ktime, hrow, hstride, held steps, parity)."""
    return ((fs[F_P1], fs[F_V1], fs[F_T], fs[F_WTAU], fs[F_DPLAST], fs[F_MINDT2], fs[F_DTFREE], fs[F_FLOOR]),
            (ist[I_STATUS], ist[I_STEPS], ist[I_KRISE], ist[I_KTIME], ist[I_HROW], ist[I_HSTRIDE], ist[I_NHELD],
             ist[I_PARITY]))
# the per-node work arrays of run_dome (rows of `work`, (N_WORK, N+2))
(W_VH, W_QH, W_R1H, W_R2H, W_ACC, W_F, W_TAULIM, W_ATAU_OLD, W_ATAU_NEW, W_WINV, W_VFAC,
 W_HELD) = range(12)
N_WORK = 12


# what run_dome takes, by name (numba passes namedtuples of arrays and of scalars as they are)
Rays = namedtuple("Rays", "M inv_rho_M ftau gcos dc wm sin_half dtheta_half vol_half")
Rays.__doc__ = """Per-node arrays of the ray set (radial.rays.RaySet.kernel_arrays): the volume
factor M of (2.6), 1/(rho M), the flux-form factor ftau of (3.6), g cos theta, the cone
measures dc, the cone masses wm, sin theta at the half nodes, the node spacings and the volumes
between neighbouring rays."""
Params = namedtuple("Params", "p1_0 V1_0 V_fixed gamma p2 rho mu c k H rise_break t_max max_steps cfl motion "
                              "dt_first visc hyper has_tau has_g want_hist")
Params.__doc__ = """The scalars of a dome stage: the gas at the start (p1_0, V1_0, the fixed part
of the cavity V_fixed, gamma), the ambient pressure, the medium (rho, mu, c, k), the depth H, the
breakdown rise, the guards (t_max, max_steps), the scheme (cfl, motion, the first step,
visc, hyper) and the switches (has_tau, has_g, want_hist)."""
Outputs = namedtuple("Outputs", "rise_levels rise_out rise_time time_levels time_out hist final scal")
Outputs.__doc__ = """Where run_dome writes: the state at the apex rises rise_levels (sorted) into
rise_out (k, 4, N+1) with their times, at the times time_levels (sorted) into time_out, the
history rows into hist (cap, N_HIST), the state at the end of the dome stage into final (4, N+1)
and the scalars of the end into scal (N_END,), named by End."""
State = namedtuple("State", "r1s r2s vs taus work fs ist")
State.__doc__ = """The kernel's state between calls: the ping-pong buffers r1s, r2s, vs, taus
(2, N+1) (row 0 holds the initial state on the first call; taus has tau0 at the half nodes in
columns 0..N-1), work (N_WORK, N+2), fs (N_FS,) and ist (N_IST,), zeros on the first call."""
End = namedtuple("End", "t p1 V1 apex_rise apex_velocity steps history_rows rise_profiles held_steps")
End.__doc__ = "The scalars of the end of the dome stage, as scal holds them."
N_END = len(End._fields)


@njit(cache=True, fastmath=FAST, error_model="numpy")
def run_dome(rays, par, outs, state, budget):
    """Advance the dome stage from t = 0 towards breakdown, stop, t_max or max_steps, taking
    at most `budget` steps in this call; returns the status code, RUNNING when the budget ran
    out first (call again with the same arguments to go on: the state lives in them, so a
    solve in several calls is the same to the bit as one in a single call, and the caller
    sees Ctrl-C between calls). rays: Rays; par: Params; outs: Outputs; state: State.
    """
    M, inv_rho_M, ftau, gcos, dc, wm = rays.M, rays.inv_rho_M, rays.ftau, rays.gcos, rays.dc, rays.wm
    sin_half, dtheta_half, vol_half = rays.sin_half, rays.dtheta_half, rays.vol_half
    p1_0, V1_0, V_fixed, gamma, p2 = par.p1_0, par.V1_0, par.V_fixed, par.gamma, par.p2
    rho, mu, c, k, H = par.rho, par.mu, par.c, par.k, par.H
    rise_break, t_max, max_steps, cfl, motion = par.rise_break, par.t_max, par.max_steps, par.cfl, par.motion
    dt_first, visc, hyper, has_tau, has_g, want_hist = (par.dt_first, par.visc, par.hyper, par.has_tau, par.has_g,
                                                        par.want_hist)
    time_levels, time_out, hist, final = outs.time_levels, outs.time_out, outs.hist, outs.final
    r1s, r2s, vs, taus, work, fs, ist = state.r1s, state.r2s, state.vs, state.taus, state.work, state.fs, state.ist
    n = r1s.shape[1]
    N = n - 1
    inv_dth = 1.0 / dtheta_half            # 1 / (theta_{j+1} - theta_j)
    dth2 = dtheta_half * dtheta_half
    vh = work[W_VH, :n]        # v^{n+1/2}
    Qh = work[W_QH, :n]        # flux at the half time step, nodes
    r1h = work[W_R1H, :n]      # geometry at the half time step
    r2h = work[W_R2H, :n]
    acc = work[W_ACC, :n]
    F = work[W_F, :n + 1]      # F[j + 1] = F_{j+1/2}, j = 0..N-1; F[0] = 0 (symmetry)
    taulim = work[W_TAULIM, :n]
    atau_old = work[W_ATAU_OLD, :n]
    atau_new = work[W_ATAU_NEW, :n]
    winv = work[W_WINV, :n]
    vfac = work[W_VFAC, :n]
    held_f = work[W_HELD, :n]
    held = np.zeros(n, np.bool_)
    for i in range(n):
        held[i] = held_f[i] != 0.0
    two_pi_3 = 2.0 * math.pi / 3.0
    half_pi_rho = math.pi * rho
    ntime = time_levels.shape[0]
    lim_d = motion * H
    if ist[I_STARTED] == 0:
        # --- the state at t = 0 ---------------------------------------------------------------
        for i in range(n):
            winv[i] = 1.0 / (r1s[0, i] * r1s[0, i] * r2s[0, i] * r2s[0, i])
        if visc > 0.0 or hyper > 0.0:
            for j in range(N):
                vfac[j] = math.sqrt(rho * 0.25 * (r1s[0, j] + r1s[0, j + 1]) * (r2s[0, j] + r2s[0, j + 1]) / mu)
        # ping-pong state: rows (c: current, n: next) of the buffers, swapped after each step
        for i in range(n):
            r1s[1, i] = r1s[0, i]
            r2s[1, i] = r2s[0, i]
            vs[1, i] = vs[0, i]
            taus[1, i] = 0.0   # stays zero when the scene has no tangential stress
        p1 = p1_0
        fs[F_FLOOR] = FLOOR * r1s[0, 0]
        ktime = 0
        while ktime < ntime and time_levels[ktime] <= 0.0:
            _interp_state(0.0, r1s[0], r2s[0], vs[0], taus[0], r1s[0], r2s[0], vs[0], taus[0],
                          time_out[ktime])
            ktime += 1
        min_dt2 = 1e300
        # --- tau limit, F and the acceleration at t = 0 -----------------------------------
        if has_tau:
            for j in range(N):
                r1m = 0.5 * (r1s[0, j] + r1s[0, j + 1])
                r2m = 0.5 * (r2s[0, j] + r2s[0, j + 1])
                lim = tau_limit(c, k, shear_rate_and_mean_pressure(mu, r1m, r2m, p1, p2, r1m, r2m)[1])  # (3.8)
                taulim[j] = lim
                tj = min(max(taus[0, j], -lim), lim)
                taus[0, j] = tj
                F[j + 1] = (r2m * r2m - r1m * r1m) * sin_half[j] * tj
                min_dt2 = min(min_dt2, r1m * r2m * dth2[j])
        # a^0 by (3.6): the second kick's loop with dt = 0
        _kick(N, 0.0, p1, p2, r1s[0], r2s[0], inv_rho_M, F, ftau, gcos, vh, acc, atau_new, atau_old,
              has_tau, has_g)
        acc[N] = 0.0
        hrow = 0
        if want_hist:
            eel, pfrac = _shear_state(taus[0], taulim, vol_half, mu)
            _history_row(hist, 0, 0.0, 0.0, H, p1, V1_0, r1s[0], r2s[0], vs[0], M, wm, dc, gcos, 0.0, 0.0,
                         eel, pfrac, half_pi_rho, has_g)
            hrow = 1
        _store_start(fs, ist, p1, V1_0, min_dt2, dt_first, ktime, hrow)
    # --- the persistent state -------------------------------------------------------------
    par = ist[I_PARITY]
    r1c = r1s[par]
    r2c = r2s[par]
    vc = vs[par]
    tc = taus[par]
    r1n = r1s[1 - par]
    r2n = r2s[1 - par]
    vn = vs[1 - par]
    tn = taus[1 - par]
    (p1, V1, t, wtau, dplast, min_dt2, dt_free, r1_floor), (status, steps, krise, ktime, hrow, hstride, n_held_steps,
                                                           _) = _load(fs, ist)
    stop_at = steps + budget
    while status == RUNNING and steps < stop_at:
        # --- the time step ----------------------------------------------------------
        dt = dt_free
        if has_tau:
            # (3.10): dt <= cfl * min_j dtheta_j / sqrt(mu / (rho r1 r2))
            dt_cfl = cfl * math.sqrt(rho * min_dt2 / mu)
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
        # --- kick and drift: (2.7) with the midpoint flux --------------------------------
        V = _kick_drift(N, dt, vc, acc, r1c, r2c, M, dc, winv, vh, r1h, r2h, Qh, r1n, r2n)
        vh[N] = 0.0
        Qh[N] = 0.0
        r1n[N] = r1c[N]
        r2n[N] = r2c[N]
        r1h[N] = r1c[N]
        r2h[N] = r2c[N]
        dmax, e1min, mdt2 = _extremes(N, r1c, r1n, r2n, dth2, has_tau)
        nheld = 0
        if e1min < r1_floor:
            dV, nheld = _hold_at_floor(N, r1_floor, r1n, r2n, M, dc, vh, Qh, held)
            V += dV
            n_held_steps += 1
            e1min = r1_floor
        bad = not e1min > 0.0
        V += r1n[N] ** 3 * dc[N]
        V1n = V_fixed + two_pi_3 * V
        p1n = adiabat(p1_0, V1_0, V1n, gamma)                                          # (3.9)
        if bad or not (V1n > 0.0) or not math.isfinite(p1n):
            status = FAILED
            break
        # --- tangential stress: (3.7), then the Coulomb limit (3.8) ------------------------
        if has_tau:
            dplast += _shear(N, dt, mu, rho, c, k, p1n, p2, visc, r1h, r2h, r1n, r2n, Qh, tc, tn, taulim, F,
                             inv_dth, vfac, sin_half, vol_half, want_hist, hyper, dtheta_half)
            min_dt2 = mdt2
            tn[N] = 0.0
        # --- new acceleration (3.6) and the second kick -----------------------------------
        _kick(N, dt, p1n, p2, r1n, r2n, inv_rho_M, F, ftau, gcos, vh, acc, vn, atau_new, has_tau, has_g)
        vn[N] = 0.0
        if nheld > 0:
            for i in range(N):
                if held[i] and vn[i] < 0.0:
                    vn[i] = 0.0
        if want_hist and has_tau:
            # work done against the tangential forces over the step (exact for the kicks)
            w = 0.0
            for i in range(N):
                w += wm[i] * (vc[i] + vn[i]) * (atau_old[i] + atau_new[i])
            wtau -= 0.25 * dt * w
            for i in range(N):
                atau_old[i] = atau_new[i]
        t_old = t
        steps += 1
        # --- outputs, breakdown, stop ------------------------------------------------------
        status, krise, ktime, t, p1, V1 = _outputs_and_end(
            r1c, r2c, vc, tc, r1n, r2n, vn, tn, H, t_old, dt, p1, p1n, V1, V1n, krise, ktime, hit_time,
            steps, outs, rise_break, t_max, max_steps)
        if want_hist:
            hrow, hstride = _thin_history(hist, hrow, hstride)
            if steps % hstride == 0 or status != RUNNING:
                if status == BREAKDOWN or status == STOPPED:
                    eel, pfrac = _shear_state(final[3], taulim, vol_half, mu)
                    _history_row(hist, hrow, t, dt, H, p1, V1, final[0], final[1], final[2], M, wm, dc, gcos,
                                 wtau, dplast, eel, pfrac, half_pi_rho, has_g)
                else:
                    eel, pfrac = _shear_state(tn, taulim, vol_half, mu)
                    _history_row(hist, hrow, t, dt, H, p1, V1, r1n, r2n, vn, M, wm, dc, gcos, wtau, dplast,
                                 eel, pfrac, half_pi_rho, has_g)
                hrow += 1
        r1c, r1n = r1n, r1c
        r2c, r2n = r2n, r2c
        vc, vn = vn, vc
        tc, tn = tn, tc
        par = 1 - par
        # --- the next step: the cavity wall moves at most `motion` * H -------------------
        est = dt * lim_d / dmax if dmax > 0.0 else 1e300
        dt_free = min(est, 1.25 * dt_free)
    return _save_and_end(state, outs, held, par, p1, V1, t, wtau, dplast, min_dt2, dt_free, status, steps, krise,
                         ktime, hrow, hstride, n_held_steps, H, r1c, r2c, vc, tc)
