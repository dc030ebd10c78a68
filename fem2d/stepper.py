"""Implicit time stepping of the axisymmetric incompressible elastic-plastic medium.

Updated Lagrangian: each step starts on the current (isoparametric P2) geometry x_n and solves
for the displacement increment du, the pressure p and, with a cavity gas, its pressure p1, so
that at the end of the step

    M (du - dt v_n) / (theta dt^2) + theta r(du) + (1 - theta) r_n + f_p(du, p) = 0
                                                                   (momentum, for all w)
    int q (J(du) - 1) r dA = 0                                     (incompressibility, all q)
    p1 = p1(0) (V1(0) / V1(du))^gamma                              (cavity gas, (3.9))

with r(du) = int P_s(du) : grad_n w r dA + int rho g w_z r dA - sum over loaded boundaries
p_b dW_b/du . w the force of the stress deviator, gravity and the loads, r_n its value at the
start of the step, f_p(du, p) = int P_p(du, p) : grad_n w r dA the force of the pressure (the
incompressibility's multiplier, taken once in the step), M the consistent mass (weight rho r);
P_s = J s F^-T and P_p = -J p F^-T are first Piola stresses on x_n, the deviator s from the
material update (fem2d.material), W_b the volume functionals of the loaded boundaries
(fem2d.boundary: follower loads on the end-of-step geometry). The theta-scheme:
theta = 1/2 + damping, v_{n+1} = (du / dt - (1 - theta) v_n) / theta and a_{n+1} = (v_{n+1} -
v_n) / dt; theta = 1/2 is the trapezoidal rule, which conserves energy, theta > 1/2 damps
high frequencies. A static setup solves r(du) + f_p(du, p) = 0 (a load step).

A step (Simulation.step): Newton's method from the predictor dt v_n + dt^2 a_n / 2 with the
consistent tangent (the rotation of the stored stress left out of it), a kept factorisation
and a backtracking line search (_newton); once it has converged, the mesh moves by du at every
P2 node and the new state is checked for inverted elements (_accept); the energies of the step
are accumulated for the budget (_budget). The incremental J - 1 = 0 tested with the constant
keeps the medium's volume to the Newton tolerance.

All extensive quantities (forces, volumes, energies) are per radian of azimuth: multiply by
2 pi for the whole body.
"""
from __future__ import annotations

import dataclasses
import numbers
import time as _time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numba import njit
from radial._cache import ensure_numba_cache

from .assembly import Pattern, Space, boundary_pieces
from .boundary import volume_functional
from .material import M_VEC, jacobian, piola, return_map, yield_limit
from .switches import cone_dofs, ray_basis, shear_mode

ensure_numba_cache()          # before the jitted function below is defined

__all__ = ["Material", "Setup", "State", "StepFailed", "Simulation", "velocity_dofs"]

G0 = np.array([1.0, 0.0, 0.0, 1.0, 1.0])     # dJ/dg at g = 0 (the divergence)


class StepFailed(RuntimeError):
    """Newton did not converge, or an element turned inside out."""


@dataclasses.dataclass
class Material:
    density: float
    shear_modulus: float
    cohesion: float = 0.0
    friction: float = 0.0


@dataclasses.dataclass
class Setup:
    """What to solve: the material, the boundary conditions and the loads."""

    material: Material
    gravity: float = 0.0
    roller: tuple = ("axis",)               # u_r = 0 there
    fixed: tuple = ()                        # u = 0 there
    pin_z: tuple | None = None               # (r, z): fix u_z at the node nearest this point
    pressures: dict = dataclasses.field(default_factory=dict)   # boundary -> p or callable p(t)
    gas: tuple | None = None                 # (boundary, p1(0), gamma): the cavity gas
    dynamic: bool = True
    damping: float = 0.0                     # theta - 1/2 of the theta-scheme (0: trapezoidal rule)
    lithostatic: tuple | None = None         # (p at the ground, z of the ground): initial pressure
    tol: float = 1e-8                        # relative force residual
    vol_tol: float = 1e-12                   # |int (J - 1)| / volume
    max_iter: int = 25
    reuse_factor: bool = True                # modified Newton: keep the factorised tangent
    reuse_rate: float = 0.5                  # ... while the residual falls by this factor an iteration
    anderson: int = 5                        # Anderson acceleration of the kept tangent's iterations:
                                             # the corrections remembered (0: plain modified Newton,
                                             # the code before 2026-12-22; _Anderson)
    solver: str = "auto"                     # "superlu", "pardiso" or "auto" (pardiso if installed)
    # the switches towards the radial model (fem2d.switches; the defaults are the continuum):
    centre: tuple | None = None              # (r, z) of the charge centre, the origin of the rays
    kinematics: str = "free"                 # "radial": every node's increment along its ray
    deviator: str = "full"                   # "ray-shear": only the tau_r_theta mode carries stress
    cone: float | None = None                # theta0 (rad): the material initially beyond it is held
    overburden: bool = True                  # False: the yield pressure leaves out the lithostatic part

    def check(self):
        """The switches' values (ValueError naming the field and what it may be)."""
        if self.kinematics not in ("free", "radial"):
            raise ValueError(f"kinematics = {self.kinematics!r}: it must be 'free' or 'radial'")
        if self.deviator not in ("full", "ray-shear"):
            raise ValueError(f"deviator = {self.deviator!r}: it must be 'full' or 'ray-shear'")
        if (self.kinematics != "free" or self.deviator != "full" or self.cone is not None) and self.centre is None:
            raise ValueError("kinematics = 'radial', deviator = 'ray-shear' and cone need the charge centre "
                             "(Setup.centre)")
        if isinstance(self.anderson, bool) or not isinstance(self.anderson, numbers.Integral) or self.anderson < 0:
            raise ValueError(f"anderson = {self.anderson!r}: it must be a whole number >= 0 (0: plain modified Newton)")
        if isinstance(self.reuse_rate, bool) or not isinstance(self.reuse_rate, numbers.Real) \
                or not 0.0 < self.reuse_rate <= 1.0:
            raise ValueError(f"reuse_rate = {self.reuse_rate!r}: it must be a number in (0, 1] (the factor the "
                             "residual must fall by an iteration on a kept factorisation)")
        if not self.overburden and self.lithostatic is None:
            raise ValueError("overburden = False needs the lithostatic state (Setup.lithostatic)")


