"""`compare sweep SPEC`: many variants of a scene, on a local process pool or a Dask cluster.

A sweep spec is a small TOML file (docs/studies.md has the format; the minimal one is the
contract's):

    base = "sand-404"              # a scene name or path (relative to the spec's folder)
    models = ["radial"]            # and/or "radial_consistent", "fem2d"
    cells = 200                    # radial resolution (both variants)
    resolution = "coarse"          # fem2d preset
    [vary]                         # dotted scene keys: [low, high] for a range, or a list
    "medium.friction" = [0.3, 0.9]
    "charge.depth" = {low = 0.05, high = 0.12, log = true}
    "model.theta_max_deg" = {values = [85.0, 89.5]}
    [design]
    kind = "lhs"                   # "lhs" (Latin hypercube) or "grid"
    samples = 2000                 # lhs: number of variants; grid: points per range
    seed = 1

Every variant is checked before anything runs (a bad key or an out-of-range value names the
spec file, the key and the value). Results go to `results.csv` in the output folder, one row a
variant (its number, every varied input, the outcome and the numbers of each model), sorted
by variant, rewritten atomically as chunks finish; a sweep run again on the same folder takes
the rows already there and computes only the rest (the spec must be the same: `sweep.json`
keeps its fingerprint). Wall times are kept in `sweep.json`, not in the table, so that the
table of a sweep is the same however and wherever it ran.
"""
from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import math
import os
import sys
import time as _time
import tomllib
from pathlib import Path

import numpy as np

import radial
from radial import _signals
from radial.problem import RADIAL_OUTCOMES
from radial.scene import SCHEMA, SceneError, load_scene

from .errors import EnvironmentFailure
from .names import MODELS, RADIAL_VARIANTS, RESOLUTIONS, radial_scene


__all__ = ["SweepSpec", "load_spec", "run_sweep", "OUTPUTS", "SpecError"]

# the columns of each model in results.csv (prefixed by the model's name)
OUTPUTS = ("outcome", "crater_radius", "crater_radius_final", "breakdown_time", "apex_velocity", "apex_rise",
           "theta_plus_deg")
FEM_OUTPUTS = OUTPUTS + ("volume_drift", "dofs")
_KEYS = {k.dotted: k for k in SCHEMA if k.kind == "float"}


class SpecError(SceneError):
    """A sweep spec that cannot be used; the message names the file, the key and what is allowed."""


class SweepSpec:
    """A parsed, checked sweep spec: the base scene, the models, and the variants (a list of
    {dotted key: value}, numbered from 0)."""

    def __init__(self, path, base, models, cells, resolution, vary, design, raw):
        self.path, self.base, self.models, self.cells, self.resolution = path, base, models, cells, resolution
        self.vary, self.design, self.raw = vary, design, raw
        self.keys = list(vary)
        n = _count(vary, design)
        if n > MAX_VARIANTS:
            raise SpecError(f"{path}: the design has {n} variants; at most {MAX_VARIANTS} are allowed in one sweep "
                            "(check design.samples: for a grid it is the points per range)")
        self.variants = _design(vary, design)
        self.fingerprint = hashlib.sha256(json.dumps(
            {"base": base.to_dict(), "models": models, "cells": cells, "resolution": resolution,
             "variants": self.variants}, sort_keys=True).encode()).hexdigest()[:16]
        for i, var in enumerate(self.variants):        # every variant is a valid scene, or say which is not
            try:
                base.replace(**var)
            except SceneError as e:
                raise SpecError(f"{path}: variant {i} ({_fmt(var)}) is not a valid scene: "
                                f"{str(e).split(': ', 1)[-1]}") from None

    @property
    def name(self):
        return Path(self.path).stem

    def columns(self):
        cols = ["variant"] + self.keys
        for m in self.models:
            cols += [f"{m}_{o}" for o in (FEM_OUTPUTS if m == "fem2d" else OUTPUTS)]
        return cols


def _fmt(var):
    return ", ".join(f"{k} = {v:g}" for k, v in var.items())


def study_names():
    """The sweep specs shipped with the project (compare/studies/*.toml but the calibration
    specs, calibrate-*.toml)."""
    from importlib import resources
    return sorted(p.name[:-5] for p in resources.files("compare").joinpath("studies").iterdir()
                  if p.name.endswith(".toml") and not p.name.startswith("calibrate-"))


