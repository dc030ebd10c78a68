"""A result's history and dome profiles as pandas DataFrames (pandas is optional: the extra
``ejecta[pandas]``; it is imported only when a frame is asked for).

    >>> r = radial.solve("sand-404", history=True, profiles=True)
    >>> history_frame(r.history, name="radial")      # indexed by time, one column a history
    >>> profiles_frame(r.profiles)                    # long: label, time, x, z

Both models' results (radial.RadialResult, fem2d.FemResult) have histories of this form (a dict
of equal-length arrays, "time" first) and profiles of this form (radial.problem.Profile).
This module imports neither fem2d nor compare (the layers point one way: compare -> fem2d ->
radial).
"""
from __future__ import annotations

import numpy as np

__all__ = ["history_frame", "profiles_frame", "history_units", "pandas", "PANDAS_MISSING"]

PANDAS_MISSING = "pandas is not installed: pip install 'ejecta[pandas]'"

# the units of the history columns: the radial model's (radial.solver.HISTORY_FIELDS), and
# those only fem2d's histories have (fem2d/dome.py, DomeRun._record: the energies are 2 pi x
# the integrals over the (r, z) half-plane, in J like the radial model's; "volume" is
# state.space.volume(), the medium's volume / 2 pi, "int r dA" (fem2d/assembly.py); "wall" is
# perf_counter seconds since the start of the run; "newton" and "factorisations" are counts
# a step). A column whose unit is not known here has none in attrs["units"].
_FEM2D_UNITS = {"elastic_energy": "J", "volume": "m^3/(2 pi)", "wall": "s", "newton": "count",
                "factorisations": "count"}


def history_units() -> dict:
    """{history column: unit} of both models' histories (radial.solver is imported here, not at
    the top, so that radial.solver may import this module)."""
    from .solver import HISTORY_FIELDS
    return {**HISTORY_FIELDS, **_FEM2D_UNITS}


def pandas():
    """The pandas module, or ImportError naming the extra that installs it."""
    try:
        import pandas as pd
    except ImportError as e:
        raise ImportError(PANDAS_MISSING, name="pandas") from e
    return pd


def history_frame(history: dict, name=None):
    """A result's history (a dict of equal-length arrays: radial.solve(..., history=True) or
    fem2d.solve's) as a DataFrame indexed by "time" [s], one column a history in the dict's
    order; df.attrs["units"] holds the unit of each column (and of "time") where it is known,
    df.attrs["name"] the name given (e.g. "radial", "fem2d"). A history without "time" is
    indexed by its row ("step")."""
    pd = pandas()
    if history is None:
        raise ValueError("no history: solve with history=True (radial.solve) to keep the time histories")
    if not isinstance(history, dict) or not history:
        raise ValueError(f"a history is a dict of equal-length arrays, not {type(history).__name__}")
    cols = {k: np.asarray(v) for k, v in history.items()}
    lengths = {k: v.shape[0] if v.ndim else 1 for k, v in cols.items()}
    if len(set(lengths.values())) > 1 or any(v.ndim != 1 for v in cols.values()):
        raise ValueError("the history's arrays must be one-dimensional and of one length: "
                         + ", ".join(f"{k} {v.shape}" for k, v in cols.items()))
    if "time" in cols:
        index = pd.Index(cols.pop("time").copy(), name="time")
    else:
        index = pd.RangeIndex(next(iter(lengths.values())), name="step")
    df = pd.DataFrame({k: v.copy() for k, v in cols.items()}, index=index, columns=list(cols))
    units = history_units()
    df.attrs["units"] = {k: units[k] for k in [index.name, *cols] if k in units}
    if name is not None:
        df.attrs["name"] = name
    return df


def profiles_frame(profiles):
    """A result's dome profiles (objects with .label, .time, .x, .z: radial.problem.Profile; or
    a result, whose .profiles are taken) as one long DataFrame, a row a surface point: label
    (e.g. "H/3", "t=0.01"), time [s], x [m] from the axis, z [m] above the original ground, the
    profiles in their order and each one's points in theirs. df.attrs["units"] holds the units."""
    pd = pandas()
    if hasattr(profiles, "profiles") and not hasattr(profiles, "x"):
        profiles = profiles.profiles
    labels, times, xs, zs = [], [], [], []
    for p in profiles or ():
        x = np.asarray(p.x, float).ravel()
        z = np.asarray(p.z, float).ravel()
        if x.shape != z.shape:
            raise ValueError(f"profile {p.label!r}: x and z differ in length ({x.size}, {z.size})")
        labels.append(np.full(x.size, str(p.label), dtype=object))
        times.append(np.full(x.size, float(p.time)))
        xs.append(x)
        zs.append(z)

    def cat(parts, dtype):
        return np.concatenate(parts) if parts else np.zeros(0, dtype)
    df = pd.DataFrame({"label": cat(labels, object), "time": cat(times, float), "x": cat(xs, float),
                       "z": cat(zs, float)})
    df.attrs["units"] = {"time": "s", "x": "m", "z": "m"}
    return df
