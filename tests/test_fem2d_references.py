"""Checks of fem2d.references against independent calculations (ODE integration,
quadrature, classical limits), not against numbers produced by the module itself."""
import math

import numpy as np
import pytest

scipy = pytest.importorskip("scipy")
from scipy.integrate import quad, solve_ivp  # noqa: E402
from scipy.optimize import brentq  # noqa: E402

from fem2d.references import (  # noqa: E402
    cavity_radial_stiffness_and_mass,
    cavity_ringing,
    cavity_wall_displacement_infinite,
    hill_cavity_expansion,
    lithostatic_pressure,
    mogi_displacement_incompressible,
    mogi_uplift_incompressible,
    pressure_dependent_cavity_expansion,
    suddenly_pressurised_cavity,
)

MU = 3.0e8      # shear modulus, Pa
RHO = 2000.0    # density, kg/m^3
A = 0.5         # cavity radius, m


def lame_thick_sphere_wall(a, b, p, E, nu):
    """Compressible Lame thick sphere under internal pressure p, traction-free at b
    (Timoshenko & Goodier): u(r) = p a^3 / (E (b^3 - a^3)) [(1 - 2nu) r + (1 + nu) b^3 / (2 r^2)];
    b = inf: u(a) = p a (1 + nu) / (2E)."""
    if math.isinf(b):
        return p * a * (1 + nu) / (2 * E)
    return p * a ** 3 / (E * (b ** 3 - a ** 3)) * ((1 - 2 * nu) * a + (1 + nu) * b ** 3 / (2 * a ** 2))


# ------------------------------------------------------------------------------ lithostatic
def test_lithostatic_pressure():
    z = np.array([0.0, -1.0, -10.0])
    p = lithostatic_pressure(z, 2500.0, 9.81, 1.0e5)
    assert np.allclose(p, [1.0e5, 1.0e5 + 24525.0, 1.0e5 + 245250.0], rtol=1e-14)
    assert lithostatic_pressure(-2.0, 1000.0, 10.0, 0.0) == pytest.approx(2.0e4, rel=1e-14)
    assert isinstance(lithostatic_pressure(-2.0, 1000.0, 10.0, 0.0), float)
    with pytest.raises(ValueError):
        lithostatic_pressure(0.1, 1000.0, 10.0, 0.0)


# ------------------------------------------------------------------------------ Mogi / Lame
def test_mogi_uplift_volume_equals_cavity_volume_change():
    """nu = 1/2: the surface uplift volume equals the cavity's volume change 4 pi a^2 u(a)."""
    a, d, p = 0.3, 4.0, 2.0e6
    vol, _ = quad(lambda r: mogi_uplift_incompressible(a, d, p, MU, r) * 2 * math.pi * r,
                  0.0, math.inf, epsabs=0, epsrel=1e-12)
    dV = 4 * math.pi * a ** 2 * cavity_wall_displacement_infinite(a, p, MU)
    assert vol == pytest.approx(dV, rel=1e-9)


def test_mogi_shape_and_horizontal_component():
    a, d, p = 0.2, 3.0, 1.0e6
    r = np.array([0.0, 1.0, 3.0, 30.0, 300.0])
    ur, uz = mogi_displacement_incompressible(a, d, p, MU, r)
    # on the axis: u_z = (1 - nu) p a^3 / (mu d^2) with nu = 1/2
    assert uz[0] == pytest.approx(0.5 * p * a ** 3 / (MU * d ** 2), rel=1e-14)
    assert ur[0] == 0.0
    # point source: displacement is radial from the source centre, |u| ~ 1/R^2
    assert np.allclose(ur / uz, r / d, rtol=1e-14)
    R = np.hypot(r, d)
    assert np.allclose(np.hypot(ur, uz) * R ** 2, uz[0] * d ** 2, rtol=1e-12)
    assert np.allclose(mogi_uplift_incompressible(a, d, p, MU, r), uz)
    with pytest.raises(ValueError):
        mogi_uplift_incompressible(1.0, 0.5, p, MU, 0.0)


