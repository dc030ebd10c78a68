"""The equations of Guzhov & Korotkov (1975), written once, each citing its number.

Symbols as in ../shared/paper/READING.md: theta from the upward vertical, r1 cavity radius,
r2 ground-surface radius along the ray, r0 the ray's centre of mass, v0 = dr0/dt, tau0 the
mean tangential stress, p1 cavity pressure, p2 ambient pressure, rho density, mu shear
modulus, c cohesion, k friction, g gravity.

Every function is a numba ``@njit`` function of floats (or numpy arrays, elementwise), so the
stepping kernel inlines them and Python code calls the same lines. Cancellation-free forms
are used where the paper's form subtracts nearly equal numbers:

    M  = r2^3 - r1^3 = 3 m / (rho sin theta)     conserved along each ray (2.6)
    S  = r1^2 + r1 r2 + r2^2
    r2 - r1 = M / S                               (never formed as a difference)
"""
import math

import numpy as np
from numba import njit

__all__ = [
    "volume_factor", "sum_squares", "thickness", "centre_of_mass", "cavity_wall_speed",
    "surface_speed", "flux", "accel_pressure", "shear_rate_and_mean_pressure",
    "tau_limit", "adiabat", "characteristic_speed", "initial_cavity_pressure",
    "initial_velocity", "initial_volume_factor", "field_velocity", "ray_pressure", "field_inertia",
    "convective_factor", "ray_force", "normal_rate", "shear_rate", "inviscid_acceleration", "point_pressure",
    "yield_scale", "normal_return", "consistent_wave_speed2",
]


@njit(cache=True, error_model="numpy")
def initial_volume_factor(H, theta, R):
    """Section 4: m0 = rho sin(theta) ((H / cos theta)^3 - R^3) / 3, so M0 = (H / cos theta)^3 - R^3."""
    return (H / np.cos(theta)) ** 3 - R ** 3


@njit(cache=True, error_model="numpy")
def volume_factor(r1, r2):
    """(2.6): M = r2^3 - r1^3 = 3 m / (rho sin theta), constant in time for each ray."""
    return (r2 - r1) * (r1 * r1 + r1 * r2 + r2 * r2)


@njit(cache=True, error_model="numpy")
def sum_squares(r1, r2):
    """S = r1^2 + r1 r2 + r2^2, the factor of (2.7)."""
    return r1 * r1 + r1 * r2 + r2 * r2


@njit(cache=True, error_model="numpy")
def thickness(M, S):
    """r2 - r1 = M / S, cancellation-free for thin domes (from (2.6))."""
    return M / S


@njit(cache=True, error_model="numpy")
def centre_of_mass(r1, r2):
    """(2.6): r0 = 3 (r2^4 - r1^4) / (4 (r2^3 - r1^3)) = 3 (r1 + r2)(r1^2 + r2^2) / (4 S)."""
    return 3.0 * (r1 + r2) * (r1 * r1 + r2 * r2) / (4.0 * sum_squares(r1, r2))


@njit(cache=True, error_model="numpy")
def flux(S, v0):
    """(2.7): Q = r^2 v_r = (r1^2 + r1 r2 + r2^2) v0 / 3, the same at every radius of the ray."""
    return S * v0 / 3.0


@njit(cache=True, error_model="numpy")
def cavity_wall_speed(r1, S, v0):
    """(2.7): v1 = dr1/dt = Q / r1^2."""
    return S * v0 / (3.0 * r1 * r1)


@njit(cache=True, error_model="numpy")
def surface_speed(r2, S, v0):
    """(2.7): v2 = dr2/dt = Q / r2^2."""
    return S * v0 / (3.0 * r2 * r2)


@njit(cache=True, error_model="numpy")
def field_velocity(Q, r):
    """(2.7): the radial velocity of the medium at radius r of a ray, v_r = Q / r^2."""
    return Q / (r * r)


@njit(cache=True, error_model="numpy")
def ray_pressure(p1, p2, s):
    """(3.5): the pressure along a ray, linear from p1 at the cavity (s = 0) to p2 at the ground
    (s = 1), s = (r - r1) / (r2 - r1); the p0 of (3.8) is its mean over the ray."""
    return p1 + (p2 - p1) * s


@njit(cache=True, error_model="numpy")
def accel_pressure(p1, p2, S, inv_rho_M):
    """(3.6), pressure term: (p1 - p2) / (rho (r2 - r1)) = (p1 - p2) S / (rho M)."""
    return (p1 - p2) * S * inv_rho_M


