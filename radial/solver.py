"""The radial model's driver: scene -> ray set -> the dome stage (the jitted kernel) -> the
ballistic stage -> result, in the order of the paper's sections.

``solve(scene, cells=200)`` computes the dome stage of Guzhov & Korotkov (1975) on ``cells``
intervals in theta over [0, theta0] and the crater that follows:

- the ray set and the start (sections 2, 4 and 6): radial.rays (RaySet, StartState);
- the dome stage (section 3, (3.6)-(3.10)): radial.kernel.run_dome, called in chunks so that
  Ctrl-C reaches a long solve (``_dome_stage``);
- the ballistic stage (section 5): radial.ballistics.ballistic_stage;
- what was asked for (histories, profiles, frames for VTK, the heap) into a RadialResult.

Only what is asked for is computed and kept: histories, dome profiles, snapshots for VTK and
the heap are off unless requested. What both models share (the outcome words, the result's
base, p1(0) and the time scales) is in radial.problem.
"""
from __future__ import annotations

import dataclasses
import math
import time as _time

import numpy as np

from . import equations as eq
from . import consistent, kernel
from .ballistics import ballistic_stage
from .problem import RADIAL_OUTCOMES, CraterResult, Profile, cavity_pressure_at_start, characteristic_time, \
    max_time, rise_label
from .rays import GRIDS, RaySet, StartState
from .scene import load_scene

__all__ = ["solve", "RadialResult", "Profile", "OUTCOMES", "HISTORY_FIELDS", "SolverOptionError", "VERIFIED_CELLS"]

# the resolutions whose answers are verified (docs/limits.md, "Resolution": 10 and 20 cells
# within 5.1% and 8.3% of 5000 cells; 2 cells give sand-404 a camouflet, 3 cells half its R+);
# the command line refuses others, solve() runs them with a note
VERIFIED_CELLS = (10, 5000)

OUTCOMES = RADIAL_OUTCOMES
# the kernel's status codes and the outcome words
_WORDS = {kernel.BREAKDOWN: "ejection", kernel.STOPPED: "camouflet", kernel.TIMEOUT: "timeout",
          kernel.STEP_LIMIT: "step_limit", kernel.FAILED: "failed"}

HISTORY_FIELDS = {
    "time": "s", "apex_rise": "m", "apex_velocity": "m/s", "cavity_pressure": "Pa",
    "cavity_volume": "m^3", "kinetic_energy": "J", "field_kinetic_energy": "J",
    "gravity_energy": "J", "friction_work": "J", "tangential_force_work": "J",
    "shear_elastic_energy": "J", "plastic_dissipation": "J", "plastic_fraction": "1", "dt": "s",
    "gas_energy": "J", "gas_work": "J", "ambient_work": "J",
}
# the kernel's history columns, by name
_HISTORY_COLUMNS = (
    ("time", kernel.H_T), ("apex_rise", kernel.H_RISE), ("apex_velocity", kernel.H_VAPEX),
    ("cavity_pressure", kernel.H_P1), ("cavity_volume", kernel.H_V1), ("kinetic_energy", kernel.H_KE),
    ("field_kinetic_energy", kernel.H_KEFIELD), ("gravity_energy", kernel.H_PEG),
    ("tangential_force_work", kernel.H_WTAU), ("plastic_fraction", kernel.H_PLASTIC), ("dt", kernel.H_DT),
    ("plastic_dissipation", kernel.H_DPLAST), ("shear_elastic_energy", kernel.H_EEL))


class SolverOptionError(ValueError):
    """An option of solve() out of its allowed range."""