def test_cavity_wall_displacement_matches_lame():
    p = 1.0e6
    for nu in (0.25, 0.5):
        E = 2 * MU * (1 + nu)
        assert cavity_wall_displacement_infinite(A, p, MU) == pytest.approx(
            lame_thick_sphere_wall(A, math.inf, p, E, nu), rel=1e-14)
    # large finite sphere tends to it
    assert cavity_wall_displacement_infinite(A, p, MU) == pytest.approx(
        lame_thick_sphere_wall(A, 1e4 * A, p, 3 * MU, 0.5), rel=1e-10)


# ------------------------------------------------------------------- independent 1-D solver
def yield_deviator(sr, coh, k):
    """q = sigma_theta - sigma_r >= 0 at yield for the radial stress sr, found by root finding
    on sqrt(J2) - (c + k p) evaluated from the full stress tensor diag(sr, st, st)."""
    def f(q):
        st = sr + q
        m = (sr + 2 * st) / 3
        j2 = 0.5 * ((sr - m) ** 2 + 2 * (st - m) ** 2)
        return math.sqrt(j2) - (coh + k * (-m))

    hi = 1.0
    while f(hi) <= 0:
        hi *= 4
    return brentq(f, 0.0, hi, xtol=1e-14 * hi, rtol=1e-15)


def integrate_equilibrium(a, Amp, mu, coh, k, p_inf, b):
    """Given the displacement amplitude (u = Amp / r^2), integrate d sigma_r/dr = 2 q / r from
    the outer boundary (sigma_r = -p_inf) inwards, q = min(trial 6 mu Amp / r^3, yield value).
    Variable s = r^-3 (s = 0 is r = inf): d sigma_r/ds = -(2/3) q / s.
    Returns (p_c, plastic radius, sigma_r(r) callable)."""
    s0 = 0.0 if math.isinf(b) else b ** -3
    sa = a ** -3
    tol = dict(rtol=1e-12, atol=1e-12 * mu * Amp * sa)

    def elastic_rhs(s, y):
        q = min(6 * mu * Amp * s, yield_deviator(y[0], coh, k))
        return [-(2.0 / 3.0) * (q / s if s > 0 else 6 * mu * Amp)]

    def plastic_rhs(s, y):
        return [-(2.0 / 3.0) * yield_deviator(y[0], coh, k) / s]

    def reach_yield(s, y):
        return 6 * mu * Amp * s - yield_deviator(y[0], coh, k)

    reach_yield.terminal = True
    reach_yield.direction = 1
    first = solve_ivp(elastic_rhs, (s0, sa), [-p_inf], method="DOP853", events=reach_yield,
                      dense_output=True, **tol)
    if first.status == 0:       # no yield: elastic all through
        return -first.y[0, -1], a, lambda r: first.sol(r ** -3)[0]
    sR = first.t_events[0][0]
    second = solve_ivp(plastic_rhs, (sR, sa), first.y_events[0][0], method="DOP853",
                       dense_output=True, **tol)
    sig = lambda r: np.where(r ** -3 < sR, first.sol(r ** -3)[0], second.sol(r ** -3)[0])  # noqa: E731
    return -second.y[0, -1], sR ** (-1.0 / 3.0), sig


