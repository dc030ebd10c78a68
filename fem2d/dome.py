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
"""
from __future__ import annotations

import dataclasses
import math
import sys
import time as _time
from types import SimpleNamespace

import numpy as np

from radial import equations as eq
from radial.ballistics import ballistic_stage
from radial.scene import load_scene
from radial.solver import Profile

from .mesh import RayMeshSpec, quality, ray_mesh
from .stepper import Material, Setup, Simulation, StepFailed, dof_positions

__all__ = ["PRESETS", "solve", "FemResult", "Interrupted", "OUTCOMES"]

# the outcome words of fem2d.solve: the radial model's (radial.OUTCOMES), and one more
OUTCOMES = {
    "ejection": "the dome reached the breakdown rise and material was thrown out (R+ > 0)",
    "fallback": "the dome reached the breakdown rise but no material passes (5.1): R+ = 0",
    "camouflet": "the apex stopped rising before breakdown: no ejection, R+ = 0",
    "timeout": "the dome was still rising below the breakdown rise at max_time: R+ = 0",
    "step_limit": "max_steps were taken before breakdown: R+ = 0",
    "failed": "a step failed after 10 cuts of dt (Newton or an inverted element): R+ = 0, "
              "the last good state kept",
    "interrupted": "stopped by Ctrl-C or SIGTERM: R+ = 0, the last finished step kept",
}


class Interrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM through the CLI) during fem2d.solve: a KeyboardInterrupt that carries
    the result up to the last finished step (``.result``, outcome "interrupted") so that a
    caller can keep its frames."""

    def __init__(self, result):
        super().__init__(f"fem2d interrupted at t = {result.breakdown_time:.6g} s after {result.steps} steps")
        self.result = result

# mesh presets: lines reaching the surface, lines below, and the growth of the layers outwards
# from square cells at the cavity; each preset halves every element of the last (the growth
# ratio is the square root of the last's), and the number of layers follows from the domain
PRESETS = {
    "coarse": dict(n_up=24, n_down=8, growth=1.44),
    "medium": dict(n_up=48, n_down=16, growth=1.2),
    "fine": dict(n_up=96, n_down=32, growth=1.2 ** 0.5),
}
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