@dataclasses.dataclass(kw_only=True)
class RadialResult(CraterResult):
    """The radial model's result: CraterResult (radial.problem) and the rays."""

    cells: int
    theta: np.ndarray              # nodes [rad]
    state: dict                    # final per-ray state: r1, r2, r0, v0, tau0 (half nodes), mass
    flight_distance: np.ndarray | None = None   # L(theta) at the nodes (NaN: not thrown out)
    ejected: np.ndarray | None = None

    def _title(self):
        return f"radial model, {self.cells} cells"

    def _metrics_extra(self):
        return {"cells": int(self.cells)}

    def _summary_extra(self):
        return [f"  steps / wall time                {self.steps} / " + (
            f"{self.wall_time * 1e3:.3g} ms" if self.wall_time < 1 else f"{self.wall_time:.3g} s")]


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
          heap: bool = False, heap_bins: int = 400, cfl: float = 0.75, motion: float = 0.003, visc: float = 0.05,
          hyper: float = 0.6, grid: str = "wave", max_steps: int = 20_000_000) -> RadialResult:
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
    values = scene.values
    # sections 2, 4 and 6: the rays and the start
    rays = RaySet.build(scene, cells, grid)
    start = StartState.build(scene, rays, cavity_pressure_at_start(values))
    # section 3: the dome stage
    out = _Outputs.make(rays, values["charge.depth"], history, profiles, profile_rises, profile_times, frame_times)
    status, end = _dome_stage(values, rays, start, out, cfl=cfl, motion=motion, visc=visc, hyper=hyper,
                              max_steps=max_steps, want_hist=history)
    res = _result(scene, rays, status, end, out, max_steps)
    # section 5: the ballistic stage
    if status == kernel.BREAKDOWN:
        _ballistics(res, rays, values, heap, heap_bins)
    if history:
        res.history = _histories(out, end, values)
    _keep_profiles_and_frames(res, rays, out, end, profiles, profile_rises)
    res.wall_time = _time.perf_counter() - t_start
    return res


def _first_step(values, arrays, start, motion):
    """The first step: the cavity wall moves by about motion * H under v0 and the gas's
    acceleration (3.6) of the start. arrays: the kernel's Rays."""
    H = values["charge.depth"]
    N = arrays.M.size - 1
    S = eq.sum_squares(start.r1, start.r2)
    a0 = eq.accel_pressure(start.p1, values["ambient.pressure"], S, arrays.inv_rho_M) - arrays.gcos
    scale = S / (3.0 * start.r1 * start.r1)
    v1 = np.abs(start.v0 * scale)[:N]
    a1 = np.abs(a0 * scale)[:N]
    lim = motion * H
    dts = 2.0 * lim / (v1 + np.sqrt(v1 * v1 + 2.0 * a1 * lim) + 1e-300)
    dt_first = float(np.min(dts))
    if not math.isfinite(dt_first) or dt_first <= 0:
        dt_first = 1e-3 * characteristic_time(values, start.p1)
    return dt_first


@dataclasses.dataclass
class _Outputs:
    """What the kernel is asked to keep: the apex rises and times at which to copy the state,
    the history buffer, the end state (radial.kernel.Outputs, with the asked times kept)."""

    arrays: kernel.Outputs
    profile_times: list
    frame_times: list

    @classmethod
    def make(cls, rays, H, history, profiles, profile_rises, profile_times, frame_times):
        n = rays.theta.size
        levels = np.array(sorted(f * H for f in profile_rises), float) if profiles else np.zeros(0)
        ptimes = sorted(set(float(t) for t in profile_times)) if profiles else []
        ftimes = sorted(set(float(t) for t in frame_times))
        tlev = np.array(sorted(set(ptimes) | set(ftimes)), float)
        if np.any(~np.isfinite(tlev)) or np.any(tlev < 0):
            raise SolverOptionError("profile_times and frame_times must be finite times >= 0")
        arrays = kernel.Outputs(rise_levels=levels, rise_out=np.zeros((levels.size, 4, n)),
                                rise_time=np.zeros(levels.size), time_levels=tlev,
                                time_out=np.zeros((tlev.size, 4, n)),
                                hist=np.zeros((8192 if history else 1, kernel.N_HIST)),
                                final=np.zeros((4, n)), scal=np.zeros(kernel.N_END))
        return cls(arrays, ptimes, ftimes)


