"""fem2d: the axisymmetric incompressible Coulomb-plastic finite-element reference.

Mixed Taylor-Hood (P2 displacement increment, P1 pressure) on isoparametric triangles in the
(r, z) half-plane, every form weighted by r with the hoop term; elastic-perfectly-plastic
medium with sqrt(J2) <= c + k p and zero dilatancy (fem2d.material); implicit dynamics,
updated Lagrangian, follower pressure loads and the adiabatic cavity gas (fem2d.stepper);
structured meshes (fem2d.mesh); benchmarks against known answers (python -m fem2d.verify).
"""
from .stepper import Material, Setup, Simulation, StepFailed

__all__ = ["Material", "Setup", "Simulation", "StepFailed"]