@njit(cache=True, error_model="numpy")
def shear_rate_and_mean_pressure(mu, r1m, r2m, p1, p2, q1, q2):
    """(3.7) and (3.5)/(2.8), sharing one division.

    Returns (A, p0): A = 2 mu / (r1 r2 (r1 + r2)) at the geometry (r1m, r2m), so that
    (3.7) reads dtau0/dt = 2 mu / (3 r1 r2 (r1 + r2)) d/dtheta[S v0] = A dQ/dtheta; and
    p0 = (p1 (2 r1 + r2) + p2 (r1 + 2 r2)) / (3 (r1 + r2)) at the geometry (q1, q2)."""
    dm = r1m * r2m * (r1m + r2m)
    dq = 3.0 * (q1 + q2)
    inv = 1.0 / (dm * dq)
    return 2.0 * mu * dq * inv, (p1 * (2.0 * q1 + q2) + p2 * (q1 + 2.0 * q2)) * (dm * inv)


@njit(cache=True, error_model="numpy")
def tau_limit(c, k, p0):
    """(3.8): tau*0 = c + k p0 where p0 > -c/k, else 0 (c + k p0 <= 0 there)."""
    t = c + k * p0
    return t if t > 0.0 else 0.0


@njit(cache=True, error_model="numpy")
def adiabat(p1_initial, V_initial, V, gamma):
    """(3.9): dp1/p1 = -gamma dV1/V1, so p1 = p1(0) (V1(0) / V1)^gamma."""
    return p1_initial * (V_initial / V) ** gamma


@njit(cache=True, error_model="numpy")
def characteristic_speed(mu, rho, r1, r2):
    """(3.10): d theta/dt = +- sqrt(mu / (rho r1 r2)), the CFL speed of the explicit scheme."""
    return math.sqrt(mu / (rho * r1 * r2))


@njit(cache=True, error_model="numpy")
def initial_cavity_pressure(gamma, beta, E, r1):
    """Section 4 (READING.md): p1 = 3 (gamma - 1) beta E / (4 pi r1^3)."""
    return 3.0 * (gamma - 1.0) * beta * E / (4.0 * math.pi * r1 ** 3)


@njit(cache=True, error_model="numpy")
def initial_velocity(r1, r2, M, alpha, E, rho):
    """(4.1): v0 = 3 / (r2^3 - r1^3) sqrt(r1 r2 (r2 - r1) alpha E / (2 pi rho)), with r2 - r1 = M / S."""
    S = sum_squares(r1, r2)
    return 3.0 / M * np.sqrt(r1 * r2 * (M / S) * alpha * E / (2.0 * math.pi * rho))


# ---------------------------------------------------------------------------------------------
# The energy-consistent variant (model.variant = "consistent"): docs/theory.md, "The
# energy-consistent variant", equations (C1)-(C8). The same field v_r = Q / r^2 along each
# ray as (2.7); q = r1^3 / 3 is the ray's coordinate (dq/dt = Q), P its momentum per steradian.

SQRT6 = math.sqrt(6.0)


@njit(cache=True, error_model="numpy")
def field_inertia(M, S, r1, r2):
    """(C1): K = 1/r1 - 1/r2 = M / (S r1 r2): the field's kinetic energy is rho K Q^2 / 2 per
    steradian and its momentum conjugate to q is P = rho K Q."""
    return M / (S * r1 * r2)


@njit(cache=True, error_model="numpy")
def convective_factor(M, S, r1, r2):
    """(C2): 1/r1^4 - 1/r2^4 = M (r1 + r2)(r1^2 + r2^2) / (S r1^4 r2^4) = -dK/dq."""
    a = r1 * r1
    b = r2 * r2
    return M * (r1 + r2) * (a + b) / (S * a * a * b * b)


@njit(cache=True, error_model="numpy")
def ray_force(p1, p2, rho_g_cos, r2_minus_r1, N_normal, shear_div):
    """(C3) without the convective term: the generalised force on a ray per steradian, gas minus
    ambient pressure, gravity -rho g cos(theta) (r2 - r1), the normal-deviator resistance N of
    (C5) and the inter-ray force (F_{i+1/2} - F_{i-1/2}) / dc_i."""
    return p1 - p2 - rho_g_cos * r2_minus_r1 - N_normal + shear_div


@njit(cache=True, error_model="numpy")
def normal_rate(mu, Q, r3):
    """(C4): d sigma_n / dt = 2 sqrt(6) mu Q / r^3, the elastic rate of the normal deviator
    sigma_n (the amplitude on the unit tensor diag(-2, 1, 1) / sqrt(6) in (r, theta, phi))."""
    return 2.0 * SQRT6 * mu * Q / r3


@njit(cache=True, error_model="numpy")
def shear_rate(mu, dQ_dtheta, r3):
    """(C4): d tau / dt = 2 mu D_r_theta = mu (dQ/dtheta) / r^3 (tau = s_r_theta)."""
    return mu * dQ_dtheta / r3


