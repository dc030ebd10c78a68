"""The dome stage of a scene with the finite-element reference, to breakdown, then the crater.

The same scene as the radial model, from the same initial state, to the same breakdown
criterion, with the same observables:

- domain: the ground z = 0, the charge centre at depth H with the whole spherical cavity of
  radius r1, the axis, and a far circle of radius `far` x H about the charge (fixed; the
  distance is checked by benchmarks/fem2d_domain.py); a structured mesh fine at the cavity and
  in the dome, graded outwards (fem2d.mesh);
- initial state: lithostatic pressure p2 + rho g depth, no stress deviator, the cavity gas at
  p1(0), the velocity v_r = Q(theta) / rho_c^2 about the charge with Q from (4.1) along every
  ray (r2 the distance to the outer boundary along it);
- the dome stage: implicit steps (fem2d.stepper), the step set by the motion of the surface,
  cut and retried when Newton fails or an element inverts; a new mesh of the current domain,
  with every field carried over (fem2d.transfer), when the elements' quality drops;
- breakdown when the apex has risen by breakdown_rise x H (a camouflet when it stops first);
- the ballistic stage (radial.ballistics) on the material at breakdown, grouped into rays by
  its initial angle about the charge so that (5.1) is applied to each ray's centre of mass as
  in the radial model: theta+, R+ = H tan theta+, the slope correction and the heap.

The driver: solve() builds a DomeRun and loops over its parts, as pyro2 splits a run into
compute_timestep / evolve / finished and PyClaw's solver accepts or rejects a step while its
controller owns the output times and frames:

- the step size: first_dt(), then next_dt(step) from the motion of the boundaries and Newton's
  iterations; each step is shortened to end on the next output time;
- try_step(dt): a step, cut by half and tried again from the same state when it fails, up to
  10 times (then the outcome "failed"); record(step): the counters and the histories;
- capture(step): the profiles at the apex rises passed (interpolated in the step), the
  profiles and frames at the output times, the progress line;
- the ends: finished() (max_steps, max_time: pyro2's), off_budget() (the energy budget),
  dome_done() (breakdown, camouflet); remesh_if_needed() between steps;
- a _Snapshot of the run at the start of each step: Ctrl-C restores it (outcome "interrupted")
  and solve raises Interrupted with the result to the last finished step;
- finish(): the FemResult, at breakdown the crater and the heap by the ballistic stage.
"""
from __future__ import annotations

import dataclasses
import logging
import math
import time as _time
from types import SimpleNamespace

import numpy as np

from radial import _signals
from radial import equations as eq
from radial.ballistics import ballistic_stage
from radial.scene import load_scene
from radial.problem import OUTCOMES as SHARED_OUTCOMES
from radial.problem import CraterResult, Profile, cavity_pressure_at_start, characteristic_time, max_time, \
    rise_label

from .mesh import RayMeshSpec, quality, ray_mesh
from .presets import MESH_METHODS, PRESETS
from .stepper import Material, Setup, Simulation, State, StepFailed, dof_positions
from .switches import DEFAULTS as SWITCH_DEFAULTS
from .switches import angle_from_vertical, check_switches, point_mass_factor

_LOG = logging.getLogger("fem2d")       # -v: a line a step (compare run -v)

__all__ = ["PRESETS", "solve", "FemResult", "Interrupted", "OUTCOMES"]

# the outcome words of fem2d.solve: both models' (radial.problem.OUTCOMES), "interrupted" included
OUTCOMES = SHARED_OUTCOMES


class Interrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM through the CLI) during fem2d.solve: a KeyboardInterrupt that carries
    the result up to the last finished step (``.result``, outcome "interrupted") so that a
    caller can keep its frames."""

    def __init__(self, result):
        super().__init__(f"fem2d interrupted at t = {result.breakdown_time:.6g} s after {result.steps} steps")
        self.result = result

FAR = 8.0            # far circle radius / H: moving it to 10 H changes R+ by < 1% (benchmarks/fem2d_domain.py)
CAVITY_MOTION = 4.0  # the cavity wall may move this many times the surface's motion limit
# a run whose energy budget is off by more than this fraction of the work done ends "failed":
# the mesh no longer carries the flow (a medium without strength, c = k = 0, goes
# Rayleigh-Taylor unstable at the cavity wall, docs/limits.md); runs that hold their shape
# stay below 0.06 (docs/verification.md)
ENERGY_LIMIT = 0.25


def layers(H, a, Rf, n_up, growth):
    """Layers from the cavity to the far circle: first layer the cavity arc of one line (the
    lines reaching the surface span about 2/3 of the half circle), then geometric growth."""
    h0 = a * (2.0 * math.pi / 3.0) / n_up
    L = Rf - a
    return int(math.ceil(math.log(1.0 + (L / h0) * (growth - 1.0)) / math.log(growth)))


@dataclasses.dataclass(kw_only=True)
class FemResult(CraterResult):
    """The reference's result: CraterResult (radial.problem, the same names as the radial
    model's where they mean the same) and the mesh's. Its VTK frames are written by
    compare.vtk.write_fem_result (fem2d writes no files)."""

    resolution: str
    dofs: int
    remeshes: int
    volume_drift: float
    energy_error: float
    rays: dict | None = None            # the ray-grouped material at breakdown
    breakdown_mesh: object = None       # MeshTri2 at breakdown (for pictures)
    breakdown_fields: dict | None = None
    min_angle_deg: float = float("nan")        # the smallest element angle met over the run
    min_jacobian_ratio: float = float("nan")   # the smallest min/max Jacobian of an element met
    # the switches towards the radial model the run used (fem2d.switches; cone in degrees or None)
    switches: dict = dataclasses.field(default_factory=lambda: dict(SWITCH_DEFAULTS))
    mesh: str = "conformal"             # how the mesh lines ran: "conformal" or "rays" (solve's mesh)

    def _title(self):
        return f"fem2d reference, {self.resolution} ({self.dofs} DOFs)"

    def switched(self):
        """The switches that differ from the continuum's defaults: {name: value}."""
        return {k: v for k, v in self.switches.items() if SWITCH_DEFAULTS[k] != v}

    def _metrics_extra(self):
        out = {"dofs": int(self.dofs), "volume_drift": float(self.volume_drift), "resolution": self.resolution,
               "remeshes": int(self.remeshes), "energy_error": float(self.energy_error),
               "min_angle_deg": float(self.min_angle_deg), "min_jacobian_ratio": float(self.min_jacobian_ratio)}
        if self.switched():                    # the continuum's metrics stay as they were
            out["switches"] = dict(self.switches)
        if self.mesh != "conformal":           # ... and so does the default mesh's
            out["mesh"] = self.mesh
        return out

    def _summary_extra(self):
        lines = [f"  steps / remeshes / wall time     {self.steps} / {self.remeshes} / {self.wall_time:.1f} s",
                 f"  volume drift / energy budget     {self.volume_drift:.1e} / {self.energy_error:.1e}",
                 f"  worst element met                {self.min_angle_deg:.3g} deg, Jacobian ratio "
                 f"{self.min_jacobian_ratio:.3g}"]
        if self.switched():
            lines.append("  switches towards the radial model " +
                         ", ".join(f"{k} = {v!r}" for k, v in self.switched().items()))
        if self.mesh != "conformal":
            lines.append(f"  mesh lines                       {self.mesh} (solve's mesh)")
        return lines


# ------------------------------------------------------------------------------ set-up


# the heap from the material's quadrature points: each lands as a point mass, so the bins must
# hold many (400 bins, the radial model's number, left the coarse sand heap noisy by x3)
HEAP_BINS = 120


def scene_setup(scene, switches=None):
    """The stepper's Setup of a scene and p1(0); `switches` (fem2d.switches.check_switches' dict,
    None: the defaults) sets the kinematics, the deviator, the cone and the overburden."""
    values = scene.values
    p1_0 = cavity_pressure_at_start(values)
    mat = Material(values["medium.density"], values["medium.shear_modulus"], values["medium.cohesion"],
                   values["medium.friction"])
    setup = Setup(mat, gravity=values["ambient.gravity"], roller=("axis",), fixed=("far",),
                  pressures={"surface": values["ambient.pressure"]},
                  gas=("cavity", float(p1_0), values["charge.gamma"]),
                  lithostatic=(values["ambient.pressure"], 0.0), dynamic=True)
    if switches is not None:
        setup.centre = (0.0, -values["charge.depth"])
        setup.kinematics, setup.deviator = switches["kinematics"], switches["deviator"]
        setup.cone = None if switches["cone"] is None else math.radians(switches["cone"])
        setup.overburden = switches["overburden"]
    return setup, p1_0


def scene_mesh(scene, resolution, far=FAR, method="conformal"):
    """The undeformed mesh of a scene: (RayMesh, RayMeshSpec, the preset's dict). method: how the
    mesh lines run (fem2d.mesh: "conformal", bent to meet the ground at right angles, the
    default; "rays", straight rays from the charge centre, for the runs held to the rays)."""
    values = scene.values
    H, a = values["charge.depth"], values["charge.cavity_radius"]
    pr = dict(PRESETS[resolution] if isinstance(resolution, str) else resolution)
    pr.setdefault("n_r", layers(H, a, far * H, pr["n_up"], pr["growth"]))
    spec = RayMeshSpec(H=H, a=a, Rf=far * H, n_theta_up=pr["n_up"], n_theta_down=pr["n_down"], n_r=pr["n_r"],
                       max_growth=pr["growth"] * 1.05, method=method)
    return ray_mesh(spec), spec, pr


def initial_velocity(scene, Rf, initial="field", cone=None):
    """v_r = Q(theta) / R^2 about the charge, Q from (4.1) with r2 the distance to the boundary.
    initial = "point-mass": each ray's Q times fem2d.switches.point_mass_factor (the ray's kinetic
    energy that of the radial model's point mass); cone (degrees): zero beyond theta0."""
    values = scene.values
    H, r1, rho = values["charge.depth"], values["charge.cavity_radius"], values["medium.density"]
    alpha, E = values["charge.kinetic_fraction"], values["charge.energy"]
    if alpha <= 0:
        return None

    def fn(r, z):
        dz = z + H
        R = np.hypot(r, dz)
        th = np.arctan2(r, dz)
        c = np.cos(th)
        r2 = np.where(c > H / Rf, H / np.maximum(c, 1e-300), Rf)
        M = r2 ** 3 - r1 ** 3
        v0 = eq.initial_velocity(np.full_like(r2, r1), r2, M, alpha, E, rho)       # (4.1)
        Q = eq.flux(eq.sum_squares(r1, r2), v0)                                      # (2.7)
        if initial == "point-mass":
            Q = Q * point_mass_factor(r1, r2)
        if cone is not None:
            Q = np.where(angle_from_vertical(r, z, (0.0, -H)) > math.radians(cone), 0.0, Q)
        vr = Q / np.maximum(R, 1e-300) ** 2
        return vr * np.sin(th), vr * np.cos(th)
    return fn


