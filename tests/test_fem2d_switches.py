"""The switches of fem2d.solve that turn the continuum into the radial model one assumption at
a time (fem2d.switches, docs/fem2d.md "Switches"): kinematics, deviator, cone, overburden,
initial. The defaults are pinned by tests/test_fem2d_reference.py; here each switch is checked
against something computed another way:

- the ray-shear return map against a 1D elastic-perfectly-plastic shear (tau = mu gamma up to
  c + k p) and a pure normal deviatoric strain (no stress), its tangent against a difference;
- radial kinematics: no velocity across the rays at any node (round-off), the volume kept; the
  initial flow Q / R^2 inside a cone kept by the projection as well as with free kinematics
  (no locking of P2/P1 with half the velocity unknowns);
- overburden = False: tau_y lower by exactly k rho g depth0; cone: the material beyond theta0
  does not move, through a remesh;
- initial = "point-mass": each ray's kinetic energy m v0^2 / 2 of the radial model;
- the chain free/full -> radial -> ray-shear -> cone -> no overburden (-> point-mass) runs to
  breakdown on sand-404 (XCOARSE, one step coarser than the coarse preset, as
  tests/test_fem2d_hard_cases.py; the coarse preset and Schooner in the slow set).
"""
import math

import numpy as np
import pytest

import fem2d
import radial
from fem2d import dome
from fem2d.material import S2, return_map, yield_limit
from fem2d.remesh import remesh
from fem2d.stepper import _reduced, dof_positions, node_dofs, velocity_dofs
from fem2d.switches import DEFAULTS, shear_mode
from radial import equations as eq

# one step coarser than the coarse preset (tests/test_fem2d_hard_cases.py)
XCOARSE = dict(n_up=12, n_down=4, growth=1.44 ** 2)
SAND = radial.load_scene("sand-404")
SCHOONER = radial.load_scene("schooner")


def _rays(X, rd, zd, H):
    """Along-ray and across-ray unit vectors at the nodes, from the charge centre (0, -H)."""
    dr, dz = X[rd], X[zd] + H
    R = np.hypot(dr, dz)
    return np.array([dr / R, dz / R]), np.array([dz / R, -dr / R])


def _across(state, H):
    """max |v . e_t| over the nodes / max |v|."""
    rd, zd = node_dofs(state.space)
    _, et = _rays(dof_positions(state.space), rd, zd, H)
    v = np.array([state.v[rd], state.v[zd]])
    return float(np.max(np.abs(np.einsum("in,in->n", v, et))) / np.max(np.abs(v)))


# ------------------------------------------------------------------------------ the values


@pytest.mark.parametrize("kw, words", [
    (dict(kinematics="rays"), r"kinematics = 'rays': it must be one of 'free', 'radial'"),
    (dict(deviator="shear"), r"deviator = 'shear': it must be one of 'full', 'ray-shear'"),
    (dict(initial="mass"), r"initial = 'mass': it must be one of 'field', 'point-mass'"),
    (dict(overburden="no"), r"overburden = 'no': it must be True or False"),
    (dict(cone=-5.0), r"cone = -5.0: it must be None, 'scene'"),
    (dict(cone=200), r"cone = 200: .*0 < theta0 <= 180"),
    (dict(cone="sky"), r"cone = 'sky'"),
    (dict(cone=True), r"cone = True"),
    (dict(cone=float("nan")), r"cone = nan"),
    (dict(mesh="ray"), r"mesh = 'ray': it must be one of conformal, rays"),
    (dict(mesh=None), r"mesh = None: it must be one of conformal, rays"),
])
def test_bad_switch_values_are_refused(kw, words):
    with pytest.raises(ValueError, match=words):
        fem2d.solve("sand-404", resolution=XCOARSE, progress=False, **kw)


def test_cone_scene_is_theta_max():
    run = dome.DomeRun(SAND, XCOARSE, progress=False, cone="scene")
    assert run.switches["cone"] == SAND["model.theta_max_deg"] == 89.5
    assert run.sim.setup.cone == pytest.approx(math.radians(89.5), rel=1e-15)
    assert dome.DomeRun(SAND, XCOARSE, progress=False, cone=40).switches["cone"] == 40.0


# ------------------------------------------------------------------------------ ray-shear material

ANGLES = np.radians([0.0, 30.0, 60.0, 89.0, 120.0, 180.0])