@pytest.mark.parametrize("coh,k,p_inf,b,amp", [
    (1.0e6, 0.0, 0.0, math.inf, 8.0),        # Hill, tau_y = c
    (1.0e6, 0.3, 0.0, math.inf, 8.0),
    (5.0e5, 0.6, 2.0e6, math.inf, 20.0),     # lithostatic pre-pressure
    (1.0e6, 0.4, 1.0e6, 6 * A, 5.0),         # finite sphere with outer pressure p_inf
    (2.0e5, 1.2, 5.0e5, 20 * A, 30.0),       # strong friction, big plastic zone
    (1.0e6, 0.3, 0.0, math.inf, 0.5),        # elastic
])
def test_pressure_dependent_expansion_vs_ode(coh, k, p_inf, b, amp):
    """Choose the displacement, integrate equilibrium numerically, feed the resulting cavity
    pressure to the closed form and compare u_a, the plastic radius and the stresses."""
    qy = math.sqrt(3) * (coh + k * p_inf)
    Amp = amp * qy * A ** 3 / (6 * MU)      # amp > 1: yields (roughly) for b = inf
    p_c, R_num, sig_num = integrate_equilibrium(A, Amp, MU, coh, k, p_inf, b)
    sol = pressure_dependent_cavity_expansion(A, p_c, MU, coh, k, p_inf=p_inf, b=b)
    assert sol.plastic == (amp > 1)
    assert sol.u_a == pytest.approx(Amp / A ** 2, rel=1e-6)
    assert sol.c == pytest.approx(R_num, rel=1e-6)
    rmax = min(b, 10 * max(R_num, A))
    r = np.geomspace(A, rmax, 25)
    assert np.allclose(sol.sigma_r(r), sig_num(r), rtol=1e-6, atol=1e-7 * p_c)
    assert sol.sigma_r(A) == pytest.approx(-p_c, rel=1e-12)
    assert sol.u(r) == pytest.approx(sol.u_a * A ** 2 / r ** 2, rel=1e-12)


@pytest.mark.parametrize("coh,k,p_inf,b", [
    (1.0e6, 0.3, 0.0, math.inf), (5.0e5, 0.6, 2.0e6, math.inf), (1.0e6, 0.4, 1.0e6, 6 * A)])
def test_pressure_dependent_expansion_invariants(coh, k, p_inf, b):
    """Equilibrium (finite differences of the returned stresses), yield in the plastic zone,
    admissibility in the elastic zone, continuity at the plastic radius, outer boundary."""
    p_c = p_inf + 8.0 * math.sqrt(3) * (coh + k * p_inf) if math.isinf(b) else 1.5e7
    sol = pressure_dependent_cavity_expansion(A, p_c, MU, coh, k, p_inf=p_inf, b=b)
    assert sol.plastic and A < sol.c < b
    r = np.geomspace(A * 1.001, min(b, 5 * sol.c) * 0.999, 301)
    r = r[np.abs(r - sol.c) > 1e-3 * sol.c]
    h = 1e-6 * r
    dsr = (sol.sigma_r(r + h) - sol.sigma_r(r - h)) / (2 * h)
    sr, st = sol.sigma_r(r), sol.sigma_theta(r)
    assert np.allclose(dsr, 2 * (st - sr) / r, rtol=1e-6)
    # stress invariants from the tensor
    m = (sr + 2 * st) / 3
    j2 = 0.5 * ((sr - m) ** 2 + 2 * (st - m) ** 2)
    f = np.sqrt(j2) - (coh + k * (-m))
    scale = coh + k * p_c
    assert np.allclose(f[r < sol.c], 0.0, atol=1e-10 * scale)
    assert np.all(f[r > sol.c] < 1e-10 * scale)
    assert np.allclose(sol.pressure(r), -m, rtol=1e-12)
    assert np.allclose(sol.sqrt_J2(r), np.sqrt(j2), rtol=1e-10)
    # continuity of sigma_r, sigma_theta, p at r = c
    e = 1e-9 * sol.c
    for fn in (sol.sigma_r, sol.sigma_theta, sol.pressure):
        assert fn(sol.c - e) == pytest.approx(fn(sol.c + e), rel=1e-7, abs=1e-8 * p_c)
    # far field / outer surface carries the initial pressure p_inf
    rb = 1e6 * A if math.isinf(b) else b
    assert sol.sigma_r(rb) == pytest.approx(-p_inf, abs=1e-9 * p_c)


def test_plastic_zone_mean_pressure_is_not_radial_pressure():
    """The trap: with k > 0 the mean pressure in the plastic zone is -sigma_r - 2q/3."""
    sol = pressure_dependent_cavity_expansion(A, 3.0e7, MU, 1.0e6, 0.5)
    r = 0.5 * (A + sol.c)
    q = sol.sigma_theta(r) - sol.sigma_r(r)
    assert q > 0
    assert sol.pressure(r) == pytest.approx(-sol.sigma_r(r) - 2 * q / 3, rel=1e-13)
    assert sol.pressure(r) < -sol.sigma_r(r)