# ------------------------------------------------------------------------------ observables


def surface_profile(state):
    """The ground surface now: (x, z) of its P2 nodes sorted outwards, and its initial x."""
    ub = state.space.ub
    X = dof_positions(state.space)
    d = ub.get_dofs("surface")
    rd, zd = d.all("u^1"), d.all("u^2")
    o = np.argsort(state.X0[rd])
    return X[rd][o], X[zd][o], state.X0[rd][o]


def apex(state):
    """Height and vertical velocity of the surface on the axis."""
    ub = state.space.ub
    zd = ub.get_dofs("surface").all("u^2")
    rpos = ub.doflocs[0, zd]
    k = zd[np.argmin(rpos)]
    X = dof_positions(state.space)
    return float(X[k]), float(state.v[k])


def mesh_quality(state):
    """Smallest angle (deg) of the vertex triangles and smallest element Jacobian ratio."""
    m = state.space.mesh
    q = quality(SimpleNamespace(p=m.doflocs[:, :m.nvertices], t=m.t))
    d = state.space.ub.mapping.detDF(state.space.ub.X)
    d = d * np.sign(d.mean(axis=1))[:, None]              # signed: a folding element goes below 0
    ratio = float(np.min(d.min(axis=1) / d.max(axis=1)))
    return q["min_angle_deg"], ratio


