"""Closed-form (or 1-D exact) reference solutions for verifying the axisymmetric FE solver.

Everything is SI and uses plain numpy/scipy.  The material the references describe is the
one of the finite-element solver: incompressible (Poisson ratio 1/2, shear modulus ``mu``),
elastic-perfectly-plastic with the yield condition ``sqrt(J2) <= c + k p`` and zero
dilatancy, small strain.

Conventions
-----------
* Stresses are positive in tension; the mean pressure ``p = -(sigma_1 + sigma_2 + sigma_3)/3``
  is positive in compression.  ``J2 = s_ij s_ij / 2`` with ``s`` the stress deviator.
* Spherical problems: ``r`` is the distance from the cavity centre, ``sigma_r`` and
  ``sigma_theta = sigma_phi`` the principal stresses, ``u`` the radial displacement.
* The vertical coordinate ``z`` points up; the ground surface is ``z = 0``.

Derivations
-----------
**A. Incompressible spherical kinematics.**  ``div u = u' + 2u/r = 0`` gives ``u = A / r^2``
(``A = u_a a^2``, ``u_a`` the wall displacement) in the elastic *and* the plastic zone: the
elastic strain is deviatoric (nu = 1/2) and the plastic strain is deviatoric (zero
dilatancy).  Strains: ``eps_r = -2A/r^3``, ``eps_theta = eps_phi = A/r^3`` (trace free, so
deviatoric).  In spherical symmetry the deviator is ``s = (sigma_theta - sigma_r)/3 *
diag(-2, 1, 1)``, hence ``sqrt(J2) = |sigma_theta - sigma_r| / sqrt(3)``.  Write
``q = sigma_theta - sigma_r`` (``q > 0`` for expansion).  Then
``p = -(sigma_r + 2 sigma_theta)/3 = -sigma_r - (2/3) q``: the mean pressure is *not* the
radial pressure ``-sigma_r`` wherever the deviator is non-zero.  Equilibrium:
``d sigma_r/dr = 2 (sigma_theta - sigma_r)/r = 2 q / r``.

**B. Elastic zone** (deviator = 2 mu x deviatoric strain measured from a hydrostatic initial
state ``sigma = -p_inf I``): ``q = 6 mu A / r^3``; equilibrium then gives
``sigma_r = -p_inf - 4 mu A (1/r^3 - 1/b^3)`` with the outer condition
``sigma_r(b) = -p_inf`` (``b = inf`` allowed), ``sigma_theta = sigma_r + 6 mu A / r^3`` and a
*uniform* mean pressure ``p_e = p_inf - 4 mu A / b^3`` (``= p_inf`` for ``b = inf``).

**C. Plastic zone, yield sqrt(J2) = c + k p.**  With ``P = -sigma_r`` the yield condition
``q / sqrt(3) = c + k (P - 2q/3)`` is linear in ``q``::

    q = 3 (c + k P) / (sqrt(3) + 2 k)

and equilibrium ``dP/dr = -2q/r`` becomes ``d(c + kP)/dr = -alpha (c + kP) / r`` with::

    alpha = 6 k / (sqrt(3) + 2 k)            (0 <= alpha < 3)
    c + k P(r) = (c + k p_c) (a/r)^alpha      (k > 0),
    P(r) = p_c - 2 sqrt(3) c ln(r/a)          (k = 0, Hill with Y = sqrt(3) c).

Both are evaluated with one cancellation-free formula, ``L = ln(r/a)``::

    P(r) = p_c exp(-alpha L) - c L 6/(sqrt(3) + 2k) * (1 - exp(-alpha L))/(alpha L).

At the elastic-plastic radius ``R`` the elastic zone is at yield,
``6 mu A / R^3 = sqrt(3) (c + k p_e)``, i.e. with ``q_y0 = sqrt(3)(c + k p_inf)`` and
``lambda = 2k/sqrt(3)``::

    q_R = q_y0 / (1 + lambda (R/b)^3),     A = q_R R^3 / (6 mu),     u_a = A / a^2,
    P_el(R) = -sigma_r(R) = p_inf + (2/3) q_R (1 - (R/b)^3).

Continuity of ``sigma_r`` at ``R`` (``P_plastic(R) = P_el(R)``) fixes ``R``; continuity of the
deviator (and of ``p``) then holds automatically.  For ``b = inf``,
``P_R = p_inf + (2/3) q_y0`` and::

    R = a [(c + k p_c) / (c + k P_R)]^(1/alpha)       (k > 0)
    R = a exp((p_c - P_R) / (2 sqrt(3) c))            (k = 0).

For finite ``b`` the single equation is solved by bracketing (``R`` in ``[a, b]``).  The
elastic limit (first yield at ``r = a``) is ``p_c - p_inf = (2/3) q_y0 (1 - a^3/b^3) /
(1 + lambda a^3/b^3)``; the limit (collapse) load, ``R = b``, is
``p_lim = p_inf + (c + k p_inf) ((b/a)^alpha - 1) / k`` (``p_inf + 2 sqrt(3) c ln(b/a)`` for
``k = 0``).  Under monotone loading the plastic multiplier stays non-negative because
``alpha < 3`` (the yield deviator at a plastic point grows like ``(R/r)^alpha`` while the
trial deviator grows like ``(R/r)^3``), so the deformation-type solution above is also the
incremental (flow-theory) solution.

**D. Radial ringing of a cavity (energy / Rayleigh method).**  With ``u = U a^2/r^2`` (exact
kinematics of the incompressible radial motion), for ``a <= r <= b``::

    T = (1/2) int rho (dU/dt)^2 a^4/r^4 4 pi r^2 dr = (1/2) M (dU/dt)^2,
        M = 4 pi rho a^4 (1/a - 1/b) = 4 pi rho a^3 (1 - a/b),
    W = int mu (eps_r^2 + 2 eps_theta^2) 4 pi r^2 dr = int 6 mu U^2 a^4/r^6 4 pi r^2 dr
      = (1/2) K_s U^2,     K_s = 16 pi mu a^4 (1/a^3 - 1/b^3) = 16 pi mu a (1 - a^3/b^3).

An adiabatic gas (``dp = -gamma p dV/V``, ``V = 4 pi a^3/3``, ``dV = 4 pi a^2 U``) pushes on
the wall with ``-3 gamma p_gas U / a`` over the area ``4 pi a^2``: ``K_g = 12 pi gamma p_gas a``.
The equation of motion ``M U'' + (K_s + K_g) U = 4 pi a^2 dp(t)`` (the same follows from
integrating the radial momentum balance from a to b) gives::

    omega^2 = (K_s + K_g) / M = (4 mu (1 - a^3/b^3) + 3 gamma p_gas) / (rho a^2 (1 - a/b)).

Limits: ``b = inf`` -> ``omega = 2 sqrt(mu/rho) / a``; ``mu = 0, b = inf`` -> Minnaert's
``omega^2 = 3 gamma p_gas / (rho a^2)``; thin shell ``b -> a`` ->
``omega^2 = 12 mu / (rho a^2) = 2E / (rho a^2 (1 - nu))`` (breathing mode of a thin sphere).
A step ``dp`` on the wall gives ``U(t) = U_s (1 - cos omega t)`` with
``U_s = 4 pi a^2 dp / K`` (``= dp a / (4 mu)`` for ``b = inf``, no gas).  Pre-stress
(geometric-stiffness) terms of order ``p_gas`` are neglected, as in any small-strain solver
that applies the gas pressure on the reference configuration.

Sources: Mogi (1958), Bull. Earthq. Res. Inst. 36; Hill (1950), *The Mathematical Theory of
Plasticity*, ch. V (expansion of a spherical shell); Lame's thick sphere (e.g. Timoshenko &
Goodier, *Theory of Elasticity*, sec. 141); Minnaert (1933), Phil. Mag. 16.  Items C and D
are derived above (they reduce to those classical results in the stated limits).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import brentq

__all__ = [
    "lithostatic_pressure",
    "mogi_displacement_incompressible",
    "mogi_uplift_incompressible",
    "cavity_wall_displacement_infinite",
    "CavityExpansionSolution",
    "hill_cavity_expansion",
    "pressure_dependent_cavity_expansion",
    "cavity_radial_stiffness_and_mass",
    "cavity_ringing",
    "SuddenCavityResponse",
    "suddenly_pressurised_cavity",
]

SQRT3 = math.sqrt(3.0)


def _out(x):
    """Return a Python float for 0-d results, the array otherwise."""
    x = np.asarray(x, dtype=float)
    return float(x) if x.ndim == 0 else x


def _check_positive(**kw):
    for name, val in kw.items():
        if not (val > 0 and math.isfinite(val)):
            raise ValueError(f"{name} must be positive and finite, got {val!r}")


def _check_outer(a, b):
    if not b > a:
        raise ValueError(f"outer radius b={b!r} must exceed the cavity radius a={a!r}")


# --------------------------------------------------------------------------------------------
# 5. lithostatic pressure
# --------------------------------------------------------------------------------------------
def lithostatic_pressure(z, rho, g, p_surface=0.0):
    """Lithostatic (overburden) pressure ``p = p_surface + rho g (-z)`` for ``z <= 0``.

    ``z`` is the vertical coordinate pointing up with the ground at ``z = 0`` (scalar or
    array), ``rho`` the (uniform) density, ``g > 0`` the magnitude of gravity and
    ``p_surface`` the pressure on the ground (e.g. the atmosphere).  Pressure is positive in
    compression.  Raises ``ValueError`` for points above the ground (``z > 0``).
    """
    z = np.asarray(z, dtype=float)
    if np.any(z > 0):
        raise ValueError("lithostatic_pressure is defined for z <= 0 (ground at z = 0, z up)")
    return _out(p_surface - rho * g * z)


# --------------------------------------------------------------------------------------------
# 1. Mogi source in an incompressible half-space
# --------------------------------------------------------------------------------------------
def mogi_displacement_incompressible(a, d, p, mu, r):
    """Surface displacement ``(u_r, u_z)`` of a Mogi source in an incompressible half-space.

    Mogi (1958): a small spherical cavity of radius ``a`` whose centre is at depth ``d``,
    loaded by the overpressure ``p``, in a homogeneous elastic half-space with shear modulus
    ``mu`` and Poisson ratio ``nu``::

        u_z = (1 - nu) p a^3 d / (mu (d^2 + r^2)^(3/2)),
        u_r = (1 - nu) p a^3 r / (mu (d^2 + r^2)^(3/2)),

    here with ``nu = 1/2``; ``r`` is the horizontal distance from the axis (scalar or array),
    ``u_z`` positive up, ``u_r`` positive away from the axis.  Point-source solution: its
    relative error is of order ``(a/d)^3`` (McTigue 1987 gives the next-order correction).
    With ``nu = 1/2`` the uplift volume ``int u_z 2 pi r dr = pi p a^3 / mu`` equals the
    cavity volume change ``4 pi a^2 * p a / (4 mu)``.
    """
    _check_positive(a=a, d=d, mu=mu)
    if a >= d:
        raise ValueError("the cavity must be buried: a < d")
    r = np.asarray(r, dtype=float)
    f = 0.5 * p * a ** 3 / (mu * (d * d + r * r) ** 1.5)
    return _out(f * r), _out(f * d)


def mogi_uplift_incompressible(a, d, p, mu, r):
    """Vertical surface displacement above a Mogi source, incompressible half-space.

    ``u_z(r) = (1 - nu) p a^3 d / (mu (d^2 + r^2)^1.5)`` with ``nu = 1/2``, i.e.
    ``u_z = p a^3 d / (2 mu (d^2 + r^2)^1.5)`` (Mogi 1958); see
    :func:`mogi_displacement_incompressible` for the assumptions.
    """
    return mogi_displacement_incompressible(a, d, p, mu, r)[1]


def cavity_wall_displacement_infinite(a, p, mu):
    """Wall displacement ``u(a) = p a / (4 mu)`` of a spherical cavity in an infinite medium.

    Linear elasticity (Lame), cavity radius ``a``, overpressure ``p``, shear modulus ``mu``;
    the field ``u = p a^3 / (4 mu r^2)`` is independent of the Poisson ratio.
    """
    _check_positive(a=a, mu=mu)
    return p * a / (4.0 * mu)


# --------------------------------------------------------------------------------------------
# 2./3. quasi-static cavity expansion
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CavityExpansionSolution:
    """Quasi-static expansion of a spherical cavity in an incompressible medium.

    Attributes: cavity radius ``a``, outer radius ``b`` (``inf`` allowed), cavity pressure
    ``p_c``, far-field/outer pressure ``p_inf``, shear modulus ``mu``, plastic radius ``c``
    (``= a`` when the response is elastic), wall displacement ``u_a``, ``plastic`` flag,
    ``elastic_limit_pressure`` (cavity pressure of first yield) and ``limit_pressure``
    (cavity pressure at which the plastic zone reaches ``b``; ``inf`` for ``b = inf``).
    Functions of ``r`` (``a <= r <= b``, scalar or array): :meth:`u`, :meth:`sigma_r`,
    :meth:`sigma_theta`, :meth:`pressure`, :meth:`sqrt_J2`.  Stresses tension-positive.
    """

    a: float
    b: float
    p_c: float
    p_inf: float
    mu: float
    c: float
    u_a: float
    plastic: bool
    elastic_limit_pressure: float
    limit_pressure: float
    _radial_pressure_plastic: Callable = field(repr=False, compare=False)
    _q_plastic: Callable = field(repr=False, compare=False)

    @property
    def plastic_radius(self) -> float:
        """Alias of ``c`` (the elastic-plastic boundary)."""
        return self.c

    @property
    def A(self) -> float:
        """Displacement amplitude: ``u(r) = A / r^2``, ``A = u_a a^2``."""
        return self.u_a * self.a ** 2

    def _radii(self, r):
        r = np.asarray(r, dtype=float)
        tol = 1e-12 * self.a
        if np.any(r < self.a - tol) or np.any(r > self.b * (1 + 1e-12)):
            raise ValueError("r must lie in [a, b]")
        return r

    def u(self, r):
        """Radial displacement ``u = u_a a^2 / r^2`` (exact in both zones)."""
        r = self._radii(r)
        return _out(self.A / r ** 2)

    def _q(self, r):
        el = 6.0 * self.mu * self.A / r ** 3
        if not self.plastic:
            return el
        return np.where(r < self.c, self._q_plastic(r), el)

    def sigma_r(self, r):
        """Radial stress (tension positive); ``sigma_r(a) = -p_c``."""
        r = self._radii(r)
        el = -self.p_inf - 4.0 * self.mu * self.A * (1.0 / r ** 3 - 1.0 / self.b ** 3)
        if self.plastic:
            el = np.where(r < self.c, -self._radial_pressure_plastic(r), el)
        return _out(el)

    def sigma_theta(self, r):
        """Hoop stress ``sigma_theta = sigma_phi = sigma_r + q``."""
        r = self._radii(r)
        return _out(np.asarray(self.sigma_r(r)) + self._q(r))

    def pressure(self, r):
        """Mean pressure ``p = -(sigma_r + 2 sigma_theta)/3`` (compression positive)."""
        r = self._radii(r)
        return _out(-(np.asarray(self.sigma_r(r)) + 2.0 * np.asarray(self.sigma_theta(r))) / 3.0)

    def sqrt_J2(self, r):
        """``sqrt(J2) = |sigma_theta - sigma_r| / sqrt(3)``."""
        r = self._radii(r)
        return _out(np.abs(self._q(r)) / SQRT3)


def _no_plastic_zone(r):  # placeholder for elastic solutions (never evaluated where used)
    return np.full_like(np.asarray(r, dtype=float), np.nan)


def hill_cavity_expansion(a, p_c, mu, Y, b=math.inf):
    """Hill's elastic-perfectly-plastic expansion of a spherical cavity (incompressible).

    Medium: shear modulus ``mu``, Poisson ratio 1/2, von Mises (= Tresca in spherical
    symmetry) with uniaxial yield stress ``Y = sqrt(3) tau_y`` (``|sigma_theta - sigma_r| <= Y``),
    small strain, quasi-static, monotone loading, stress-free initial state.  Cavity radius
    ``a``, cavity pressure ``p_c``, traction-free outer surface at ``r = b`` (``b = inf``:
    infinite medium).

    Elastic when ``p_c <= (2Y/3)(1 - a^3/b^3)``: ``u = A/r^2``, ``A = p_c / (4 mu (1/a^3 - 1/b^3))``.
    Otherwise the plastic radius ``c`` solves (Hill 1950, ch. V)::

        p_c = 2Y ln(c/a) + (2Y/3)(1 - c^3/b^3)       [b = inf: p_c = (2Y/3)(1 + 3 ln(c/a))]

    with ``u(a) = Y c^3 / (6 mu a^2)`` (``u = Y c^3 / (6 mu r^2)``), stresses
    ``sigma_r = -p_c + 2Y ln(r/a)``, ``sigma_theta = sigma_r + Y`` for ``a <= r <= c`` and
    ``sigma_r = -(2Y/3) c^3 (1/r^3 - 1/b^3)``, ``sigma_theta = (Y/3) c^3 (1/r^3 + 2/b^3)``
    for ``c <= r <= b``.  The shell collapses (``c = b``) at ``p_c = 2Y ln(b/a)``; larger
    pressures raise ``ValueError``.  Returns a :class:`CavityExpansionSolution`.
    """
    _check_positive(a=a, mu=mu, Y=Y)
    _check_outer(a, b)
    if not p_c >= 0:
        raise ValueError("cavity pressure p_c must be >= 0")
    beta = 0.0 if math.isinf(b) else (a / b) ** 3
    p_el = 2.0 * Y / 3.0 * (1.0 - beta)
    p_lim = math.inf if math.isinf(b) else 2.0 * Y * math.log(b / a)
    if p_c <= p_el:
        A = p_c / (4.0 * mu * (1.0 - beta)) * a ** 3
        return CavityExpansionSolution(a, b, p_c, 0.0, mu, a, A / a ** 2, False, p_el, p_lim,
                                       _no_plastic_zone, _no_plastic_zone)
    if p_c >= p_lim:
        raise ValueError(f"p_c={p_c!r} reaches the collapse load 2Y ln(b/a)={p_lim!r}")
    if math.isinf(b):
        cr = a * math.exp(p_c / (2.0 * Y) - 1.0 / 3.0)
    else:
        def g(x):  # x = ln(c/a); increasing in x
            return 2.0 * Y * x + 2.0 * Y / 3.0 * (1.0 - beta * math.exp(3.0 * x)) - p_c
        cr = a * math.exp(brentq(g, 0.0, math.log(b / a), xtol=1e-15, rtol=1e-15, maxiter=500))
    A = Y * cr ** 3 / (6.0 * mu)

    def P(r):
        return p_c - 2.0 * Y * np.log(np.asarray(r, dtype=float) / a)

    def q(r):
        return np.full_like(np.asarray(r, dtype=float), Y)

    return CavityExpansionSolution(a, b, p_c, 0.0, mu, cr, A / a ** 2, True, p_el, p_lim, P, q)


def _expm1_over(x):
    """(exp(x) - 1)/x, -> 1 as x -> 0 (array-safe)."""
    x = np.asarray(x, dtype=float)
    small = np.abs(x) < 1e-300
    xs = np.where(small, 1.0, x)
    return np.where(small, 1.0, np.expm1(xs) / xs)


def pressure_dependent_cavity_expansion(a, p_c, mu, c, k, p_inf=0.0, b=math.inf):
    """Spherical cavity expansion, yield ``sqrt(J2) <= c + k p``, incompressible, small strain.

    Medium: shear modulus ``mu`` (nu = 1/2), cohesion ``c >= 0``, friction coefficient
    ``k >= 0`` (``c + k p_inf > 0``), elastic-perfectly-plastic, zero dilatancy, quasi-static
    monotone loading from the uniform initial pressure ``p_inf`` (far-field / lithostatic
    value; for finite ``b`` the outer surface keeps the pressure ``p_inf``, ``b = inf``
    allowed).  Cavity radius ``a``, cavity pressure ``p_c > p_inf``.  Derivation: module
    docstring, part C.  Key results, ``q = sigma_theta - sigma_r``, ``P = -sigma_r``,
    ``alpha = 6k/(sqrt(3) + 2k)``::

        plastic (a <= r <= R):  c + k P(r) = (c + k p_c)(a/r)^alpha     (k = 0: P = p_c - 2 sqrt(3) c ln(r/a))
                                q = 3 (c + k P) / (sqrt(3) + 2k),   p = P - 2q/3
        elastic (R <= r <= b):  q = 6 mu A / r^3,  sigma_r = -p_inf - 4 mu A (1/r^3 - 1/b^3)
        at r = R:               6 mu A / R^3 = sqrt(3)(c + k (p_inf - 4 mu A / b^3)),  P continuous
        b = inf:                R = a [(c + k p_c) / (c + k P_R)]^(1/alpha),  P_R = p_inf + (2/3) sqrt(3)(c + k p_inf)
        wall displacement:      u_a = A / a^2,  A = q_R R^3 / (6 mu)

    ``k = 0`` is Hill's solution with ``Y = sqrt(3) c`` (``tau_y = c``) shifted by ``-p_inf``.
    Pressures above the collapse load (``R = b``) raise ``ValueError``.  The returned
    :class:`CavityExpansionSolution` has the plastic radius in ``.c`` (alias
    ``.plastic_radius``) -- not to be confused with the cohesion argument ``c``.
    """
    coh = float(c)
    _check_positive(a=a, mu=mu)
    _check_outer(a, b)
    if not (coh >= 0 and k >= 0):
        raise ValueError("cohesion c and friction coefficient k must be >= 0")
    if not coh + k * p_inf > 0:
        raise ValueError("need c + k p_inf > 0 (a non-empty elastic domain)")
    if not p_c > p_inf:
        raise ValueError("the cavity pressure must exceed the far-field pressure: p_c > p_inf")

    inf_b = math.isinf(b)
    beta = 0.0 if inf_b else (a / b) ** 3
    lam = 2.0 * k / SQRT3
    alpha = 6.0 * k / (SQRT3 + 2.0 * k)
    gfac = 6.0 / (SQRT3 + 2.0 * k)            # alpha / k
    qy0 = SQRT3 * (coh + k * p_inf)

    # elastic limit: first yield at r = a
    p_el = p_inf + 2.0 / 3.0 * qy0 * (1.0 - beta) / (1.0 + lam * beta)
    if inf_b:
        p_lim = math.inf
    else:
        Lb = math.log(b / a)
        p_lim = p_inf + (coh + k * p_inf) * Lb * gfac * float(_expm1_over(alpha * Lb))

    if p_c <= p_el:
        A = (p_c - p_inf) / (4.0 * mu * (1.0 - beta)) * a ** 3
        return CavityExpansionSolution(a, b, p_c, p_inf, mu, a, A / a ** 2, False, p_el, p_lim,
                                       _no_plastic_zone, _no_plastic_zone)
    if p_c >= p_lim:
        raise ValueError(f"p_c={p_c!r} reaches the collapse load {p_lim!r} (plastic zone = shell)")

    def P_plastic(r):
        """-sigma_r in the plastic zone; cancellation-free for small k (incl. k = 0)."""
        L = np.log(np.asarray(r, dtype=float) / a)
        e = np.exp(-alpha * L)
        # (1 - exp(-alpha L))/(alpha L) = exp(-alpha L) * (exp(alpha L) - 1)/(alpha L)
        return p_c * e - coh * L * gfac * e * _expm1_over(alpha * L)

    def q_plastic(r):
        return 3.0 * (coh + k * P_plastic(r)) / (SQRT3 + 2.0 * k)

    if inf_b:
        P_R = p_inf + 2.0 / 3.0 * qy0
        if k > 0:
            LR = math.log1p(k * (p_c - P_R) / (coh + k * P_R)) / alpha
        else:
            LR = (p_c - P_R) / (2.0 * SQRT3 * coh)
        R = a * math.exp(LR)
        qR = qy0
    else:
        def P_el(R):
            x = (R / b) ** 3
            qR_ = qy0 / (1.0 + lam * x)
            return p_inf + 2.0 / 3.0 * qR_ * (1.0 - x)

        def h(L):
            R_ = a * math.exp(L)
            return float(P_plastic(R_)) - P_el(R_)

        LR = brentq(h, 0.0, math.log(b / a), xtol=1e-15, rtol=1e-15, maxiter=500)
        R = a * math.exp(LR)
        qR = qy0 / (1.0 + lam * (R / b) ** 3)
    A = qR * R ** 3 / (6.0 * mu)
    return CavityExpansionSolution(a, b, p_c, p_inf, mu, R, A / a ** 2, True, p_el, p_lim,
                                   P_plastic, q_plastic)


# --------------------------------------------------------------------------------------------
# 4. ringing of a cavity
# --------------------------------------------------------------------------------------------
def _gas_args(p_gas, gamma):
    if (p_gas is None) != (gamma is None):
        raise ValueError("give both p_gas and gamma, or neither")
    if p_gas is None:
        return 0.0, 0.0
    if not (p_gas >= 0 and gamma > 0):
        raise ValueError("need p_gas >= 0 and gamma > 0")
    return float(p_gas), float(gamma)


def cavity_radial_stiffness_and_mass(a, mu, rho, b=math.inf, p_gas=None, gamma=None):
    """Generalised stiffness ``K`` and mass ``M`` of the radial mode ``u = U a^2 / r^2``.

    Incompressible linear-elastic sphere ``a <= r <= b`` (traction-free at ``b``;
    ``b = inf`` allowed), density ``rho``, shear modulus ``mu`` (``mu = 0`` allowed with a
    gas), optional adiabatic gas in the cavity (pressure ``p_gas``, index ``gamma``)::

        M = 4 pi rho a^4 (1/a - 1/b)
        K = 16 pi mu a^4 (1/a^3 - 1/b^3) + 12 pi gamma p_gas a

    so that ``T = M U'^2 / 2``, ``W = K U^2 / 2`` and ``M U'' + K U = 4 pi a^2 dp(t)``.
    Derivation: module docstring, part D.
    """
    _check_positive(a=a, rho=rho)
    _check_outer(a, b)
    if not mu >= 0:
        raise ValueError("mu must be >= 0")
    pg, gam = _gas_args(p_gas, gamma)
    inv_b = 0.0 if math.isinf(b) else 1.0 / b
    M = 4.0 * math.pi * rho * a ** 4 * (1.0 / a - inv_b)
    K = 16.0 * math.pi * mu * a ** 4 * (1.0 / a ** 3 - inv_b ** 3) + 12.0 * math.pi * gam * pg * a
    if not K > 0:
        raise ValueError("zero stiffness (mu = 0 and no gas)")
    return K, M


def cavity_ringing(a, mu, rho, b=math.inf, p_gas=None, gamma=None):
    """Natural angular frequency of small radial oscillations of a spherical cavity.

    ``omega = sqrt(K / M)`` with ``K``, ``M`` of :func:`cavity_radial_stiffness_and_mass`::

        omega^2 = (4 mu (1 - a^3/b^3) + 3 gamma p_gas) / (rho a^2 (1 - a/b))

    Incompressible linear elasticity, small amplitude, undamped, pre-stress neglected.
    ``b = inf``, no gas: ``omega = 2 sqrt(mu/rho) / a``.  Rad/s.
    """
    K, M = cavity_radial_stiffness_and_mass(a, mu, rho, b, p_gas, gamma)
    return math.sqrt(K / M)


@dataclass(frozen=True)
class SuddenCavityResponse:
    """Undamped response ``U(t) = U_s (1 - cos omega t)`` of the wall to a step ``dp`` at t = 0.

    ``U_s`` static wall displacement, ``omega`` natural angular frequency, ``K``, ``M`` the
    generalised stiffness and mass, ``dp`` the step.  ``U(t) = 0`` for ``t < 0``.
    """

    U_s: float
    omega: float
    K: float
    M: float
    dp: float
    a: float

    @property
    def period(self) -> float:
        return 2.0 * math.pi / self.omega

    @property
    def force(self) -> float:
        """Generalised force ``4 pi a^2 dp``."""
        return 4.0 * math.pi * self.a ** 2 * self.dp

    def U(self, t):
        """Wall displacement at time ``t``."""
        t = np.asarray(t, dtype=float)
        return _out(np.where(t >= 0, self.U_s * (1.0 - np.cos(self.omega * t)), 0.0))

    def velocity(self, t):
        """Wall velocity ``U_s omega sin(omega t)``."""
        t = np.asarray(t, dtype=float)
        return _out(np.where(t >= 0, self.U_s * self.omega * np.sin(self.omega * t), 0.0))

    def u(self, r, t):
        """Radial displacement ``U(t) a^2 / r^2`` (broadcast over ``r`` and ``t``)."""
        r = np.asarray(r, dtype=float)
        return _out(np.asarray(self.U(t)) * self.a ** 2 / r ** 2)


def suddenly_pressurised_cavity(a, mu, rho, dp, b=math.inf, p_gas=None, gamma=None):
    """Step load ``dp`` applied at ``t = 0`` on the wall of a spherical cavity at rest.

    Incompressible linear-elastic sphere ``a <= r <= b`` (traction-free outer surface,
    ``b = inf`` allowed), small strain, undamped; optional adiabatic gas as in
    :func:`cavity_ringing`.  ``M U'' + K U = 4 pi a^2 dp`` with ``U(0) = U'(0) = 0`` gives::

        U_s = dp / (K / (4 pi a^2)) = 4 pi a^2 dp / K     (= dp a / (4 mu) for b = inf, no gas)
        U(t) = U_s (1 - cos omega t),   omega = sqrt(K / M)

    (peak ``2 U_s`` at ``t = pi / omega``).  Returns a :class:`SuddenCavityResponse`.
    """
    K, M = cavity_radial_stiffness_and_mass(a, mu, rho, b, p_gas, gamma)
    U_s = 4.0 * math.pi * a ** 2 * dp / K
    return SuddenCavityResponse(U_s=U_s, omega=math.sqrt(K / M), K=K, M=M, dp=float(dp), a=float(a))