@njit(cache=True, error_model="numpy")
def inviscid_acceleration(p1, p2, rho, K, conv, rho_g_cos, r2_minus_r1, Q):
    """(C6): dQ/dt of the ray without deviatoric stress,
    rho K dQ/dt = p1 - p2 + rho Q^2 conv / 2 - rho g cos(theta) (r2 - r1)."""
    return (p1 - p2 + 0.5 * rho * Q * Q * conv - rho_g_cos * r2_minus_r1) / (rho * K)


@njit(cache=True, error_model="numpy")
def point_pressure(p1, rho, Qdot_inviscid, Q, K, r1, r, rho_g_cos, normal_total, normal_partial, shear_total,
                   shear_partial):
    """(C6): the mean pressure p = -tr(sigma) / 3 at radius r of a ray from its radial momentum
    balance with the ray's dQ/dt of (C3), all but the point's own deviator:
    p = p_inv(r) + w(r) (N - G) - sqrt(6) I(r) + G(r),  w = (1/r1 - 1/r) / K,
    p_inv = p1 - rho dQ*/dt (1/r1 - 1/r) + rho Q^2 (1/r1^4 - 1/r^4) / 2 - rho g cos(theta) (r - r1),
    dQ*/dt of the ray without deviator (inviscid_acceleration), I(r) = int_r1^r sigma_n dr'/r'
    (N = sqrt(6) I(r2), (C5)) and G(r) the inter-ray force of the part r1..r of the ray (G at r2).
    At r2 it is p2; at rest it is p2 + rho g depth: the overburden. The point's own share,
    - 2 sigma_n / sqrt(6) from s_rr and half its cell's part of I, is taken in normal_return."""
    a = 1.0 / (r1 * r1)
    b = 1.0 / (r * r)
    x = 1.0 / r1 - 1.0 / r
    return (p1 - rho * Qdot_inviscid * x + 0.5 * rho * Q * Q * (a * a - b * b) - rho_g_cos * (r - r1)
            + (x / K) * (normal_total - shear_total) - SQRT6 * normal_partial + shear_partial)


@njit(cache=True, error_model="numpy")
def yield_scale(sigma_n, tau, Y):
    """(C7): one yield condition on the whole deviator, sqrt(J2) = sqrt(sigma_n^2 / 2 + tau^2)
    <= Y = max(c + k p, 0); returns the factor (<= 1) of the radial return."""
    j = math.sqrt(0.5 * sigma_n * sigma_n + tau * tau)
    return Y / j if j > Y else 1.0


@njit(cache=True, error_model="numpy")
def normal_return(s_trial, tau, Y0, a):
    """(C7) for the normal mode, with the point's own share of the pressure, p = p_rest -
    a sigma_n / k (a = k (2 / sqrt(6) + sqrt(6) w / 2): s_rr = -2 sigma_n / sqrt(6) and half of the
    point's own cell, of weight w = int dr / r, in I of (C6)): the sigma_n on [0, s_trial] with
    sqrt(sigma_n^2 / 2 + tau^2) = Y0 - a sigma_n, Y0 = c + k p_rest (0 when there is none); elastic
    (s_trial) when inside. Returns (sigma_n, the yield stress there)."""
    y = Y0 - a * s_trial
    if y > 0.0 and 0.5 * s_trial * s_trial + tau * tau <= y * y:
        return s_trial, y
    # s^2 (1/2 - a^2) + 2 a Y0 s + tau^2 - Y0^2 = 0, the root between 0 and s_trial
    A = 0.5 - a * a
    B = 2.0 * a * Y0
    C = tau * tau - Y0 * Y0
    best = 0.0
    if abs(A) < 1e-12:
        cand1 = -C / B if B != 0.0 else 0.0
        cand2 = cand1
    else:
        d = B * B - 4.0 * A * C
        if d < 0.0:
            d = 0.0
        sq = math.sqrt(d)
        cand1 = (-B + sq) / (2.0 * A)
        cand2 = (-B - sq) / (2.0 * A)
    for cnd in (cand1, cand2):
        if cnd * s_trial > 0.0 and abs(cnd) <= abs(s_trial) and Y0 - a * cnd >= 0.0 and abs(cnd) > abs(best):
            best = cnd
    y = Y0 - a * best
    return best, (y if y > 0.0 else 0.0)


@njit(cache=True, error_model="numpy")
def consistent_wave_speed2(mu, rho, S, r1, r2):
    """(C8): (d theta / dt)^2 = mu S / (3 rho r1^2 r2^2) of the consistent variant's shear waves
    (>= (3.10)^2: the stiffness is at the cavity, the inertia over the whole ray)."""
    return mu * S / (3.0 * rho * r1 * r1 * r2 * r2)
