"""`compare run`: run a scene with the models asked for and write metrics.json (the contract)."""
from __future__ import annotations

import platform
from pathlib import Path

import radial

from .outputs import atomic_write_text, write_json


def code_version() -> dict:
    import numba
    import numpy
    return {"ejecta": radial.__version__, "python": platform.python_version(),
            "numpy": numpy.__version__, "numba": numba.__version__}


def fem2d_available() -> bool:
    try:
        import fem2d
    except ImportError:
        return False
    return callable(getattr(fem2d, "solve", None))


def run_scene(scene, out: Path, only=None, cells=200, resolution="coarse", echo=print) -> dict:
    """Run the models on a scene, print a summary, write metrics.json and the resolved scene."""
    out = Path(out)
    metrics = {"scene": scene.name}
    want_radial = only in (None, "radial")
    want_fem = only in (None, "fem2d")
    if want_fem and not fem2d_available():
        if only == "fem2d":
            from .cli import UsageError
            raise UsageError("compare run --only fem2d: the finite-element reference (fem2d) is not "
                             "available yet; use --only radial")
        echo("note: the finite-element reference (fem2d) is not available yet: running the radial model only")
        want_fem = False
    if want_radial:
        r = radial.solve(scene, cells=cells)
        echo(r.summary())
        metrics["radial"] = r.metrics()
    obs = scene["observed.crater_radius"]
    if obs is not None and "radial" in metrics:
        metrics["observed"] = {"crater_radius": obs}
        metrics.setdefault("comparison", {})["radial_vs_observed_rel_diff"] = \
            metrics["radial"]["crater_radius"] / obs - 1.0 if obs > 0 else None
    metrics["code_version"] = code_version()
    metrics["scene_file"] = scene.path
    metrics["resolved_scene"] = scene.to_dict()
    write_json(out / "metrics.json", metrics)
    atomic_write_text(out / "scene.toml", scene.to_toml())
    echo(f"wrote {out / 'metrics.json'}")
    return metrics