def _dome_stage(values, rays, start, out, *, cfl, motion, visc, hyper, max_steps, want_hist):
    """(3.6)-(3.10) from the start to breakdown, stop, max_time or max_steps: the kernel in
    chunks of CHUNK_WORK / n steps (a few tens of ms), so that Ctrl-C and SIGTERM reach a
    long solve; the answer is the same to the bit. Returns the status and kernel.End."""
    n = rays.theta.size
    c, k = values["medium.cohesion"], values["medium.friction"]
    rise_break = values["model.breakdown_rise"] * values["charge.depth"]
    arrays = rays.kernel_arrays()
    par = kernel.Params(p1_0=start.p1, V1_0=start.V1, V_fixed=rays.V_fixed, gamma=values["charge.gamma"],
                        p2=values["ambient.pressure"], rho=rays.rho, mu=values["medium.shear_modulus"], c=c, k=k,
                        H=values["charge.depth"], rise_break=rise_break, t_max=max_time(values, start.p1),
                        max_steps=int(max_steps), cfl=float(cfl), motion=float(motion),
                        dt_first=_first_step(values, arrays, start, motion), visc=float(visc), hyper=float(hyper),
                        has_tau=(c > 0.0 or k > 0.0), has_g=values["ambient.gravity"] > 0.0, want_hist=want_hist)
    buffers = [np.zeros((2, n)) for _ in range(4)]
    for buf, x in zip(buffers, (start.r1, start.r2, start.v0)):
        buf[0] = x
    state = kernel.State(*buffers, work=np.zeros((kernel.N_WORK, n + 1)), fs=np.zeros(kernel.N_FS),
                         ist=np.zeros(kernel.N_IST, np.int64))
    status = kernel.RUNNING
    if values["model.variant"] == "consistent":
        # docs/theory.md, "The energy-consistent variant": the points cost NQ x a node-step
        cr = rays.consistent_arrays(values["charge.cavity_radius"], consistent.NQ)
        cs = consistent.ConsState(P=np.zeros(n), **{f: np.zeros((n, consistent.NQ))
                                                    for f in consistent.ConsState._fields[1:]})
        budget = max(16, CHUNK_WORK // (n * consistent.NQ))
        while status == kernel.RUNNING:
            status = consistent.run_dome_consistent(arrays, cr, par, out.arrays, state, cs, budget)
    else:
        budget = max(64, CHUNK_WORK // n)
        while status == kernel.RUNNING:
            status = kernel.run_dome(arrays, par, out.arrays, state, budget)
    return status, kernel.End(*out.arrays.scal)


def _result(scene, rays, status, end, out, max_steps):
    r1f, r2f, vf, tauf = out.arrays.final
    N = rays.cells
    notes = []
    state = {"r1": r1f.copy(), "r2": r2f.copy(), "r0": eq.centre_of_mass(r1f, r2f), "v0": vf.copy(),
             "tau0": tauf[:N].copy(), "mass": rays.mass.copy(), "theta_half": rays.half[:N].copy()}
    res = RadialResult(outcome=_WORDS[status], crater_radius=0.0, crater_radius_final=0.0,
                       breakdown_time=float(end.t), apex_velocity=float(end.apex_velocity),
                       apex_rise=float(end.apex_rise), theta_plus=0.0, cells=N, steps=int(end.steps),
                       wall_time=0.0, cavity_pressure=float(end.p1), cavity_volume=float(end.V1),
                       theta=rays.theta, state=state, scene=scene, notes=notes)
    if not VERIFIED_CELLS[0] <= N <= VERIFIED_CELLS[1]:
        notes.append(f"{N} cells is outside the verified range {VERIFIED_CELLS[0]} to {VERIFIED_CELLS[1]} "
                     "(docs/limits.md, 'Resolution'): the numbers are not vouched for")
    if end.held_steps > 0:
        notes.append(f"the cavity wall was held at {kernel.FLOOR:g} r1(0) on some rays in {int(end.held_steps)} steps "
                     "(long rays falling back: outside the model's validity, docs/limits.md)")
    if status == kernel.TIMEOUT:
        t_max = max_time(scene.values, cavity_pressure_at_start(scene.values))
        notes.append(f"max_time = {t_max:.4g} s reached before breakdown")
    elif status == kernel.STEP_LIMIT:
        notes.append(f"max_steps = {max_steps} reached before breakdown")
    elif status == kernel.FAILED:
        notes.append("the state became non-physical (see docs/limits.md)")
    return res


def _ballistics(res, rays, values, heap, heap_bins):
    """Section 5 on the rays at breakdown: flight, theta+, R+, the slope correction, the heap."""
    H, k = values["charge.depth"], values["medium.friction"]
    theta, r0, v = rays.theta, res.state["r0"], res.state["v0"]
    st, ct = np.sin(theta), np.cos(theta)
    b = ballistic_stage(theta, r0 * st, r0 * ct - H, v * st, v * ct, rays.mass, H=H, g=rays.g,
                        friction=k, rho1=values["medium.heap_density"], heap=heap, heap_bins=heap_bins)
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
        res.notes.append("no friction (k = 0): no slope stands, the slope correction is not applied")
    theta0 = theta[-1]
    if b.theta_plus >= theta0 * (1 - 1e-9) or b.theta_plus > theta[-2]:
        res.notes.append("theta+ reached the edge of the moving region theta0: R+ is set by theta0")


def _histories(out, end, values):
    gamma, p2 = values["charge.gamma"], values["ambient.pressure"]
    h = out.arrays.hist[: int(end.history_rows)]
    hd = {name: h[:, col].copy() for name, col in _HISTORY_COLUMNS}
    # the work of friction: the stress power of tau0 on the shear of the medium (3.7),
    # stored elastically or dissipated by the Coulomb limit (3.8); never negative
    hd["friction_work"] = hd["shear_elastic_energy"] + hd["plastic_dissipation"]
    hd["gas_energy"] = hd["cavity_pressure"] * hd["cavity_volume"] / (gamma - 1.0)
    hd["gas_work"] = hd["gas_energy"][0] - hd["gas_energy"]            # adiabatic, exact
    hd["ambient_work"] = p2 * (hd["cavity_volume"] - hd["cavity_volume"][0])
    hd["gravity_energy"] = hd["gravity_energy"] - hd["gravity_energy"][0]
    return hd


def _keep_profiles_and_frames(res, rays, out, end, profiles, profile_rises):
    a = out.arrays
    H, t_end, N = rays.H, float(end.t), rays.cells
    if profiles:
        for kk in range(int(end.rise_profiles)):
            res.profiles.append(_profile(rays.theta, a.rise_out[kk], H, a.rise_time[kk],
                                         rise_label(sorted(profile_rises)[kk])))
        for kk, tt in enumerate(a.time_levels):
            if tt in out.profile_times and (tt <= t_end):
                res.profiles.append(_profile(rays.theta, a.time_out[kk], H, tt, f"t={tt:g}"))
    for kk, tt in enumerate(a.time_levels):
        if tt in out.frame_times and tt <= t_end:
            so = a.time_out[kk]
            res.frames.append((float(tt), {"r1": so[0].copy(), "r2": so[1].copy(), "v0": so[2].copy(),
                                           "tau0": so[3][:N].copy()}))


# node-steps of one kernel call (see _dome_stage): about 20-40 ms of work
CHUNK_WORK = 4_000_000


def _profile(theta, st, H, t, label):
    r2 = st[1]
    return Profile(time=float(t), rise=float(r2[0] - H), label=label,
                   x=r2 * np.sin(theta), z=r2 * np.cos(theta) - H)
