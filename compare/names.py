"""One source for the names that the command line, the sweeps and the studies share: the
models and fem2d's mesh presets, with the default preset of `compare run` (the same from
Python and from the command line)."""
from fem2d.presets import PRESETS

__all__ = ["MODELS", "RESOLUTIONS", "DEFAULT_RESOLUTION", "RADIAL_CELLS"]

MODELS = ("radial", "fem2d")
RESOLUTIONS = tuple(PRESETS)                 # coarse, medium, fine
# the default fem2d preset of `compare run`: within about 1% of fine in crater radius and
# breakdown time, and a few minutes for a scene (docs/verification.md, "dome stage")
DEFAULT_RESOLUTION = "medium"
# the radial resolutions of `compare convergence`
RADIAL_CELLS = (25, 50, 100, 200, 400, 800)