@dataclasses.dataclass
class FemResult:
    """Plain data, the same names as the radial model's result where they mean the same."""

    outcome: str
    crater_radius: float
    crater_radius_final: float
    breakdown_time: float
    apex_velocity: float
    apex_rise: float
    theta_plus: float
    resolution: str
    dofs: int
    steps: int
    remeshes: int
    wall_time: float
    volume_drift: float
    energy_error: float
    cavity_pressure: float
    cavity_volume: float
    history: dict
    profiles: list
    frames: list = dataclasses.field(default_factory=list)
    rays: dict | None = None            # the ray-grouped material at breakdown
    heap_x: np.ndarray | None = None
    heap_h: np.ndarray | None = None
    heap_edges: np.ndarray | None = None
    ejected_mass: float = 0.0
    slope_corrected: bool = False
    notes: list = dataclasses.field(default_factory=list)
    scene: object = None
    breakdown_mesh: object = None       # MeshTri2 at breakdown (for pictures)
    breakdown_fields: dict | None = None
    min_angle_deg: float = float("nan")        # the smallest element angle met over the run
    min_jacobian_ratio: float = float("nan")   # the smallest min/max Jacobian of an element met

    def metrics(self) -> dict:
        return {"outcome": self.outcome, "crater_radius": float(self.crater_radius),
                "crater_radius_final": float(self.crater_radius_final),
                "breakdown_time": float(self.breakdown_time), "apex_velocity": float(self.apex_velocity),
                "dofs": int(self.dofs), "volume_drift": float(self.volume_drift),
                "wall_time": float(self.wall_time), "resolution": self.resolution, "steps": int(self.steps),
                "remeshes": int(self.remeshes), "energy_error": float(self.energy_error),
                "theta_plus_deg": math.degrees(self.theta_plus), "apex_rise": float(self.apex_rise),
                "min_angle_deg": float(self.min_angle_deg), "min_jacobian_ratio": float(self.min_jacobian_ratio)}

    def write_vtk(self, folder, stem="fem2d"):
        """Write the frames (the asked frame_times, then the state at breakdown) as
        folder/stem_NNNN.vtu with velocity, pressure, sqrt(J2), plastic strain, the yielding
        flag and the initial position, and folder/stem.pvd with their times; returns the .pvd.
        Nothing is written unless asked: this is the only writer of fem2d."""
        from compare.vtk import write_fem_series          # one VTK writer for the project
        frames = list(self.frames) + ([self.breakdown_fields] if self.breakdown_fields is not None else [])
        frames.sort(key=lambda fr: fr["time"])
        return write_fem_series(frames, folder, stem)

    def summary(self) -> str:
        H = self.scene["charge.depth"]
        lines = [
            f"fem2d reference, {self.resolution} ({self.dofs} DOFs): outcome {self.outcome}",
            f"  R+ (intermediate crater radius)  {self.crater_radius:.4g} m  (R+/H = {self.crater_radius / H:.4g})",
            f"  final crater radius (slope)      {self.crater_radius_final:.4g} m",
            f"  breakdown time                   {self.breakdown_time:.4g} s",
            f"  apex velocity at breakdown       {self.apex_velocity:.4g} m/s",
            f"  steps / remeshes / wall time     {self.steps} / {self.remeshes} / {self.wall_time:.1f} s",
            f"  volume drift / energy budget     {self.volume_drift:.1e} / {self.energy_error:.1e}",
            f"  worst element met                {self.min_angle_deg:.3g} deg, Jacobian ratio "
            f"{self.min_jacobian_ratio:.3g}",
        ]
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


# ------------------------------------------------------------------------------ set-up


# the heap from the material's quadrature points: each lands as a point mass, so the bins must
# hold many (400 bins, the radial model's number, left the coarse sand heap noisy by x3)
HEAP_BINS = 120


def scene_setup(scene):
    v = scene.values
    p1_0 = v["charge.cavity_pressure"]
    if p1_0 is None:
        p1_0 = float(eq.initial_cavity_pressure(v["charge.gamma"], v["charge.gas_fraction"], v["charge.energy"],
                                                v["charge.cavity_radius"]))
    mat = Material(v["medium.density"], v["medium.shear_modulus"], v["medium.cohesion"], v["medium.friction"])
    return Setup(mat, gravity=v["ambient.gravity"], roller=("axis",), fixed=("far",),
                 pressures={"surface": v["ambient.pressure"]}, gas=("cavity", float(p1_0), v["charge.gamma"]),
                 lithostatic=(v["ambient.pressure"], 0.0), dynamic=True), p1_0


def scene_mesh(scene, resolution, far=FAR):
    v = scene.values
    H, a = v["charge.depth"], v["charge.cavity_radius"]
    pr = dict(PRESETS[resolution] if isinstance(resolution, str) else resolution)
    pr.setdefault("n_r", layers(H, a, far * H, pr["n_up"], pr["growth"]))
    spec = RayMeshSpec(H=H, a=a, Rf=far * H, n_theta_up=pr["n_up"], n_theta_down=pr["n_down"], n_r=pr["n_r"],
                       max_growth=pr["growth"] * 1.05)
    return ray_mesh(spec), spec, pr


def initial_velocity(scene, Rf):
    """v_r = Q(theta) / R^2 about the charge, Q from (4.1) with r2 the distance to the boundary."""
    v = scene.values
    H, r1, rho = v["charge.depth"], v["charge.cavity_radius"], v["medium.density"]
    alpha, E = v["charge.kinetic_fraction"], v["charge.energy"]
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
        vr = Q / np.maximum(R, 1e-300) ** 2
        return vr * np.sin(th), vr * np.cos(th)
    return fn