def _point_basis():
    """Points at ANGLES about a charge centre, their e_r, e_t computed here, and e_s."""
    centre = (0.0, -2.0)
    R = 0.7
    r = R * np.sin(ANGLES)
    z = centre[1] + R * np.cos(ANGLES)
    er = np.array([np.sin(ANGLES), np.cos(ANGLES)])
    et = np.array([np.cos(ANGLES), -np.sin(ANGLES)])
    return er, et, shear_mode(r, z, centre)


def _g_of(G2, Gtt):
    """g-vector [Grr, Grz, Gzr, Gzz, Gtt] of a displacement gradient G2 (2, 2, n) in the rz plane."""
    return np.array([G2[0, 0], G2[0, 1], G2[1, 0], G2[1, 1], Gtt])


def _tau(s, er, et):
    """tau_r_theta = e_r . s . e_t of Mandel deviators s (4, n)."""
    S = np.array([[s[0], s[3] / S2], [s[3] / S2, s[1]]])
    return np.einsum("in,ijn,jn->n", er, S, et)


def test_ray_shear_is_a_1d_elastic_perfectly_plastic_shear():
    """Shear increments along e_s at six angles: tau = mu gamma until c + k p, then constant, and
    elastic unloading; the reference is the 1D law with the Hughes-Winget strain of the
    increment, dgamma = dG / (1 - dG^2 / 16) for G = (dG / 2) (e_r e_t + e_t e_r) (no spin)."""
    er, et, es = _point_basis()
    n = ANGLES.size
    mu, c, k = 3.0e6, 2.0e3, 0.5
    p = np.full(n, 1.0e4)
    tau_y = c + k * 1.0e4
    A = np.einsum("in,jn->ijn", er, et) + np.einsum("in,jn->ijn", et, er)
    s = np.zeros((4, n))
    tau_ref = 0.0
    loads = [2.5e-4] * 14 + [-2.5e-4] * 6
    plateau = 0
    for dG in loads:
        m = return_map(s, _g_of(0.5 * dG * A, np.zeros(n)), p, mu, c, k, tangent=False, mode=es)
        s = m["s"]
        tau_ref = float(np.clip(tau_ref + mu * dG / (1.0 - dG * dG / 16.0), -tau_y, tau_y))
        np.testing.assert_allclose(_tau(s, er, et), tau_ref, rtol=1e-12, atol=1e-12 * tau_y)
        np.testing.assert_allclose(s, S2 * _tau(s, er, et) * es, rtol=0, atol=1e-12 * tau_y)  # the mode alone
        assert np.all(m["plastic"]) == (tau_ref == tau_y)
        plateau += tau_ref == tau_y
    assert plateau == 5 and tau_ref == pytest.approx(tau_y - 6 * 2.5e-4 * mu, rel=1e-6)   # yielded, unloaded


def test_ray_shear_carries_no_normal_deviator():
    """A pure normal deviatoric strain along the rays, eps (e_r e_r - (e_t e_t + hoop) / 2), gives
    no stress in the ray-shear mode; the full deviator gives 2 mu eps of it."""
    er, et, es = _point_basis()
    n = ANGLES.size
    mu, eps = 3.0e6, 1e-4
    G2 = eps * (np.einsum("in,jn->ijn", er, er) - 0.5 * np.einsum("in,jn->ijn", et, et))
    g = _g_of(G2, np.full(n, -0.5 * eps))
    s0, p = np.zeros((4, n)), np.full(n, 1e4)
    m = return_map(s0, g, p, mu, 1e9, 0.0, tangent=False, mode=es)
    assert np.max(np.abs(m["s"])) < 1e-12 * mu * eps
    full = return_map(s0, g, p, mu, 1e9, 0.0, tangent=False)
    srr_along = np.einsum("in,ijn,jn->n", er, np.array([[full["s"][0], full["s"][3] / S2],
                                                       [full["s"][3] / S2, full["s"][1]]]), er)
    np.testing.assert_allclose(srr_along, 2 * mu * eps, rtol=1e-3)