def equilibrated(A, sweeps=3):
    """The matrix Dr A Dc (CSC) and its scalings (dr, dc) after `sweeps` of Ruiz's equilibration
    (each divides every row and column by the square root of its largest magnitude). The
    tangent mixes displacements (m), pressures (Pa) and inertia M / dt^2 at the far nodes: its
    entries span 4e-3 to 6e18 (Schooner, coarse), and SuperLU without scaling loses 17-21% of
    the pressure update to rounding (benchmarks/bench_factor.py)."""
    A = sp.csr_matrix(A, copy=True)          # the caller's matrix is left as it was
    A.sum_duplicates()
    data, dr, dc = _ruiz(A.indptr, A.indices, A.data, sweeps)
    return sp.csr_matrix((data, A.indices, A.indptr), shape=A.shape).tocsc(), (dr, dc)


@njit(cache=True)
def _ruiz(indptr, indices, data, sweeps):
    """Ruiz's sweeps over a CSR matrix: the scaled entries and the row and column scalings."""
    n = indptr.size - 1
    dr, dc = np.ones(n), np.ones(n)
    rmax, cmax = np.zeros(n), np.zeros(n)
    for _ in range(sweeps):
        rmax[:] = 0.0
        cmax[:] = 0.0
        for i in range(n):
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                m = abs(data[k]) * dr[i] * dc[j]
                if m > rmax[i]:
                    rmax[i] = m
                if m > cmax[j]:
                    cmax[j] = m
        for i in range(n):
            if rmax[i] > 0.0:
                dr[i] /= np.sqrt(rmax[i])
            if cmax[i] > 0.0:
                dc[i] /= np.sqrt(cmax[i])
    out = np.empty_like(data)
    for i in range(n):
        for k in range(indptr[i], indptr[i + 1]):
            out[k] = data[k] * dr[i] * dc[indices[k]]
    return out, dr, dc


class LinearSolver:
    """A sparse direct solver that keeps its factorisation: pypardiso when installed (and asked
    for, or "auto"), else SuperLU (scipy)."""

    keep_ordering = True     # pardiso: refactorise on the kept ordering while the pattern stays
    # SuperLU: the tangent equilibrated (equilibrated()), then factorised in symmetric mode on the
    # minimum degree ordering of A^T + A (its structure is symmetric), a diagonal pivot kept while
    # it is above 0.01 of its column. Without the equilibration (equilibrate = False: COLAMD on the
    # raw matrix, the solver before 2026-12-17) the solves of the Schooner tangents are wrong by
    # percent in the pressure update and factorise 1.5-2.3 x slower (benchmarks/bench_factor.py,
    # the table in docs/performance.md)
    equilibrate = True
    ordering = "MMD_AT_PLUS_A"
    pivot_threshold = 0.01

    def __init__(self, kind="auto"):
        self.kind = kind
        self.lu = None
        self._pardiso = None
        self._pattern = None          # (indptr, indices) of the last full pardiso factorisation
        self._scale = None            # SuperLU: the row and column scalings of the factorised matrix
        if kind in ("auto", "pardiso"):
            try:
                import pypardiso
                self._pardiso = pypardiso.PyPardisoSolver()
                self._pardiso.set_matrix_type(11)          # real, non-symmetric
            except ImportError:
                if kind == "pardiso":
                    raise
        self.name = "pardiso" if self._pardiso is not None else "superlu"

    def factor(self, A):
        if self._pardiso is not None:
            A = A.tocsr()
            A.sort_indices()
            ps = self._pardiso
            if (self.keep_ordering and self._pattern is not None and self._same_pattern(A)
                    and hasattr(ps, "_call_pardiso")):
                # the sparsity pattern of the last factorisation (the mesh has not changed):
                # numerical factorisation on the kept fill-reducing ordering (phase 22), which
                # skips the ordering that pypardiso's factorize (phase 12) redoes every time
                # (benchmarks/bench_factor.py)
                ps._check_A(A)
                ps.factorized_A = A.copy()
                ps.set_phase(22)
                ps._call_pardiso(A, np.zeros((A.shape[0], 1)))
            else:
                ps.factorize(A)
                self._pattern = (A.indptr.copy(), A.indices.copy())
            self.lu = A
        else:
            try:
                if self.equilibrate:
                    As, self._scale = equilibrated(A)
                    self.lu = spla.splu(As, permc_spec=self.ordering, diag_pivot_thresh=self.pivot_threshold,
                                        options=dict(SymmetricMode=True))
                else:                          # the solver before 2026-12-17 (benchmarks/fem2d_speed.py)
                    self._scale = None
                    self.lu = spla.splu(A.tocsc(), permc_spec="COLAMD")
            except RuntimeError as e:          # "Factor is exactly singular": a degenerate tangent
                raise StepFailed(f"the tangent cannot be factorised ({e})") from None

    def drop(self):
        """Forget the factorisation and the ordering (after a failed step: they may come from a
        diverged iterate, and pardiso's matching and scaling depend on the values)."""
        self.lu = None
        self._pattern = None

    def _same_pattern(self, A):
        indptr, indices = self._pattern
        return (A.shape[0] + 1 == indptr.size and np.array_equal(A.indptr, indptr)
                and np.array_equal(A.indices, indices))

    def solve(self, b):
        if self._pardiso is not None:
            return self._pardiso.solve(self.lu, b)
        if self._scale is None:
            return self.lu.solve(b)
        dr, dc = self._scale
        if np.ndim(b) == 2:                    # several right-hand sides, as columns
            return dc[:, None] * self.lu.solve(dr[:, None] * b)
        return dc * self.lu.solve(dr * b)

    def __call__(self, A, b):
        self.factor(A)
        return self.solve(b)


def dof_positions(space):
    """Positions of the P2 nodes as a dof vector (r at the r-dofs, z at the z-dofs)."""
    ub = space.ub
    X = np.zeros(ub.N)
    m = space.mesh
    nv = m.nvertices
    nd, fd = ub.nodal_dofs, ub.facet_dofs
    X[nd[0]], X[nd[1]] = m.doflocs[0, :nv], m.doflocs[1, :nv]
    X[fd[0]], X[fd[1]] = m.doflocs[0, nv:], m.doflocs[1, nv:]
    return X