# ------------------------------------------------------------------------------ observables


def surface_profile(st):
    """The ground surface now: (x, z) of its P2 nodes sorted outwards, and its initial x."""
    ub = st.space.ub
    X = dof_positions(st.space)
    d = ub.get_dofs("surface")
    rd, zd = d.all("u^1"), d.all("u^2")
    o = np.argsort(st.X0[rd])
    return X[rd][o], X[zd][o], st.X0[rd][o]


def apex(st):
    """Height and vertical velocity of the surface on the axis."""
    ub = st.space.ub
    zd = ub.get_dofs("surface").all("u^2")
    rpos = ub.doflocs[0, zd]
    k = zd[np.argmin(rpos)]
    X = dof_positions(st.space)
    return float(X[k]), float(st.v[k])


def mesh_quality(st):
    """Smallest angle (deg) of the vertex triangles and smallest element Jacobian ratio."""
    m = st.space.mesh
    q = quality(SimpleNamespace(p=m.doflocs[:, :m.nvertices], t=m.t))
    d = st.space.ub.mapping.detDF(st.space.ub.X)
    d = d * np.sign(d.mean(axis=1))[:, None]              # signed: a folding element goes below 0
    ratio = float(np.min(d.min(axis=1) / d.max(axis=1)))
    return q["min_angle_deg"], ratio


def material_rays(st, H, rho, n_bins, theta_max):
    """The material grouped into rays by its initial angle about the charge: each element's
    mass, and per ray the mass, centre of mass and mean velocity (as the radial model's rays)."""
    sp_ = st.space
    w = sp_.w
    mass_q = rho * 2 * math.pi * w                        # per quadrature point
    X = dof_positions(sp_)
    xq = sp_.vec_of(X)                                    # current positions at the qps
    x0q = sp_.vec_of(st.X0)                               # initial positions
    vq = sp_.vec_of(st.v)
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


class _Progress:
    def __init__(self, enabled, target):
        self.on = enabled
        self.target = target
        self.t0 = _time.perf_counter()
        self.last = 0.0

    def update(self, rise, t, steps, remeshes, force=False):
        if not self.on:
            return
        now = _time.perf_counter()
        if not force and now - self.last < 0.5:
            return
        self.last = now
        f = max(0.0, min(1.0, rise / self.target)) if self.target > 0 else 0.0
        bar = "#" * int(30 * f) + "." * (30 - int(30 * f))
        sys.stderr.write(f"\r  fem2d [{bar}] rise {100 * f:5.1f}% of breakdown  t = {t:.4g} s  "
                         f"steps {steps}  remeshes {remeshes}  {now - self.t0:6.0f} s ")
        sys.stderr.flush()

    def close(self):
        if self.on:
            sys.stderr.write("\n")


