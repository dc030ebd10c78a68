"""The radial model: scene -> state arrays -> the jitted kernel -> the ballistic stage -> result.

``solve(scene, cells=200)`` computes the dome stage of Guzhov & Korotkov (1975) on ``cells``
intervals in theta over [0, theta0] and the crater that follows. Only what is asked for is
computed and kept: histories, dome profiles, snapshots for VTK and the heap are off unless
requested.
"""
from __future__ import annotations

import dataclasses
import functools
import math
import time as _time

import numpy as np

from . import equations as eq
from . import kernel as K
from .ballistics import ballistic_stage
from .scene import Scene, SceneError, load_scene

__all__ = ["solve", "RadialResult", "Profile", "OUTCOMES", "HISTORY_FIELDS", "SolverOptionError", "VERIFIED_CELLS"]

# the resolutions whose answers are verified (docs/limits.md, "Resolution": 10 and 20 cells
# within 5.1% and 8.3% of 5000 cells; 2 cells give sand-404 a camouflet, 3 cells half its R+);
# the command line refuses others, solve() runs them with a note
VERIFIED_CELLS = (10, 5000)

OUTCOMES = {
    "ejection": "the dome reached the breakdown rise and material was thrown out (R+ > 0)",
    "fallback": "the dome reached the breakdown rise but no material passes (5.1): R+ = 0",
    "camouflet": "the dome stopped rising before breakdown: no ejection, R+ = 0",
    "timeout": "the dome was still rising below the breakdown rise at max_time: R+ = 0",
    "step_limit": "max_steps were taken before breakdown: R+ = 0",
    "failed": "a non-physical state (cavity radius <= 0 or a non-finite number): R+ = 0",
}

HISTORY_FIELDS = {
    "time": "s", "apex_rise": "m", "apex_velocity": "m/s", "cavity_pressure": "Pa",
    "cavity_volume": "m^3", "kinetic_energy": "J", "field_kinetic_energy": "J",
    "gravity_energy": "J", "friction_work": "J", "tangential_force_work": "J",
    "shear_elastic_energy": "J", "plastic_dissipation": "J", "plastic_fraction": "1", "dt": "s",
    "gas_energy": "J", "gas_work": "J", "ambient_work": "J",
}


class SolverOptionError(ValueError):
    """An option of solve() out of its allowed range."""


@dataclasses.dataclass
class Profile:
    """The ground surface at one moment: x (from the axis) and z (above the original ground)."""

    time: float
    rise: float          # apex rise at that moment [m]
    label: str           # e.g. "H/3" or "t=0.01"
    x: np.ndarray
    z: np.ndarray


@dataclasses.dataclass
class RadialResult:
    """Plain data: floats and numpy arrays (SI units)."""

    outcome: str
    crater_radius: float           # R+ = H tan(theta+)
    crater_radius_final: float     # after the slope correction
    breakdown_time: float          # end of the dome stage (breakdown, or the stop of a camouflet)
    apex_velocity: float           # surface velocity on the axis at that time
    apex_rise: float
    theta_plus: float              # rad
    cells: int
    steps: int
    wall_time: float
    cavity_pressure: float         # p1 at the end of the dome stage
    cavity_volume: float
    theta: np.ndarray              # nodes [rad]
    state: dict                    # final per-ray state: r1, r2, r0, v0, tau0 (half nodes), mass
    flight_distance: np.ndarray | None = None   # L(theta) at the nodes (NaN: not thrown out)
    ejected: np.ndarray | None = None
    ejected_mass: float = 0.0
    slope_corrected: bool = False
    history: dict | None = None
    profiles: list = dataclasses.field(default_factory=list)
    frames: list = dataclasses.field(default_factory=list)   # (time, state dict)
    heap_x: np.ndarray | None = None
    heap_h: np.ndarray | None = None
    heap_edges: np.ndarray | None = None
    notes: list = dataclasses.field(default_factory=list)
    scene: Scene | None = None

    def metrics(self) -> dict:
        """The contract's metrics.json block for this model."""
        return {"outcome": self.outcome, "crater_radius": float(self.crater_radius),
                "crater_radius_final": float(self.crater_radius_final),
                "breakdown_time": float(self.breakdown_time),
                "apex_velocity": float(self.apex_velocity), "cells": int(self.cells),
                "wall_time": float(self.wall_time), "steps": int(self.steps),
                "theta_plus_deg": math.degrees(self.theta_plus), "apex_rise": float(self.apex_rise)}

    def summary(self) -> str:
        H = self.scene["charge.depth"] if self.scene is not None else float("nan")
        lines = [
            f"radial model, {self.cells} cells: outcome {self.outcome}",
            f"  R+ (intermediate crater radius)  {self.crater_radius:.4g} m  (R+/H = {self.crater_radius / H:.4g})",
            f"  final crater radius (slope)      {self.crater_radius_final:.4g} m",
            f"  breakdown time                   {self.breakdown_time:.4g} s",
            f"  apex velocity at breakdown       {self.apex_velocity:.4g} m/s",
            f"  steps / wall time                {self.steps} / " + (
                f"{self.wall_time * 1e3:.3g} ms" if self.wall_time < 1 else f"{self.wall_time:.3g} s"),
        ]
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


