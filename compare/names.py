"""One source for the names that the command line, the sweeps and the studies share: the
models and fem2d's mesh presets, with the default preset of `compare run` (the same from
Python and from the command line)."""
from fem2d.presets import PRESETS

__all__ = ["MODELS", "RADIAL_VARIANTS", "MODEL_LABELS", "RESOLUTIONS", "DEFAULT_RESOLUTION", "RADIAL_CELLS",
           "DECOMPOSE_RESOLUTION"]

# the models of `compare run --only`, of a sweep spec's `models` and of metrics.json's blocks:
# "radial" is the radial model's paper variant (model.variant = "paper", whatever the scene
# says), "radial_consistent" its consistent variant, "fem2d" the finite-element reference
MODELS = ("radial", "radial_consistent", "fem2d")
# the radial models and the model.variant each one runs with
RADIAL_VARIANTS = {"radial": "paper", "radial_consistent": "consistent"}
# how the figures and tables name them
MODEL_LABELS = {"radial": "radial (paper)", "radial_consistent": "radial (consistent)", "fem2d": "fem2d"}
RESOLUTIONS = tuple(PRESETS)                 # coarse, medium, fine
# the default fem2d preset of `compare run`: coarse, 0.5% below fine in the crater radius
# (Schooner -0.50%, -0.85% on another Newton path, as close as medium's -0.55%; sand-404 -0.15%
# against medium's -0.07%) and
# 0.12% in the breakdown time, in an eighth of medium's time (docs/verification.md, "Mesh
# convergence", docs/performance.md); medium and fine on --resolution
DEFAULT_RESOLUTION = "coarse"
# the radial resolutions of `compare convergence`
RADIAL_CELLS = (25, 50, 100, 200, 400, 800)
# the default fem2d preset of `compare decompose` (six finite-element runs)
DECOMPOSE_RESOLUTION = "coarse"


def radial_scene(scene, model="radial"):
    """The scene as the radial model `model` runs it: model.variant set to its variant (the
    paper's for "radial" even when the scene asks for "consistent")."""
    variant = RADIAL_VARIANTS[model]
    return scene if scene["model.variant"] == variant else scene.replace(**{"model.variant": variant})