@pytest.mark.parametrize("b", [math.inf, 8 * A])
def test_k0_reproduces_hill(b):
    tau = 1.0e6
    Y = math.sqrt(3) * tau
    for p_c in (0.3 * Y, 1.5 * Y, 3.0 * Y):
        h = hill_cavity_expansion(A, p_c, MU, Y, b=b)
        for k in (0.0, 1e-10):
            s = pressure_dependent_cavity_expansion(A, p_c, MU, tau, k, b=b)
            assert s.plastic == h.plastic
            assert s.c == pytest.approx(h.c, rel=1e-8)
            assert s.u_a == pytest.approx(h.u_a, rel=1e-8)
            r = np.linspace(A, min(b, 4 * h.c), 17)
            assert np.allclose(s.sigma_r(r), h.sigma_r(r), rtol=1e-8, atol=1e-9 * p_c)
            assert np.allclose(s.sigma_theta(r), h.sigma_theta(r), rtol=1e-8, atol=1e-9 * p_c)
    # far-field pressure with k = 0 is a pure shift
    p_inf = 4.0e6
    s = pressure_dependent_cavity_expansion(A, p_inf + 2 * Y, MU, tau, 0.0, p_inf=p_inf, b=b)
    h = hill_cavity_expansion(A, 2 * Y, MU, Y, b=b)
    assert s.c == pytest.approx(h.c, rel=1e-10) and s.u_a == pytest.approx(h.u_a, rel=1e-10)
    assert s.sigma_r(1.5 * A) == pytest.approx(h.sigma_r(1.5 * A) - p_inf, rel=1e-10)


def test_hill_infinite_medium_classical_formulas():
    Y = 2.0e6
    c_over_a = 2.5
    p_c = 2 * Y / 3 * (1 + 3 * math.log(c_over_a))
    h = hill_cavity_expansion(A, p_c, MU, Y)
    assert h.c == pytest.approx(c_over_a * A, rel=1e-13)
    assert h.u_a == pytest.approx(Y * (c_over_a * A) ** 3 / (6 * MU * A ** 2), rel=1e-13)
    assert h.sigma_theta(1.2 * A) - h.sigma_r(1.2 * A) == pytest.approx(Y, rel=1e-12)
    # independent numerical route (k = 0, tau_y = Y / sqrt 3)
    p_num, R_num, _ = integrate_equilibrium(A, h.u_a * A ** 2, MU, Y / math.sqrt(3), 0.0, 0.0,
                                            math.inf)
    assert p_num == pytest.approx(p_c, rel=1e-8)
    assert R_num == pytest.approx(h.c, rel=1e-6)
    # elastic below 2Y/3, matching Lame
    e = hill_cavity_expansion(A, 0.5 * Y, MU, Y)
    assert not e.plastic and e.c == A
    assert e.u_a == pytest.approx(cavity_wall_displacement_infinite(A, 0.5 * Y, MU), rel=1e-14)


def test_hill_finite_shell():
    Y, b = 2.0e6, 5 * A
    # elastic: compare with the compressible Lame formula at nu = 1/2
    p = 0.5 * Y
    e = hill_cavity_expansion(A, p, MU, Y, b=b)
    assert not e.plastic
    assert e.u_a == pytest.approx(lame_thick_sphere_wall(A, b, p, 3 * MU, 0.5), rel=1e-13)
    assert e.sigma_r(b) == pytest.approx(0.0, abs=1e-9 * p)
    # plastic: Hill's thick-shell relation for a chosen plastic radius
    cr = 2.0 * A
    p_c = 2 * Y * math.log(cr / A) + 2 * Y / 3 * (1 - (cr / b) ** 3)
    h = hill_cavity_expansion(A, p_c, MU, Y, b=b)
    assert h.c == pytest.approx(cr, rel=1e-12)
    assert h.sigma_r(b) == pytest.approx(0.0, abs=1e-9 * p_c)
    assert h.sigma_r(A) == pytest.approx(-p_c, rel=1e-13)
    # collapse load 2Y ln(b/a)
    assert h.limit_pressure == pytest.approx(2 * Y * math.log(b / A), rel=1e-14)
    # (p_lim - p_c ~ 3Y (1 - c/b)^2 near collapse)
    near = hill_cavity_expansion(A, h.limit_pressure * (1 - 1e-12), MU, Y, b=b)
    assert near.c == pytest.approx(b, rel=1e-5)
    with pytest.raises(ValueError):
        hill_cavity_expansion(A, h.limit_pressure * 1.01, MU, Y, b=b)
    with pytest.raises(ValueError):
        pressure_dependent_cavity_expansion(A, 1.0e9, MU, 1e6, 0.3, b=b)