def solve(scene, resolution="coarse", *, profile_rises=(1 / 6, 1 / 3, 1 / 2), profile_times=(),
          frame_times=(), progress=None, far=FAR, max_steps=20000, remesh_angle=12.0, remesh_ratio=0.25,
          motion=0.05, damping=0.0):
    """Run the finite-element reference on a scene (a Scene, a shipped name or a path).

    resolution: "coarse", "medium" or "fine" (PRESETS). motion: largest move of the surface in
    a step, as a fraction of the smallest element size at the surface. Returns a FemResult."""
    t_start = _time.perf_counter()
    scene = load_scene(scene)
    if isinstance(resolution, str) and resolution not in PRESETS:
        raise ValueError(f"resolution = {resolution!r}: it must be one of {', '.join(PRESETS)}")
    v = scene.values
    H = v["charge.depth"]
    rho = v["medium.density"]
    setup, p1_0 = scene_setup(scene)
    setup.damping = damping
    rm, spec, preset = scene_mesh(scene, resolution, far)
    mesh = rm.quadratic()
    sim = Simulation(mesh, setup, velocity=initial_velocity(scene, spec.Rf))
    rise_break = v["model.breakdown_rise"] * H
    t_char = max(H * math.sqrt(rho / p1_0), math.sqrt(H / v["ambient.gravity"]) if v["ambient.gravity"] > 0 else 0)
    t_max = v["model.max_time"] or 40.0 * t_char
    prog = _Progress(sys.stderr.isatty() if progress is None else progress, rise_break)
    notes = []
    if v["medium.cohesion"] <= 0.0 and v["medium.friction"] <= 0.0:
        notes.append("the medium has no strength (c = k = 0): the gas pushing it is Rayleigh-Taylor unstable at "
                     "the cavity wall, the mesh tangles and the result depends on round-off; the reference is "
                     "not reliable here (docs/limits.md)")

    vol0 = sim.state.space.volume()
    hist = {k: [] for k in ("time", "apex_rise", "apex_velocity", "cavity_pressure", "cavity_volume",
                             "kinetic_energy", "elastic_energy", "gravity_energy", "gas_work", "ambient_work",
                             "plastic_dissipation", "volume", "dt", "newton", "factorisations", "wall",
                             "plastic_fraction")}

    def record(s):
        st = s.state
        z, w = apex(st)
        e = s.energies()
        hist["time"].append(st.t)
        hist["apex_rise"].append(z)
        hist["apex_velocity"].append(w)
        hist["cavity_pressure"].append(st.p1)
        hist["cavity_volume"].append(2 * math.pi * st.V1)
        for key, name in (("kinetic_energy", "kinetic"), ("elastic_energy", "elastic"),
                          ("gravity_energy", "gravity"), ("gas_work", "gas_work"),
                          ("ambient_work", "ambient_work"), ("plastic_dissipation", "plastic")):
            hist[key].append(2 * math.pi * e[name])
        hist["volume"].append(st.space.volume())
        hist["plastic_fraction"].append(float(st.yielding.mean()))

    record(sim)
    hist["dt"].append(0.0)
    hist["newton"].append(0)
    hist["factorisations"].append(0)
    hist["wall"].append(_time.perf_counter() - t_start)
    profiles = []
    rise_levels = sorted(f * H for f in profile_rises)
    times = sorted(set(float(t) for t in profile_times) | set(float(t) for t in frame_times))
    frames = []
    krise = 0
    while times and times[0] <= sim.state.t:             # outputs at the start: the initial state
        hit = times.pop(0)
        if hit in [float(t) for t in frame_times]:
            frames.append(_frame(sim.state))
        if hit in [float(t) for t in profile_times]:
            x, zz, _ = surface_profile(sim.state)
            profiles.append(Profile(time=sim.state.t, rise=apex(sim.state)[0], label=f"t={hit:g}", x=x, z=zz))
    # the first step: the surface moves about `motion` of an element under its velocity and
    # the acceleration of the gas on the roof, a0 ~ p1 / (rho (H - r1))
    h_min = _surface_size(sim.state)
    a0 = p1_0 / (rho * (H - v["charge.cavity_radius"]))
    d = motion * h_min
    dt = 2 * d / (math.sqrt(2 * a0 * d) + 1e-300)
    dt = min(dt, CAVITY_MOTION * motion * _boundary_time(sim.state, ("cavity",)))
    outcome = None
    steps = 0
    remeshes = 0
    fresh = mesh_quality(sim.state)
    worst = fresh                  # the worst element quality met over the run (every step is checked)
    cuts = 0
    prev = None
    good = (sim, sim.state, prev, steps, remeshes, len(profiles), len(frames), list(times), krise, len(notes))
    interrupted = False
    work_max = [0.0]
    while outcome is None:
        try:
            # the last finished step: what an interrupt keeps
            good = (sim, sim.state, prev, steps, remeshes, len(profiles), len(frames), list(times), krise, len(notes))
            st = sim.state
            z_now, w_now = apex(st)
            if steps >= max_steps:
                outcome = "step_limit"
                notes.append(f"max_steps = {max_steps} reached at t = {st.t:.4g} s")
                break
            if st.t >= t_max:
                outcome = "timeout"
                notes.append(f"max_time = {t_max:.4g} s reached before breakdown")
                break
            dt_step = min(dt, t_max - st.t)
            hit = None
            if times and st.t + dt_step >= times[0] - 1e-15 * max(1.0, st.t):
                dt_step = max(times[0] - st.t, 1e-9 * t_char)
                hit = times.pop(0)
            saved = sim.state
            try:
                info = sim.step(dt_step)
            except StepFailed as e:
                sim.state = saved
                cuts += 1
                if cuts > 10:
                    outcome = "failed"
                    notes.append(f"the step at t = {st.t:.6g} s (step {steps + 1}) failed after 10 cuts of dt: {e}")
                    break
                dt *= 0.5
                if hit is not None:
                    times.insert(0, hit)
                continue
            cuts = 0
            steps += 1
            prev = saved
            record(sim)
            hist["dt"].append(dt_step)
            hist["newton"].append(info["iterations"])
            hist["factorisations"].append(info["factorisations"])
            hist["wall"].append(_time.perf_counter() - t_start)
            stn = sim.state
            off, work = _energy_off(hist, work_max)
            if off > ENERGY_LIMIT * work and steps > 10:
                outcome = "failed"
                notes.append(f"the energy budget is off by {100 * off / work:.0f}% of the work done at t = {stn.t:.6g} s "
                             f"(step {steps}, {remeshes} remeshes): the mesh no longer carries the flow")
                break
            z_new, w_new = apex(stn)
            # outputs at apex rises and times
            while krise < len(rise_levels) and z_new >= rise_levels[krise] > z_now - 1e-300:
                s_ = (rise_levels[krise] - z_now) / (z_new - z_now) if z_new > z_now else 1.0
                profiles.append(_interp_profile(prev, stn, s_, H, f"{profile_rises_label(rise_levels[krise] / H)}"))
                krise += 1
            if hit is not None:
                if hit in [float(t) for t in profile_times]:
                    x, zz, _ = surface_profile(stn)
                    profiles.append(Profile(time=stn.t, rise=z_new, label=f"t={hit:g}", x=x, z=zz))
                if hit in [float(t) for t in frame_times]:
                    frames.append(_frame(stn))
            prog.update(z_new, stn.t, steps, remeshes)
            if z_new >= rise_break:
                outcome = "breakdown"
                break
            if w_new <= 0.0 and steps > 2:
                outcome = "camouflet"
                break
            # the next step: no node of the ground surface moves more than `motion` of the length
            # of its edges, nor a node of the cavity wall more than CAVITY_MOTION x that
            # (benchmarks/fem2d_timestep.py)
            lim = motion * min(_boundary_time(stn, ("surface",)), CAVITY_MOTION * _boundary_time(stn, ("cavity",)))
            grow = 1.25 if info["iterations"] <= 10 else (1.0 if info["iterations"] <= 15 else 0.7)
            dt = min(lim, grow * dt_step if hit is None else max(dt, dt_step))
            # a new mesh when the elements' quality drops below the bounds and well below what a
            # fresh mesh of the current domain had
            ang, ratio = mesh_quality(stn)
            worst = (min(worst[0], ang), min(worst[1], ratio))
            if (ang < remesh_angle and ang < 0.7 * fresh[0]) or (ratio < remesh_ratio and ratio < 0.7 * fresh[1]):
                try:
                    sim = _remesh(sim, spec, preset)
                    fresh = mesh_quality(sim.state)
                    remeshes += 1
                except Exception as e:                      # keep going on the old mesh, say so
                    notes.append(f"remeshing failed at t = {stn.t:.4g} s ({e}); continuing on the old mesh")
                    remesh_angle = -1.0
                    remesh_ratio = -1.0
        except KeyboardInterrupt:
            sim, sim.state, prev, steps, remeshes, n_prof, n_fr, times, krise, n_notes = good
            del profiles[n_prof:], frames[n_fr:], notes[n_notes:]
            for key in hist:
                del hist[key][steps + 1:]
            outcome = "interrupted"
            interrupted = True
            notes.append(f"interrupted at t = {sim.state.t:.6g} s after {steps} steps; the last finished step kept")
    prog.close()
    st = sim.state
    H_ = H
    res = _finish(scene, sim, prev, outcome, rise_break, hist, profiles, frames, notes, resolution, steps,
                  remeshes, vol0, t_start, H_)
    res.min_angle_deg, res.min_jacobian_ratio = float(worst[0]), float(worst[1])
    if interrupted:
        raise Interrupted(res)
    return res


