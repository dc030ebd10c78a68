"""The outputs of `compare sweep`, `compare calibrate` and `compare run` as pandas DataFrames
(pandas is optional: the extra ``ejecta[pandas]``; it is imported only when a frame is asked for).

    sweep_frame(out)          results.csv of a sweep: one row a variant
    calibration_frame(out)    calibration.json: one row a fitted key
    evaluations_frame(out)    evaluations.json: one row an evaluated point and scene
    metrics_frame(out, ...)   metrics.json of one or several runs: one row a model

``out`` is the output folder or the file in it. The frames keep the files' numbers as they
are (SI units, angles in degrees); df.attrs["units"] gives the unit of each column where it is
known. A result's history and profiles: radial._frames (history_frame, profiles_frame).
"""
from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path

from radial._frames import PANDAS_MISSING, history_frame, pandas, profiles_frame

__all__ = ["sweep_frame", "calibration_frame", "evaluations_frame", "metrics_frame", "history_frame",
           "profiles_frame", "PANDAS_MISSING", "OUTPUT_UNITS"]

# the units of the models' outputs (results.csv's <model>_<output>, metrics.json's blocks)
OUTPUT_UNITS = {"crater_radius": "m", "crater_radius_final": "m", "breakdown_time": "s", "apex_velocity": "m/s",
                "apex_rise": "m", "theta_plus_deg": "deg", "volume_drift": "1", "dofs": "count",
                "wall_time": "s", "steps": "count", "cells": "count", "crater_depth": "m", "crater_volume": "m^3",
                "lip_height": "m", "remeshes": "count", "energy_error": "1", "min_angle_deg": "deg",
                "min_jacobian_ratio": "1"}


def _scene_units():
    from radial.scene import SCHEMA
    return {k.dotted: k.unit for k in SCHEMA if k.unit}


def _file(where, name, what):
    """The file `name` in the folder `where`, or `where` itself if it is a file."""
    p = Path(os.fspath(where))
    if p.is_dir():
        p = p / name
    if not p.is_file():
        raise FileNotFoundError(f"{p}: no such file (give the output folder of {what} or its {name})")
    return p


def _read_json(path):
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: not a JSON file of compare ({e})") from None


# -- sweeps -----------------------------------------------------------------------------------

_SUMMARY_PATHS = ("table", "out")          # run_sweep's summary names its table; "out": a dict of the caller's


def sweep_frame(where):
    """results.csv of a sweep as a DataFrame, a row a variant, the columns the file's in its
    order: "variant" (int), every varied scene key (float), then each model's outputs
    (<model>_outcome a string: ejection, camouflet, ...; <model>_dofs an int; the others
    floats). An empty cell (a number the model did not give, an optional scene key the base
    leaves unset) is NaN. where: the sweep's output folder, its results.csv, or the dict
    compare.sweep.run_sweep returned if it names the folder or the table (one of the keys
    table, or out as a caller may add it). df.attrs: "units" (the scene keys' and the outputs'),
    "sweep" (sweep.json beside the table, without its wall times, if it is there)."""
    pd = pandas()
    if isinstance(where, dict):
        got = next((where[k] for k in _SUMMARY_PATHS if isinstance(where.get(k), (str, os.PathLike))), None)
        if got is None:
            raise TypeError("sweep_frame: this dict does not name the sweep's folder or results.csv (compare.sweep."
                            "run_sweep's summary holds " + ", ".join(map(str, where)) + "): give the folder passed "
                            "to run_sweep as out")
        where = got
    path = _file(where, "results.csv", "compare sweep")
    with open(path, newline="", encoding="utf-8") as f:
        lines = list(csv.reader(f))
    if not lines:
        raise ValueError(f"{path}: empty (not a results table of compare sweep)")
    cols, body = lines[0], lines[1:]
    bad = [n for n, r in enumerate(body, start=2) if len(r) != len(cols)]
    if bad:
        raise ValueError(f"{path}: line(s) {', '.join(map(str, bad[:8]))} do not have the {len(cols)} cells of the "
                         "header (a table being written, or cut short)")
    raw = {c: [r[i] for r in body] for i, c in enumerate(cols)}
    data = {c: _sweep_column(c, v, path) for c, v in raw.items()}
    df = pd.DataFrame(data, columns=cols)
    units = _scene_units()
    df.attrs["units"] = {c: units.get(c) or OUTPUT_UNITS.get(_output_name(c)) for c in cols
                         if units.get(c) or OUTPUT_UNITS.get(_output_name(c))}
    meta = path.with_name("sweep.json")
    if meta.is_file():
        try:
            m = _read_json(meta)
            df.attrs["sweep"] = {k: v for k, v in m.items() if k != "wall_times"}
        except ValueError:
            pass
    return df


def _output_name(col):
    from .names import MODELS
    for m in sorted(MODELS, key=len, reverse=True):          # radial_consistent_... before radial_...
        if col.startswith(m + "_"):
            return col[len(m) + 1:]
    return None


