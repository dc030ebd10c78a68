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
    "initial_velocity", "initial_volume_factor", "field_velocity", "ray_pressure",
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