def _energy_off(hist, work_max):
    """The energy budget at the last step: |gas + ambient work - (kinetic + elastic + gravity +
    plastic dissipation)| and the largest work done so far (kept in work_max[0])."""
    lhs = hist["gas_work"][-1] + hist["ambient_work"][-1]
    rhs = hist["kinetic_energy"][-1] - hist["kinetic_energy"][0] + hist["elastic_energy"][-1] \
        + hist["gravity_energy"][-1] + hist["plastic_dissipation"][-1]
    work_max[0] = max(work_max[0], abs(lhs))
    return abs(lhs - rhs), max(work_max[0], 1e-300)


def profile_rises_label(f):
    for frac, lab in ((1 / 6, "H/6"), (1 / 3, "H/3"), (1 / 2, "H/2")):
        if abs(f - frac) < 1e-9:
            return lab
    return f"{f:g}H"


def _surface_speed(st):
    ub = st.space.ub
    d = ub.get_dofs("surface")
    rd, zd = d.all("u^1"), d.all("u^2")
    return float(np.max(np.hypot(st.v[rd], st.v[zd])))


def _boundary_time(st, names=("surface", "cavity")):
    """min over the edges of these boundaries of length / speed of its end nodes."""
    m = st.space.mesh
    ub = st.space.ub
    out = np.inf
    for name in names:
        f = m.boundaries[name]
        e = m.facets[:, f]
        L = np.hypot(*(m.doflocs[:, e[1]] - m.doflocs[:, e[0]]))
        nd = ub.nodal_dofs
        sp = np.maximum(np.hypot(st.v[nd[0, e[0]]], st.v[nd[1, e[0]]]), np.hypot(st.v[nd[0, e[1]]], st.v[nd[1, e[1]]]))
        out = min(out, float(np.min(L / np.maximum(sp, 1e-300))))
    return out


