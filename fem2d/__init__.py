"""fem2d: the axisymmetric incompressible Coulomb-plastic finite-element reference.

Mixed Taylor-Hood (P2 displacement increment, P1 pressure) on isoparametric triangles in the
(r, z) half-plane, every form weighted by r with the hoop term; elastic-perfectly-plastic
medium with sqrt(J2) <= c + k p and zero dilatancy (fem2d.material); implicit dynamics,
updated Lagrangian, follower pressure loads and the adiabatic cavity gas (fem2d.stepper);
structured meshes (fem2d.mesh) and remeshing with field transfer (fem2d.remesh,
fem2d.transfer); the dome stage of a scene, to breakdown, and its crater (fem2d.solve);
benchmarks against known answers (python -m fem2d.verify).

    import fem2d
    r = fem2d.solve("sand-404", resolution="coarse")
    r.outcome, r.crater_radius, r.breakdown_time, r.volume_drift, r.dofs

Switches towards the radial model, one assumption at a time (fem2d.switches, docs/fem2d.md):
fem2d.solve(..., kinematics="radial", deviator="ray-shear", cone="scene", overburden=False,
initial="point-mass"); r.switches records them.
"""
from .presets import PRESETS

# the solver's names are imported when first used, so that `fem2d.presets` (which the command
# line reads for its choices) does not load scikit-fem and scipy
_LAZY = {"solve": ".dome", "FemResult": ".dome", "Interrupted": ".dome", "OUTCOMES": ".dome",
         "Material": ".stepper", "Setup": ".stepper", "Simulation": ".stepper", "StepFailed": ".stepper"}


def __getattr__(name):
    if name in _LAZY:
        import importlib
        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'fem2d' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = ["solve", "PRESETS", "FemResult", "Interrupted", "OUTCOMES", "Material", "Setup", "Simulation", "StepFailed"]
