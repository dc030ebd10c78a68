"""The ray set of the radial model: the grid in theta (section 6), the geometry of each ray
(section 2) and the state at the start of the dome stage (section 4), as named arrays.

Node i stands for the cone between theta_{i-1/2} and theta_{i+1/2} (theta_{-1/2} = 0,
theta_{N+1/2} = theta0); half nodes carry tau0. Everything here depends on the scene and the
grid only, not on the physics of a variant: a second radial variant builds on the same RaySet.
"""
from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from . import equations as eq
from .kernel import Rays
from .scene import SceneError

__all__ = ["GRIDS", "RaySet", "StartState", "theta_grid"]

GRIDS = ("wave", "uniform")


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


def theta_grid(theta0: float, cells: int, kind: str = "wave") -> np.ndarray:
    """The nodes theta_0 = 0 ... theta_N = theta0 (section 6): "wave", equal shear-wave travel
    times (3.10) at t = 0; "uniform", equal spacing."""
    return _grid_cached(float(theta0), int(cells), kind).copy()


@dataclasses.dataclass(frozen=True)
class RaySet:
    """The grid and the rays' geometry for a scene (N cells, N + 1 nodes)."""

    theta: np.ndarray          # nodes [rad]
    half: np.ndarray           # theta_{i+1/2}, with theta_{N+1/2} = theta0
    dtheta: np.ndarray         # theta_{j+1} - theta_j
    dc: np.ndarray             # cos theta_{i-1/2} - cos theta_{i+1/2}: the cone of node i is 2 pi dc
    M: np.ndarray              # (2.6): r2^3 - r1^3 of each ray, from the initial ground
    mass: np.ndarray           # cone masses 2 pi rho M dc / 3
    vol_half: np.ndarray       # volume of the medium between neighbouring rays (plastic dissipation)
    V_fixed: float             # the cavity beyond theta0, which does not move
    H: float
    rho: float
    g: float

    @property
    def cells(self) -> int:
        return self.theta.size - 1

    @classmethod
    def build(cls, scene, cells: int, grid: str = "wave") -> "RaySet":
        values = scene.values
        H, r1_0, R = values["charge.depth"], values["charge.cavity_radius"], values["charge.charge_radius"]
        rho, g = values["medium.density"], values["ambient.gravity"]
        theta0 = math.radians(values["model.theta_max_deg"])
        N = int(cells)
        theta = theta_grid(theta0, N, grid)
        half = np.concatenate((0.5 * (theta[1:] + theta[:-1]), [theta0]))     # theta_{i+1/2}
        lower = np.concatenate(([0.0], half[:-1]))                             # theta_{i-1/2}
        dc = np.cos(lower) - np.cos(half)
        M = eq.initial_volume_factor(H, theta, R)                              # section 4, (2.6)
        if not np.all(np.isfinite(M)) or np.any(M <= 0):
            raise SceneError(f"{scene.path}: the initial ray volumes are not positive and finite "
                             "(check charge.depth, charge.charge_radius and model.theta_max_deg).")
        vol_half = np.zeros(N + 1)
        vol_half[:N] = 2.0 * math.pi / 3.0 * 0.5 * (M[:-1] + M[1:]) * (np.cos(theta[:-1]) - np.cos(theta[1:]))
        return cls(theta=theta, half=half, dtheta=np.diff(theta), dc=dc, M=M,
                   mass=2.0 * math.pi * rho * M * dc / 3.0, vol_half=vol_half,
                   V_fixed=2.0 * math.pi / 3.0 * r1_0 ** 3 * (1.0 + math.cos(theta0)), H=H, rho=rho, g=g)

    def kernel_arrays(self) -> Rays:
        """The per-node arrays of the stepping kernel (radial.kernel.Rays)."""
        M, dc = self.M, self.dc
        return Rays(M=M, inv_rho_M=1.0 / (self.rho * M), ftau=1.5 / (self.rho * M * dc),
                    gcos=self.g * np.cos(self.theta), dc=dc, wm=self.mass, sin_half=np.sin(self.half),
                    dtheta_half=self.dtheta, vol_half=self.vol_half)

    def consistent_arrays(self, r1_0: float, nq: int):
        """The consistent variant's points (radial.consistent.ConsRays): nq material points a
        ray, labelled by their initial radius, uniform in log r from r1(0) to r2(0) (midpoints);
        their weights are the volume per steradian, sum = M / 3 (2.6)."""
        from .consistent import ConsRays
        n = self.theta.size
        r2_0 = np.cbrt(r1_0 ** 3 + self.M)
        L = np.log(r2_0 / r1_0)
        eta = (np.arange(nq) + 0.5) / nq
        rinit = r1_0 * np.exp(np.outer(L, eta))
        rinit3 = rinit ** 3
        W = rinit3 * (L / nq)[:, None]
        W *= (self.M / 3.0 / W.sum(axis=1))[:, None]
        Wh = np.zeros_like(W)
        Wh[:-1] = 0.5 * (W[:-1] + W[1:])
        dcos = np.zeros(n)
        dcos[:-1] = np.cos(self.theta[:-1]) - np.cos(self.theta[1:])
        half_geom = np.zeros((n, 2))
        half_geom[:-1, 0] = dcos[:-1] / self.dtheta
        half_geom[:-1, 1] = self.dtheta
        half_geom[-1, 1] = 1.0
        return ConsRays(rinit3=rinit3, W=W, Wh=Wh, vol_n=2.0 * math.pi * self.dc[:, None] * W,
                        vol_h=2.0 * math.pi * dcos[:, None] * Wh, half_geom=half_geom,
                        rho_g_cos=self.rho * self.g * np.cos(self.theta), r1_0_3=np.full(n, r1_0 ** 3))

    def cavity_volume(self, r1) -> float:
        """V1 of (3.9): the moving cones and the fixed part beyond theta0."""
        return self.V_fixed + 2.0 * math.pi / 3.0 * float(np.sum(r1 ** 3 * self.dc))


@dataclasses.dataclass(frozen=True)
class StartState:
    """The medium and the gas at t = 0 (section 4): the cavity radius r1, the ground r2 from
    (2.6), the velocity v0 from (4.1) (zero at the edge node N), p1(0) and V1(0)."""

    r1: np.ndarray
    r2: np.ndarray
    v0: np.ndarray
    p1: float
    V1: float

    @classmethod
    def build(cls, scene, rays: RaySet, p1_0: float) -> "StartState":
        values = scene.values
        n = rays.theta.size
        r1 = np.full(n, values["charge.cavity_radius"])
        r2 = np.cbrt(r1 ** 3 + rays.M)
        v0 = np.zeros(n)
        alpha = values["charge.kinetic_fraction"]
        if alpha > 0:
            N = n - 1
            v0[:N] = eq.initial_velocity(r1[:N], r2[:N], rays.M[:N], alpha, values["charge.energy"], rays.rho)  # (4.1)
        return cls(r1=r1, r2=r2, v0=v0, p1=p1_0, V1=rays.cavity_volume(r1))