@pytest.mark.parametrize("load", ["elastic", "plastic"])
def test_ray_shear_tangent_is_the_derivative(load):
    """ds/dg = D E and ds/dp of the ray-shear return map against central differences, with the
    overburden left out of the yield pressure (p_lith), elastic and on the yield surface."""
    rng = np.random.default_rng(7)
    er, et, es = _point_basis()
    n = ANGLES.size
    mu, c, k = 3.0e6, 1.0e3, 0.6
    amp = 1e-4 if load == "elastic" else 3e-3
    g = amp * rng.standard_normal((5, n))
    if load == "plastic":                        # and a shear along e_s well beyond the yield strain
        A = np.einsum("in,jn->ijn", er, et) + np.einsum("in,jn->ijn", et, er)
        g += _g_of(5e-3 * A, np.zeros(n))
    p = 1e4 * (1 + rng.random(n))
    p_lith = 0.3 * p
    s0 = np.zeros((4, n))                      # the rotation of s_old is left out of the tangent
    m = return_map(s0, g, p, mu, c, k, mode=es, p_lith=p_lith)
    assert np.all(m["plastic"]) if load == "plastic" else not np.any(m["plastic"])
    dsdg = np.einsum("ijn,jan->ian", m["D"], m["E"])
    h = 1e-7 * amp
    for a in range(5):
        dg = np.zeros((5, n))
        dg[a] = h
        fd = (return_map(s0, g + dg, p, mu, c, k, tangent=False, mode=es, p_lith=p_lith)["s"]
              - return_map(s0, g - dg, p, mu, c, k, tangent=False, mode=es, p_lith=p_lith)["s"]) / (2 * h)
        np.testing.assert_allclose(dsdg[:, a], fd, rtol=1e-6, atol=1e-6 * mu)
    hp = 1e-6 * p
    fd = (return_map(s0, g, p + hp, mu, c, k, tangent=False, mode=es, p_lith=p_lith)["s"]
          - return_map(s0, g, p - hp, mu, c, k, tangent=False, mode=es, p_lith=p_lith)["s"]) / (2 * hp)
    np.testing.assert_allclose(m["dsdp"], fd, rtol=1e-6, atol=1e-8 * k)
    if load == "plastic":
        assert np.max(np.abs(m["D"])) < 1e-12 * mu and np.all(np.abs(m["dsdp"]).sum(0) > 0)


def test_assembled_tangent_with_the_switches():
    """The Newton tangent T^T K T of radial kinematics, ray-shear, a cone and no overburden
    against a central difference of T^T R along T a, on Schooner (XCOARSE) at the start of the
    dome stage, with an increment that makes some points yield (test_fem2d_tangent's check)."""
    run = dome.DomeRun(SCHOONER, XCOARSE, progress=False, kinematics="radial", deviator="ray-shear", cone=60.0,
                       overburden=False)
    sim = run.sim
    st, pat, dt = sim.state, sim.state.pattern, 1e-3
    T, nu = sim._reduction(st)                 # nu: the along-ray unknowns, then pressures and p1
    rng = np.random.default_rng(2)
    x = np.concatenate([np.zeros(pat.Nu), st.p, [st.p1]])
    a = np.zeros(T.shape[1])
    a[:nu] = 3e-3 * rng.standard_normal(nu)
    x[pat.free] += T @ a
    ev = sim._evaluate(st, x, dt, tangent=False)
    assert ev["m"]["plastic"].mean() > 0.05
    K = _reduced(ev["tangent"](), (T, nu))
    va = rng.standard_normal(T.shape[1])
    va[:nu] *= 1e-3
    va[nu:] *= 1e-3 * np.abs(x[pat.Nu:]).max()
    v = np.zeros_like(x)
    v[pat.free] = T @ va
    eps = 1e-6
    fd = T.T @ ((sim._evaluate(st, x + eps * v, dt, tangent=False)["R"]
                 - sim._evaluate(st, x - eps * v, dt, tangent=False)["R"]) / (2 * eps))[pat.free]
    assert np.linalg.norm(K @ va - fd) < 1e-8 * np.linalg.norm(fd)


# ------------------------------------------------------------------------------ radial kinematics


def test_radial_kinematics_moves_along_the_rays_and_keeps_the_volume():
    """Schooner (an initial velocity to project) with radial kinematics: at the start, after a
    few steps and after a remesh, no node moves across its ray (round-off), and each
    Lagrangian step keeps the medium's volume as the free run does (< 1e-9 a step,
    tests/test_fem2d_dome.py)."""
    H = SCHOONER["charge.depth"]
    run = dome.DomeRun(SCHOONER, XCOARSE, progress=False, kinematics="radial")
    assert _across(run.sim.state, H) < 1e-12
    dt = run.first_dt()
    vols = [run.sim.state.space.volume()]
    X_start = dof_positions(run.sim.state.space)
    for _ in range(4):
        step = run.try_step(dt)
        assert step is not None, run.notes
        run.record(step)
        dt = run.next_dt(step)
        assert _across(run.sim.state, H) < 1e-12
        vols.append(run.sim.state.space.volume())
    assert np.max(np.abs(np.diff(vols))) / vols[0] < 1e-9
    # every node has moved along its ray: the displacement is parallel to its ray
    st = run.sim.state
    rd, zd = node_dofs(st.space)
    du = dof_positions(st.space) - X_start
    _, et = _rays(X_start, rd, zd, H)
    d = np.array([du[rd], du[zd]])
    assert np.max(np.abs(np.einsum("in,in->n", d, et))) < 1e-12 * np.max(np.abs(d))
    run.sim = remesh(run.sim, run.spec, run.preset)
    assert _across(run.sim.state, H) < 1e-12
    step = run.try_step(dt)
    assert step is not None and _across(run.sim.state, H) < 1e-12


