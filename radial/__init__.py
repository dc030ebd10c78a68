"""The radial approximation of an ejection explosion (Guzhov & Korotkov 1975).

    >>> import radial
    >>> r = radial.solve(radial.load_scene("sand-404"), cells=200)
    >>> r.outcome, r.crater_radius

The medium is incompressible and moves only along rays from the charge, with Coulomb
friction between neighbouring rays, driven by the adiabatic gas in the cavity; the equations
are integrated over the radius so that only the angle and the time remain. See docs/theory.md.
"""
from ._cache import ensure_numba_cache

ensure_numba_cache()                      # before the first jitted function is defined

from .scene import Scene, SceneError, load_scene, scene_names  # noqa: E402
from .solver import OUTCOMES, VERIFIED_CELLS, Profile, RadialResult, SolverOptionError, solve  # noqa: E402

__version__ = "0.1.0"
__all__ = ["Scene", "SceneError", "load_scene", "scene_names", "solve", "RadialResult",
           "Profile", "OUTCOMES", "SolverOptionError", "VERIFIED_CELLS", "__version__"]