def _surface_size(st):
    m = st.space.mesh
    f = m.boundaries["surface"]
    e = m.facets[:, f]
    p = m.doflocs
    return float(np.min(np.hypot(*(p[:, e[1]] - p[:, e[0]]))))


def _interp_profile(a, b, s, H, label):
    xa, za, _ = surface_profile(a.state if hasattr(a, "state") else a)
    xb, zb, _ = surface_profile(b)
    if xa.shape != xb.shape:            # a remesh between: take the later one
        xa, za = xb, zb
    x = xa + s * (xb - xa)
    z = za + s * (zb - za)
    t = a.t + s * (b.t - a.t)
    return Profile(time=float(t), rise=float(z[0]), label=label, x=x, z=z)


def _frame(st):
    """The fields of a state for a VTK frame (copied)."""
    sp_ = st.space
    s2 = np.einsum("ieq,ieq->eq", st.s, st.s)
    return dict(time=st.t, doflocs=sp_.mesh.doflocs.copy(), t=sp_.mesh.t.copy(), ub_nodal=sp_.ub.nodal_dofs.copy(),
                ub_facet=sp_.ub.facet_dofs.copy(), v=st.v.copy(), X0=st.X0.copy(), p=st.p.copy(),
                tau=np.sqrt(s2 / 2).mean(axis=1), gp=st.gp.mean(axis=1), yielding=st.yielding.mean(axis=1))