def _sweep_column(col, cells, path):
    import numpy as np
    pd = pandas()
    out = _output_name(col)
    if col == "variant" or out == "dofs":
        if all(c != "" for c in cells):
            try:
                return np.array([int(c) for c in cells], dtype=np.int64)
            except ValueError:
                raise ValueError(f"{path}: column {col!r} holds a cell that is not an integer") from None
        return pd.array([None if c == "" else int(c) for c in cells], dtype="Int64")
    if out == "outcome":
        return _text(cells)
    try:
        return np.array([math.nan if c == "" else float(c) for c in cells], dtype=float)
    except ValueError:                      # a column this module does not know: kept as text
        return _text(cells)


def _text(cells):
    """A column of words: pandas' own string type (str in pandas 3, object before), empty cells
    missing."""
    pd = pandas()
    return pd.Series([None if c == "" else c for c in cells], dtype=None if any(c != "" for c in cells) else object)


# -- calibrations -----------------------------------------------------------------------------

def calibration_frame(where):
    """calibration.json of a calibration as a DataFrame, a row a fitted key (the index "key"):
    value (the fit), start, low and high (the bounds), log (log-scaled in the fit), unit,
    sigma_low and sigma_high (the one-sigma interval, cut at the bounds; NaN without a
    covariance), sd (the one-sigma error in the fitted coordinate, log10 for a log-scaled key),
    coordinate, at_bound. where: the output folder or its calibration.json. df.attrs: the fit's
    model, target, ok, converged, cost, chi2, dof, p_value, evaluation_count, wall_time,
    warnings, problems and "scenes" (each scene's observed and model value, error and band)."""
    import numpy as np
    pd = pandas()
    path = _file(where, "calibration.json", "compare calibrate")
    doc = _read_json(path)
    if not isinstance(doc, dict) or not isinstance(doc.get("best"), dict) or not isinstance(doc.get("fit"), dict):
        raise ValueError(f"{path}: not the calibration.json of compare calibrate (no 'best' and 'fit')")
    keys = list(doc["best"])
    sig = doc.get("one_sigma") or {}
    cov = (doc.get("covariance") or {}).get("matrix")
    coords = (doc.get("covariance") or {}).get("coordinates") or keys
    units = _scene_units()
    rows = []
    for i, k in enumerate(keys):
        b = doc["fit"].get(k, {})
        s = sig.get(k)
        rows.append({"key": k, "value": float(doc["best"][k]),
                     "start": float(doc.get("start", {}).get(k, math.nan)),
                     "low": float(b.get("low", math.nan)), "high": float(b.get("high", math.nan)),
                     "log": bool(b.get("log", False)), "unit": units.get(k, ""),
                     "sigma_low": float(s[0]) if s else math.nan, "sigma_high": float(s[1]) if s else math.nan,
                     "sd": math.sqrt(max(cov[i][i], 0.0)) if cov else math.nan,
                     "coordinate": coords[i] if i < len(coords) else k,
                     "at_bound": bool((doc.get("at_bound") or {}).get(k, False))})
    df = pd.DataFrame(rows, columns=["key", "value", "start", "low", "high", "log", "unit", "sigma_low",
                                     "sigma_high", "sd", "coordinate", "at_bound"]).set_index("key")
    df["log"] = df["log"].astype(bool)
    df["at_bound"] = df["at_bound"].astype(bool)
    for c in ("value", "start", "low", "high", "sigma_low", "sigma_high", "sd"):
        df[c] = df[c].astype(np.float64)
    df.attrs.update({k: doc.get(k) for k in ("model", "target", "sigma", "ok", "converged", "cost", "chi2", "dof",
                                             "p_value", "evaluation_count", "wall_time", "warnings", "problems",
                                             "spec")})
    df.attrs["scenes"] = doc.get("scenes", {})
    df.attrs["units"] = {k: units[k] for k in keys if k in units}
    return df


