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
    """fem2d needs the extra `fem` (scikit-fem, scipy, meshio)."""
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
            raise UsageError("compare run --only fem2d: the finite-element reference needs the extra 'fem' "
                             "(pip install '.[fem]'); use --only radial without it")
        echo("note: the finite-element reference is not installed (pip install '.[fem]'): "
             "running the radial model only")
        want_fem = False
    results = {}
    if want_radial:
        r = radial.solve(scene, cells=cells)
        echo(r.summary())
        metrics["radial"] = r.metrics()
        results["radial"] = r
    if want_fem:
        import fem2d
        f = fem2d.solve(scene, resolution=resolution)
        echo(f.summary())
        metrics["fem2d"] = f.metrics()
        results["fem2d"] = f
    obs = scene["observed.crater_radius"]
    if obs is not None:
        metrics["observed"] = {"crater_radius": obs}
    comp = {}
    for name in ("radial", "fem2d"):
        if name in metrics and obs:
            comp[f"{name}_vs_observed_rel_diff"] = metrics[name]["crater_radius_final"] / obs - 1.0
    if "radial" in results and "fem2d" in results:
        fr, rr = results["fem2d"], results["radial"]
        comp["crater_radius_rel_diff"] = rr.crater_radius / fr.crater_radius - 1.0 if fr.crater_radius > 0 else None
        comp["crater_radius_final_rel_diff"] = (rr.crater_radius_final / fr.crater_radius_final - 1.0
                                                if fr.crater_radius_final > 0 else None)
        comp["breakdown_time_rel_diff"] = rr.breakdown_time / fr.breakdown_time - 1.0
        comp["speedup"] = fr.wall_time / max(rr.wall_time, 1e-12)
    if comp:
        metrics["comparison"] = comp
    metrics["code_version"] = code_version()
    metrics["scene_file"] = scene.path
    metrics["resolved_scene"] = scene.to_dict()
    write_json(out / "metrics.json", metrics)
    atomic_write_text(out / "scene.toml", scene.to_toml())
    echo(f"wrote {out / 'metrics.json'}")
    return metrics