def test_radial_kinematics_does_not_lock():
    """The initial flow Q(theta) / R^2 inside a cone of 60 deg (the rays beyond it held: in the
    radial kinematics a ray that ends on the fixed far circle cannot move) is kept by the
    incompressible projection with half the velocity unknowns as well as with all of them:
    P2 / P1 with the radial constraint does not lock (Schooner, coarse: 0.987 of the free
    projection's kinetic energy measured)."""
    ke = {}
    for kin in ("free", "radial"):
        sim = dome.DomeRun(SCHOONER, "coarse", progress=False, kinematics=kin, cone=60.0).sim
        ke[kin] = sim._potentials(sim.state)["kinetic"]
    space = sim.state.space
    vq = space.vec_of(velocity_dofs(space, dome.initial_velocity(SCHOONER, 8 * SCHOONER["charge.depth"],
                                                                    cone=60.0)))
    interpolated = 0.5 * SCHOONER["medium.density"] * float(np.sum((vq ** 2).sum(0) * space.w))
    assert ke["radial"] / ke["free"] > 0.98
    assert 0.9 < ke["radial"] / interpolated < 1.0
    # without a cone, the field above the ground corner (82.8 deg) as interpolated (below it the
    # discrete projection leaks, docs/fem2d.md)
    st = dome.DomeRun(SCHOONER, "coarse", progress=False, kinematics="radial").sim.state
    sp_, H = st.space, SCHOONER["charge.depth"]
    up = np.degrees(np.arctan2(sp_.r, sp_.z + H)) < 82.8
    vq = sp_.vec_of(st.v)
    vi = sp_.vec_of(velocity_dofs(sp_, dome.initial_velocity(SCHOONER, 8 * H)))
    assert float(np.sum(((vq ** 2).sum(0) * sp_.w)[up])) == pytest.approx(float(np.sum(((vi ** 2).sum(0) * sp_.w)[up])),
                                                                          rel=0.01)


