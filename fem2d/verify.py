"""Verification benchmarks of the finite-element core against known answers.

    python -m fem2d.verify [--resolution fast|fine] [--only NAME ...] [--json]

Each benchmark runs the solver on a problem with a closed-form (or 1-D exact) answer from
fem2d.references and prints the error against it:

- shell:        a pressurised elastic thick shell against Lame's incompressible solution;
- deep-cavity:  a pressurised elastic cavity at depth 10 a under a free surface: the wall
  displacement against the infinite-medium value p a / (4 mu) (0.5%), the uplift above it
  against Mogi's incompressible point source p a^3 / (2 mu d^2) (1%);
- hill:         Hill's elastic-perfectly-plastic cavity expansion (k = 0) in a thick shell,
  plastic radius 2 a: the wall displacement (1% at the fine resolution);
- coulomb:      the same with the pressure-dependent yield sqrt(J2) <= c + k p (k = 0.3) and an
  initial pressure, against the closed form, itself checked against an ODE integration;
- gravity:      a block under its own weight and the ambient pressure, lithostatic at the
  start, stepped 100 times with inertia: it must stay at rest;
- ringing:      a gas-filled spherical cavity in an elastic shell released from rest: the
  frequency against the analytic one (2%), the total energy (kinetic + elastic + gas) conserved
  (1%) by the undamped trapezoidal rule, and the medium's volume per step (1e-6).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

from . import references as ref
from .mesh import RayMeshSpec, annulus_mesh, block_mesh, ray_mesh
from .stepper import Material, Setup, Simulation, dof_positions

RESOLUTIONS = ("fast", "fine")


def _result(name, quantity, reference, value, tolerance, resolution, dofs, wall, note=""):
    rel = abs(value - reference) / abs(reference) if reference != 0 else abs(value)
    return dict(name=name, quantity=quantity, reference=float(reference), value=float(value),
                rel_error=float(rel), tolerance=float(tolerance), passed=bool(rel <= tolerance),
                resolution=resolution, dofs=int(dofs), wall_time=float(wall), note=note)


def _wall_radial_displacement(sim, centre=(0.0, 0.0), boundary="cavity"):
    """Mean radial displacement of a spherical boundary, weighted by its area (sin theta)."""
    st = sim.state
    ub = st.space.ub
    X = dof_positions(st.space)
    U = X - st.X0
    d = ub.get_dofs(boundary)
    cr, cz = d.all("u^1"), d.all("u^2")
    rr, zz = st.X0[cr] - centre[0], st.X0[cz] - centre[1]
    R = np.hypot(rr, zz)
    ur = (U[cr] * rr + U[cz] * zz) / R
    th = np.arctan2(rr, zz)
    o = np.argsort(th)
    w = np.sin(th[o])
    return float(np.trapezoid(ur[o] * w, th[o]) / np.trapezoid(w, th[o])), ur


def _dofs(sim):
    return sim.state.space.ub.N + sim.state.space.pb.N


# --------------------------------------------------------------------------- benchmarks


def deep_cavity(resolution="fast"):
    a, d, mu, p = 1.0, 10.0, 1.0, 1e-4
    n = {"fast": (24, 10, 24), "fine": (48, 20, 48)}[resolution]
    Rf = 12.0 * d
    spec = RayMeshSpec(H=d, a=a, Rf=Rf, n_theta_up=n[0], n_theta_down=n[1], n_r=n[2], max_growth=1.3)
    mesh = ray_mesh(spec).quadratic()
    t0 = time.perf_counter()
    su = Setup(Material(1.0, mu, 1e9, 0.0), pressures={"cavity": p, "surface": 0.0}, fixed=("far",),
               dynamic=False)
    sim = Simulation(mesh, su)
    sim.step(1.0)
    wall = time.perf_counter() - t0
    u_wall, _ = _wall_radial_displacement(sim, centre=(0.0, -d))
    st = sim.state
    X = dof_positions(st.space)
    ub = st.space.ub
    top = ub.get_dofs("surface").all("u^2")
    on_axis = top[np.argmin(np.abs(ub.doflocs[0, top]))]          # the surface node at r = 0
    uplift = float(X[on_axis] - st.X0[on_axis])
    return [
        _result("deep-cavity", "wall displacement / (p a / 4 mu)", ref.cavity_wall_displacement_infinite(a, p, mu),
                u_wall, 0.005, resolution, _dofs(sim), wall, f"d/a = {d:g}, far boundary fixed at {Rf:g} a"),
        _result("deep-cavity", "uplift on the axis / Mogi", float(ref.mogi_uplift_incompressible(a, d, p, mu, 0.0)),
                uplift, 0.01, resolution, _dofs(sim), wall, "Mogi's point source is exact to (a/d)^3"),
    ]


def shell(resolution="fast"):
    """The elastic thick shell b = 20 a under a cavity pressure (Lame, incompressible)."""
    a, b, mu, pc = 1.0, 20.0, 1.0, 1e-6
    mesh = annulus_mesh(a, b, *_shell(resolution))
    t0 = time.perf_counter()
    su = Setup(Material(1.0, mu, 1e9, 0.0), pressures={"cavity": pc, "far": 0.0}, dynamic=False, pin_z=(b, 0.0))
    sim = Simulation(mesh, su)
    sim.step(1.0)
    u, _ = _wall_radial_displacement(sim)
    K, _M = ref.cavity_radial_stiffness_and_mass(a, mu, 1.0, b=b)
    return [_result("shell", "elastic wall displacement (b = 20 a)", 4 * math.pi * a ** 2 * pc / K, u, 1e-3,
                    resolution, _dofs(sim), time.perf_counter() - t0, "incompressible Lame shell")]


SHELL_MESHES = {"fast": (12, 24), "medium": (24, 48), "fine": (48, 96)}


def _shell(resolution):
    """The annulus mesh (n_r, n_theta) of the cavity benchmarks: a named resolution, or the
    pair itself (benchmarks/fem2d_plastic_series.py refines through it)."""
    return tuple(resolution) if isinstance(resolution, (tuple, list)) else SHELL_MESHES[resolution]


def hill(resolution="fast", nsteps=10):
    # tau_y / mu small: the solver is finite-strain, the reference small-strain; the wall's area
    # grows by 2 u / a, which moves u(a) by about 3 x that (c^3 and c ~ exp(p_c / 2 Y))
    a, b, mu, tau_y = 1.0, 20.0, 1.0, 1e-5
    Y = math.sqrt(3.0) * tau_y
    pc = 2 * Y * math.log(2.0) + 2 * Y / 3 * (1 - 8 / b ** 3)      # plastic radius 2 a
    exact = ref.hill_cavity_expansion(a, pc, mu, Y, b=b)
    mesh = annulus_mesh(a, b, *_shell(resolution))
    t0 = time.perf_counter()
    su = Setup(Material(1.0, mu, tau_y, 0.0), pressures={"cavity": lambda t: pc * t, "far": 0.0},
               dynamic=False, pin_z=(b, 0.0))
    sim = Simulation(mesh, su)
    for _ in range(nsteps):
        sim.step(1.0 / nsteps)
    u, _ = _wall_radial_displacement(sim)
    tol = 0.01 if resolution == "fine" else 0.05
    return [_result("hill", "wall displacement (k = 0, plastic radius 2a)", exact.u_a, u, tol, resolution,
                    _dofs(sim), time.perf_counter() - t0, f"b = {b:g} a, tau_y / mu = {tau_y:g}, {nsteps} load steps")]


def coulomb(resolution="fast", nsteps=10):
    a, b, mu, c, k, pinf = 1.0, 20.0, 1.0, 1e-5, 0.3, 1e-5
    pc = pinf + 2.5e-5
    exact = ref.pressure_dependent_cavity_expansion(a, pc, mu, c, k, p_inf=pinf, b=b)
    mesh = annulus_mesh(a, b, *_shell(resolution))
    t0 = time.perf_counter()
    su = Setup(Material(1.0, mu, c, k), pressures={"cavity": lambda t: pinf + (pc - pinf) * t, "far": pinf},
               dynamic=False, pin_z=(b, 0.0), lithostatic=(pinf, 0.0))
    sim = Simulation(mesh, su)
    for _ in range(nsteps):
        sim.step(1.0 / nsteps)
    u, _ = _wall_radial_displacement(sim)
    tol = 0.01 if resolution == "fine" else 0.05
    return [_result("coulomb", f"wall displacement (k = {k:g}, plastic radius {exact.c:.3f} a)", exact.u_a, u, tol,
                    resolution, _dofs(sim), time.perf_counter() - t0,
                    "closed form of fem2d.references, checked there against an ODE integration")]


def gravity(resolution="fast", nsteps=100):
    rho, g, p2 = 1900.0, 9.81, 1e5
    n = {"fast": (4, 8), "fine": (16, 32)}[resolution]
    mesh = block_mesh(10.0, 20.0, *n)
    t0 = time.perf_counter()
    su = Setup(Material(rho, 1e8, 1e5, 0.6), gravity=g, pressures={"surface": p2}, fixed=("far",),
               lithostatic=(p2, 0.0), dynamic=True)
    sim = Simulation(mesh, su)
    dt = 1e-3
    vmax = 0.0
    for _ in range(nsteps):
        sim.step(dt)
        vmax = max(vmax, float(np.max(np.abs(sim.state.v))))
    scale = g * dt * nsteps               # the speed of free fall over the run
    return [_result("gravity", "max |v| / (g t) at rest over 100 steps", 0.0, vmax / scale, 1e-9, resolution,
                    _dofs(sim), time.perf_counter() - t0, "lithostatic start, ambient pressure on the top")]


def ringing(resolution="fast"):
    a, b, mu, rho, p0, gam = 1.0, 4.0, 1.0, 1.0, 1e-3, 1.4
    n = {"fast": (6, 12), "fine": (16, 32)}[resolution]
    mesh = annulus_mesh(a, b, *n)
    # released from rest: the gas pressure p0 acts on an unstressed shell
    omega = ref.cavity_ringing(a, mu, rho, b=b, p_gas=p0, gamma=gam)
    T = 2 * math.pi / omega
    nper = {"fast": 40, "fine": 100}[resolution]
    dt = T / nper
    t0 = time.perf_counter()
    su = Setup(Material(rho, mu, 1e9, 0.0), gas=("cavity", p0, gam), pressures={"far": 0.0},
               dynamic=True, pin_z=(b, 0.0))
    sim = Simulation(mesh, su)
    E0 = None
    us, ts, Es, dvol, kes = [], [], [], [], []
    vol0 = sim.state.space.volume()
    for i in range(int(2.5 * nper)):
        v_before = sim.state.space.volume()
        sim.step(dt)
        dvol.append(abs(sim.state.space.volume() - v_before) / vol0)
        u, _ = _wall_radial_displacement(sim)
        e = sim.energies()
        gas_energy = sim.state.p1 * sim.state.V1 / (gam - 1)
        E = e["kinetic"] + e["elastic"] + gas_energy - e["ambient_work"]
        if E0 is None:
            E0 = p0 * sim.state.V1_0 / (gam - 1)
        us.append(u)
        ts.append(sim.state.t)
        Es.append(E)
        kes.append(e["kinetic"])
    us, ts, Es = np.array(us), np.array(ts), np.array(Es)
    # period from the up-crossings of the mean
    x = us - 0.5 * (us.max() + us.min())
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    tc = ts[up] - x[up] * (ts[up + 1] - ts[up]) / (x[up + 1] - x[up])
    T_num = float(np.mean(np.diff(tc))) if tc.size > 1 else float("nan")
    wall = time.perf_counter() - t0
    dE = float(np.max(np.abs(Es - E0)))
    Ekin_scale = float(np.max(kes))        # the energy exchanged in the oscillation
    return [
        _result("ringing", "period", T, T_num, 0.02, resolution, _dofs(sim), wall,
                f"b = {b:g} a, gas p0 / mu = {p0:g}, {nper} steps a period"),
        _result("ringing", "total energy drift / energy exchanged", 0.0, dE / Ekin_scale, 0.01, resolution,
                _dofs(sim), wall, "kinetic + elastic + gas, trapezoidal rule (no damping)"),
        _result("ringing", "largest volume change of the medium in a step", 0.0, max(dvol), 1e-6, resolution,
                _dofs(sim), wall, "relative to its volume"),
    ]


def energy(resolution="fast"):
    """A gas cavity bursting into a yielding shell under gravity, undamped: the budget
    kinetic + elastic + gas + gravity + plastic dissipation stays constant."""
    a, b, mu, rho, p0, gam, g = 1.0, 4.0, 1.0, 1.0, 4e-3, 1.4, 1e-4
    n = {"fast": (6, 12), "fine": (16, 32)}[resolution]
    mesh = annulus_mesh(a, b, *n)
    T = 2 * math.pi / ref.cavity_ringing(a, mu, rho, b=b, p_gas=p0, gamma=gam)
    nper = {"fast": 40, "fine": 100}[resolution]
    dt = T / nper
    t0 = time.perf_counter()
    su = Setup(Material(rho, mu, 2e-4, 0.3), gas=("cavity", p0, gam), pressures={"far": 0.0}, gravity=g,
               dynamic=True, pin_z=(b, 0.0))
    sim = Simulation(mesh, su)
    E0 = p0 * sim.state.V1_0 / (gam - 1)
    vol0 = sim.state.space.volume()
    drift, kes, dvol = [], [], []
    for _ in range(2 * nper):
        v_before = sim.state.space.volume()
        sim.step(dt)
        dvol.append(abs(sim.state.space.volume() - v_before) / vol0)
        e = sim.energies()
        E = (e["kinetic"] + e["elastic"] + sim.state.p1 * sim.state.V1 / (gam - 1) + e["gravity"]
             + e["plastic"] - e["ambient_work"])
        drift.append(E - E0)
        kes.append(e["kinetic"])
    wall = time.perf_counter() - t0
    scale = max(kes)
    plast = sim.energies()["plastic"]
    return [
        _result("energy", "budget drift / energy exchanged (plastic, gravity)", 0.0, max(np.abs(drift)) / scale,
                0.01, resolution, _dofs(sim), wall,
                f"plastic dissipation {plast / scale:.2f} of the kinetic maximum; trapezoidal rule"),
        _result("energy", "largest volume change of the medium in a step", 0.0, max(dvol), 1e-6, resolution,
                _dofs(sim), wall, "relative to its volume"),
    ]


BENCHMARKS = {"deep-cavity": deep_cavity, "shell": shell, "hill": hill, "coulomb": coulomb, "gravity": gravity,
              "ringing": ringing, "energy": energy}


def hill_convergence(levels=("fast", "medium", "fine"), echo=print):
    """Hill's benchmark on successively halved meshes: errors and the observed order."""
    rows = [hill(lv)[0] for lv in levels]
    errs = np.array([r["rel_error"] for r in rows])
    orders = np.log(errs[:-1] / errs[1:]) / np.log(2.0)
    for r, o in zip(rows, list(orders) + [float("nan")]):
        echo(f"hill {r['resolution']:7s} {r['dofs']:7d} dofs  error {r['rel_error']:.3e}  "
             f"order to the next {o:.2f}  {r['wall_time']:.1f} s")
    return rows, orders