def test_pressure_dependent_limit_and_elastic_limit():
    coh, k, p_inf, b = 1.0e6, 0.4, 1.0e6, 6 * A
    s = pressure_dependent_cavity_expansion(A, 2.0e6, MU, coh, k, p_inf=p_inf, b=b)
    # just above the elastic limit the plastic radius is ~a; just below the limit load ~b
    just = pressure_dependent_cavity_expansion(A, s.elastic_limit_pressure * (1 + 1e-9), MU,
                                               coh, k, p_inf=p_inf, b=b)
    assert just.plastic and just.c == pytest.approx(A, rel=1e-6)
    near = pressure_dependent_cavity_expansion(A, s.limit_pressure * (1 - 1e-10), MU, coh, k,
                                               p_inf=p_inf, b=b)
    assert near.c == pytest.approx(b, rel=1e-5)
    # limit load by direct integration of the fully plastic shell from b (sigma_r = -p_inf)
    sol = solve_ivp(lambda r, y: [2 * yield_deviator(y[0], coh, k) / r], (b, A), [-p_inf],
                    rtol=1e-12, atol=1e-6)
    assert s.limit_pressure == pytest.approx(-sol.y[0, -1], rel=1e-8)
    # the plastic radius grows monotonically with the cavity pressure
    ps = np.linspace(s.elastic_limit_pressure * 1.01, s.limit_pressure * 0.99, 40)
    cs = [pressure_dependent_cavity_expansion(A, p, MU, coh, k, p_inf=p_inf, b=b).c for p in ps]
    assert np.all(np.diff(cs) > 0)


# ------------------------------------------------------------------------------ ringing
def test_ringing_infinite_medium():
    assert cavity_ringing(A, MU, RHO) == pytest.approx(2 * math.sqrt(MU / RHO) / A, rel=1e-14)
    # large finite sphere tends to it
    assert cavity_ringing(A, MU, RHO, b=1e6 * A) == pytest.approx(
        2 * math.sqrt(MU / RHO) / A, rel=1e-5)


def test_ringing_minnaert_limit():
    """mu = 0 in an unbounded medium: Minnaert's bubble, omega^2 = 3 gamma p / (rho a^2)."""
    p, gam = 1.0e5, 1.4
    w = cavity_ringing(A, 0.0, 1000.0, p_gas=p, gamma=gam)
    assert w == pytest.approx(math.sqrt(3 * gam * p / 1000.0) / A, rel=1e-14)
    with pytest.raises(ValueError):
        cavity_ringing(A, MU, RHO, p_gas=p)


def test_ringing_thin_shell_limit():
    """b -> a: breathing mode of a thin sphere, omega^2 = 2E / (rho a^2 (1 - nu)) = 12 mu/(rho a^2)."""
    w = cavity_ringing(A, MU, RHO, b=A * (1 + 1e-6))
    assert w == pytest.approx(math.sqrt(12 * MU / RHO) / A, rel=1e-5)