def spec_path(name_or_path, what="sweep spec", names=None) -> Path:
    """A spec by path, or a shipped one (compare/studies/<name>.toml) by name; names: the
    shipped names of this kind, for the message (default: the sweep studies)."""
    p = Path(name_or_path)
    if p.is_file() or p.suffix == ".toml":        # a folder of that name (an output folder) is not a spec
        return p
    from importlib import resources
    q = resources.files("compare").joinpath("studies", f"{name_or_path}.toml")
    if q.is_file():
        return Path(str(q))
    import difflib
    names = study_names() if names is None else names
    close = difflib.get_close_matches(str(name_or_path), names, n=2)
    raise SpecError(f"{name_or_path}: no such {what} and no shipped one of that name"
                    + (f". Did you mean {', '.join(repr(c) for c in close)}?" if close else "")
                    + f" Shipped: {', '.join(names)}.")


def read_spec(path, what="sweep spec") -> dict:
    """The TOML table of a spec file, or a SpecError naming the file (sweeps and calibrations)."""
    where = str(path)
    try:
        return tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SpecError(f"{where}: no such {what}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise SpecError(f"{where}: cannot read the {what} ({e})") from None
    except tomllib.TOMLDecodeError as e:
        raise SpecError(f"{where}: not valid TOML ({e})") from None


def load_spec(path) -> SweepSpec:
    path = Path(path)
    where = str(path)
    raw = read_spec(path)
    allowed = {"base", "models", "cells", "resolution", "vary", "design", "title", "variants"}
    for k in raw:
        if k not in allowed:
            import difflib
            close = difflib.get_close_matches(k, sorted(allowed), n=1)
            raise SpecError(f"{where}: unknown key {k!r}" + (f" (did you mean {close[0]!r}?)" if close else "")
                            + f"; the keys are {', '.join(sorted(allowed))}")
    if "base" not in raw or not isinstance(raw["base"], str):
        raise SpecError(f"{where}: key 'base' must name a scene (a shipped name or a path)")
    b = raw["base"]
    cand = (path.parent / b) if not Path(b).is_absolute() else Path(b)
    try:
        base = load_scene(str(cand) if cand.suffix == ".toml" and cand.exists() else b)
    except SceneError as e:
        raise SpecError(f"{where}: key 'base' = {b!r}: {e}") from None
    models = raw.get("models", ["radial"])
    if not isinstance(models, list) or not models or any(m not in MODELS for m in models) or len(set(models)) < len(models):
        raise SpecError(f"{where}: key 'models' = {models!r}: it must be a list of distinct names from "
                        f"{', '.join(MODELS)}")
    cells = raw.get("cells", 200)
    lo, hi = radial.VERIFIED_CELLS
    if isinstance(cells, bool) or not isinstance(cells, int) or not lo <= cells <= hi:
        raise SpecError(f"{where}: key 'cells' = {cells!r}: it must be an integer from {lo} to {hi} (the range whose "
                        "answers are verified: docs/limits.md, 'Resolution')")
    resolution = raw.get("resolution", "coarse")
    if resolution not in RESOLUTIONS:
        raise SpecError(f"{where}: key 'resolution' = {resolution!r}: it must be one of {', '.join(RESOLUTIONS)}")
    vary = {}
    for key, val in (raw.get("vary") or {}).items():
        vary[key] = _range(where, key, val)
    if "variants" in raw:                           # an explicit list: [[variants]] tables of dotted keys
        lst = raw["variants"]
        if vary or not isinstance(lst, list) or not lst or not all(isinstance(v, dict) for v in lst):
            raise SpecError(f"{where}: key 'variants' must be a list of [[variants]] tables of dotted scene keys "
                            "(and then no [vary] table)")
        keys = []
        for n, var in enumerate(lst):
            for key, val in var.items():
                if key == "label":
                    continue
                _range(where, key, {"values": [val]})
                if key not in keys:
                    keys.append(key)
        vary = {k: {"kind": "list"} for k in keys}
        listed = [{k: float(v) for k, v in var.items() if k != "label"} for var in lst]
        return SweepSpec(where, base, models, cells, resolution, vary, {"kind": "list", "variants": listed}, raw)
    if not vary:
        raise SpecError(f"{where}: table [vary] is empty: give at least one dotted scene key")
    design = dict(kind="grid" if all(v["kind"] == "values" for v in vary.values()) else "lhs", samples=None, seed=1)
    d = raw.get("design") or {}
    for k in d:
        if k not in design:
            raise SpecError(f"{where}: unknown key 'design.{k}'; the keys are design.kind, design.samples, design.seed")
    design.update(d)
    if design["kind"] not in ("lhs", "grid", "oat"):
        raise SpecError(f"{where}: key 'design.kind' = {design['kind']!r}: it must be 'lhs' (Latin hypercube), "
                        "'grid' (every combination) or 'oat' (one key at a time about the base)")
    s = design["samples"]
    if design["kind"] == "lhs" and s is None:
        raise SpecError(f"{where}: key 'design.samples' is missing: a Latin hypercube needs the number of variants")
    if s is not None and (isinstance(s, bool) or not isinstance(s, int) or not 1 <= s <= 10**7):
        raise SpecError(f"{where}: key 'design.samples' = {s!r}: it must be an integer from 1 to 10000000")
    if design["kind"] == "grid" and any(v["kind"] == "range" for v in vary.values()) and s is None:
        raise SpecError(f"{where}: key 'design.samples' is missing: a grid over ranges needs the points per range")
    if isinstance(design["seed"], bool) or not isinstance(design["seed"], int):
        raise SpecError(f"{where}: key 'design.seed' = {design['seed']!r}: it must be an integer")
    return SweepSpec(where, base, models, cells, resolution, vary, design, raw)


def _range(where, key, val):
    if key not in _KEYS:
        import difflib
        close = difflib.get_close_matches(key, sorted(_KEYS), n=1)
        raise SpecError(f"{where}: key 'vary.\"{key}\"': {key!r} is not a numeric scene key"
                        + (f" (did you mean {close[0]!r}?)" if close else "") + "; docs/scene-format.md lists them")

    def num(x):
        return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
    bad = (f"{where}: key 'vary.\"{key}\"' = {val!r}: it must be [low, high] (a range), "
           "{low = .., high = .., log = true|false}, or {values = [..]} (a list)")
    if isinstance(val, list):
        if len(val) == 2 and all(num(x) for x in val) and val[0] < val[1]:
            return dict(kind="range", low=float(val[0]), high=float(val[1]), log=False)
        raise SpecError(bad)
    if isinstance(val, dict):
        if set(val) == {"values"} and isinstance(val["values"], list) and val["values"] and all(num(x) for x in val["values"]):
            return dict(kind="values", values=[float(x) for x in val["values"]])
        if {"low", "high"} <= set(val) <= {"low", "high", "log"} and num(val["low"]) and num(val["high"]) \
                and val["low"] < val["high"] and isinstance(val.get("log", False), bool):
            lg = val.get("log", False)
            if lg and val["low"] <= 0:
                raise SpecError(f"{where}: key 'vary.\"{key}\"': a log range needs low > 0 (it is {val['low']!r})")
            return dict(kind="range", low=float(val["low"]), high=float(val["high"]), log=lg)
    raise SpecError(bad)


def _axis(r, u):
    """Map u in [0, 1] onto a range."""
    if r["log"]:
        return float(math.exp(math.log(r["low"]) + u * (math.log(r["high"]) - math.log(r["low"]))))
    return float(r["low"] + u * (r["high"] - r["low"]))


MAX_VARIANTS = 10**6


def _count(vary, design):
    kind = design["kind"]
    if kind == "list":
        return len(design["variants"])
    if kind == "lhs":
        return design["samples"]
    if kind == "oat":
        return 1 + sum(len(r["values"]) if r["kind"] == "values" else 2 for r in vary.values())
    n = 1
    for r in vary.values():
        n *= len(r["values"]) if r["kind"] == "values" else design["samples"]
    return n


def _design(vary, design):
    keys = list(vary)
    if design["kind"] == "list":
        return [dict(v) for v in design["variants"]]
    if design["kind"] == "oat":                        # one at a time: the base, then each value of each key
        out = [{}]
        for k in keys:
            r = vary[k]
            vals = r["values"] if r["kind"] == "values" else [r["low"], r["high"]]
            out += [{k: float(x)} for x in vals]
        return out
    if design["kind"] == "grid":
        axes = []
        for k in keys:
            r = vary[k]
            if r["kind"] == "values":
                axes.append(r["values"])
            else:
                n = design["samples"]
                axes.append([_axis(r, i / (n - 1)) if n > 1 else _axis(r, 0.5) for i in range(n)])
        return [dict(zip(keys, combo)) for combo in itertools.product(*axes)]
    n = design["samples"]
    rng = np.random.default_rng(design["seed"])
    out = [dict() for _ in range(n)]
    for k in keys:
        r = vary[k]
        strata = (rng.permutation(n) + rng.random(n)) / n          # one point in each of n strata
        for i in range(n):
            if r["kind"] == "values":
                out[i][k] = r["values"][min(int(strata[i] * len(r["values"])), len(r["values"]) - 1)]
            else:
                out[i][k] = _axis(r, float(strata[i]))
    return out


# -- running -----------------------------------------------------------------------------------

def run_chunk(base_dict, path, models, cells, resolution, keys, items):
    """Run variants [(number, {key: value})] of a base scene; returns rows (dicts) and the wall
    time of each. A module-level function so that process pools and Dask can ship it."""
    from radial.scene import scene_from_dict
    base = scene_from_dict(base_dict, path)
    rows = []
    for i, var in items:
        s = base.replace(**var)
        row = {"variant": i, **{k: base[k] for k in keys}, **var}
        t0 = _time.perf_counter()
        for m in RADIAL_VARIANTS:                 # radial: the paper variant; radial_consistent
            if m in models:
                row.update(_outputs(m, radial.solve(radial_scene(s, m), cells), OUTPUTS))
        if "fem2d" in models:
            import fem2d
            try:
                f = fem2d.solve(s, resolution=resolution, progress=_in_main_process())
            except fem2d.Interrupted:
                raise KeyboardInterrupt from None
            row.update(_outputs("fem2d", f, FEM_OUTPUTS))
        row["_wall"] = _time.perf_counter() - t0
        rows.append(row)
    return rows


def _outputs(model, r, names):
    out = {}
    for n in names:
        if n == "theta_plus_deg":
            v = math.degrees(r.theta_plus)
        else:
            v = getattr(r, n)
        out[f"{model}_{n}"] = v
    return out


def _cell(v):
    if v is None:                       # an optional scene key the base leaves unset
        return ""
    if isinstance(v, str):
        return v
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return str(int(v))
    v = float(v)
    # 12 significant digits: far beyond the models' accuracy, and the same in every process
    # (a run in a fresh clone once gave a breakdown time differing in the 16th digit between
    # the pytest process and a Dask worker; the full repr would make the tables differ)
    return f"{v:.12g}" if math.isfinite(v) else ""


def table_text(columns, rows) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in sorted(rows, key=lambda r: r["variant"]):
        w.writerow([_cell(r[c]) for c in columns])
    return buf.getvalue()


def read_table(path):
    """Rows of a results.csv as dicts of strings (variant as int)."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["variant"] = int(r["variant"])
    return rows


def read_kept_rows(path, spec):
    """The rows of a results.csv that can be taken up for spec: {variant: row}, and the line
    numbers of the rows that cannot (truncated, unreadable, duplicated, or not this spec's
    variant); those are run again. A table with other columns is refused (SpecError)."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            lines = list(csv.reader(f))
    except (UnicodeDecodeError, csv.Error) as e:
        raise SpecError(f"{path}: not a results table of compare sweep ({e}); give another --out, or --force "
                        "to start afresh") from None
    cols = spec.columns()
    if not lines or lines[0] != cols:
        raise SpecError(f"{path}: its columns are not those of this sweep ({spec.path}); give another --out, or "
                        "--force to start afresh")
    kept, bad = {}, []
    for lineno, fields in enumerate(lines[1:], start=2):
        row = _parse_row(fields, cols, spec)
        if row is None or row["variant"] in kept:
            bad.append(lineno)
            continue
        kept[row["variant"]] = row
    return kept, bad


def _parse_row(fields, cols, spec):
    if len(fields) != len(cols):
        return None
    row = dict(zip(cols, fields))
    try:
        i = int(row["variant"])
    except ValueError:
        return None
    if not 0 <= i < len(spec.variants):
        return None
    row["variant"] = i
    var = spec.variants[i]
    for k in spec.keys:                        # the inputs must be this variant's, as the table writes them
        want = var[k] if k in var else spec.base[k]
        if row[k] != _cell(want):
            return None
    for m in spec.models:                      # every output a number (or empty) and the outcome a word
        for o in (FEM_OUTPUTS if m == "fem2d" else OUTPUTS):
            v = row[f"{m}_{o}"]
            if o == "outcome":
                if v not in _WORDS:
                    return None
            elif v != "":
                try:
                    if not math.isfinite(float(v)):
                        return None
                except ValueError:
                    return None
    return row


_WORDS = set(RADIAL_OUTCOMES)           # a kept row's outcome: fem2d rows are never 'interrupted'


def run_sweep(spec, out, *, workers=None, scheduler=None, chunk=None, echo=print, progress=None,
              max_variants=None, force=False) -> dict:
    """Run a sweep (a SweepSpec or a spec path) into the folder out; returns its summary.

    workers: processes of the local pool (default: the machine's cores; 1 runs in this
    process); scheduler: the address of a Dask distributed scheduler instead of the pool.
    A results.csv already in `out` from the same spec is taken up and only the missing
    variants are run (rows that are truncated or unreadable are run again, and said). The
    folder follows the policy of compare.outputs; force: start afresh where it holds another
    sweep's results or another command's outputs. max_variants: stop after this many new
    variants (for tests)."""
    from .outputs import InPlace, check_out_path, claim
    if not isinstance(spec, SweepSpec):
        spec = load_spec(spec)
    res = check_out_path(out)
    claim(res, "sweep", Path(out), force)               # refuses a folder that is not ours, before any work
    cols = spec.columns()
    rows = {}
    table_path = Path(out) / "results.csv"
    walls = {}
    fresh = False
    if (res / "results.csv").exists():
        try:
            meta = json.loads((res / "sweep.json").read_text())
        except (OSError, ValueError):
            meta = {}
        if meta.get("fingerprint") != spec.fingerprint:
            if not force:
                raise SpecError(f"{table_path}: it holds the results of another sweep (spec {meta.get('spec', '?')}); "
                                "give another --out, or --force to start afresh there")
            fresh = True
        else:
            try:
                rows, bad = read_kept_rows(res / "results.csv", spec)
            except SpecError:
                if not force:
                    raise
                rows, bad, fresh = {}, [], True
            if bad:
                echo(f"note: {table_path}: {len(bad)} row(s) could not be taken up (truncated, unreadable or not this "
                     f"sweep's variants; lines {', '.join(map(str, bad[:8]))}{' ...' if len(bad) > 8 else ''}): "
                     "they are run again")
            walls = {int(k): v for k, v in meta.get("wall_times", {}).items() if int(k) in rows}
    client = _dask_client(scheduler) if scheduler else None   # before anything is written
    folder = InPlace(out, "sweep", force=force)
    if fresh:
        for name in ("results.csv", "sweep.json"):
            folder.remove(name)
    todo = [(i, v) for i, v in enumerate(spec.variants) if i not in rows]
    if max_variants is not None:
        todo = todo[:max_variants]
    n_total = len(spec.variants)
    out = folder.shown
    echo(f"sweep {spec.name}: {n_total} variants of {spec.base.name} ({', '.join(spec.models)}), "
         f"{len(rows)} already in {table_path}, {len(todo)} to run")
    t0 = _time.perf_counter()
    base_dict = spec.base.to_dict()
    if chunk is None:
        per = 1 if "fem2d" in spec.models else 64
        chunk = max(1, min(per, math.ceil(len(todo) / (4 * (workers or _cpus()))) or 1))
    chunks = [todo[k:k + chunk] for k in range(0, len(todo), chunk)]
    from radial._progress import Progress
    prog = Progress(f"sweep {spec.name}", total=n_total, unit="variants", initial=len(rows), enabled=progress)
    last_write = [_time.perf_counter()]

    def save(force=False):
        if not force and _time.perf_counter() - last_write[0] < 2.0:
            return
        _write(spec, folder, cols, rows, walls)
        last_write[0] = _time.perf_counter()

    def take(result):
        for r in result:
            walls[r["variant"]] = r.pop("_wall")
            rows[r["variant"]] = r
        prog.update(len(rows))
        save()

    args = (base_dict, spec.path, spec.models, spec.cells, spec.resolution, spec.keys)
    try:
        if scheduler:
            _run_dask(client, args, chunks, take)
        elif (workers or _cpus()) == 1 or len(chunks) <= 1:
            for c in chunks:
                _signals.check()        # a Ctrl-C that compiled code swallowed (radial._signals)
                take(run_chunk(*args, c))
        else:
            warm_kernels(spec.models, spec.base)
            _signals.check()            # ... in the compile, say: no workers are started
            _run_pool(workers or _cpus(), args, chunks, take)
    except BaseException as e:          # keep every finished row, whatever stopped the sweep
        from .outputs import signals_held
        with signals_held():            # a second Ctrl-C does not cut the last save short
            _keep_rows(e, prog, save, folder, out, rows, n_total)
        raise
    prog.close()
    save(force=True)
    return _summary(spec, todo, rows, n_total, t0, echo, table_path)


def _keep_rows(e, prog, save, folder, out, rows, n_total):
    """The last save of an interrupted or failed sweep, and the line that says what was kept."""
    prog.close(f"stopped at {len(rows)} of {n_total} variants")
    try:
        save(force=True)
        kept = f"{len(rows)} of {n_total} variants kept in results.csv (run the same command again to go on)"
    except OSError as w:            # the disk is full or gone: say so, the last good table stays
        kept = (f"the last table could not be written ({w}); "
                + ("results.csv holds the rows written before" if (folder / "results.csv").exists()
                   else "no rows were kept"))
    why = "interrupted" if _signals.is_interrupt(e) else f"stopped by an error ({type(e).__name__})"
    print(f"{out}: {why}; {kept}", file=sys.stderr)


def _summary(spec, todo, rows, n_total, t0, echo, table_path):
    wall = _time.perf_counter() - t0
    ran = len(todo)
    summary = {"variants": n_total, "ran": ran, "wall_time": wall,
               "rate": ran / wall if wall > 0 else None, "complete": len(rows) == n_total,
               "table": str(table_path)}                # results.csv (compare.tables.sweep_frame takes the summary)
    echo(f"wrote {table_path}: {len(rows)} of {n_total} variants; {ran} run in {wall:.1f} s"
         + ((f" ({ran / wall:.0f} variants/s)" if ran / wall >= 1 else f" ({wall / ran:.0f} s a variant)")
            if wall > 0 and ran else ""))
    return summary


def _write(spec, folder, cols, rows, walls):
    folder.write_text("results.csv", table_text(cols, rows.values()))
    folder.write_json("sweep.json", {"spec": spec.path, "fingerprint": spec.fingerprint, "base": spec.base.name,
                                    "models": spec.models, "cells": spec.cells, "resolution": spec.resolution,
                                    "variants": len(spec.variants), "done": len(rows),
                                    "complete": len(rows) == len(spec.variants), "design": spec.design,
                                    "vary": spec.vary, "code_version": _version(), "provenance": _provenance(),
                                    "options": _options(spec),
                                    "wall_times": {str(k): v for k, v in sorted(walls.items())}})


def _in_main_process():
    """fem2d's progress for a variant run in this process (workers = 1: the automatic display),
    none in a pool's or a cluster's worker (many at once, and their stderr is not the user's)."""
    import multiprocessing
    return None if multiprocessing.current_process().name == "MainProcess" else False


def warm_kernels(models, scene):
    """Load (or compile) the radial model's kernels in this process before the workers fork,
    so that they inherit them instead of each loading or compiling its own (issue 18)."""
    for m in RADIAL_VARIANTS:
        if m in models:
            radial.solve(radial_scene(scene, m), 10)


_PROVENANCE = []


def _provenance():
    """compare.run.provenance(), taken once per process (a sweep rewrites sweep.json often)."""
    if not _PROVENANCE:
        from .run import provenance
        _PROVENANCE.append(provenance())
    return _PROVENANCE[0]


def _options(spec):
    from .run import numerical_options
    o = numerical_options(spec.cells, spec.resolution)
    return {m: o["fem2d" if m == "fem2d" else "radial"] for m in spec.models}


def _version():
    from .run import code_version
    return code_version()


def _cpus():
    """The CPUs this process may run on (a batch job's share, not the machine's)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _worker(conn, parent):
    """A pool worker: chunks in through conn, rows (or the error) out. Ctrl-C is the parent's
    to handle (a terminal sends it to the whole group); SIGTERM ends the worker at once, and so
    does the parent's death (Linux). It starts with both signals blocked (the parent holds them
    while it forks), sets its own handlers, then takes them."""
    import pickle
    import signal
    import traceback
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _signals.clear()                    # the parent's recorded stop and held clean-up are not this process's
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    _die_with_parent(parent)
    while True:
        try:
            task = conn.recv()
        except EOFError:
            return
        if task is None:
            return
        try:
            fn, a = task
            conn.send(("ok", fn(*a)))
        except BaseException as e:      # noqa: BLE001 - the parent raises it
            err = e if isinstance(e, Exception) else RuntimeError(f"{type(e).__name__} in a sweep worker")
            try:
                pickle.loads(pickle.dumps(err))           # can the parent rebuild it?
            except Exception:
                err = RuntimeError(f"{type(e).__name__}: {e}")
            conn.send(("error", err, traceback.format_exc()))


def _die_with_parent(parent):
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes
        import signal
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM))            # PR_SET_PDEATHSIG
        if os.getppid() != parent:                    # the parent died before the call
            os._exit(1)
    except (OSError, AttributeError):
        pass


def _run_pool(workers, args, chunks, take, fn=None):
    """Run fn(*args, chunk) (default: run_chunk) for the chunks on `workers` forked processes, each fed one chunk at a time through a
    pipe. No threads and no queues: on Ctrl-C, SIGTERM or an error the workers are ended at
    once (SIGTERM, then SIGKILL after 1 s) and joined, so nothing is left running and
    nothing waits at exit."""
    import multiprocessing as mp
    from multiprocessing.connection import wait
    ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
    procs, conns, busy = [], [], {}
    pending = list(reversed(chunks))
    from .outputs import signals_held
    fn = run_chunk if fn is None else fn
    died = EnvironmentFailure("a sweep worker process died (killed, or out of memory); the finished rows are kept")
    try:
        with signals_held():            # Ctrl-C waits until every worker is forked and has its handlers
            for _ in range(min(workers, len(chunks))):
                a, b = ctx.Pipe()
                p = ctx.Process(target=_worker, args=(b, os.getpid()), daemon=True)
                p.start()
                b.close()
                procs.append(p)
                conns.append(a)
        for c in conns:
            if pending:
                _send(c, (fn, (*args, pending.pop())), died)
                busy[c] = True
        while busy:
            for c in wait(list(busy)):
                try:
                    msg = c.recv()
                except (EOFError, OSError):
                    raise died from None
                except Exception as e:              # a result that cannot be unpickled
                    raise EnvironmentFailure(f"a sweep worker's answer could not be read ({e})") from None
                if msg[0] == "error":
                    if os.environ.get("COMPARE_DEBUG"):
                        sys.stderr.write(f"in the sweep worker:\n{msg[2]}")
                    raise msg[1]
                take(msg[1])
                _signals.check()                    # a Ctrl-C that compiled code swallowed
                if pending:
                    _send(c, (fn, (*args, pending.pop())), died)
                else:
                    del busy[c]
                    _send(c, None, died)
    finally:
        with signals_held():            # a second Ctrl-C must not leave workers running
            _stop(procs)
            for c in conns:
                c.close()


def _send(conn, obj, died):
    try:
        conn.send(obj)
    except OSError:                     # the worker is gone (BrokenPipe, ConnectionReset)
        raise died from None


def _stop(procs):
    """End and join the worker processes, whatever they are doing."""
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(1.0)
        if p.is_alive():
            p.kill()
            p.join(1.0)


def _dask_client(address):
    """A client of the Dask scheduler at address, or a SpecError saying why not."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise SpecError("compare sweep --scheduler: dask.distributed is not installed "
                        "(pip install '.[dask]')") from None
    try:
        return Client(address, timeout="10s")
    except Exception as e:              # unreachable, refused, a malformed address
        raise SpecError(f"compare sweep --scheduler {address}: cannot reach the Dask scheduler ({e})") from None


def _run_dask(client, args, chunks, take, fn=None, close=True):
    from dask.distributed import as_completed
    fn = run_chunk if fn is None else fn
    futs = []
    try:
        futs = [client.submit(fn, *args, c, pure=False) for c in chunks]
        for f in as_completed(futs):
            take(f.result())
    finally:
        try:                            # the cluster is the user's: stop our work on it, quickly
            client.cancel(futs, force=True)
        except Exception:               # noqa: BLE001 - the scheduler may be gone already
            pass
        if close:
            client.close(timeout=2)