def cfl_limit(visc: float) -> float:
    """Largest stable Courant number of the scheme with numerical viscosity ``visc``.

    Leapfrog with the viscous stress taken at the half step is stable for
    about cfl <= sqrt(1 + 4 visc^2) - 2 visc on a uniform grid; the light node on the axis
    lowers that (measured at 6400 cells: benchmarks/radial_scheme_study.py); 0.85 x the
    formula is allowed."""
    return 0.85 * (math.sqrt(1.0 + 4.0 * visc * visc) - 2.0 * visc)


def _check_options(cells, cfl, motion, max_steps, visc, hyper=0.0):
    if isinstance(cells, bool) or not isinstance(cells, (int, np.integer)) or not 2 <= cells <= 10**6:
        raise SolverOptionError(f"cells = {cells!r}: it must be an integer from 2 to 1000000")
    if not (isinstance(visc, (int, float)) and 0 <= visc <= 0.5):
        raise SolverOptionError(f"visc = {visc!r}: it must be a number in [0, 0.5]")
    if not (isinstance(hyper, (int, float)) and 0 <= hyper <= 2):     # stability measured to 2 (table 3b)
        raise SolverOptionError(f"hyper = {hyper!r}: it must be a number in [0, 2]")
    if not (isinstance(cfl, (int, float)) and 0 < cfl <= cfl_limit(visc)):
        raise SolverOptionError(f"cfl = {cfl!r}: it must be a number in (0, {cfl_limit(visc):.3f}] "
                                f"(the stability limit with visc = {visc:g})")
    if not (isinstance(motion, (int, float)) and 0 < motion <= 0.1):
        raise SolverOptionError(f"motion = {motion!r}: it must be a number in (0, 0.1]")
    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
        raise SolverOptionError(f"max_steps = {max_steps!r}: it must be a positive integer")