def _ray_leak():
    import importlib.util
    from pathlib import Path
    path = Path(__file__).resolve().parent.parent / "benchmarks" / "fem2d_ray_leak.py"
    spec = importlib.util.spec_from_file_location("fem2d_ray_leak", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_rays_ending_on_the_fixed_far_circle_lock_only_slowly():
    """The elastic deep cavity of fem2d.verify (benchmarks/fem2d_ray_leak.py; far circle fixed at
    12 d, the ground meeting it at 85.2 deg). Free, the wall moves as Lame's cavity at every angle
    on every mesh. Held along the rays, a ray that ends on the fixed far circle cannot move in the
    continuum (r^2 a constant along it), and the discrete one approaches that only slowly: the
    wall straight down moves 0.99 of Lame's on the coarsest mesh and about half on the mesh four
    times finer (0.513 measured). With a cone inside the corner angle every moving ray ends on
    the ground and the top of the wall converges (0.966, 0.971 measured on the two finer meshes;
    the free wall's 1.009)."""
    leak = _ray_leak()
    down = {}
    for lv in (1, 4):
        th, u, _ = leak.wall_displacement(lv, "free")
        assert np.all(np.abs(u - 1.0) < 0.015), (lv, u)
        th, u, _ = leak.wall_displacement(lv, "radial")
        down[lv] = u[np.argmax(th)]
        assert abs(u[np.argmin(th)] - 1.0) < 0.01                       # the rays to the ground move
    assert down[1] > 0.95 and down[4] < 0.6
    top = [leak.wall_displacement(lv, "radial", 85.0)[1][0] for lv in (2, 4)]
    assert abs(top[1] / top[0] - 1.0) < 0.01 and 0.9 < top[1] < 1.0


@pytest.mark.parametrize("args, says", [
    (["--levels", "a,b"], "--levels = 'a,b': give comma-separated numbers from 0.5"),
    (["--levels", "0"], "--levels = '0'"),
    (["--angles", "200"], "--angles = '200': give comma-separated numbers from 0 to 180"),
])
def test_the_leak_benchmark_refuses_a_bad_value_in_one_line(tmp_path, args, says):
    import subprocess
    import sys
    from pathlib import Path
    script = Path(__file__).resolve().parent.parent / "benchmarks" / "fem2d_ray_leak.py"
    r = subprocess.run([sys.executable, str(script), *args], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and says in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and r.stdout == "" and list(tmp_path.iterdir()) == []


def _mesh_lines(args, cwd):
    import subprocess
    import sys
    from pathlib import Path
    script = Path(__file__).resolve().parent.parent / "benchmarks" / "fem2d_mesh_lines.py"
    return subprocess.run([sys.executable, str(script), *args], cwd=cwd, capture_output=True, text=True, timeout=120)


def test_the_mesh_lines_benchmark_measures_the_angle_to_the_rays(tmp_path):
    """benchmarks/fem2d_mesh_lines.py on the coarse preset: the rays mesh's lines 0 deg off the
    rays, the conformal ones 5-15 deg in the median and beyond 45 deg at the most (docs/fem2d.md
    gives 9.6 and 63 deg for sand-404); slivers only on the rays mesh; a bad value one line, exit 2."""
    r = _mesh_lines(["--scenes", "sand-404", "--presets", "coarse"], tmp_path)
    assert r.returncode == 0, r.stderr
    rows = {line.split("|")[3].strip(): [c.strip() for c in line.split("|")[4:6]]
            for line in r.stdout.splitlines() if line.startswith("| sand-404 | coarse |")}
    assert sorted(rows) == ["conformal", "rays"], r.stdout
    med, _, top = (float(x) for x in rows["conformal"][0].split("/"))
    assert 5.0 < med < 15.0 and top > 45.0, rows
    assert [float(x) for x in rows["rays"][0].split("/")] == [0.0, 0.0, 0.0], rows
    assert float(rows["rays"][1]) < 10.0 < float(rows["conformal"][1]), rows
    for args, says in ((["--presets", "huge"], "--presets: 'huge' is not a preset"),
                       (["--scenes", "nowhere"], "--scenes:")):
        r = _mesh_lines(args, tmp_path)
        assert r.returncode == 2 and says in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and r.stdout == "" and list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------------ overburden, cone


def _off_the_rays(space, H, theta):
    """The largest angle [rad] between a mesh vertex (about the charge centre) and the nearest
    of the rays theta (the triangles' corners: the P2 mesh's p holds the edge midpoints too,
    and a diagonal's midpoint lies between two rays)."""
    P = space.mesh.p[:, np.unique(space.mesh.t)]
    ang = np.arctan2(P[0], P[1] + H)
    return float(np.max(np.min(np.abs(ang[:, None] - theta[None, :]), axis=1)))


def test_the_rays_mesh_keeps_its_lines_on_the_rays_through_steps_and_a_remesh():
    """mesh = "rays": every vertex on one of the rays from the charge centre (at the preset's
    angles, fem2d.mesh.ray_angles), after a few steps held to the rays, after a remesh (which
    takes the spec's method) and more steps; the conformal mesh is not, at the start nor after
    its remesh (up to 62-72 deg off the rays, docs/fem2d.md). The result records the mesh."""
    from fem2d.mesh import ray_angles
    H = SAND["charge.depth"]
    theta = ray_angles(math.acos(1.0 / dome.FAR), XCOARSE["n_up"], XCOARSE["n_down"])
    off, remeshed = {}, {}
    for mesh in ("rays", "conformal"):
        run = dome.DomeRun(SAND, XCOARSE, progress=False, kinematics="radial", mesh=mesh)
        dt = run.first_dt()
        worst = _off_the_rays(run.sim.state.space, H, theta)
        for k in range(2):
            for _ in range(4):
                step = run.try_step(dt)
                assert step is not None, run.notes
                run.record(step)
                dt = run.next_dt(step)
            worst = max(worst, _off_the_rays(run.sim.state.space, H, theta))
            if k == 0:
                run.sim = remesh(run.sim, run.spec, run.preset)
                remeshed[mesh] = _off_the_rays(run.sim.state.space, H, theta)
                worst = max(worst, remeshed[mesh])
        off[mesh] = worst
    assert off["rays"] < 1e-9, off
    assert remeshed["conformal"] > math.radians(1.0), remeshed        # a remesh keeps conformal lines conformal
    r = fem2d.solve(SAND, XCOARSE, progress=False, max_steps=1, mesh="rays")
    assert r.mesh == "rays"
    assert r.metrics()["mesh"] == "rays" and "mesh lines                       rays" in r.summary(), r.summary()
    c = fem2d.solve(SAND, XCOARSE, progress=False, max_steps=1)
    assert c.mesh == "conformal" and "mesh" not in c.metrics() and "mesh lines" not in c.summary()


def test_no_overburden_lowers_tau_y_by_k_rho_g_depth():
    """At t = 0 the pressure is lithostatic, p = p2 + rho g depth: the continuum's tau_y is higher
    than with overburden = False by k rho g depth0 at each point (depth0 = -z of the point), and
    without the overburden the yield pressure is p2 (tau_y = k p2 for sand) wherever the P1
    pressure is exactly linear in z (the straight elements; the curved ones at the cavity and the
    ground carry the interpolation's error of the lithostatic pressure)."""
    tau = {}
    for ob in (True, False):
        sim = dome.DomeRun(SAND, XCOARSE, progress=False, overburden=ob).sim
        st = sim.state
        x = np.concatenate([np.zeros(st.pattern.Nu), st.p, [st.p1]])
        tau[ob] = sim._evaluate(st, x, 1e-4, tangent=False)["m"]["tau_y"]
    k, rho, g, p2 = (SAND[key] for key in ("medium.friction", "medium.density", "ambient.gravity", "ambient.pressure"))
    depth = -st.space.z
    assert depth.min() > 0
    np.testing.assert_allclose(tau[True] - tau[False], k * rho * g * depth, rtol=1e-9, atol=1e-9 * k * p2)
    exact = np.isclose(tau[False], k * p2, rtol=1e-9, atol=0)
    assert exact.mean() > 0.8
    # at a point, by the formula: c + k (p - rho g depth0), cut at 0
    t, above = yield_limit(100.0, 0.5, np.array([1e3, 1e3]), np.array([400.0, 1e4]))
    assert t.tolist() == [100.0 + 0.5 * 600.0, 0.0] and above.tolist() == [True, False]


def _held_by_cone(space, X0, H, theta0_deg):
    """The nodes the cone must hold: those of elements whose initial centroid lies beyond theta0
    (computed here from the mesh's vertices), as a boolean per P2 node (rd order)."""
    ub = space.ub
    t = space.mesh.t
    cr = np.abs(X0[ub.nodal_dofs[0][t]]).mean(axis=0)
    cz = X0[ub.nodal_dofs[1][t]].mean(axis=0) + H
    beyond = np.degrees(np.arctan2(cr, cz)) > theta0_deg
    rd, _ = node_dofs(space)
    held_r = np.zeros(ub.N, bool)
    held_r[space.edofs[:, beyond]] = True
    return held_r[rd]


def test_cone_holds_the_material_beyond_theta0():
    """cone = 60 deg on sand: in a few steps, then after a remesh (the held set decided again from
    the carried initial positions) and more steps, the nodes of the material initially beyond
    60 deg (by element, _held_by_cone) do not move and are at rest, those well beyond it (70 deg)
    are where they started; the material inside moves."""
    H = SAND["charge.depth"]
    run = dome.DomeRun(SAND, XCOARSE, progress=False, cone=60.0)
    dt = run.first_dt()
    for k in range(2):
        X_start = dof_positions(run.sim.state.space)
        for _ in range(4):
            step = run.try_step(dt)
            assert step is not None, run.notes
            run.record(step)
            dt = run.next_dt(step)
        st = run.sim.state
        rd, zd = node_dofs(st.space)
        X = dof_positions(st.space)
        held = _held_by_cone(st.space, st.X0, H, 60.0)
        ang0 = np.degrees(np.arctan2(np.abs(st.X0[rd]), st.X0[zd] + H))
        assert held[ang0 > 70.0].all() and not held[ang0 < 50.0].any()
        assert np.all(X[rd][held] == X_start[rd][held]) and np.all(X[zd][held] == X_start[zd][held])
        assert np.all(st.v[rd][held] == 0.0) and np.all(st.v[zd][held] == 0.0)
        # where they started: exactly on the first mesh; after the remesh to the new boundary
        # nodes' placement on the old curved boundary (fem2d.remesh), ~1e-4 H at the cavity
        well = ang0 > 70.0
        tol = 0.0 if k == 0 else 1e-3 * H
        assert np.max(np.abs(X[rd][well] - st.X0[rd][well])) <= tol
        assert np.max(np.abs(X[zd][well] - st.X0[zd][well])) <= tol
        inside = ~held & (ang0 < 45.0) & (np.hypot(X[rd], X[zd] + H) < 2 * H)
        assert np.min(np.hypot(st.v[rd], st.v[zd])[inside]) > 0
        if k == 0:
            run.sim = remesh(run.sim, run.spec, run.preset)


# ------------------------------------------------------------------------------ initial velocity


def _ray_energy(fn, theta, r1, r2, rho, n=64):
    """Kinetic energy per steradian of the velocity field fn along the ray at theta, from r1 to
    r2: int rho |v|^2 / 2 R^2 dR by Gauss-Legendre (about the charge centre at (0, -H))."""
    x, w = np.polynomial.legendre.leggauss(n)
    R = 0.5 * (r2 - r1) * x + 0.5 * (r2 + r1)
    H = SCHOONER["charge.depth"]
    vr, vz = fn(R * math.sin(theta), -H + R * math.cos(theta))
    return 0.5 * (r2 - r1) * float(np.sum(w * 0.5 * rho * (vr ** 2 + vz ** 2) * R ** 2))


@pytest.mark.parametrize("theta_deg", [0.0, 30.0, 60.0, 80.0])
def test_point_mass_initial_velocity_has_the_radial_models_energy(theta_deg):
    """initial = "point-mass": each ray's kinetic energy is the radial model's point mass's,
    m v0^2 / 2 with m = rho (r2^3 - r1^3) / 3 per steradian and v0 of (4.1); "field" gives
    alpha E / (4 pi) per steradian, whatever the ray."""
    s = SCHOONER
    H, r1, rho = s["charge.depth"], s["charge.cavity_radius"], s["medium.density"]
    alpha, E = s["charge.kinetic_fraction"], s["charge.energy"]
    th = math.radians(theta_deg)
    r2 = H / math.cos(th)
    M = r2 ** 3 - r1 ** 3
    v0 = 3.0 / M * math.sqrt(r1 * r2 * (r2 - r1) * alpha * E / (2 * math.pi * rho))       # (4.1)
    Rf = 8 * H
    field = _ray_energy(dome.initial_velocity(s, Rf), th, r1, r2, rho)
    point = _ray_energy(dome.initial_velocity(s, Rf, "point-mass"), th, r1, r2, rho)
    assert field == pytest.approx(alpha * E / (4 * math.pi), rel=1e-10)
    assert point == pytest.approx(0.5 * rho * M / 3 * v0 ** 2, rel=1e-10)
    assert float(eq.initial_velocity(r1, r2, M, alpha, E, rho)) == pytest.approx(v0, rel=1e-12)
    # beyond a cone the velocity is zero
    vr, vz = dome.initial_velocity(s, Rf, "point-mass", cone=theta_deg - 1.0)(
        np.array([0.5 * H * math.sin(th)]), np.array([-H + 0.5 * H * math.cos(th)]))
    assert vr[0] == 0.0 and vz[0] == 0.0 or theta_deg == 0.0


def test_point_mass_and_cone_give_the_radial_models_kinetic_energy():
    """Schooner's initial kinetic energy: the field's alpha E (4.06e12 J on XCOARSE after the
    projection, of alpha E = 4.15e12 J) against the radial model's point masses inside theta0
    (7.93e11 J, radial.solve); point-mass + cone in fem2d gives those to the discretisation
    (7.67e11 J on XCOARSE with radial kinematics: the rays beyond the ground corner at 82.8 deg
    end on the fixed far circle, and the jump at theta0 is smeared over an element)."""
    r = radial.solve(SCHOONER, 400, history=True)
    radial_ke = r.history["kinetic_energy"][0]
    ke = {}
    for kw in (dict(), dict(kinematics="radial", initial="point-mass", cone="scene")):
        sim = dome.DomeRun(SCHOONER, XCOARSE, progress=False, **kw).sim
        ke[len(kw)] = 2 * math.pi * sim._potentials(sim.state)["kinetic"]
    aE = SCHOONER["charge.kinetic_fraction"] * SCHOONER["charge.energy"]
    assert ke[0] == pytest.approx(aE, rel=0.03)
    assert radial_ke == pytest.approx(7.93e11, rel=0.01)
    assert ke[3] == pytest.approx(radial_ke, rel=0.04)


# ------------------------------------------------------------------------------ the chain

CHAIN = [
    ("free/full", dict()),
    ("radial", dict(kinematics="radial")),
    ("+ ray-shear", dict(kinematics="radial", deviator="ray-shear")),
    ("+ cone", dict(kinematics="radial", deviator="ray-shear", cone="scene")),
    ("+ no overburden", dict(kinematics="radial", deviator="ray-shear", cone="scene", overburden=False)),
    ("+ point-mass", dict(kinematics="radial", deviator="ray-shear", cone="scene", overburden=False,
                          initial="point-mass")),
]


def check_chain_link(f, kw, scene):
    """A link of the chain: to breakdown with a crater, finite numbers, the volume kept, the
    switches recorded; with radial kinematics no velocity across the rays at breakdown; with a
    cone no motion of the material initially well beyond theta0."""
    H = scene["charge.depth"]
    want = dict(DEFAULTS, **kw)
    if want["cone"] == "scene":
        want["cone"] = scene["model.theta_max_deg"]
    assert f.switches == want
    assert f.outcome == "ejection", (f.outcome, f.notes)
    assert f.apex_rise == pytest.approx(scene["model.breakdown_rise"] * H, rel=1e-9)
    for x in (f.crater_radius, f.crater_radius_final, f.breakdown_time, f.apex_velocity, f.energy_error):
        assert math.isfinite(x)
    assert 0 < f.crater_radius < 5 * H
    assert abs(f.volume_drift) < 1e-3 and f.energy_error < dome.ENERGY_LIMIT and f.min_jacobian_ratio > 0
    fr = f.breakdown_fields
    nd, fd = fr["ub_nodal"], fr["ub_facet"]
    rd, zd = np.concatenate([nd[0], fd[0]]), np.concatenate([nd[1], fd[1]])
    dl = fr["doflocs"]
    X = np.concatenate([dl[:, :nd.shape[1]], dl[:, nd.shape[1]:]], axis=1)
    v = np.array([fr["v"][rd], fr["v"][zd]])
    if want["kinematics"] == "radial":
        e = X - np.array([[0.0], [-H]])
        across = (v[0] * e[1] - v[1] * e[0]) / np.hypot(*e)
        assert np.max(np.abs(across)) < 1e-12 * np.max(np.abs(v))
    if want["cone"] is not None:
        # the material well beyond theta0 (10 deg) is at rest, and where it started to the
        # remeshes' carrying of the initial positions X0: fem2d.remesh places the new cavity wall
        # on the old curve and moves its mid-nodes to keep the volume, and X0 is interpolated (at
        # new boundary nodes a little outside the old mesh, extrapolated). Measured after the
        # chain: at the held cavity wall 4e-3 H (sand XCOARSE, 5 remeshes), 1.2e-2 H (sand
        # coarse, 20), 5.6e-3 H (Schooner coarse, 31); inside 5e-5 H, 2.8e-3 H, 1.4e-3 H
        X0 = np.array([fr["X0"][rd], fr["X0"][zd]])
        far = np.degrees(np.arctan2(np.abs(X0[0]), X0[1] + H)) > want["cone"] + 10.0
        assert far.sum() > 10 and np.all(v[:, far] == 0.0)
        wall = far & (np.hypot(X0[0], X0[1] + H) < 1.5 * scene["charge.cavity_radius"])
        moved = np.hypot(*(X - X0)) / H
        assert np.max(moved[wall]) < 2e-2 and np.max(moved[far & ~wall]) < 5e-3


# the fast chain: sand-404 on XCOARSE to a breakdown at a rise of H/4 (about 15 s for the five
# runs; H/2 takes 40 s, and the coarse preset's chain, both scenes, is in the slow set). Sand has
# no initial velocity, so the point-mass link would be the no-overburden run again.
SAND_QUARTER = SAND.replace(**{"model.breakdown_rise": 0.25})


@pytest.fixture(scope="module")
def sand_chain():
    return {name: (kw, fem2d.solve(SAND_QUARTER, resolution=XCOARSE, progress=False, **kw))
            for name, kw in CHAIN[:5]}


@pytest.mark.parametrize("name", [c[0] for c in CHAIN[:5]])
def test_chain_runs_to_breakdown(sand_chain, name):
    kw, f = sand_chain[name]
    check_chain_link(f, kw, SAND_QUARTER)


def test_chain_switches_change_the_answer(sand_chain):
    """Each switch changes the run (none is silently ignored): the breakdown times differ."""
    times = [sand_chain[name][1].breakdown_time for name, _ in CHAIN[:5]]
    assert len(set(times)) == len(times)
    assert "switches" not in sand_chain["free/full"][1].metrics()
    assert sand_chain["+ cone"][1].metrics()["switches"]["cone"] == 89.5


@pytest.mark.slow
@pytest.mark.parametrize("scene", ["sand-404", "schooner"])
@pytest.mark.parametrize("name", [c[0] for c in CHAIN])
def test_chain_coarse(scene, name):
    kw = dict(CHAIN)[name]
    s = radial.load_scene(scene)
    check_chain_link(fem2d.solve(s, resolution="coarse", progress=False, **kw), kw, s)