def run(resolution="fast", only=None, echo=print):
    out = []
    for name, fn in BENCHMARKS.items():
        if only and name not in only:
            continue
        rows = fn(resolution)
        out.extend(rows)
        for r in rows:
            echo(f"{r['name']:12s} {r['quantity']:52s} ref {r['reference']:11.5g} got {r['value']:11.5g} "
                 f"err {r['rel_error']:9.2e} tol {r['tolerance']:7.1e} {'ok  ' if r['passed'] else 'FAIL'} "
                 f"{r['dofs']:7d} dofs {r['wall_time']:7.1f} s")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m fem2d.verify", description="fem2d verification benchmarks")
    ap.add_argument("--resolution", choices=RESOLUTIONS, default="fast")
    ap.add_argument("--only", nargs="*", choices=list(BENCHMARKS), default=None)
    ap.add_argument("--json", action="store_true", help="print a JSON list of the results")
    ap.add_argument("--convergence", action="store_true", help="Hill's benchmark on three meshes, with the order")
    ap.add_argument("--markdown", action="store_true", help="print the results as a markdown table")
    a = ap.parse_args(argv)
    if a.convergence:
        hill_convergence()
        return 0
    rows = run(a.resolution, a.only, echo=(lambda s: None) if (a.json or a.markdown) else print)
    if a.markdown:
        print("| benchmark | quantity | reference | value | error | bound | DOFs | wall time |")
        print("|---|---|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['name']} | {r['quantity']} | {r['reference']:.5g} | {r['value']:.5g} | {r['rel_error']:.2e} | "
                  f"{r['tolerance']:.0e} | {r['dofs']} | {r['wall_time']:.1f} s |")
    if a.json:
        print(json.dumps([{k: r[k] for k in ("name", "quantity", "reference", "value", "rel_error", "tolerance",
                                             "passed", "resolution", "dofs", "wall_time", "note")} for r in rows],
                         indent=2))
    return 0 if all(r["passed"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