def solve(scene, cells: int = 200, *, history: bool = False, profiles: bool = False,
          profile_rises=(1 / 6, 1 / 3, 1 / 2), profile_times=(), frame_times=(),
          heap: bool = False, heap_bins: int = 400, cfl: float = 0.75, motion: float = 0.003, visc: float = 0.05, hyper: float = 0.6, grid: str = "wave",
          max_steps: int = 20_000_000) -> RadialResult:
    """Run the radial model on a scene (a Scene, a shipped scene's name or a path).

    cells: intervals in theta over [0, theta0]. history: keep the time histories.
    profiles: keep the surface at apex rises ``profile_rises`` (fractions of H; those above
    the breakdown rise are never reached) and at ``profile_times`` [s]. frame_times: keep the
    whole per-ray state at these times (for VTK). heap: compute the ejecta heap h(x).
    cfl: Courant number of the CFL limit (3.10); motion: largest move of the cavity wall in
    one step as a fraction of H. visc: numerical viscosity of elastic ringing, held to the
    Coulomb limit; hyper: grid-scale viscosity where the medium yields (docs/theory.md,
    "The scheme").
    """
    t_start = _time.perf_counter()
    scene = load_scene(scene)
    _check_options(cells, cfl, motion, max_steps, visc, hyper)
    if grid not in GRIDS:
        raise SolverOptionError(f"grid = {grid!r}: it must be one of {', '.join(GRIDS)}")
    v = scene.values
    H, r1_0, R = v["charge.depth"], v["charge.cavity_radius"], v["charge.charge_radius"]
    rho, mu, c, k = v["medium.density"], v["medium.shear_modulus"], v["medium.cohesion"], v["medium.friction"]
    p2, g = v["ambient.pressure"], v["ambient.gravity"]
    gamma, E = v["charge.gamma"], v["charge.energy"]
    alpha, beta = v["charge.kinetic_fraction"], v["charge.gas_fraction"]
    theta0 = math.radians(v["model.theta_max_deg"])
    p1_0 = v["charge.cavity_pressure"]
    if p1_0 is None:
        p1_0 = float(eq.initial_cavity_pressure(gamma, beta, E, r1_0))     # section 4

    N = int(cells)
    n = N + 1
    theta = _grid(theta0, N, grid)
    dth = np.diff(theta)                                                   # theta_{j+1} - theta_j
    half = np.concatenate((0.5 * (theta[1:] + theta[:-1]), [theta0]))     # theta_{i+1/2}
    lower = np.concatenate(([0.0], half[:-1]))                             # theta_{i-1/2}
    dc = np.cos(lower) - np.cos(half)
    M = eq.initial_volume_factor(H, theta, R)                              # section 4, (2.6)
    if not np.all(np.isfinite(M)) or np.any(M <= 0):
        raise SceneError(f"{scene.path}: the initial ray volumes are not positive and finite "
                         "(check charge.depth, charge.charge_radius and model.theta_max_deg).")
    r1 = np.full(n, r1_0)
    r2 = np.cbrt(r1 ** 3 + M)
    wm = 2.0 * math.pi * rho * M * dc / 3.0                                # cone masses
    inv_rho_M = 1.0 / (rho * M)
    ftau = 1.5 / (rho * M * dc)
    gcos = g * np.cos(theta)
    sin_half = np.sin(half)
    # volume of the medium between neighbouring rays (for the plastic dissipation)
    vol_half = np.zeros(n)
    vol_half[:N] = 2.0 * math.pi / 3.0 * 0.5 * (M[:-1] + M[1:]) * (np.cos(theta[:-1]) - np.cos(theta[1:]))

    v0 = np.zeros(n)
    if alpha > 0:
        v0[:N] = eq.initial_velocity(r1[:N], r2[:N], M[:N], alpha, E, rho)  # (4.1)
    V_fixed = 2.0 * math.pi / 3.0 * r1_0 ** 3 * (1.0 + math.cos(theta0))
    V1_0 = V_fixed + 2.0 * math.pi / 3.0 * float(np.sum(r1 ** 3 * dc))

    has_tau = (c > 0.0 or k > 0.0)
    has_g = g > 0.0
    # the first step: the cavity wall moves by about motion * H
    S = eq.sum_squares(r1, r2)
    a0 = eq.accel_pressure(p1_0, p2, S, inv_rho_M) - gcos
    scale = S / (3.0 * r1 * r1)
    v1 = np.abs(v0 * scale)[:N]
    a1 = np.abs(a0 * scale)[:N]
    lim = motion * H
    dts = 2.0 * lim / (v1 + np.sqrt(v1 * v1 + 2.0 * a1 * lim) + 1e-300)
    dt_first = float(np.min(dts))
    t_char = max(H * math.sqrt(rho / p1_0), math.sqrt(H / g) if g > 0 else 0.0)
    if not math.isfinite(dt_first) or dt_first <= 0:
        dt_first = 1e-3 * t_char
    t_max = v["model.max_time"] or 40.0 * t_char
    rise_break = v["model.breakdown_rise"] * H

    # buffers
    r1s = np.zeros((2, n)); r1s[0] = r1
    r2s = np.zeros((2, n)); r2s[0] = r2
    vs = np.zeros((2, n)); vs[0] = v0
    taus = np.zeros((2, n))
    levels = np.array(sorted(f * H for f in profile_rises), float) if profiles else np.zeros(0)
    ptimes = sorted(set(float(t) for t in profile_times)) if profiles else []
    ftimes = sorted(set(float(t) for t in frame_times))
    tlev = np.array(sorted(set(ptimes) | set(ftimes)), float)
    if np.any(~np.isfinite(tlev)) or np.any(tlev < 0):
        raise SolverOptionError("profile_times and frame_times must be finite times >= 0")
    rise_out = np.zeros((levels.size, 4, n))
    rise_time = np.zeros(levels.size)
    time_out = np.zeros((tlev.size, 4, n))
    hist = np.zeros((8192 if history else 1, K.N_HIST))
    final = np.zeros((4, n))
    scal = np.zeros(9)

    work = np.zeros((K.N_WORK, n + 1))
    fs = np.zeros(K.N_FS)
    ist = np.zeros(K.N_IST, np.int64)
    # the kernel returns to Python every CHUNK_WORK / n steps (a few tens of ms at most), so
    # that Ctrl-C and SIGTERM reach a long solve; the answer is the same to the bit
    budget = max(64, CHUNK_WORK // n)
    status = K.RUNNING
    while status == K.RUNNING:
        status = K.run_dome(r1s, r2s, vs, taus, M, inv_rho_M, ftau, gcos, dc, wm, sin_half, dth, vol_half,
                            p1_0, V1_0, V_fixed, gamma, p2, rho, mu, c, k, H, rise_break, t_max,
                            int(max_steps), float(cfl), float(motion), dt_first, float(visc), float(hyper), has_tau,
                            has_g, levels, rise_out, rise_time, tlev, time_out, hist, history, final, scal,
                            work, fs, ist, budget)

    t_end, p1_end, V1_end, rise_end, vapex_end, steps, hrows, nrise, nheld = scal
    r1f, r2f, vf, tauf = final
    r0f = eq.centre_of_mass(r1f, r2f)
    notes = []
    state = {"r1": r1f.copy(), "r2": r2f.copy(), "r0": r0f, "v0": vf.copy(), "tau0": tauf[:N].copy(),
             "mass": wm.copy(), "theta_half": half[:N].copy()}
    word = {K.BREAKDOWN: "ejection", K.STOPPED: "camouflet", K.TIMEOUT: "timeout",
            K.STEP_LIMIT: "step_limit", K.FAILED: "failed"}[status]
    res = RadialResult(outcome=word, crater_radius=0.0, crater_radius_final=0.0,
                       breakdown_time=float(t_end), apex_velocity=float(vapex_end),
                       apex_rise=float(rise_end), theta_plus=0.0, cells=N, steps=int(steps),
                       wall_time=0.0, cavity_pressure=float(p1_end), cavity_volume=float(V1_end),
                       theta=theta, state=state, scene=scene, notes=notes)
    if status == K.BREAKDOWN:
        st, ct = np.sin(theta), np.cos(theta)
        b = ballistic_stage(theta, r0f * st, r0f * ct - H, vf * st, vf * ct, wm, H=H, g=g,
                            friction=k, rho1=v["medium.heap_density"], heap=heap, heap_bins=heap_bins)
        res.flight_distance = b.flight_distance
        res.ejected = b.ejected
        res.theta_plus = b.theta_plus
        res.crater_radius = b.crater_radius
        res.crater_radius_final = b.crater_radius_final
        res.slope_corrected = b.slope_corrected
        res.ejected_mass = b.ejected_mass
        res.heap_x, res.heap_h, res.heap_edges = b.heap_x, b.heap_h, b.heap_edges
        if b.theta_plus <= 0.0:
            res.outcome = "fallback"
        if k <= 0.0 and b.theta_plus > 0.0:
            notes.append("no friction (k = 0): no slope stands, the slope correction is not applied")
        if b.theta_plus >= theta0 * (1 - 1e-9) or b.theta_plus > theta[-2]:
            notes.append("theta+ reached the edge of the moving region theta0: R+ is set by theta0")
    if not VERIFIED_CELLS[0] <= N <= VERIFIED_CELLS[1]:
        notes.append(f"{N} cells is outside the verified range {VERIFIED_CELLS[0]} to {VERIFIED_CELLS[1]} "
                     "(docs/limits.md, 'Resolution'): the numbers are not vouched for")
    if nheld > 0:
        notes.append(f"the cavity wall was held at {K.FLOOR:g} r1(0) on some rays in {int(nheld)} steps "
                     "(long rays falling back: outside the model's validity, docs/limits.md)")
    if status == K.TIMEOUT:
        notes.append(f"max_time = {t_max:.4g} s reached before breakdown")
    elif status == K.STEP_LIMIT:
        notes.append(f"max_steps = {max_steps} reached before breakdown")
    elif status == K.FAILED:
        notes.append("the state became non-physical (see docs/limits.md)")

    if history:
        h = hist[: int(hrows)]
        hd = {name: h[:, col].copy() for name, col in (
            ("time", K.H_T), ("apex_rise", K.H_RISE), ("apex_velocity", K.H_VAPEX),
            ("cavity_pressure", K.H_P1), ("cavity_volume", K.H_V1), ("kinetic_energy", K.H_KE),
            ("field_kinetic_energy", K.H_KEFIELD), ("gravity_energy", K.H_PEG),
            ("tangential_force_work", K.H_WTAU), ("plastic_fraction", K.H_PLASTIC), ("dt", K.H_DT),
            ("plastic_dissipation", K.H_DPLAST), ("shear_elastic_energy", K.H_EEL))}
        # the work of friction: the stress power of tau0 on the shear of the medium (3.7),
        # stored elastically or dissipated by the Coulomb limit (3.8); never negative
        hd["friction_work"] = hd["shear_elastic_energy"] + hd["plastic_dissipation"]
        hd["gas_energy"] = hd["cavity_pressure"] * hd["cavity_volume"] / (gamma - 1.0)
        hd["gas_work"] = hd["gas_energy"][0] - hd["gas_energy"]            # adiabatic, exact
        hd["ambient_work"] = p2 * (hd["cavity_volume"] - hd["cavity_volume"][0])
        hd["gravity_energy"] = hd["gravity_energy"] - hd["gravity_energy"][0]
        res.history = hd
    if profiles:
        labels = {1 / 6: "H/6", 1 / 3: "H/3", 1 / 2: "H/2"}
        for kk in range(int(nrise)):
            f = sorted(profile_rises)[kk]
            lab = next((s for fr, s in labels.items() if abs(fr - f) < 1e-12), f"{f:g}H")
            res.profiles.append(_profile(theta, rise_out[kk], H, rise_time[kk], lab))
        for kk, tt in enumerate(tlev):
            if tt in ptimes and (tt <= t_end):
                res.profiles.append(_profile(theta, time_out[kk], H, tt, f"t={tt:g}"))
    for kk, tt in enumerate(tlev):
        if tt in ftimes and tt <= t_end:
            so = time_out[kk]
            res.frames.append((float(tt), {"r1": so[0].copy(), "r2": so[1].copy(), "v0": so[2].copy(),
                                           "tau0": so[3][:N].copy()}))
    res.wall_time = _time.perf_counter() - t_start
    return res


GRIDS = ("wave", "uniform")
# node-steps of one kernel call (see solve): about 20-40 ms of work
CHUNK_WORK = 4_000_000


@functools.lru_cache(maxsize=64)
def _grid_cached(theta0: float, N: int, kind: str) -> np.ndarray:
    if kind == "uniform":
        th = np.linspace(0.0, theta0, N + 1)
    else:
        # equal travel time of the shear wave (3.10) across every cell at t = 0:
        # dtheta ~ sqrt(mu / (rho r1 r2)) ~ sqrt(cos theta) since r2 = H / cos theta
        u = np.linspace(0.0, theta0, 8193)
        f = 1.0 / np.sqrt(np.cos(u))
        xi = np.concatenate(([0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(u))))
        th = np.interp(np.linspace(0.0, xi[-1], N + 1), xi, u)
    th[0] = 0.0
    th[-1] = theta0
    th.setflags(write=False)
    return th


def _grid(theta0, N, kind):
    return _grid_cached(float(theta0), int(N), kind).copy()


def _profile(theta, st, H, t, label):
    r2 = st[1]
    return Profile(time=float(t), rise=float(r2[0] - H), label=label,
                   x=r2 * np.sin(theta), z=r2 * np.cos(theta) - H)