def material_rays(state, H, rho, n_bins, theta_max):
    """The material grouped into rays by its initial angle about the charge: each element's
    mass, and per ray the mass, centre of mass and mean velocity (as the radial model's rays)."""
    space = state.space
    w = space.w
    mass_q = rho * 2 * math.pi * w                        # per quadrature point
    X = dof_positions(space)
    xq = space.vec_of(X)                                  # current positions at the qps
    x0q = space.vec_of(state.X0)                          # initial positions
    vq = space.vec_of(state.v)
    ang = np.arctan2(x0q[0], x0q[1] + H)
    edges = np.linspace(0.0, theta_max, n_bins + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    # each quadrature point's mass is shared between the two nearest ray centres (linear
    # weights), so that the rays' averages vary smoothly with their angle
    f = np.clip(ang.ravel() / (theta_max / n_bins) - 0.5, 0.0, n_bins - 1.0)
    k0 = np.minimum(np.floor(f).astype(np.int64), n_bins - 2)
    w1 = f - k0
    inside = ang.ravel() < theta_max
    m = mass_q.ravel() * inside
    out = {}
    M = (np.bincount(k0, weights=m * (1 - w1), minlength=n_bins)
         + np.bincount(k0 + 1, weights=m * w1, minlength=n_bins))
    for name, arr in (("x", xq[0]), ("z", xq[1]), ("u", vq[0]), ("w", vq[1])):
        a = m * arr.ravel()
        out[name] = (np.bincount(k0, weights=a * (1 - w1), minlength=n_bins)
                     + np.bincount(k0 + 1, weights=a * w1, minlength=n_bins))
    Ms = np.where(M > 0, M, 1.0)
    rays = {name: out[name] / Ms for name in out}
    rays["mass"] = M
    rays["angle"] = centres
    rays["edges"] = edges
    # the material points themselves (for the heap)
    rays["points"] = dict(angle=ang.ravel(), x=xq[0].ravel(), z=xq[1].ravel(), u=vq[0].ravel(),
                          w=vq[1].ravel(), mass=m)
    return rays


# ------------------------------------------------------------------------------ the run


def _progress(enabled):
    """fem2d's progress (radial._progress: a bar on a terminal or in a notebook, a plain line
    every few seconds anywhere else): the fraction of the apex rise to breakdown, with the
    step, the simulated time, the apex rise and the remeshes."""
    from radial._progress import Progress
    return Progress("fem2d", total=1.0, unit="of the rise to breakdown", enabled=enabled, percent=True)


def _remeshes(n):
    return f"{n} remesh{'' if n == 1 else 'es'}"


def _progress_text(steps, t, rise, H, remeshes):
    return f"step {steps}, t = {t:.4g} s, apex rise {rise / H:.3g} H, {_remeshes(remeshes)}"


@dataclasses.dataclass(frozen=True)
class _Snapshot:
    """A run at the start of a step (the end of the last finished one): what an interrupt rolls
    back to. The simulation and its state, the state before the last step, the counters, how
    many profiles, frames and notes there were, the output times still to come and the next
    apex rise to give a profile at."""

    sim: Simulation
    state: State
    prev: State | None
    steps: int
    remeshes: int
    n_profiles: int
    n_frames: int
    n_notes: int
    times: tuple
    krise: int


@dataclasses.dataclass
class _Step:
    """A step taken (DomeRun.try_step): the solver's report, the state it started from, its
    size, the output time it ends on (None if none) and the step size asked for after the
    cuts of failed tries."""

    info: dict
    prev: State
    dt: float
    hit: float | None
    asked: float


HISTORY_COLUMNS = ("time", "apex_rise", "apex_velocity", "cavity_pressure", "cavity_volume", "kinetic_energy",
                   "elastic_energy", "gravity_energy", "gas_work", "ambient_work", "plastic_dissipation", "volume",
                   "dt", "newton", "factorisations", "wall", "plastic_fraction")


class DomeRun:
    """The dome stage of one scene: its constants, the simulation, the histories, outputs and
    counters. solve() drives it; each method is one part of a step (see the module docstring).
    `outcome` is None while it runs, then a word of OUTCOMES or "breakdown" (which finish()
    turns into "ejection" or "fallback")."""

    def __init__(self, scene, resolution="coarse", *, profile_rises=(1 / 6, 1 / 3, 1 / 2), profile_times=(),
                 frame_times=(), progress=None, far=FAR, max_steps=20000, remesh_angle=12.0, remesh_ratio=0.25,
                 motion=0.05, damping=0.0, kinematics="free", deviator="full", cone=None, overburden=True,
                 initial="field", anderson=Setup.anderson, reuse_rate=None, mesh="conformal"):
        self.t_start = _time.perf_counter()
        scene = load_scene(scene)
        if isinstance(resolution, str) and resolution not in PRESETS:
            raise ValueError(f"resolution = {resolution!r}: it must be one of {', '.join(PRESETS)}")
        if not isinstance(mesh, str) or mesh not in MESH_METHODS:
            raise ValueError(f"mesh = {mesh!r}: it must be one of {', '.join(MESH_METHODS)}")
        self.scene, self.resolution, self.mesh = scene, resolution, mesh
        values = scene.values
        self.switches = sw = check_switches(kinematics, deviator, cone, overburden, initial,
                                            theta_max_deg=values.get("model.theta_max_deg"))
        self.H = H = values["charge.depth"]
        self.rho = values["medium.density"]
        setup, self.p1_0 = scene_setup(scene, sw)
        setup.damping = damping
        setup.anderson = anderson                 # checked by Setup.check in Simulation
        rm, self.spec, self.preset = scene_mesh(scene, resolution, far, mesh)
        setup.reuse_rate = self.preset.get("reuse_rate", Setup.reuse_rate) if reuse_rate is None else reuse_rate
        self.sim = Simulation(rm.quadratic(), setup,
                              velocity=initial_velocity(scene, self.spec.Rf, sw["initial"], sw["cone"]))
        self.rise_break = values["model.breakdown_rise"] * H
        self.t_char = characteristic_time(values, self.p1_0)
        self.t_max = max_time(values, self.p1_0)
        self.max_steps, self.motion = max_steps, motion
        self.remesh_angle, self.remesh_ratio = remesh_angle, remesh_ratio
        self.progress = _progress(progress)
        self.notes = []
        if values["medium.cohesion"] <= 0.0 and values["medium.friction"] <= 0.0:
            self.notes.append("the medium has no strength (c = k = 0): the gas pushing it is Rayleigh-Taylor "
                              "unstable at the cavity wall, the mesh tangles and the result depends on round-off; "
                              "the reference is not reliable here (docs/limits.md)")
        self.vol0 = self.sim.state.space.volume()
        self.hist = {key: [] for key in HISTORY_COLUMNS}
        self._record(0.0, None)
        self.profiles, self.frames = [], []
        self.rise_levels = sorted(f * H for f in profile_rises)
        self.profile_times = {float(t) for t in profile_times}
        self.frame_times = {float(t) for t in frame_times}
        self.times = sorted(self.profile_times | self.frame_times)     # output times still to come
        self.krise = 0                                                  # the next rise level
        state = self.sim.state
        while self.times and self.times[0] <= state.t:                  # outputs at the start
            self._outputs_at(self.times.pop(0), state, apex(state)[0])
        self.outcome = None
        self.steps = 0
        self.remeshes = 0
        self.prev = None                                                # the state before the last step
        self.fresh = mesh_quality(state)       # the element quality of the current mesh when it was new
        self.worst = self.fresh                # the worst element quality met over the run (every step)
        self.work_max = 0.0                    # the largest work done so far (the energy budget's scale)

    # -- the step size (pyro2's compute_timestep) ----------------------------------------------
    def first_dt(self):
        """The first step: the surface moves about `motion` of an element under its velocity and
        the acceleration of the gas on the roof, a0 ~ p1 / (rho (H - r1))."""
        state = self.sim.state
        h_min = _surface_size(state)
        a0 = self.p1_0 / (self.rho * (self.H - self.scene.values["charge.cavity_radius"]))
        d = self.motion * h_min
        dt = 2 * d / (math.sqrt(2 * a0 * d) + 1e-300)
        return min(dt, CAVITY_MOTION * self.motion * _boundary_time(state, ("cavity",)))

    def next_dt(self, step):
        """The step after `step`: no node of the ground surface moves more than `motion` of the
        length of its edges, nor a node of the cavity wall more than CAVITY_MOTION x that
        (benchmarks/fem2d_timestep.py); it grows while Newton converges fast, and a step cut
        short at an output time does not shrink the next."""
        state = self.sim.state
        lim = self.motion * min(_boundary_time(state, ("surface",)),
                                CAVITY_MOTION * _boundary_time(state, ("cavity",)))
        iterations = step.info["iterations"]
        grow = 1.25 if iterations <= 10 else (1.0 if iterations <= 15 else 0.7)
        return min(lim, grow * step.dt if step.hit is None else max(step.asked, step.dt))

    def _clip(self, dt):
        """dt shortened to max_time and to the next output time (then taken off the list):
        (the step's size, the output time it ends on or None)."""
        t = self.sim.state.t
        dt_step = min(dt, self.t_max - t)
        hit = None
        if self.times and t + dt_step >= self.times[0] - 1e-15 * max(1.0, t):
            dt_step = max(self.times[0] - t, 1e-9 * self.t_char)
            hit = self.times.pop(0)
        return dt_step, hit

    # -- a step (the solver accepts or rejects it) ---------------------------------------------
    def try_step(self, dt):
        """A step of about dt (_clip); one that fails (Newton, an inverted element) is cut by
        half and tried again from the same state, up to 10 times. Returns the _Step, or None
        with the outcome "failed" and a note."""
        sim = self.sim
        start = sim.state
        cuts = 0
        while True:
            dt_step, hit = self._clip(dt)
            try:
                info = sim.step(dt_step)
            except StepFailed as e:
                sim.state = start
                if hit is not None:
                    self.times.insert(0, hit)
                cuts += 1
                if cuts > 10:
                    self.outcome = "failed"
                    self.notes.append(f"the step at t = {start.t:.6g} s (step {self.steps + 1}) failed after 10 "
                                      f"cuts of dt: {e}")
                    return None
                dt *= 0.5
            else:
                return _Step(info=info, prev=start, dt=dt_step, hit=hit, asked=dt)

    def record(self, step):
        """A step taken: counted, and its row of the histories."""
        self.steps += 1
        self.prev = step.prev
        self._record(step.dt, step.info)

    def _record(self, dt, info):
        sim, hist = self.sim, self.hist
        state = sim.state
        z, w = apex(state)
        e = sim.energies()
        hist["time"].append(state.t)
        hist["apex_rise"].append(z)
        hist["apex_velocity"].append(w)
        hist["cavity_pressure"].append(state.p1)
        hist["cavity_volume"].append(2 * math.pi * state.V1)
        for key, name in (("kinetic_energy", "kinetic"), ("elastic_energy", "elastic"),
                          ("gravity_energy", "gravity"), ("gas_work", "gas_work"),
                          ("ambient_work", "ambient_work"), ("plastic_dissipation", "plastic")):
            hist[key].append(2 * math.pi * e[name])
        hist["volume"].append(state.space.volume())
        hist["plastic_fraction"].append(float(state.yielding.mean()))
        hist["dt"].append(dt)
        hist["newton"].append(info["iterations"] if info is not None else 0)
        hist["factorisations"].append(info["factorisations"] if info is not None else 0)
        hist["wall"].append(_time.perf_counter() - self.t_start)

    # -- the outputs (the controller owns the output times) ------------------------------------
    def capture(self, step):
        """The outputs of a step: a profile at each apex rise passed in it (interpolated between
        the states before and after it), the profiles and frames at the output time it ends on,
        and the progress line."""
        prev, state = step.prev, self.sim.state
        z_now = apex(prev)[0]
        z_new = apex(state)[0]
        levels = self.rise_levels
        while self.krise < len(levels) and z_new >= levels[self.krise] > z_now - 1e-300:
            s = (levels[self.krise] - z_now) / (z_new - z_now) if z_new > z_now else 1.0
            label = rise_label(levels[self.krise] / self.H)
            self.profiles.append(_interp_profile(prev, state, s, self.H, label))
            self.krise += 1
        if step.hit is not None:
            self._outputs_at(step.hit, state, z_new)
        f = max(0.0, min(1.0, z_new / self.rise_break)) if self.rise_break > 0 else 0.0
        self.progress.update(f, _progress_text(self.steps, state.t, z_new, self.H, self.remeshes))
        if _LOG.isEnabledFor(logging.DEBUG):
            info = step.info or {}
            _LOG.debug("fem2d step %d: t = %.6g s, dt = %.3g s, apex rise %.4g m, %s Newton iterations, "
                       "%s factorisations", self.steps, state.t, step.dt, z_new, info.get("iterations", "?"),
                       info.get("factorisations", "?"))

    def _outputs_at(self, hit, state, rise):
        """The profile and the frame asked for at the output time `hit` (the state's time)."""
        if hit in self.profile_times:
            x, z, _ = surface_profile(state)
            self.profiles.append(Profile(time=state.t, rise=rise, label=f"t={hit:g}", x=x, z=z))
        if hit in self.frame_times:
            self.frames.append(_frame(state))

    # -- the ends (pyro2's finished) ------------------------------------------------------------
    def finished(self):
        """max_steps taken or max_time reached: the outcome (with a note), else None."""
        t = self.sim.state.t
        if self.steps >= self.max_steps:
            self.outcome = "step_limit"
            self.notes.append(f"max_steps = {self.max_steps} reached at t = {t:.4g} s")
        elif t >= self.t_max:
            self.outcome = "timeout"
            self.notes.append(f"max_time = {self.t_max:.4g} s reached before breakdown")
        return self.outcome

    def off_budget(self):
        """The energy budget at the last step, |gas + ambient work - (kinetic + elastic + gravity
        + plastic dissipation)|, off by more than ENERGY_LIMIT of the largest work done so far
        (after the first 10 steps): the outcome "failed" (with a note), else None."""
        hist = self.hist
        lhs = hist["gas_work"][-1] + hist["ambient_work"][-1]
        rhs = hist["kinetic_energy"][-1] - hist["kinetic_energy"][0] + hist["elastic_energy"][-1] \
            + hist["gravity_energy"][-1] + hist["plastic_dissipation"][-1]
        self.work_max = max(self.work_max, abs(lhs))
        off, work = abs(lhs - rhs), max(self.work_max, 1e-300)
        if off > ENERGY_LIMIT * work and self.steps > 10:
            self.outcome = "failed"
            self.notes.append(f"the energy budget is off by {100 * off / work:.0f}% of the work done at "
                              f"t = {self.sim.state.t:.6g} s (step {self.steps}, {self.remeshes} remeshes): "
                              f"the mesh no longer carries the flow")
        return self.outcome

    def dome_done(self):
        """The apex at the breakdown rise ("breakdown"), or falling back after the first two
        steps ("camouflet"): the outcome, else None."""
        z, w = apex(self.sim.state)
        if z >= self.rise_break:
            self.outcome = "breakdown"
        elif w <= 0.0 and self.steps > 2:
            self.outcome = "camouflet"
        return self.outcome

    # -- the mesh ---------------------------------------------------------------------------------
    def remesh_if_needed(self):
        """A new mesh of the current domain when the elements' quality drops below the bounds and
        well below what the current mesh had when it was new; if remeshing fails the run goes
        on on the old mesh without remeshing again, and says so."""
        state = self.sim.state
        ang, ratio = mesh_quality(state)
        self.worst = (min(self.worst[0], ang), min(self.worst[1], ratio))
        if ((ang < self.remesh_angle and ang < 0.7 * self.fresh[0])
                or (ratio < self.remesh_ratio and ratio < 0.7 * self.fresh[1])):
            try:
                self.sim = _remesh(self.sim, self.spec, self.preset)
                self.fresh = mesh_quality(self.sim.state)
                self.remeshes += 1
            except Exception as e:
                self.notes.append(f"remeshing failed at t = {state.t:.4g} s ({e}); continuing on the old mesh")
                self.remesh_angle = -1.0
                self.remesh_ratio = -1.0

    # -- interrupts -------------------------------------------------------------------------------
    def snapshot(self):
        return _Snapshot(sim=self.sim, state=self.sim.state, prev=self.prev, steps=self.steps,
                         remeshes=self.remeshes, n_profiles=len(self.profiles), n_frames=len(self.frames),
                         n_notes=len(self.notes), times=tuple(self.times), krise=self.krise)

    def restore(self, snap):
        """Back to a snapshot after Ctrl-C (or SIGTERM): the outcome "interrupted", with a note."""
        self.sim = snap.sim
        self.sim.state = snap.state
        self.prev = snap.prev
        self.steps, self.remeshes = snap.steps, snap.remeshes
        del self.profiles[snap.n_profiles:], self.frames[snap.n_frames:], self.notes[snap.n_notes:]
        self.times = list(snap.times)
        self.krise = snap.krise
        for key in self.hist:
            del self.hist[key][self.steps + 1:]
        self.outcome = "interrupted"
        self.notes.append(f"interrupted at t = {self.sim.state.t:.6g} s after {self.steps} steps; "
                          f"the last finished step kept")

    # -- the result ---------------------------------------------------------------------------------
    def finish(self):
        """The FemResult of the run as it ended: at breakdown the crater by the ballistic stage."""
        self.progress.close(f"{self.outcome or 'ended'}: {self.steps} steps, {_remeshes(self.remeshes)}")
        values = self.scene.values
        state = self.sim.state
        hist = {key: np.array(val) for key, val in self.hist.items()}
        t_end, z_end, w_end = self._end_point(hist)
        res = FemResult(outcome="ejection" if self.outcome == "breakdown" else self.outcome, crater_radius=0.0,
                        crater_radius_final=0.0, breakdown_time=float(t_end), apex_velocity=float(w_end),
                        apex_rise=float(z_end), theta_plus=0.0,
                        resolution=self.resolution if isinstance(self.resolution, str) else "custom",
                        dofs=state.space.ub.N + state.space.pb.N, steps=self.steps, remeshes=self.remeshes,
                        wall_time=0.0, volume_drift=float(state.space.volume() / self.vol0 - 1.0),
                        energy_error=_energy_error(hist), cavity_pressure=float(state.p1),
                        cavity_volume=float(2 * math.pi * state.V1), history=hist, profiles=self.profiles,
                        frames=self.frames, notes=self.notes, scene=self.scene, switches=dict(self.switches),
                        mesh=self.mesh)
        if self.outcome == "breakdown":
            self._crater(res, state, values)
        res.breakdown_mesh = state.space.mesh
        res.breakdown_fields = _frame(state)
        res.wall_time = _time.perf_counter() - self.t_start
        res.min_angle_deg, res.min_jacobian_ratio = float(self.worst[0]), float(self.worst[1])
        return res

    def _end_point(self, hist):
        """Time, apex rise and apex velocity at the end: at breakdown interpolated to the
        breakdown rise between the last two states, else the last state's."""
        state = self.sim.state
        t_end = state.t
        z_end, w_end = apex(state)
        if self.outcome == "breakdown" and self.prev is not None:
            z_prev = hist["apex_rise"][-2]
            s = (self.rise_break - z_prev) / (z_end - z_prev) if z_end > z_prev else 1.0
            t_end = hist["time"][-2] + s * (state.t - hist["time"][-2])
            w_end = hist["apex_velocity"][-2] + s * (w_end - hist["apex_velocity"][-2])
            z_end = self.rise_break
        return t_end, z_end, w_end

    def _crater(self, res, state, values):
        """The ballistic stage (radial.ballistics) on the material at breakdown grouped into
        rays, (5.1) on each ray's centre of mass: theta+, R+ and the slope correction; then the
        heap from every piece of material inside theta+ that is thrown out."""
        H = self.H
        theta_max = math.radians(89.9)
        resolution = self.resolution
        n_bins = (4 * PRESETS["coarse"]["n_up"] if not isinstance(resolution, str)
                  else 2 * PRESETS[resolution]["n_up"])
        rays = material_rays(state, H, values["medium.density"], n_bins, theta_max)
        ok = rays["mass"] > 0
        b = ballistic_stage(rays["angle"][ok], rays["x"][ok], rays["z"][ok], rays["u"][ok], rays["w"][ok],
                            rays["mass"][ok], H=H, g=values["ambient.gravity"], friction=values["medium.friction"],
                            rho1=values["medium.heap_density"], heap=False)
        res.theta_plus = b.theta_plus
        res.crater_radius = b.crater_radius
        res.crater_radius_final = b.crater_radius_final
        res.slope_corrected = b.slope_corrected
        res.rays = rays
        if b.theta_plus <= 0:
            res.outcome = "fallback"
        # the heap: every piece of material inside theta+ that is thrown out lands on its own
        P = rays["points"]
        inside = P["angle"] <= b.theta_plus
        heap = ballistic_stage(P["angle"][inside], P["x"][inside], P["z"][inside], P["u"][inside], P["w"][inside],
                               P["mass"][inside], H=H, g=values["ambient.gravity"], friction=values["medium.friction"],
                               rho1=values["medium.heap_density"], heap=True, segments=False, heap_bins=HEAP_BINS)
        res.heap_x, res.heap_h, res.heap_edges = heap.heap_x, heap.heap_h, heap.heap_edges
        res.ejected_mass = float(np.sum(P["mass"][inside][heap.ejected]))


def solve(scene, resolution="coarse", *, profile_rises=(1 / 6, 1 / 3, 1 / 2), profile_times=(),
          frame_times=(), progress=None, far=FAR, max_steps=20000, remesh_angle=12.0, remesh_ratio=0.25,
          motion=0.05, damping=0.0, kinematics="free", deviator="full", cone=None, overburden=True,
          initial="field", anderson=Setup.anderson, reuse_rate=None, mesh="conformal"):
    """Run the finite-element reference on a scene (a Scene, a shipped name or a path).

    resolution: "coarse", "medium" or "fine" (PRESETS). motion: largest move of the surface in
    a step, as a fraction of the smallest element size at the surface. anderson: the corrections
    the Newton iterations on a kept factorisation are accelerated over (fem2d.stepper._Anderson;
    0 gives the plain modified Newton of the runs before 2026-12-22: the same Newton tolerance by
    another path, so answers that differ within the solver-path spread of docs/verification.md,
    e.g. Schooner coarse R+ by 0.3%). reuse_rate: the kept factorisation is refactorised when
    the residual falls by less than this factor an iteration, in (0, 1]; None takes the
    preset's (fem2d.presets: 0.5 coarse and fine, 0.85 medium). Returns a FemResult;
    Ctrl-C (KeyboardInterrupt) raises Interrupted carrying the result to the last finished step.
    progress: None (automatic: a bar on a terminal or in a notebook, a line every few seconds
    elsewhere, through logging when it is configured; radial._progress), False (none), True,
    or "bar" / "lines" to force one. The logger "fem2d" at DEBUG gives a line a step.

    The switches towards the radial model (fem2d.switches, docs/fem2d.md; the defaults are the
    continuum): kinematics "free" | "radial" (every node moves along its ray from the charge),
    deviator "full" | "ray-shear" (only tau_r_theta carries deviatoric stress, (3.4)), cone None |
    theta0 in degrees | "scene" (model.theta_max_deg; the material initially beyond it is held),
    overburden True | False (False: the yield pressure without rho g depth0, as the radial p0),
    initial "field" | "point-mass" (each ray's kinetic energy the radial model's m v0^2 / 2).
    The result's `switches` records them.

    mesh: how the mesh lines run, at every remesh too (fem2d.mesh): "conformal" (the default:
    bent so as to meet the ground at right angles; up to 62-72 deg off the rays from the charge) or
    "rays" (straight rays from the charge centre; slivers near the corner of ground and far
    circle). Held to the rays, the continuum wants "rays": on the conformal mesh the misaligned
    lines stiffen it (docs/validation.md, "The mesh lines across the rays"). The result's `mesh`
    records it."""
    run = DomeRun(scene, resolution, profile_rises=profile_rises, profile_times=profile_times,
                  frame_times=frame_times, progress=progress, far=far, max_steps=max_steps,
                  remesh_angle=remesh_angle, remesh_ratio=remesh_ratio, motion=motion, damping=damping,
                  kinematics=kinematics, deviator=deviator, cone=cone, overburden=overburden, initial=initial,
                  anderson=anderson, reuse_rate=reuse_rate, mesh=mesh)
    try:
        return _drive(run)
    finally:
        run.progress.close("stopped")           # after an error: the bar ends its line (finish() closed it otherwise)


def _drive(run):
    """solve()'s loop over the steps, then the result (raises Interrupted after Ctrl-C)."""
    dt = run.first_dt()
    snap = run.snapshot()
    while run.outcome is None:
        try:
            _signals.check()                    # a Ctrl-C / SIGTERM that compiled code swallowed
            snap = run.snapshot()               # the last finished step: what an interrupt keeps
            if run.finished():                  # max_steps or max_time
                break
            step = run.try_step(dt)             # cut and retried; None: it failed
            if step is None:
                break
            run.record(step)
            if run.off_budget():                # the energy budget: failed
                break
            run.capture(step)
            if run.dome_done():                 # breakdown or camouflet
                break
            dt = run.next_dt(step)
            run.remesh_if_needed()
        except KeyboardInterrupt:
            run.restore(snap)
        except Exception as e:                  # numba's dispatch or cache hit by the interrupt (radial._signals)
            if not _signals.is_interrupt(e):
                raise
            run.restore(snap)
    result = run.finish()
    if run.outcome == "interrupted":
        raise Interrupted(result)
    return result


def _energy_error(hist):
    """The energy budget over the run: max |gas work + ambient work - (kinetic + elastic +
    gravity + plastic dissipation)| / max |gas work + ambient work|."""
    lhs = hist["gas_work"] + hist["ambient_work"]
    rhs = hist["kinetic_energy"] - hist["kinetic_energy"][0] + hist["elastic_energy"] + hist["gravity_energy"] \
        + hist["plastic_dissipation"]
    scale = max(float(np.max(np.abs(lhs))), 1e-300)
    return float(np.max(np.abs(lhs - rhs)) / scale)


def _boundary_time(state, names=("surface", "cavity")):
    """min over the edges of these boundaries of length / speed of its end nodes."""
    m = state.space.mesh
    ub = state.space.ub
    out = np.inf
    for name in names:
        f = m.boundaries[name]
        e = m.facets[:, f]
        L = np.hypot(*(m.doflocs[:, e[1]] - m.doflocs[:, e[0]]))
        nd = ub.nodal_dofs
        v = state.v
        speed = np.maximum(np.hypot(v[nd[0, e[0]]], v[nd[1, e[0]]]), np.hypot(v[nd[0, e[1]]], v[nd[1, e[1]]]))
        out = min(out, float(np.min(L / np.maximum(speed, 1e-300))))
    return out


def _surface_size(state):
    """The shortest edge of the ground surface."""
    m = state.space.mesh
    f = m.boundaries["surface"]
    e = m.facets[:, f]
    p = m.doflocs
    return float(np.min(np.hypot(*(p[:, e[1]] - p[:, e[0]]))))


def _interp_profile(a, b, s, H, label):
    """The surface profile a fraction s of the way from state a to state b."""
    xa, za, _ = surface_profile(a)
    xb, zb, _ = surface_profile(b)
    if xa.shape != xb.shape:            # a remesh between: take the later one
        xa, za = xb, zb
    x = xa + s * (xb - xa)
    z = za + s * (zb - za)
    t = a.t + s * (b.t - a.t)
    return Profile(time=float(t), rise=float(z[0]), label=label, x=x, z=z)


def _frame(state):
    """The fields of a state for a VTK frame (copied); per element: tau the mean sqrt(J2), s the
    mean stress deviator (Mandel: rr, zz, tt, sqrt 2 rz; not written to the VTK files), gp the
    plastic strain, yielding the fraction of the points at yield."""
    space = state.space
    s2 = np.einsum("ieq,ieq->eq", state.s, state.s)
    return dict(time=state.t, doflocs=space.mesh.doflocs.copy(), t=space.mesh.t.copy(),
                ub_nodal=space.ub.nodal_dofs.copy(), ub_facet=space.ub.facet_dofs.copy(), v=state.v.copy(),
                X0=state.X0.copy(), p=state.p.copy(), tau=np.sqrt(s2 / 2).mean(axis=1), s=state.s.mean(axis=2),
                gp=state.gp.mean(axis=1), yielding=state.yielding.mean(axis=1))


def _remesh(sim, spec, preset):
    from .remesh import remesh
    return remesh(sim, spec, preset)