def moved_mesh(space, du):
    """The MeshTri2 after moving every P2 node by du (nodes on the axis keep r = 0)."""
    ub = space.ub
    m = space.mesh
    nv = m.nvertices
    dl = m.doflocs.copy()
    on_axis = dl[0] == 0.0
    nd, fd = ub.nodal_dofs, ub.facet_dofs
    dl[0, :nv] += du[nd[0]]
    dl[1, :nv] += du[nd[1]]
    dl[0, nv:] += du[fd[0]]
    dl[1, nv:] += du[fd[1]]
    dl[0, on_axis] = 0.0
    return dataclasses.replace(m, doflocs=dl)


def node_dofs(space):
    """The two dofs (r, z) of every P2 node, vertices then edge midpoints: two arrays."""
    ub = space.ub
    return (np.concatenate([ub.nodal_dofs[0], ub.facet_dofs[0]]),
            np.concatenate([ub.nodal_dofs[1], ub.facet_dofs[1]]))


def _reduced(K, red):
    """The system matrix in the unknowns a of u = T a (red = (T, n_a)): T^T K T; K itself when
    red is None (free kinematics)."""
    return K if red is None else (red[0].T @ K @ red[0]).tocsr()


def _solve_reduced(solve, b, red):
    """The solution of K x = b on the free unknowns through the factorised reduced matrix
    (`solve` its solve): T (T^T K T)^-1 T^T b; solve(b) when red is None."""
    return solve(b) if red is None else red[0] @ solve(red[0].T @ b)


def velocity_dofs(space, fn):
    """Interpolate a velocity fn(r, z) -> (vr, vz) at the P2 nodes into a dof vector."""
    ub = space.ub
    d = ub.doflocs
    v = np.zeros(ub.N)
    rdofs = np.concatenate([ub.nodal_dofs[0], ub.facet_dofs[0]])
    zdofs = np.concatenate([ub.nodal_dofs[1], ub.facet_dofs[1]])
    vr, _ = fn(d[0, rdofs], d[1, rdofs])
    _, vz = fn(d[0, zdofs], d[1, zdofs])
    v[rdofs], v[zdofs] = vr, vz
    return v


@dataclasses.dataclass
class State:
    space: Space
    pattern: Pattern
    t: float
    v: np.ndarray                 # P2 velocity
    a: np.ndarray                 # P2 acceleration
    p: np.ndarray                 # P1 pressure (compression positive)
    s: np.ndarray                 # (4, nel, nq) stress deviator (Mandel)
    gp: np.ndarray                # (nel, nq) accumulated plastic shear strain
    yielding: np.ndarray          # (nel, nq) bool, in the last step
    X0: np.ndarray                # P2 dof vector: each node's initial position
    rdev: np.ndarray | None = None  # force of the deviator, gravity and loads at the state
    p1: float = 0.0
    V1: float = 0.0               # cavity volume / 2 pi
    V1_0: float = 0.0
    work: dict = dataclasses.field(default_factory=dict)   # accumulated energies / 2 pi
    work0: dict = dataclasses.field(default_factory=dict)  # the potentials at t = 0 (energies())
    aux: dict = dataclasses.field(default_factory=dict, repr=False)  # per-state arrays of the switches

    @property
    def mesh(self):
        return self.space.mesh


@dataclasses.dataclass
class _Evaluation:
    """What _evaluate gives at the unknowns x = [du, p, (p1)] of a step: the residual R, its
    sizes res = (force / force scale, |int (J - 1)| / volume, sum |int q (J - 1)| / volume, gas
    law) against the tolerances, r_new the force r(du) at the end of the step (the next step's
    r_n), the return map's output m, the Jacobians J at the points, the volume functionals W of
    the loaded boundaries; `matrix` the tangent when it was asked for with the residual, else
    `build_tangent()` assembles it from the residual's intermediates."""

    R: np.ndarray
    res: tuple
    r_new: np.ndarray
    m: dict
    J: np.ndarray
    W: dict
    build_tangent: object                 # () -> the tangent, a CSR of the reduced system
    matrix: object = None

    def tangent(self):
        """The tangent at these unknowns: the one assembled with the residual, or built now."""
        return self.matrix if self.matrix is not None else self.build_tangent()

    def __getitem__(self, key):
        """The keys of the dict it replaces (tests and benchmarks ask for them): "K" the
        assembled tangent, "tangent" the builder, and the fields by name."""
        if key == "K":
            if self.matrix is None:
                raise KeyError(key)
            return self.matrix
        if key == "tangent":
            return self.build_tangent
        if key in ("R", "res", "r_new", "m", "J", "W"):
            return getattr(self, key)
        raise KeyError(key)


@dataclasses.dataclass
class _Newton:
    """A converged Newton iteration of a step: the unknowns x, the evaluation at x, the sizes
    of the residuals met, the line-search factors taken, the factorisations and the time spent
    in the linear solver."""

    x: np.ndarray
    evaluation: _Evaluation
    residuals: list
    line_search: list
    factorisations: int
    linear_time: float


class _Anderson:
    """Anderson acceleration (type II; Walker & Ni, SIAM J. Numer. Anal. 49, 2011) of the
    fixed-point iteration that Newton with a kept factorisation is: x -> x + g(x),
    g(x) = -K0^-1 R(x), K0 the factorised tangent. That iteration converges only linearly (in the
    late dome stage at 0.35-0.5 an iteration, points switching between elastic and plastic);
    the accelerated step combines the last `depth` corrections,

        x+ = x + g - (dX + dG) gamma,   gamma = argmin || W (g - dG gamma) ||,

    dX, dG the differences x - x_i, g - g_i to the remembered iterates. W weighs the unknowns so
    that the least squares does not compare metres with pascals: each field's corrections (the
    displacements; the pressures with the gas's) by the largest entry of that field's first
    correction after the factorisation, the same whatever the linear solver. A fresh
    factorisation changes the map and clears the memory (a backtracked step is always followed by
    one). With an empty memory the step is the plain g. At the fixed point g = 0: each step
    converges to the same tolerance as without the acceleration, by another path (on average a
    shorter one, the saving mostly in factorisations). Over a run the other path can tip points
    between elastic and plastic, so a run's answers differ by the solver-path spread of
    docs/verification.md (Schooner coarse R+ 82.98 or 83.27 m), not by round-off
    (docs/performance.md, "Anderson acceleration")."""

    def __init__(self, depth, n_u):
        self.depth, self.n_u = int(depth), n_u
        self.clear()

    def clear(self):
        self.xs, self.gs, self.w = [], [], None

    def step(self, x, g):
        """The step from the iterate x (free unknowns) with its correction g; both remembered."""
        if self.depth <= 0:
            return g
        if self.w is None:
            self.w = np.ones(g.size)
            for part in (slice(0, self.n_u), slice(self.n_u, None)):
                big = np.max(np.abs(g[part])) if g[part].size else 0.0
                if big > 0.0:
                    self.w[part] = 1.0 / big
        gw = g * self.w
        out = g
        if self.xs:
            dG = np.array([gw - gi for gi in self.gs]).T
            dX = np.array([x - xi for xi in self.xs]).T
            gamma = np.linalg.lstsq(dG, gw, rcond=1e-10)[0]
            out = g - dX @ gamma - (dG @ gamma) / self.w
        self.xs = (self.xs + [x.copy()])[-self.depth:]
        self.gs = (self.gs + [gw])[-self.depth:]
        return out