def _remesh(sim, spec, preset):
    from .remesh import remesh
    return remesh(sim, spec, preset)


def _finish(scene, sim, prev, outcome, rise_break, hist, profiles, frames, notes, resolution, steps, remeshes,
            vol0, t_start, H):
    v = scene.values
    st = sim.state
    hist = {k: np.array(val) for k, val in hist.items()}
    t_end = st.t
    z_end, w_end = apex(st)
    if outcome == "breakdown" and prev is not None:
        # interpolate the breakdown instant between the last two states
        z_prev = hist["apex_rise"][-2]
        s_ = (rise_break - z_prev) / (z_end - z_prev) if z_end > z_prev else 1.0
        t_end = hist["time"][-2] + s_ * (st.t - hist["time"][-2])
        w_end = hist["apex_velocity"][-2] + s_ * (w_end - hist["apex_velocity"][-2])
        z_end = rise_break
    res = FemResult(outcome="ejection" if outcome == "breakdown" else outcome, crater_radius=0.0,
                    crater_radius_final=0.0, breakdown_time=float(t_end), apex_velocity=float(w_end),
                    apex_rise=float(z_end), theta_plus=0.0, resolution=resolution if isinstance(resolution, str) else "custom",
                    dofs=st.space.ub.N + st.space.pb.N, steps=steps, remeshes=remeshes, wall_time=0.0,
                    volume_drift=float(st.space.volume() / vol0 - 1.0), energy_error=0.0,
                    cavity_pressure=float(st.p1), cavity_volume=float(2 * math.pi * st.V1), history=hist,
                    profiles=profiles, frames=frames, notes=notes, scene=scene)
    # the energy budget: gas work + ambient work = kinetic + elastic + gravity + plastic dissipation
    lhs = hist["gas_work"] + hist["ambient_work"]
    rhs = hist["kinetic_energy"] - hist["kinetic_energy"][0] + hist["elastic_energy"] + hist["gravity_energy"] \
        + hist["plastic_dissipation"]
    scale = max(float(np.max(np.abs(lhs))), 1e-300)
    res.energy_error = float(np.max(np.abs(lhs - rhs)) / scale)
    if outcome == "breakdown":
        theta_max = math.radians(89.9)
        n_bins = 4 * PRESETS["coarse"]["n_up"] if not isinstance(resolution, str) else 2 * PRESETS[resolution]["n_up"]
        rays = material_rays(st, H, v["medium.density"], n_bins, theta_max)
        ok = rays["mass"] > 0
        b = ballistic_stage(rays["angle"][ok], rays["x"][ok], rays["z"][ok], rays["u"][ok], rays["w"][ok],
                            rays["mass"][ok], H=H, g=v["ambient.gravity"], friction=v["medium.friction"],
                            rho1=v["medium.heap_density"], heap=False)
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
        pb_ = ballistic_stage(P["angle"][inside], P["x"][inside], P["z"][inside], P["u"][inside], P["w"][inside],
                              P["mass"][inside], H=H, g=v["ambient.gravity"], friction=v["medium.friction"],
                              rho1=v["medium.heap_density"], heap=True, segments=False,
                              heap_bins=HEAP_BINS)
        res.heap_x, res.heap_h, res.heap_edges = pb_.heap_x, pb_.heap_h, pb_.heap_edges
        res.ejected_mass = float(np.sum(P["mass"][inside][pb_.ejected]))
    elif outcome == "camouflet":
        res.crater_radius = res.crater_radius_final = 0.0
    res.breakdown_mesh = st.space.mesh
    res.breakdown_fields = _frame(st)
    res.wall_time = _time.perf_counter() - t_start
    return res