def evaluations_frame(where):
    """Every evaluation of a calibration as a DataFrame, a row an evaluated point and scene, in
    the order they were run: evaluation (its number), each fitted key's value, scene (the name;
    the scene's number when no calibration.json or spec says the names), value (the fitted
    quantity, 0 without a crater), outcome, wall [s], and crater_radius, crater_radius_final,
    cone_depth where the evaluation kept them (NaN otherwise). where: the output folder, its
    evaluations.json or its calibration.json (which holds the same evaluations)."""
    import numpy as np
    pd = pandas()
    p = Path(os.fspath(where))
    if p.is_dir():
        p = p / "evaluations.json" if (p / "evaluations.json").is_file() else p / "calibration.json"
    path = _file(p, "evaluations.json", "compare calibrate")
    doc = _read_json(path)
    evals = doc.get("evaluations") if isinstance(doc, dict) else None
    if not isinstance(evals, list):
        raise ValueError(f"{path}: not the evaluations of compare calibrate (no 'evaluations' list)")
    names = _scene_names(path, doc)
    keys = []
    for e in evals:
        for k in e.get("x", {}):
            if k not in keys:
                keys.append(k)
    rows = []
    extra_keys = ("crater_radius", "crater_radius_final", "cone_depth")
    for n, e in enumerate(evals):
        extras = e.get("extras") or [{}] * len(e.get("values", []))
        for j, v in enumerate(e.get("values", [])):
            row = {"evaluation": n, **{k: float(e["x"].get(k, math.nan)) for k in keys},
                   "scene": names[j] if names and j < len(names) else j, "value": float(v),
                   "outcome": e["outcomes"][j] if j < len(e.get("outcomes", [])) else None,
                   "wall": float(e["walls"][j]) if j < len(e.get("walls", [])) else math.nan}
            ex = extras[j] if j < len(extras) and isinstance(extras[j], dict) else {}
            for k in extra_keys:
                row[k] = float(ex[k]) if ex.get(k) is not None else math.nan
            rows.append(row)
    cols = ["evaluation", *keys, "scene", "value", "outcome", "wall", *extra_keys]
    df = pd.DataFrame(rows, columns=cols)
    df["evaluation"] = df["evaluation"].astype(np.int64)
    for c in [*keys, "value", "wall", *extra_keys]:
        df[c] = df[c].astype(np.float64)
    units = _scene_units()
    df.attrs["units"] = {**{k: units[k] for k in keys if k in units}, "wall": "s", "crater_radius": "m",
                         "crater_radius_final": "m", "cone_depth": "m"}
    return df


def _scene_names(path, doc):
    """The scene names of a calibration's evaluations, in the spec's order: calibration.json's
    "scenes" (beside evaluations.json, or the file itself), else the spec's (by its path in the
    file), else None."""
    if isinstance(doc.get("scenes"), dict):
        return list(doc["scenes"])
    cal = path.with_name("calibration.json")
    if cal.is_file():
        try:
            c = _read_json(cal)
            if isinstance(c.get("scenes"), dict) and c.get("fingerprint") == doc.get("fingerprint"):
                return list(c["scenes"])
        except ValueError:
            pass
    spec = doc.get("spec")
    if isinstance(spec, str) and Path(spec).is_file():
        try:
            from .calibrate import load_calibration_spec
            s = load_calibration_spec(spec)
            if s.fingerprint == doc.get("fingerprint"):
                return [sc.name for sc in s.scenes]
        except Exception:           # noqa: BLE001 - a spec changed or gone since: numbers then
            pass
    return None


# -- runs -------------------------------------------------------------------------------------

def metrics_frame(where):
    """metrics.json of `compare run` as a DataFrame, a row a model: run (the output folder's
    name), scene, model (radial, radial_consistent, fem2d), then every scalar of the models'
    blocks (outcome, crater_radius, crater_radius_final, breakdown_time, apex_velocity,
    crater_depth, crater_volume, lip_height, steps, wall_time, ... ; a number the block leaves
    out or gives as null is NaN), then complete. where: an output folder or its metrics.json,
    or a list of them (the rows of all, in their order)."""
    pd = pandas()
    from .names import MODELS
    items = [where] if isinstance(where, (str, os.PathLike)) else list(where)
    if not items:
        raise ValueError("metrics_frame: no metrics.json given")
    rows, cols = [], ["run", "scene", "model"]
    for w in items:
        path = _file(w, "metrics.json", "compare run")
        doc = _read_json(path)
        if not isinstance(doc, dict) or not any(isinstance(doc.get(m), dict) for m in MODELS):
            raise ValueError(f"{path}: not the metrics.json of compare run (no block of {', '.join(MODELS)})")
        for m in MODELS:
            block = doc.get(m)
            if not isinstance(block, dict):
                continue
            row = {"run": path.parent.name, "scene": doc.get("scene"), "model": m}
            for k, v in block.items():
                if v is None or isinstance(v, (bool, int, float, str)):
                    row[k] = v
                    if k not in cols:
                        cols.append(k)
            row["complete"] = doc.get("complete")
            rows.append(row)
    cols.append("complete")
    df = pd.DataFrame(rows, columns=cols)
    for c in cols[3:]:
        vals = [v for v in df[c] if v is not None and not (isinstance(v, float) and math.isnan(v))]
        if vals and len(vals) == len(df) and all(isinstance(v, bool) for v in vals):
            df[c] = df[c].astype(bool)
        elif (vals or c in OUTPUT_UNITS) and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                for v in vals):
            if all(isinstance(v, int) for v in vals) and len(vals) == len(df):
                df[c] = df[c].astype("int64")
            else:
                df[c] = pd.to_numeric(df[c], errors="coerce").astype("float64")
    df.attrs["units"] = {c: OUTPUT_UNITS[c] for c in cols if c in OUTPUT_UNITS}
    return df