def _converged(res, su):
    return res[0] < su.tol and res[1] < su.vol_tol and res[2] < 1e3 * su.vol_tol and res[3] < 1e-12


def _residual_size(res, su):
    """One number for the residual sizes, each against its tolerance."""
    return np.sqrt((res[0] / su.tol) ** 2 + (res[2] / (1e3 * su.vol_tol)) ** 2 + (res[3] / 1e-12) ** 2)


class Simulation:
    """A mesh, a setup and the state; ``step(dt)`` advances it, ``energies()`` reports,
    ``remeshed(mesh)`` carries it onto a new mesh. Counted over its life, remeshes included:
    steps, newton_iterations, factorisations, time_linear and time_assembly (s).

    Simulation(mesh, setup, velocity) starts from rest (or the velocity fn(r, z)) at t = 0;
    Simulation(mesh, setup, state=st) goes on from a state st built on that mesh (remeshed())."""

    def __init__(self, mesh, setup: Setup, velocity=None, *, state=None):
        setup.check()
        self.setup = setup
        self.linear = LinearSolver(setup.solver)
        self.factorisations = 0
        self.steps = 0
        self.newton_iterations = 0
        self.time_linear = 0.0
        self.time_assembly = 0.0
        if state is None:
            state = self._fresh_state(Space(mesh), velocity)
        elif state.mesh is not mesh:
            raise ValueError("the state given is not on this mesh")
        self.state = state

    # -- set-up ------------------------------------------------------------------------------
    def _pattern(self, space, X0=None):
        """The Pattern of a space: the held dofs (rollers, fixed boundaries, the pin, and with a
        cone the elements whose initial centroid lies beyond it, from X0, the dof vector of the
        initial positions: fem2d.switches.cone_dofs) and the loads."""
        su = self.setup
        names = list(su.pressures) + ([su.gas[0]] if su.gas else [])
        pieces = boundary_pieces(space, names)
        ub = space.ub
        fixed = [ub.get_dofs(n).all("u^1") for n in su.roller] + [ub.get_dofs(n).all() for n in su.fixed]
        if su.pin_z is not None:
            zd = np.concatenate([ub.nodal_dofs[1], ub.facet_dofs[1]])
            d = ub.doflocs[:, zd]
            fixed.append(zd[[np.argmin((d[0] - su.pin_z[0]) ** 2 + (d[1] - su.pin_z[1]) ** 2)]])
        vd = ub.nodal_dofs[:, space.mesh.t]                     # (2, 3, nel): the vertices' r, z dofs
        if su.cone is not None:
            fixed.append(cone_dofs(dof_positions(space) if X0 is None else X0, space.edofs, vd, su.centre,
                                   su.cone))
        fixed = np.unique(np.concatenate(fixed)) if fixed else np.zeros(0, int)
        if su.cone is not None:
            held = np.zeros(ub.N, bool)
            held[fixed] = True
            # an element whose three vertices are all held (by the cone and the far circle, at the
            # corner of the ground) keeps only mid-side nodes free, too few for the three pressure
            # dofs on it (Taylor-Hood's corner condition): held whole, until there is none
            while True:
                corner = held[vd].all(axis=(0, 1)) & ~held[space.edofs].all(axis=0)
                if not corner.any():
                    break
                held[space.edofs[:, corner]] = True
            fixed = np.flatnonzero(held)
            # the pressure dofs of elements that are held whole have no equation left (J = 1 there
            # whatever p is): they are held too, at the value they have
            moving = ~held[space.edofs].all(axis=0)
            used = np.zeros(space.pb.N, bool)
            used[space.pdofs[:, moving].ravel()] = True
            fixed = np.concatenate([fixed, ub.N + np.flatnonzero(~used)])
        return Pattern(space, fixed, pieces=pieces, names=names, cavity=su.gas[0] if su.gas else None)

    # -- the switches' arrays of a state (fem2d.switches) ---------------------------------------
    def _lithostatic_part(self, space, X0):
        """overburden = False: rho g (z_top - Z0) at the quadrature points, Z0 the height of each
        point's initial position (the depth0 left out of the yield pressure); None with the
        overburden (the default)."""
        su = self.setup
        if su.overburden:
            return None
        z_top = su.lithostatic[1]
        return su.material.density * su.gravity * (z_top - space.vec_of(X0)[1])

    def _point_fields(self, state):
        """The return map's keyword arguments of the switches at the state's quadrature points:
        mode (deviator = "ray-shear": e_s from the points' positions at the start of the step)
        and p_lith (overburden = False); empty with the defaults. Kept on the state."""
        su = self.setup
        if "point" not in state.aux:
            kw = {}
            if su.deviator == "ray-shear":
                kw["mode"] = shear_mode(state.space.r, state.space.z, su.centre)
            p_lith = self._lithostatic_part(state.space, state.X0)
            if p_lith is not None:
                kw["p_lith"] = p_lith
            state.aux["point"] = kw
        return state.aux["point"]

    def _reduction(self, state):
        """kinematics = "radial": (T, n_a) of fem2d.switches.ray_basis for the state's nodes at
        their current positions (the free unknowns u = T a); None with free kinematics. Kept on
        the state."""
        su = self.setup
        if su.kinematics == "free":
            return None
        if "T" not in state.aux:
            rd, zd = node_dofs(state.space)
            state.aux["T"] = ray_basis(dof_positions(state.space), rd, zd, state.pattern.free, su.centre)
        return state.aux["T"]

    def _fresh_state(self, space, velocity):
        su = self.setup
        pat = self._pattern(space)                     # X0: the positions now
        Nu, Np = space.ub.N, space.pb.N
        nel, nq = space.r.shape
        v = velocity_dofs(space, velocity) if velocity is not None else np.zeros(Nu)
        v[~pat.free[:Nu]] = 0.0
        p = np.zeros(Np)
        if su.lithostatic is not None:
            p_top, z_top = su.lithostatic
            p = p_top + su.material.density * su.gravity * (z_top - space.pb.doflocs[1])
        state = State(space=space, pattern=pat, t=0.0, v=v, a=np.zeros(Nu), p=p,
                      s=np.zeros((4, nel, nq)), gp=np.zeros((nel, nq)), yielding=np.zeros((nel, nq), bool),
                      X0=dof_positions(space))
        if su.gas:
            name, p1_0, _ = su.gas
            X = dof_positions(space)
            rd, zd = pat.pieces[name]
            V = volume_functional(X[rd], X[zd], order=1)[0]
            state.p1, state.V1, state.V1_0 = float(p1_0), V, V
        if velocity is not None and su.dynamic:
            state.v = self._divergence_free(state)       # the interpolated field, made incompressible
        state.work = dict(gas=0.0, ambient=0.0, plastic=0.0)
        state.work0 = self._potentials(state)
        if su.dynamic:
            state.rdev = self._rest_force(state)
        else:
            x0 = np.concatenate([np.zeros(Nu), p, [state.p1] if su.gas else []])
            state.rdev = self._evaluate(state, x0, 1.0, tangent=False).r_new
        return state

    def _rest_force(self, state):
        """r at the state itself (du = 0): deviator, gravity and loads at its time."""
        space = state.space
        P0 = piola(state.s, np.zeros((5,) + space.r.shape))[0]
        f = np.bincount(space.edofs.ravel(), weights=space.forces_of(P0)[0].ravel(), minlength=space.ub.N)
        Rl = self._loads(state, np.zeros(space.ub.N), state.t, state.p1, hessians=False)[0]
        return f + self._gravity_vector(space) + Rl

    # -- pieces of the residual --------------------------------------------------------------
    def _gravity_vector(self, space):
        """The gravity load of a geometry, kept on its Space (a Newton step evaluates it at
        every residual on the same mesh)."""
        su = self.setup
        if su.gravity == 0.0:
            return np.zeros(space.ub.N)
        rg = su.material.density * su.gravity
        cache = space.__dict__.setdefault("_gravity", {})
        if rg not in cache:
            b = np.zeros((2,) + space.r.shape)
            b[1] = rg
            cache[rg] = space.load_vector(b)
        return cache[rg]

    def _loads(self, state, du, t, p1, hessians=True):
        """Pressure loads at the end-of-step geometry: residual part, Hessian blocks, d(V1)/du."""
        su = self.setup
        space = state.space
        here = space.__dict__.get("_positions")        # kept: every residual of a step asks
        if here is None:
            here = space._positions = dof_positions(space)
        X = here + du
        R = np.zeros(space.ub.N)
        hess, W, dWcav = [], {}, None
        for name in state.pattern.names:
            rd, zd = state.pattern.pieces[name]
            Wv, dW, *H = volume_functional(X[rd], X[zd], order=2 if hessians else 1)
            W[name] = Wv
            if su.gas and name == su.gas[0]:
                p_load = p1
                dWcav = dW
            else:
                pv = su.pressures[name]
                p_load = float(pv(t)) if callable(pv) else float(pv)
            np.add.at(R, rd.ravel(), -p_load * dW[0].ravel())
            np.add.at(R, zd.ravel(), -p_load * dW[1].ravel())
            if hessians:
                Hrr, Hrz = H
                nf = rd.shape[1]
                H6 = np.zeros((6, 6, nf))
                H6[:3, :3], H6[:3, 3:] = Hrr, Hrz
                H6[3:, :3] = np.transpose(Hrz, (1, 0, 2))
                hess.append(-p_load * H6)
        return R, hess, W, dWcav

    def _potentials(self, state):
        """Gravity potential and kinetic and elastic energy of a state (per radian)."""
        su = self.setup
        space = state.space
        rho = su.material.density
        Epot = rho * su.gravity * float(np.sum(space.z * space.w))
        vq = space.vec_of(state.v)
        Ekin = 0.5 * rho * float(np.sum((vq ** 2).sum(0) * space.w))
        Eel = float(np.sum(np.einsum("ieq,ieq->eq", state.s, state.s) * space.w)) / (4.0 * su.material.shear_modulus)
        return dict(gravity=Epot, kinetic=Ekin, elastic=Eel)

    # -- one step ------------------------------------------------------------------------------
    def step(self, dt):
        """Advance by dt (a load step when the setup is static). Raises StepFailed, leaving the
        state as it was and dropping the kept factorisation (it may hold the tangent of a
        diverged iterate: a retry with a smaller dt must start from a fresh one)."""
        try:
            return self._step(dt)
        except StepFailed:
            self.linear.drop()
            raise

    def _step(self, dt):
        t0 = _time.perf_counter()
        state = self.state
        newton = self._newton(state, dt)
        self.factorisations += newton.factorisations
        new, detmin = self._accept(state, dt, newton.x, newton.evaluation)
        self.state = new
        iterations = len(newton.residuals) - 1
        self.steps += 1
        self.newton_iterations += iterations
        self.time_linear += newton.linear_time
        self.time_assembly += _time.perf_counter() - t0 - newton.linear_time
        return dict(iterations=iterations, factorisations=newton.factorisations, residuals=newton.residuals,
                    min_det=detmin, steps=newton.line_search)

    def _newton(self, state, dt):
        """Newton's iteration of a step of dt from `state`, from the predictor du = dt v + dt^2 a / 2,
        with a kept factorisation: the tangent is factorised again only when the residual falls by
        less than a factor `reuse_rate` in an iteration (or grows). The kept factorisation
        survives a change of dt (the tangent's 1 / dt^2 term): the convergence rate decides when
        it is too far off. The iterations on a kept factorisation are accelerated (_Anderson,
        `Setup.anderson`). A fresh Newton step that does not reduce the residual backtracks.
        Raises StepFailed when it does not converge in max_iter iterations."""
        su = self.setup
        pat = state.pattern
        Nu = pat.Nu
        free = pat.free
        if su.dynamic:
            du0 = dt * state.v + 0.5 * dt * dt * state.a              # predictor
        else:
            du0 = np.zeros(Nu)
        du0[~free[:Nu]] = 0.0
        x = np.concatenate([du0, state.p, [state.p1] if su.gas else []])
        red = self._reduction(state)
        if red is not None:                          # the predictor onto the rays (T T^T, T^T T = I)
            x[free] = red[0] @ (red[0].T @ x[free])
        residuals, line_search = [], []
        lin_time = 0.0
        lin = self.linear
        fresh = lin.lu is None or not su.reuse_factor
        current = self._evaluate(state, x, dt, tangent=fresh)
        nfact = 0
        accel = _Anderson(su.anderson, int(free[:Nu].sum()))
        for it in range(su.max_iter):
            residuals.append(current.res)
            if it > 0 and _converged(current.res, su):
                break
            tl = _time.perf_counter()
            if fresh:
                lin.factor(_reduced(current.tangent(), red))
                nfact += 1
                accel.clear()
            dx = np.zeros_like(x)
            dx[free] = _solve_reduced(lin.solve, -current.R[free], red)
            lin_time += _time.perf_counter() - tl
            if not np.all(np.isfinite(dx)):
                raise StepFailed(f"t = {state.t:.6g} s: the linear solve gave non-finite values")
            x_trial = x.copy()
            x_trial[free] += accel.step(x[free], dx[free])
            trial = self._evaluate(state, x_trial, dt, tangent=False)
            rate = _residual_size(trial.res, su) / max(_residual_size(current.res, su), 1e-300)
            if not np.isfinite(rate):
                rate = np.inf           # a non-finite residual is never a good step
            if rate > 1.0 and not fresh:
                fresh = True            # the kept tangent (or the extrapolation) failed: refactorise, same x
                continue
            if rate > 1.0:              # a fresh Newton step that does not help: backtrack along it
                # (fresh: the memory was cleared at the factorisation, so the trial was x + dx)
                lam, x_trial, trial = self._backtrack(state, x, dx, dt, current)
                line_search.append(lam)
            x, current = x_trial, trial
            fresh = rate > su.reuse_rate or not su.reuse_factor
        else:
            residuals.append(current.res)
            if not _converged(current.res, su):
                lin.drop()
                raise StepFailed(f"t = {state.t:.6g} s, dt = {dt:.3g} s: Newton did not converge in "
                                 f"{su.max_iter} iterations (force residual {current.res[0]:.2e}, "
                                 f"volume {current.res[1]:.2e})")
        return _Newton(x=x, evaluation=current, residuals=residuals, line_search=line_search,
                       factorisations=nfact, linear_time=lin_time)

    def _backtrack(self, state, x, dx, dt, current):
        """The backtracking line search along dx from x (whose evaluation is `current`): the
        first of lam = 1/2, 1/4, 1/8, 1/16 whose residual is smaller, or 1/16 if none is.
        Returns lam, the iterate x + lam dx and the evaluation at that iterate."""
        su = self.setup
        size0 = _residual_size(current.res, su)
        for lam in (0.5, 0.25, 0.125, 0.0625):
            x_trial = x + lam * dx
            trial = self._evaluate(state, x_trial, dt, tangent=False)
            if _residual_size(trial.res, su) < size0:
                break
        return lam, x_trial, trial

    def _accept(self, state, dt, x, evaluation):
        """The state at the end of a converged step from `state` (x: the unknowns of its solution,
        `evaluation` the residual's evaluation at x): the mesh moved by du (StepFailed
        if an element degenerates or turns inside out), the velocity and acceleration of the
        theta-scheme, the return map's stress, the energies of the step (_budget). Returns it
        and the smallest Jacobian determinant of the moved mesh."""
        su = self.setup
        space, pat = state.space, state.pattern
        Nu, Np = pat.Nu, pat.Np
        du, p = x[:Nu], x[Nu:Nu + Np]
        m = evaluation.m
        try:
            new_space = Space(moved_mesh(space, du))
        except Exception as e:            # skfem refuses a zero Jacobian
            raise StepFailed(f"t = {state.t:.6g} s, dt = {dt:.3g} s: the moved mesh is degenerate ({e})") from None
        # skfem integrates with |det|: an element turned inside out shows only as a sign change
        orient = np.sign(space.ub.mapping.detDF(space.ub.X).mean(axis=1))[:, None]
        detmin = float(np.min(new_space.ub.mapping.detDF(new_space.ub.X) * orient))
        if not detmin > 0.0:
            raise StepFailed(f"t = {state.t:.6g} s, dt = {dt:.3g} s: an element turned inside out")
        if su.dynamic:
            th = 0.5 + su.damping
            v_new = (du / dt - (1.0 - th) * state.v) / th
            a_new = (v_new - state.v) / dt
        else:
            a_new, v_new = state.a, du / dt
        p1, V1 = (float(x[-1]), evaluation.W[su.gas[0]]) if su.gas else (0.0, 0.0)
        work = self._budget(state, dt, evaluation, p1, V1)
        # the pattern of the moved mesh: the topology is the same, so it is reused
        new = State(space=new_space, pattern=pat, t=state.t + dt, v=v_new, a=a_new, p=p, s=m["s"],
                    gp=state.gp + m["dgamma"], yielding=m["plastic"], X0=state.X0, rdev=evaluation.r_new,
                    p1=p1, V1=V1, V1_0=state.V1_0 if su.gas else 0.0, work=work, work0=state.work0)
        return new, detmin

    def _budget(self, state, dt, evaluation, p1, V1):
        """The energies accumulated to the end of the step of dt from `state` (`evaluation` at its
        solution; p1, V1: the gas at its end): state.work plus the plastic dissipation, the gas's
        internal energy given up and the ambient pressure's work of the step."""
        su = self.setup
        mat = su.material
        space, pat = state.space, state.pattern
        m = evaluation.m
        # plastic dissipation of the step: s : (s_trial - s) / (2 mu) over the step's volume
        # the work of the stress on the plastic strain (s_trial - s) / (2 mu) of the step, with the
        # stress averaged over the step as the trapezoidal rule averages the forces (so that the
        # budget closes to the order of the time integration; backward Euler would take s alone)
        s_avg = 0.5 * (m["s"] + m["s_rot"]) if su.dynamic and su.damping == 0.0 else m["s"]
        diss = float(np.sum(np.einsum("ieq,ieq->eq", s_avg, m["s_trial"] - m["s"]) * space.w)) \
            / (2 * mat.shear_modulus)
        work = dict(state.work)
        work["plastic"] += diss
        if su.gas:
            gam = su.gas[2]
            # the gas's internal energy given up in the step (exact for the adiabat)
            work["gas"] += (state.p1 * state.V1 - p1 * V1) / (gam - 1)
        t_new = state.t + dt
        for name in pat.names:
            if not (su.gas and name == su.gas[0]):
                pv = su.pressures[name]
                # the ambient pressure's work, trapezoidal in time (exact when p is constant)
                pa = 0.5 * ((pv(state.t) if callable(pv) else pv) + (pv(t_new) if callable(pv) else pv))
                X = dof_positions(space)
                rd, zd = pat.pieces[name]
                W0 = volume_functional(X[rd], X[zd], order=1)[0]
                work["ambient"] += pa * (evaluation.W[name] - W0)
        return work

    def _evaluate(self, state, x, dt, tangent=True):
        """Residual (and tangent) of a step of dt from `state` at the unknowns x = [du, p, (p1)]: an
        _Evaluation, its tangent assembled when `tangent`, else built on demand.

        Static:  r(du) + f_p(du, p) = 0.
        Dynamic (theta-scheme, theta = 1/2 + damping; 1/2 is the trapezoidal rule):
            M (du - dt v_n) / (theta dt^2) + theta r(du) + (1 - theta) r_n + f_p(du, p) = 0,
            v_{n+1} = (du / dt - (1 - theta) v_n) / theta,
        where r = internal force of the stress deviator + gravity - pressure loads, and f_p the
        force of the pressure, the incompressibility's multiplier, applied once in the step
        (carrying it in r_n too makes the constrained system unstable)."""
        su = self.setup
        mat = su.material
        space, pat = state.space, state.pattern
        Nu, Np = pat.Nu, pat.Np
        w = space.w
        free = pat.free
        t_new = state.t + dt
        fgrav = self._gravity_vector(space)
        th = 0.5 + su.damping if su.dynamic else 1.0
        du, p = x[:Nu], x[Nu:Nu + Np]
        p1 = x[-1] if su.gas else 0.0
        g = space.g_of(du)
        pq = space.p_of(p)
        # a residual alone leaves out the derivatives, which cost nearly as much again: Newton
        # evaluates more than twice as many residuals as tangents (the tangent builds them)
        kw = self._point_fields(state)
        m = return_map(state.s, g, pq, mat.shear_modulus, mat.cohesion, mat.friction, tangent=tangent, **kw)
        Ps = piola(m["s"], g, derivatives=False)[0]
        Pp = piola(-pq * M_VEC[:, None, None], g, derivatives=False)[0]
        J, dJ = jacobian(g)
        ed = space.edofs
        Re_s, Re_p = space.forces_of(Ps, Pp)
        Rl, _, W, dWcav = self._loads(state, du, t_new, p1, hessians=False)     # _tangent takes the Hessians
        r_new = np.bincount(ed.ravel(), weights=Re_s.ravel(), minlength=Nu) + fgrav + Rl
        R_u = th * r_new + np.bincount(ed.ravel(), weights=Re_p.ravel(), minlength=Nu)
        if su.dynamic:
            Me = space.mass_local(mat.density)
            cm = 1.0 / (th * dt * dt)
            inert = np.einsum("jke,ke->je", Me, (du - dt * state.v)[ed])
            R_u = R_u + cm * np.bincount(ed.ravel(), weights=inert.ravel(), minlength=Nu) + (1 - th) * state.rdev
        R_p = np.bincount(space.pdofs.ravel(), weights=np.einsum("keq,eq->ke", space.psi, (J - 1.0) * w).ravel(),
                          minlength=Np)
        R = [R_u, R_p]
        if su.gas:
            name, p10, gam = su.gas
            V = W[name]
            # a Newton iterate that turns the cavity inside out gets a huge residual, so that the
            # iteration backtracks from it (or the step fails and is cut) rather than go on with NaN
            R.append([(p1 - p10 * (state.V1_0 / V) ** gam) / p10 if V > 0.0 else 1e30])
        R = np.concatenate(R)
        # force scale: loads, gravity and the internal (and inertial) forces they balance
        fu = free[:Nu]
        fref = (np.linalg.norm(Rl[fu]) + np.linalg.norm(fgrav[fu])
                + np.linalg.norm(np.bincount(ed.ravel(), weights=(np.abs(Re_s) + np.abs(Re_p)).ravel(),
                                             minlength=Nu)[fu])
                + (np.linalg.norm(cm * np.bincount(ed.ravel(), weights=np.abs(inert).ravel(), minlength=Nu)[fu])
                   if su.dynamic else 0.0) + 1e-300)
        red = self._reduction(state)
        # the force residual: of the free displacement dofs, or (radial kinematics) of the unknowns
        # along the rays, T^T R (the reactions across the rays do no work)
        force = np.linalg.norm(R_u[fu]) if red is None else np.linalg.norm((red[0].T @ R[free])[:red[1]])
        res = (force / fref, abs(R_p.sum()) / space.volume(),
               np.abs(R_p).sum() / space.volume(), abs(R[-1]) if su.gas else 0.0)

        def build():
            # built after a residual alone, the return map runs again with its derivatives (the
            # stress it gives is the residual's: the same inputs)
            mt = m if tangent else return_map(state.s, g, pq, mat.shear_modulus, mat.cohesion, mat.friction, **kw)
            _, dPds, dPdg_s = piola(m["s"], g)
            dPdg_p = piola(-pq * M_VEC[:, None, None], g)[2]
            return self._tangent(state, dt, th, mt, dPds, dPdg_s, dPdg_p, dJ, W, dWcav, du, p1,
                                 Me if su.dynamic else None)
        return _Evaluation(R=R, res=res, r_new=r_new, m=m, J=J, W=W, build_tangent=build,
                           matrix=build() if tangent else None)

    def _tangent(self, state, dt, th, m, dPds, dPdg_s, dPdg_p, dJ, W, dWcav, du, p1, Me):
        """The tangent of _evaluate's residual at the same unknowns (from its intermediates)."""
        su = self.setup
        space, pat = state.space, state.pattern
        w = space.w
        hess = self._loads(state, du, state.t + dt, p1, hessians=True)[1]
        if su.dynamic:
            cm = 1.0 / (th * dt * dt)
        # deviatoric part (weight theta) and pressure part (weight 1) of the tangent, as matrices
        # at the points (element-major views: (nel, nq, 5, 5))
        em = lambda a: np.moveaxis(a, (0, 1), (2, 3))
        A = th * (em(dPds) @ em(m["D"]) @ em(m["E"]) + em(dPdg_s)) + em(dPdg_p)
        Kuu = space.stiffness_local(A)
        if su.dynamic:
            Kuu = Kuu + cm * Me
        dPdp = np.einsum("abeq,beq->aeq", dPds, th * m["dsdp"] - M_VEC[:, None, None])
        Kup = np.einsum("ajeq,aeq,keq,eq->jke", space.B, dPdp, space.psi, w, optimize=True)
        Kpu = np.einsum("keq,aeq,ajeq,eq->kje", space.psi, dJ, space.B, w, optimize=True)
        parts = [Kuu, Kup, Kpu] + [th * h for h in hess]
        if su.gas:
            name, p10, gam = su.gas
            V = W[name]
            dWf = np.concatenate([dWcav[0], dWcav[1]]).ravel()
            with np.errstate(invalid="ignore"):     # V <= 0 at a diverged iterate: NaN, then StepFailed
                parts += [-th * dWf, (gam * (state.V1_0 / V) ** gam / V) * dWf, [1.0 / p10]]
        return pat.matrix(parts)

    def remeshed(self, mesh):
        """This simulation carried onto a new mesh of the current domain: velocity, pressure and
        initial positions by interpolation, the stress deviator and plastic strain by a bounded
        projection (fem2d.transfer); the velocity then projected onto the incompressible fields
        (M v - G^T l = M v_old, G v = 0), and the gas law re-referenced so that p1 is unchanged."""
        from . import transfer as tr
        su = self.setup
        old = self.state
        space = Space(mesh)
        loc = tr.Locator(old.space.mesh)
        v = tr.transfer_nodal(old.space.ub, space.ub, old.v, locator=loc)
        X0 = tr.transfer_nodal(old.space.ub, space.ub, old.X0, locator=loc)
        p = tr.transfer_nodal(old.space.pb, space.pb, old.p, locator=loc)
        # the stress deviator by the limited linear fit (second order; the lumped projection
        # smooths it and loses its elastic energy at every remesh), then back onto the yield
        # surface of the carried pressure wherever the fit left it outside
        qt = tr.QuadratureTransfer(old.space.ub, space.ub, method="linear", locator=loc)
        s = np.array([qt(old.s[i]) for i in range(4)])
        tau_y = yield_limit(su.material.cohesion, su.material.friction, space.p_of(p),
                            self._lithostatic_part(space, X0))[0]
        tau = np.sqrt(np.einsum("ieq,ieq->eq", s, s) / 2.0)
        s = s * np.where(tau > tau_y, tau_y / np.where(tau > 0, tau, 1.0), 1.0)
        gp = qt(old.gp)
        yielding = tr.transfer_quadrature_nearest(old.space.ub, space.ub, old.yielding.astype(float)) > 0.5
        # the state is built with this simulation's methods (they depend on the setup alone), then
        # a Simulation of the same setup goes on from it with a fresh linear solver and these counters
        pat = self._pattern(space, X0)
        state = State(space=space, pattern=pat, t=old.t, v=v, a=np.zeros(space.ub.N), p=p, s=s, gp=gp,
                   yielding=yielding, X0=X0, p1=old.p1, V1_0=old.V1_0, work=dict(old.work), work0=old.work0)
        if su.gas:
            name, _, _ = su.gas
            X = dof_positions(space)
            rd, zd = pat.pieces[name]
            state.V1 = volume_functional(X[rd], X[zd], order=1)[0]
            state.V1_0 = old.V1_0 * state.V1 / old.V1          # keeps p1 = p1(0) (V1_0 / V1)^gamma
        state.v = self._divergence_free(state)
        state.rdev = self._rest_force(state)
        new_sim = Simulation(mesh, su, state=state)
        new_sim.steps, new_sim.newton_iterations = self.steps, self.newton_iterations
        new_sim.factorisations = self.factorisations
        new_sim.time_linear, new_sim.time_assembly = self.time_linear, self.time_assembly
        return new_sim

    def _divergence_free(self, state):
        """The M-orthogonal projection of state.v onto the fields with int q div v r dA = 0."""
        space, pat = state.space, state.pattern
        Nu, Np = pat.Nu, pat.Np
        Me = space.mass_local(self.setup.material.density)
        w = space.w
        Kup = -np.einsum("ajeq,a,keq,eq->jke", space.B, G0, space.psi, w, optimize=True)
        Kpu = np.einsum("keq,a,ajeq,eq->kje", space.psi, G0, space.B, w, optimize=True)
        parts = [Me, Kup, Kpu] + [np.zeros((6, 6, pat.pieces[n][0].shape[1])) for n in pat.names]
        rhs_u = np.bincount(space.edofs.ravel(), weights=np.einsum("jke,ke->je", Me, state.v[space.edofs]).ravel(),
                            minlength=Nu)
        rhs = np.concatenate([rhs_u, np.zeros(Np)])
        if self.setup.gas:
            nfd = pat.pieces[self.setup.gas[0]][0].size * 2
            parts += [np.zeros(nfd), np.zeros(nfd), [1.0]]
            rhs = np.concatenate([rhs, [0.0]])
        x = np.zeros(pat.N)
        red = self._reduction(state)            # radial kinematics: the projection onto the rays' fields
        lin = LinearSolver(self.setup.solver)
        lin.factor(_reduced(pat.matrix(parts), red))
        x[pat.free] = _solve_reduced(lin.solve, rhs[pat.free], red)
        return x[:Nu]

    def energies(self):
        """Energy budget per radian: inputs (gas work + ambient work) against stored and lost."""
        state = self.state
        now = self._potentials(state)
        w0 = state.work0
        return dict(gas_work=state.work.get("gas", 0.0), ambient_work=state.work.get("ambient", 0.0),
                    kinetic=now["kinetic"] - w0["kinetic"], elastic=now["elastic"] - w0["elastic"],
                    gravity=now["gravity"] - w0["gravity"], plastic=state.work.get("plastic", 0.0))