@pytest.mark.parametrize("b,gas", [(math.inf, None), (3 * A, None), (3 * A, (2.0e6, 1.3))])
def test_ringing_stiffness_mass_by_quadrature(b, gas):
    """K and M from numerical quadrature of the energy densities of u = U a^2 / r^2 (strains
    from numerical differentiation) plus the gas stiffness from the adiabat p V^gamma = const."""
    U = 1.0
    u = lambda r: U * A ** 2 / r ** 2  # noqa: E731

    def energy_density(r):
        h = 1e-5 * r
        er = (u(r + h) - u(r - h)) / (2 * h)
        et = u(r) / r
        tr = er + 2 * et
        return MU * ((er - tr / 3) ** 2 + 2 * (et - tr / 3) ** 2)

    W, _ = quad(lambda r: energy_density(r) * 4 * math.pi * r ** 2, A, b, epsrel=1e-11)
    # kinetic energy T = (1/2) int rho v^2 dV for a unit wall velocity (v = u at U = 1)
    T, _ = quad(lambda r: 0.5 * RHO * u(r) ** 2 * 4 * math.pi * r ** 2, A, b, epsrel=1e-11)
    K_num, M_num = 2 * W / U ** 2, 2 * T / U ** 2
    kw = {}
    if gas:
        p0, gam = gas
        kw = dict(p_gas=p0, gamma=gam)
        pg = lambda x: p0 * (A / (A + x)) ** (3 * gam)  # noqa: E731  (adiabat, V ~ (a + x)^3)
        dx = 1e-6 * A
        K_num += -(pg(dx) - pg(-dx)) / (2 * dx) * 4 * math.pi * A ** 2
    K, M = cavity_radial_stiffness_and_mass(A, MU, RHO, b=b, **kw)
    assert K == pytest.approx(K_num, rel=1e-7)
    assert M == pytest.approx(M_num, rel=1e-9)
    assert cavity_ringing(A, MU, RHO, b=b, **kw) == pytest.approx(math.sqrt(K_num / M_num), rel=1e-7)


def test_ringing_from_momentum_balance():
    """Independent route: rho f'' int_a^b dr/r^2 = p_wall + int 2 (sigma_r - sigma_theta)/r dr
    (integrated radial momentum, sigma_r(b) = 0) with sigma_r - sigma_theta = 2 mu (e_r - e_t)."""
    b = 4 * A
    f = 1.0                                     # u = f / r^2
    mass, _ = quad(lambda r: RHO / r ** 2, A, b)
    stiff, _ = quad(lambda r: -2 * 2 * MU * (-2 * f / r ** 3 - f / r ** 3) / r, A, b)
    assert cavity_ringing(A, MU, RHO, b=b) == pytest.approx(math.sqrt(stiff / mass), rel=1e-10)


@pytest.mark.parametrize("b", [math.inf, 2.5 * A])
def test_suddenly_pressurised_cavity(b):
    dp = 1.0e6
    s = suddenly_pressurised_cavity(A, MU, RHO, dp, b=b)
    # static displacement against Lame (nu = 1/2) and p a / (4 mu)
    assert s.U_s == pytest.approx(lame_thick_sphere_wall(A, b, dp, 3 * MU, 0.5), rel=1e-13)
    if math.isinf(b):
        assert s.U_s == pytest.approx(dp * A / (4 * MU), rel=1e-14)
    # energy consistency: strain energy at rest = half the work of the static load
    F = dp * 4 * math.pi * A ** 2
    assert 0.5 * s.K * s.U_s ** 2 == pytest.approx(0.5 * F * s.U_s, rel=1e-13)
    # history against numerical integration of M U'' + K U = F
    t_end = 2.5 * s.period
    num = solve_ivp(lambda t, y: [y[1], (F - s.K * y[0]) / s.M], (0, t_end), [0.0, 0.0],
                    method="DOP853", rtol=1e-11, atol=1e-14 * s.U_s, dense_output=True)
    t = np.linspace(0, t_end, 50)
    assert np.allclose(s.U(t), num.sol(t)[0], rtol=0, atol=1e-8 * s.U_s)
    assert np.allclose(s.velocity(t), num.sol(t)[1], rtol=0, atol=1e-8 * s.U_s * s.omega)
    # energy balance along the motion: T + W = work of the constant load
    Ut, Vt = s.U(t), s.velocity(t)
    assert np.allclose(0.5 * s.M * Vt ** 2 + 0.5 * s.K * Ut ** 2, F * Ut, rtol=0,
                       atol=1e-12 * F * s.U_s)
    assert s.U(s.period / 2) == pytest.approx(2 * s.U_s, rel=1e-13)
    assert s.U(-1.0) == 0.0
