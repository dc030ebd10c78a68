"""What the two models share, in one place: the outcome words, the start and the time scales
of a scene, the labels of the dome profiles, and the base of both results (metrics.json's
block and the printed summary). fem2d imports this module (the layers point one way:
compare -> fem2d -> radial; radial imports neither).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import equations as eq

__all__ = ["OUTCOMES", "RADIAL_OUTCOMES", "cavity_pressure_at_start", "characteristic_time", "max_time",
           "rise_label", "RISES", "Profile", "CraterResult"]

# the outcome words of both models; "interrupted" is fem2d's alone (a radial solve is either
# done or raises KeyboardInterrupt)
OUTCOMES = {
    "ejection": "the dome reached the breakdown rise and material was thrown out (R+ > 0)",
    "fallback": "the dome reached the breakdown rise but no material passes (5.1): R+ = 0",
    "camouflet": "the dome stopped rising before breakdown: no ejection, R+ = 0",
    "timeout": "the dome was still rising below the breakdown rise at max_time: R+ = 0",
    "step_limit": "max_steps were taken before breakdown: R+ = 0",
    "failed": "the run could not go on (radial: a non-physical state, a cavity radius <= 0 or a non-finite "
              "number; fem2d: a step failed after 10 cuts of dt, or the energy budget went off): R+ = 0, "
              "the last good state kept",
    "interrupted": "stopped by Ctrl-C or SIGTERM: R+ = 0, the last finished step kept",
}
RADIAL_OUTCOMES = {k: v for k, v in OUTCOMES.items() if k != "interrupted"}

# the apex rises (fractions of H) at which both models keep the dome profile, and their labels
RISES = {1 / 6: "H/6", 1 / 3: "H/3", 1 / 2: "H/2"}


def rise_label(fraction: float) -> str:
    """'H/6', 'H/3', 'H/2' for those fractions of H, else e.g. '0.25H'."""
    for f, label in RISES.items():
        if abs(fraction - f) < 1e-9:
            return label
    return f"{fraction:g}H"


def cavity_pressure_at_start(values) -> float:
    """p1(0): the scene's charge.cavity_pressure, or from the energy and the gas fraction (section 4)."""
    p1 = values["charge.cavity_pressure"]
    if p1 is None:
        p1 = float(eq.initial_cavity_pressure(values["charge.gamma"], values["charge.gas_fraction"],
                                              values["charge.energy"], values["charge.cavity_radius"]))
    return p1


def characteristic_time(values, p1_0) -> float:
    """The dome's time scale: the larger of H sqrt(rho / p1(0)) (the gas) and sqrt(H / g) (gravity)."""
    H, rho, g = values["charge.depth"], values["medium.density"], values["ambient.gravity"]
    return max(H * math.sqrt(rho / p1_0), math.sqrt(H / g) if g > 0 else 0.0)


def max_time(values, p1_0) -> float:
    """The guard on the dome stage's duration: model.max_time, default 40 characteristic times."""
    return values["model.max_time"] or 40.0 * characteristic_time(values, p1_0)


@dataclasses.dataclass
class Profile:
    """The ground surface at one moment: x (from the axis) and z (above the original ground)."""

    time: float
    rise: float          # apex rise at that moment [m]
    label: str           # e.g. "H/3" or "t=0.01"
    x: np.ndarray
    z: np.ndarray


@dataclasses.dataclass(kw_only=True)
class CraterResult:
    """What both models return (SI units): the contract's numbers, the histories, profiles,
    frames and heap that were asked for, and notes. RadialResult and FemResult extend it."""

    outcome: str
    crater_radius: float           # R+ = H tan(theta+)
    crater_radius_final: float     # after the slope correction
    breakdown_time: float          # end of the dome stage (breakdown, or the stop of a camouflet)
    apex_velocity: float           # surface velocity on the axis at that time
    apex_rise: float
    theta_plus: float              # rad
    steps: int
    wall_time: float
    cavity_pressure: float         # p1 at the end of the dome stage
    cavity_volume: float
    history: dict | None = None
    profiles: list = dataclasses.field(default_factory=list)
    frames: list = dataclasses.field(default_factory=list)
    heap_x: np.ndarray | None = None
    heap_h: np.ndarray | None = None
    heap_edges: np.ndarray | None = None
    ejected_mass: float = 0.0
    slope_corrected: bool = False
    notes: list = dataclasses.field(default_factory=list)
    scene: object = None

    def metrics(self) -> dict:
        """The contract's metrics.json block for this model."""
        out = {"outcome": self.outcome, "crater_radius": float(self.crater_radius),
               "crater_radius_final": float(self.crater_radius_final),
               "breakdown_time": float(self.breakdown_time), "apex_velocity": float(self.apex_velocity),
               "wall_time": float(self.wall_time), "steps": int(self.steps),
               "theta_plus_deg": math.degrees(self.theta_plus), "apex_rise": float(self.apex_rise)}
        out.update(self._metrics_extra())
        return out

    def summary(self) -> str:
        H = self.scene["charge.depth"] if self.scene is not None else float("nan")
        lines = [
            f"{self._title()}: outcome {self.outcome}",
            f"  R+ (intermediate crater radius)  {self.crater_radius:.4g} m  (R+/H = {self.crater_radius / H:.4g})",
            f"  final crater radius (slope)      {self.crater_radius_final:.4g} m",
            f"  breakdown time                   {self.breakdown_time:.4g} s",
            f"  apex velocity at breakdown       {self.apex_velocity:.4g} m/s",
        ] + self._summary_extra()
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)

    def to_frame(self):
        """The time histories as a pandas DataFrame indexed by time (radial._frames.history_frame;
        solve with history=True; fem2d results always have them). pandas is optional:
        pip install 'ejecta[pandas]'."""
        from ._frames import history_frame
        return history_frame(self.history, name=self._title())

    def profiles_frame(self):
        """The dome profiles as a long DataFrame (label, time, x, z) (radial._frames.profiles_frame)."""
        from ._frames import profiles_frame
        return profiles_frame(self.profiles)

    # what each model adds
    def _title(self) -> str:
        return "model"

    def _metrics_extra(self) -> dict:
        return {}

    def _summary_extra(self) -> list:
        return []
