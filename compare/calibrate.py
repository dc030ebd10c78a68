"""`compare calibrate SPEC`: fit scene keys of one model to the observed craters of several
scenes by bounded least squares, and say how well the fit pins them.

A calibration spec (docs/calibration.md, "compare calibrate", has the format):

    models = ["radial"]                 # one model: radial (the variant the scene says, a [set]
                                        # key), radial_consistent, or fem2d
    cells = 200                         # radial resolution
    resolution = "coarse"               # fem2d preset
    scenes = ["sand-404", "sand-230"]   # each with observed.crater_radius (or an [observed] entry)
    target = "crater_radius"            # the model's quantity fitted to the observed radius
    sigma = 0.05                        # optional: the observations' relative one-sigma error
    [set]                               # fixed overrides for every scene (optional)
    "model.variant" = "paper"
    [fit]                               # the keys to fit, with bounds
    "medium.shear_modulus" = {low = 1e4, high = 1e7, log = true}
    "model.theta_max_deg" = [80.0, 89.9]
    [observed]                          # optional: observed radii [m] that replace the scenes'
    "sand-404" = 0.15054

The residual of scene i is r_i = (v_i / o_i - 1) / sigma (sigma = 1 when not given): the
relative misfit of the model's value v_i to the observation o_i. The fit runs in the unit
box of the bounds (log-scaled keys in log10), from the box's middle, with
scipy.optimize.least_squares (trust-region reflective); the Jacobian is a forward difference
in that box, its points evaluated together (on the process pool or Dask as a sweep's are).

Covariance (docs/calibration.md, "The one-sigma bands"): in the fitted coordinates q (log10 x
for a log-scaled key, x otherwise) C = s^2 (J^T J)^-1, J = dr/dq at the optimum, with
s^2 = 1 when sigma is given and SSR / (m - n) when it is not and there are more scenes than
keys (none otherwise). The band of scene i's value is v_i +- sqrt(g C g^T), g = dv_i/dq.

Every evaluation is kept in evaluations.json as it finishes: the same command on the same
folder takes them up and runs only what is missing (the optimiser is deterministic, so it
retraces its path through the kept answers)."""
from __future__ import annotations

import hashlib
import json
import math
import sys
import time as _time
from pathlib import Path

import numpy as np

import radial
from radial import _signals
from radial.scene import SceneError, load_scene

from .names import MODELS, RESOLUTIONS
from .sweep import (_KEYS, SpecError, _cpus, _dask_client, _in_main_process, _run_dask, _run_pool, read_spec,
                    spec_path, warm_kernels)

__all__ = ["CalibrationSpec", "load_calibration_spec", "run_calibration", "least_squares_fit", "FitResult",
           "TARGETS", "calibration_names", "calibration_spec_path"]

TARGETS = ("crater_radius", "crater_radius_final")
SPEC_KEYS = ("title", "models", "cells", "resolution", "scenes", "target", "sigma", "set", "fit", "observed",
             "observed_source", "profile_points", "max_evaluations", "step", "xtol", "scan")
# keys fem2d does not use: fitting them would fit nothing
FEM2D_UNUSED = ("model.theta_max_deg", "model.variant")
# the difference step in the unit box: the radial model's R+ carries a discretisation noise of
# about 1e-4 (relative) from one value of a key to the next (sand-404, 200 cells: steps of
# 0.01 deg in theta0 change R+ by 0.3e-4 to 1.4e-4 H), so a step of 1e-3 gave Jacobians of
# noise and stalled the fit; 0.02 of the bounds' span changes R+ by about 100 x the noise
STEP = 0.02
# outcomes that are answers: a crater, or none (radius 0); any other outcome (timeout, failed,
# step_limit) is a failure of the run, never taken for "no crater" at the optimum and never
# kept for a later run to take up
ANSWERS = ("ejection", "camouflet", "fallback")


class CalibrationSpec:
    """A parsed, checked calibration spec."""

    def __init__(self, path, model, cells, resolution, scenes, target, sigma, fixed, fit, observed,
                 observed_source, profile_points, max_evaluations, step=STEP, xtol=1e-10, scan=0):
        self.path, self.model, self.cells, self.resolution = path, model, cells, resolution
        self.scenes, self.target, self.sigma, self.fixed, self.fit = scenes, target, sigma, fixed, fit
        self.observed, self.observed_source = observed, observed_source
        self.profile_points, self.max_evaluations, self.step, self.xtol = profile_points, max_evaluations, step, xtol
        self.scan = scan
        self.keys = list(fit)
        self.fingerprint = hashlib.sha256(json.dumps(
            {"scenes": [s.to_dict() for s in scenes], "model": model, "cells": cells, "resolution": resolution,
             "target": target, "sigma": sigma, "fit": fit, "observed": observed, "step": step, "scan": scan}, sort_keys=True).encode()).hexdigest()[:16]

    @property
    def name(self):
        return Path(self.path).stem

    def coordinates(self):
        return [f"log10 {k}" if self.fit[k]["log"] else k for k in self.keys]

    def to_q(self, k, x):
        return math.log10(x) if self.fit[k]["log"] else x

    def from_u(self, u):
        """The scene values of a point of the unit box."""
        out = {}
        for k, ui in zip(self.keys, u):
            r = self.fit[k]
            if r["log"]:
                out[k] = float(10 ** (math.log10(r["low"]) + float(ui) * (math.log10(r["high"]) - math.log10(r["low"]))))
            else:
                out[k] = float(r["low"] + float(ui) * (r["high"] - r["low"]))
        return out

    def q_span(self):
        """d q / d u for each key."""
        return np.array([(math.log10(self.fit[k]["high"]) - math.log10(self.fit[k]["low"])) if self.fit[k]["log"]
                         else self.fit[k]["high"] - self.fit[k]["low"] for k in self.keys])


def model_code() -> str:
    """A hash of the models' source (radial/*.py, fem2d/*.py): kept evaluations made by other
    code are not taken up."""
    import fem2d
    h = hashlib.sha256()
    for pkg in (radial, fem2d):
        for f in sorted(Path(pkg.__file__).parent.glob("*.py")):
            h.update(f.name.encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def calibration_names():
    """The calibration specs shipped with the project (compare/studies/calibrate-*.toml)."""
    from importlib import resources
    return sorted(p.name[:-5] for p in resources.files("compare").joinpath("studies").iterdir()
                  if p.name.startswith("calibrate-") and p.name.endswith(".toml"))


def calibration_spec_path(name_or_path) -> Path:
    """A calibration spec by path, or a shipped one by name (compare.sweep.spec_path)."""
    return spec_path(name_or_path, "calibration spec", calibration_names())


def _num(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def load_calibration_spec(path) -> CalibrationSpec:
    """Read and check a calibration spec; a SpecError names the file, the key and what is allowed."""
    path = Path(path)
    where = str(path)
    raw = read_spec(path, "calibration spec")
    if not isinstance(raw, dict):
        raise SpecError(f"{where}: a calibration spec must be a TOML table")
    for k in raw:
        if k not in SPEC_KEYS:
            import difflib
            close = difflib.get_close_matches(k, SPEC_KEYS, n=1)
            raise SpecError(f"{where}: unknown key {k!r}" + (f" (did you mean {close[0]!r}?)" if close else "")
                            + f"; the keys are {', '.join(SPEC_KEYS)}")
    if not isinstance(raw.get("title", ""), str):
        raise SpecError(f"{where}: key 'title' must be a string")
    models = raw.get("models", ["radial"])
    if not isinstance(models, list) or not models or any(m not in MODELS for m in models):
        raise SpecError(f"{where}: key 'models' = {models!r}: it must be a list of one name from {', '.join(MODELS)}")
    if len(models) != 1:
        raise SpecError(f"{where}: key 'models' = {models!r}: a calibration fits one model; give one name "
                        f"(one of {', '.join(MODELS)}) and calibrate the others with specs of their own")
    model = models[0]
    cells = raw.get("cells", 200)
    lo, hi = radial.VERIFIED_CELLS
    if isinstance(cells, bool) or not isinstance(cells, int) or not lo <= cells <= hi:
        raise SpecError(f"{where}: key 'cells' = {cells!r}: it must be an integer from {lo} to {hi}")
    resolution = raw.get("resolution", "coarse")
    if resolution not in RESOLUTIONS:
        raise SpecError(f"{where}: key 'resolution' = {resolution!r}: it must be one of {', '.join(RESOLUTIONS)}")
    target = raw.get("target", "crater_radius_final")
    if target not in TARGETS:
        raise SpecError(f"{where}: key 'target' = {target!r}: it must be one of {', '.join(TARGETS)}")
    sigma = raw.get("sigma")
    if sigma is not None and not (_num(sigma) and 1e-6 <= sigma < 1):
        raise SpecError(f"{where}: key 'sigma' = {sigma!r}: it must be a number from 1e-6 to below 1, the "
                        "observations' relative one-sigma error")
    pp = raw.get("profile_points", 9)
    if isinstance(pp, bool) or not isinstance(pp, int) or not (pp == 0 or 3 <= pp <= 41):
        raise SpecError(f"{where}: key 'profile_points' = {pp!r}: it must be 0 (no profile of the objective) "
                        "or an integer from 3 to 41")
    step = raw.get("step", STEP)
    if not (_num(step) and 1e-6 <= step <= 0.2):
        raise SpecError(f"{where}: key 'step' = {step!r}: it must be a number from 1e-6 to 0.2 (the difference "
                        "step, as a fraction of each key's bounds)")
    xtol = raw.get("xtol", 1e-10)
    if not (_num(xtol) and 1e-15 <= xtol <= 0.1):
        raise SpecError(f"{where}: key 'xtol' = {xtol!r}: it must be a number from 1e-15 to 0.1 (the fit stops when a "
                        "step moves the keys by less than this, as a fraction of their bounds)")
    scan = raw.get("scan", 0)
    if isinstance(scan, bool) or not isinstance(scan, int) or not (scan == 0 or 2 <= scan <= 21):
        raise SpecError(f"{where}: key 'scan' = {scan!r}: it must be 0 (start at the box's middle) or an integer from "
                        "2 to 21 (points per key of a grid scanned first; the fit starts at its best point)")
    me = raw.get("max_evaluations", 200)
    if isinstance(me, bool) or not isinstance(me, int) or not 1 <= me <= 100000:
        raise SpecError(f"{where}: key 'max_evaluations' = {me!r}: it must be an integer from 1 to 100000")
    names = raw.get("scenes")
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise SpecError(f"{where}: key 'scenes' must be a list of scene names or paths (relative to the spec's folder)")
    fixed = raw.get("set") or {}
    if not isinstance(fixed, dict):
        raise SpecError(f"{where}: key 'set' must be a table of dotted scene keys")
    fit_raw = raw.get("fit") or {}
    if not isinstance(fit_raw, dict) or not fit_raw:
        raise SpecError(f"{where}: table [fit] is missing or empty: give at least one dotted scene key with bounds")
    fit = {}
    for key, val in fit_raw.items():
        fit[key] = _bounds(where, key, val)
        if model == "fem2d" and key in FEM2D_UNUSED:
            raise SpecError(f"{where}: key 'fit.\"{key}\"': fem2d does not use {key} (it is the radial model's); "
                            "fit a key fem2d uses")
        if key in fixed:
            raise SpecError(f"{where}: key {key!r} is both in [set] and in [fit]; give it in one of them")
    obs_raw = raw.get("observed") or {}
    if not isinstance(obs_raw, dict):
        raise SpecError(f"{where}: key 'observed' must be a table of scene name = observed radius [m]")
    osrc = raw.get("observed_source", "")
    if not isinstance(osrc, str):
        raise SpecError(f"{where}: key 'observed_source' must be a string saying where the [observed] radii come from")
    scenes, observed = [], []
    for n in names:
        cand = (path.parent / n) if not Path(n).is_absolute() else Path(n)
        try:
            s = load_scene(str(cand) if cand.suffix == ".toml" and cand.exists() else n)
        except SceneError as e:
            raise SpecError(f"{where}: key 'scenes': {n!r}: {e}") from None
        try:
            s = s.replace(**fixed) if fixed else s
        except SceneError as e:
            raise SpecError(f"{where}: table [set] on scene {s.name!r}: {str(e).split(': ', 1)[-1]}") from None
        for key, r in fit.items():
            for end in ("low", "high"):
                try:
                    s.replace(**{key: r[end]})
                except SceneError as e:
                    raise SpecError(f"{where}: key 'fit.\"{key}\"': the bound {end} = {r[end]:g} is outside what scene "
                                    f"{s.name!r} allows: {str(e).split(': ', 1)[-1]}") from None
        o = obs_raw.get(s.name, obs_raw.get(n, s["observed.crater_radius"]))
        if o is None:
            raise SpecError(f"{where}: scene {s.name!r} has no observed.crater_radius (and the spec's [observed] "
                            "table gives none): a calibration needs an observed crater radius for every scene")
        if not _num(o) or o < 1e-6:
            raise SpecError(f"{where}: key 'observed.\"{s.name}\"' = {o!r}: it must be a crater radius of at least "
                            "1e-6 m")
        scenes.append(s)
        observed.append(float(o))
    if len({s.name for s in scenes}) < len(scenes):
        raise SpecError(f"{where}: key 'scenes' names a scene twice")
    for k in obs_raw:
        if k not in {s.name for s in scenes} and k not in names:
            raise SpecError(f"{where}: key 'observed.\"{k}\"': no scene of that name in 'scenes'")
    return CalibrationSpec(where, model, cells, resolution, scenes, target, sigma, dict(fixed), fit,
                           observed, osrc, pp, me, float(step), float(xtol), scan)


def _bounds(where, key, val):
    if key not in _KEYS:
        import difflib
        close = difflib.get_close_matches(key, sorted(_KEYS), n=1)
        raise SpecError(f"{where}: key 'fit.\"{key}\"': {key!r} is not a numeric scene key"
                        + (f" (did you mean {close[0]!r}?)" if close else "") + "; docs/scene-format.md lists them")
    if key.startswith("observed."):
        raise SpecError(f"{where}: key 'fit.\"{key}\"': an observation is not a model parameter; fit a key of "
                        "[charge], [medium], [ambient] or [model]")
    bad = (f"{where}: key 'fit.\"{key}\"' = {val!r}: it must be [low, high] or {{low = .., high = .., log = true|false}}"
           " with low < high")
    if isinstance(val, list) and len(val) == 2 and all(_num(x) for x in val) and val[0] < val[1]:
        r = dict(low=float(val[0]), high=float(val[1]), log=False)
    elif isinstance(val, dict) and {"low", "high"} <= set(val) <= {"low", "high", "log"} and _num(val["low"]) \
            and _num(val["high"]) and val["low"] < val["high"] and isinstance(val.get("log", False), bool):
        if val.get("log") and val["low"] <= 0:
            raise SpecError(f"{where}: key 'fit.\"{key}\"': a log-scaled key needs low > 0 (it is {val['low']!r})")
        r = dict(low=float(val["low"]), high=float(val["high"]), log=bool(val.get("log", False)))
    else:
        raise SpecError(bad)
    if r["log"]:
        decades = math.log10(r["high"]) - math.log10(r["low"])
        if not 1e-6 <= decades <= 12:
            raise SpecError(f"{where}: key 'fit.\"{key}\"' = {val!r}: a log-scaled box must span 1e-6 to 12 decades "
                            f"(this one spans {decades:.3g})")
    elif not r["high"] - r["low"] >= 1e-6 * max(abs(r["low"]), abs(r["high"])):
        raise SpecError(f"{where}: key 'fit.\"{key}\"' = {val!r}: the box is too narrow to fit in (high - low must be "
                        "at least 1e-6 of the larger bound)")
    return r


# -- evaluating ------------------------------------------------------------------------------

def evaluate_chunk(model, cells, resolution, target, items):
    """Run the model on [(tag, scene dict, path, {key: value})]; returns [(tag, value,
    outcome, wall, extra)], extra holding R+, R_final and the cone's depth
    (radial.ballistics.cone_depth). A crater the model does not make (a camouflet) counts as
    radius 0.
    Module-level so that process pools and Dask can ship it."""
    from radial.ballistics import cone_depth
    from radial.scene import scene_from_dict

    from .names import radial_scene
    out = []
    for tag, d, path, values in items:
        s = scene_from_dict(d, path).replace(**values)
        t0 = _time.perf_counter()
        if model == "fem2d":
            import fem2d
            try:
                r = fem2d.solve(s, resolution=resolution, progress=_in_main_process())
            except fem2d.Interrupted:
                raise KeyboardInterrupt from None
        else:
            r = radial.solve(radial_scene(s, model) if model != "radial" else s, cells)
        wall = _time.perf_counter() - t0
        v = float(getattr(r, target))
        if r.outcome != "ejection" or not math.isfinite(v):
            v = 0.0
        crater = r.outcome == "ejection"
        extra = {"crater_radius": float(r.crater_radius) if crater else 0.0,
                 "crater_radius_final": float(r.crater_radius_final) if crater else 0.0,
                 "cone_depth": float(cone_depth(r, s["charge.depth"])) if crater else 0.0}
        out.append((tag, v, r.outcome, wall, extra))
    return out


def _key(x: dict) -> str:
    return json.dumps({k: float(v) for k, v in sorted(x.items())})


class _Evaluator:
    """Model values at parameter points, through a cache (the kept evaluations), on the pool,
    Dask or in this process."""

    def __init__(self, spec, workers=None, client=None, kept=None, on_batch=None, echo=print):
        self.spec, self.workers, self.client = spec, workers, client
        self.cache = dict(kept or {})          # key -> {"x", "values", "outcomes", "walls"}
        self.order = list(self.cache)
        self.on_batch, self.echo = on_batch, echo
        self.ran = 0
        self.dicts = [(s.to_dict(), s.path) for s in spec.scenes]

    def __call__(self, points):
        """An array (len(points), scenes) of model values."""
        todo = []
        for x in points:
            k = _key(x)
            if k not in self.cache and k not in {t[0] for t in todo}:
                todo.append((k, x))
        if todo:
            items = [((k, j), d, p, x) for k, x in todo for j, (d, p) in enumerate(self.dicts)]
            got = {}
            args = (self.spec.model, self.spec.cells, self.spec.resolution, self.spec.target)

            def take(result):
                for tag, v, oc, w, extra in result:
                    got[tag] = (v, oc, w, extra)
            # the radial model's evaluations take milliseconds: a pool's forks cost more than they
            # save (sand, 64 evaluations: 33.6 s on 2 processes, 1.5 s in this one), so by
            # default it runs here; fem2d's take a minute, and run on the CPUs this process may use
            n = self.workers or (_cpus() if self.spec.model == "fem2d" else 1)
            chunks = [[it] for it in items]
            if self.client is not None:
                _run_dask(self.client, args, chunks, take, fn=evaluate_chunk, close=False)
            elif n == 1 or len(chunks) == 1:
                for c in chunks:
                    take(evaluate_chunk(*args, c))
            else:
                if self.spec.model != "fem2d":     # "radial" runs the variant each scene says: both
                    warm_kernels(("radial", "radial_consistent") if self.spec.model == "radial"
                                 else (self.spec.model,), self.spec.scenes[0])
                _run_pool(n, args, chunks, take, fn=evaluate_chunk)
            for k, x in todo:
                rec = {"x": x, "values": [got[(k, j)][0] for j in range(len(self.dicts))],
                       "outcomes": [got[(k, j)][1] for j in range(len(self.dicts))],
                       "walls": [got[(k, j)][2] for j in range(len(self.dicts))],
                       "extras": [got[(k, j)][3] for j in range(len(self.dicts))]}
                self.cache[k] = rec
                self.order.append(k)
            self.ran += len(todo)
            if self.on_batch:
                self.on_batch()
        return np.array([self.cache[_key(x)]["values"] for x in points], dtype=float)


# -- fitting ---------------------------------------------------------------------------------

class FitResult:
    """What least_squares_fit found: u (unit box), x (scene values), values, residuals, the
    Jacobian of the residuals in the fitted coordinates, the covariance and the bands."""

    def __init__(self, **kw):
        self.__dict__.update(kw)


def least_squares_fit(spec, evaluate, max_nfev=None):
    """Fit spec.fit's keys: evaluate(list of {key: value}) -> array (points, scenes) of model
    values. Two passes of least_squares from the box's middle: with the spec's difference
    step, then from that optimum with a step ten times smaller (kept if it lowers the
    objective; it recovers the fits that a coarse step stalls in a wide box). Returns a
    FitResult."""
    from scipy.optimize import least_squares
    obs = np.asarray(spec.observed, float)
    sig = spec.sigma or 1.0
    n = len(spec.keys)
    budget = max_nfev or spec.max_evaluations

    def resid(values):
        return (values / obs - 1.0) / sig

    def fun(u):
        return resid(evaluate([spec.from_u(u)])[0])

    def forward_jac(h0):
        def jac(u):
            """Forward differences (backward at the upper bound), the points evaluated together."""
            h = np.array([h0 if ui + h0 <= 1.0 else -h0 for ui in u])
            pts = [spec.from_u(u)] + [spec.from_u(u + h[i] * np.eye(n)[i]) for i in range(n)]
            v = resid(evaluate(pts))
            return ((v[1:] - v[0]) / h[:, None]).T
        return jac

    def central_jac(u, h0):
        """Central differences where the bounds allow (for the covariance: second order)."""
        cols, pts = [], []
        for i in range(n):
            lo, hi = max(u[i] - h0, 0.0), min(u[i] + h0, 1.0)
            a, b = u.copy(), u.copy()
            a[i], b[i] = lo, hi
            pts += [spec.from_u(a), spec.from_u(b)]
            cols.append(hi - lo)
        v = resid(evaluate(pts))
        return np.array([(v[2 * i + 1] - v[2 * i]) / cols[i] for i in range(n)]).T

    def solve(u0, h0, nfev):
        return least_squares(fun, u0, jac=forward_jac(h0), bounds=(np.zeros(n), np.ones(n)), method="trf",
                             x_scale=1.0, xtol=spec.xtol, ftol=1e-12, gtol=1e-12, max_nfev=nfev)

    u0 = np.full(n, 0.5)
    scanned = None
    if spec.scan:                     # a grid over the box first (one batch); start at its best point
        import itertools
        axis = np.linspace(0.0, 1.0, spec.scan)
        grid = [np.array(p) for p in itertools.product(axis, repeat=n)]
        costs = [float(0.5 * r @ r) for r in (resid(v) for v in evaluate([spec.from_u(g) for g in grid]))]
        u0 = grid[int(np.argmin(costs))].copy()
        u0 = np.clip(u0, 1e-6, 1 - 1e-6)          # least_squares wants a start inside the box
        scanned = {"points": len(grid), "start": spec.from_u(u0), "best_cost": min(costs)}
    sol = solve(u0, spec.step, budget)
    h_final, passes, nfev = spec.step, 1, int(sol.nfev)
    if budget - nfev >= 3 and sol.cost > 0:
        polish = solve(np.clip(sol.x, 0.0, 1.0), spec.step / 10, budget - nfev)
        nfev += int(polish.nfev)
        if polish.cost <= sol.cost:
            sol, h_final, passes = polish, spec.step / 10, 2
    u = np.clip(sol.x, 0.0, 1.0)
    x = spec.from_u(u)
    values = evaluate([x])[0]
    r = resid(values)
    Jq = central_jac(u, h_final) / spec.q_span()[None, :]      # d r / d q
    m = len(obs)
    at_bound = [bool(sol.active_mask[i] != 0 or u[i] <= 1e-6 or u[i] >= 1 - 1e-6) for i in range(n)]
    cov, why, s2 = None, None, None
    if spec.sigma is not None:
        s2 = 1.0
    elif m > n:
        s2 = float(r @ r / (m - n))
    else:
        why = (f"{m} observation(s) for {n} key(s) and no 'sigma' in the spec: the residuals cannot say how "
               "uncertain the observations are (give sigma, the observations' relative error)")
    if s2 is not None:
        JtJ = Jq.T @ Jq
        if not np.all(np.isfinite(JtJ)) or np.linalg.matrix_rank(JtJ, tol=1e-12 * max(1.0, np.abs(JtJ).max())) < n:
            why = "J^T J is singular at the optimum: the observations do not pin every key (a key without effect?)"
        else:
            cov = s2 * np.linalg.inv(JtJ)
    bands = None
    if cov is not None:
        g = Jq * (obs * sig)[:, None]                 # d v / d q
        bands = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", g, cov, g), 0.0))
    chi2 = float(r @ r) if spec.sigma is not None else None
    p_value = None
    if chi2 is not None and m > n:
        from scipy.stats import chi2 as _chi2
        p_value = float(_chi2.sf(chi2, m - n))
    return FitResult(u=u, x=x, values=values, residuals=r, cost=float(0.5 * r @ r), jacobian=Jq, s2=s2,
                     covariance=cov, why_no_covariance=why, bands=bands, status=int(sol.status),
                     message=str(sol.message), nfev=nfev, converged=bool(sol.status > 0), passes=passes,
                     step=h_final, at_bound=at_bound, chi2=chi2, dof=m - n, p_value=p_value, scanned=scanned,
                     start=spec.from_u(u0))


def one_sigma(spec, fit):
    """{key: [low, high]} one-sigma intervals of the fitted keys, cut at the bounds (None
    without a covariance)."""
    if fit.covariance is None:
        return None
    out = {}
    for i, k in enumerate(spec.keys):
        sd = math.sqrt(max(fit.covariance[i, i], 0.0))
        q = spec.to_q(k, fit.x[k])
        lo, hi = (10 ** (q - sd), 10 ** (q + sd)) if spec.fit[k]["log"] else (q - sd, q + sd)
        r = spec.fit[k]
        out[k] = [max(lo, r["low"]), min(hi, r["high"])]        # cut at the bounds (the fit's box)
    return out


def profiles(spec, fit, evaluate):
    """The objective 0.5 |r|^2 along each fitted coordinate through the optimum: {key: (q, cost)}."""
    n_pts = spec.profile_points
    if not n_pts:
        return {}
    obs = np.asarray(spec.observed, float)
    sig = spec.sigma or 1.0
    span = spec.q_span()
    pts, where = [], []
    for i, k in enumerate(spec.keys):
        sd = math.sqrt(fit.covariance[i, i]) if fit.covariance is not None else 0.0
        half = max(3.0 * sd, 0.05 * span[i]) / span[i]             # in u
        us = np.clip(fit.u[i] + np.linspace(-half, half, n_pts), 0.0, 1.0)
        for ui in np.unique(us):
            u = fit.u.copy()
            u[i] = ui
            pts.append(spec.from_u(u))
            where.append((k, ui))
    vals = evaluate(pts)
    out = {}
    for (k, ui), v in zip(where, vals):
        r = (v / obs - 1.0) / sig
        x = spec.from_u(np.where(np.array(spec.keys) == k, ui, fit.u))[k]
        out.setdefault(k, ([], []))
        out[k][0].append(x)
        out[k][1].append(float(0.5 * r @ r))
    return out


# -- the command -----------------------------------------------------------------------------

def run_calibration(spec, out, *, workers=None, scheduler=None, force=False, echo=print) -> dict:
    """Run a calibration (a CalibrationSpec or a spec path) into the folder out; returns the
    content of calibration.json."""
    from .outputs import InPlace, check_out_path, claim, signals_held
    from .run import code_version
    if not isinstance(spec, CalibrationSpec):
        spec = load_calibration_spec(spec)
    res = check_out_path(out)
    claim(res, "calibrate", Path(out), force)
    from .outputs import OutputError
    kept, notes, fresh = {}, [], False
    code = model_code()
    ev_path = Path(out) / "evaluations.json"
    if (res / "evaluations.json").exists():
        try:
            meta = json.loads((res / "evaluations.json").read_text(encoding="utf-8"))
        except (OSError, ValueError, UnicodeDecodeError):
            meta = None
        if not (isinstance(meta, dict) and isinstance(meta.get("fingerprint"), str)
                and isinstance(meta.get("evaluations"), list)):
            raise OutputError(f"{ev_path}: not the evaluations of a calibration (compare calibrate did not write it, "
                              "or it was changed beyond reading); compare never replaces it: give another --out")
        if meta["fingerprint"] != spec.fingerprint:
            if not force:
                raise SpecError(f"{ev_path}: it holds the evaluations of another calibration (spec "
                                f"{meta.get('spec', '?')}); give another --out, or --force to start afresh there")
            fresh = True
        elif meta.get("code") != code:
            notes.append(f"note: {ev_path}: {len(meta['evaluations'])} evaluation(s) of other model code are not taken "
                         "up: all are run again")
        else:
            good = [e for e in meta["evaluations"] if _valid_record(e, spec)]
            bad = len(meta["evaluations"]) - len(good)
            if bad:
                notes.append(f"note: {ev_path}: {bad} evaluation(s) unreadable, not this calibration's, or of a failed "
                             "run: they are run again")
            kept = {_key(e["x"]): e for e in good}
    client = _dask_client(scheduler) if scheduler else None
    folder = InPlace(out, "calibrate", force=force)
    shown = folder.shown
    if fresh:                                 # --force on another calibration's folder: none of its results stay
        for name in ("calibration.json", "report.md", "calibration.png", "evaluations.json"):
            folder.remove(name)
        if (folder / "calibrated").is_dir():
            sub = InPlace(Path(out) / "calibrated", "calibrate", force=True)
            for name in sorted(sub.files):
                sub.remove(name)
    for line in notes:
        echo(line)
    echo(f"calibrate {spec.name}: {spec.model} on {len(spec.scenes)} scene(s) ({', '.join(s.name for s in spec.scenes)}), "
         f"fitting {', '.join(spec.keys)} to the observed {spec.target}; {len(kept)} evaluation(s) already in "
         f"{ev_path}")
    t0 = _time.perf_counter()
    last = [0.0]

    def save(force_=False):
        if not force_ and _time.perf_counter() - last[0] < 2.0:
            return
        folder.write_json("evaluations.json", {"spec": spec.path, "fingerprint": spec.fingerprint, "code": code,
                                                "evaluations": [ev.cache[k] for k in ev.order]})
        last[0] = _time.perf_counter()

    shown_at = [-1e9]

    def on_batch():
        now = _time.perf_counter()
        if spec.model != "fem2d" and now - shown_at[0] < 1.0:   # radial: a line a second at most
            save()
            return
        shown_at[0] = now
        rec = ev.cache[ev.order[-1]]
        v = np.asarray(rec["values"])
        r = (v / np.asarray(spec.observed) - 1.0) / (spec.sigma or 1.0)
        echo(f"  evaluation {len(ev.order)}: " + ", ".join(f"{k} = {rec['x'][k]:.6g}" for k in spec.keys)
             + f"; objective {0.5 * float(r @ r):.4g} ({_time.perf_counter() - t0:.1f} s)")
        save()

    ev = _Evaluator(spec, workers=workers, client=client, kept=kept, on_batch=on_batch, echo=echo)
    try:
        fit = least_squares_fit(spec, ev)
        prof = profiles(spec, fit, ev)
        save(force_=True)
        wall = _time.perf_counter() - t0          # the outputs, inside: a Ctrl-C while they are written
        doc = _document(spec, fit, prof, ev, wall, code_version())      # says what was kept, too
        if doc["ok"]:
            _write_calibrated(spec, fit, out, force)
            folder.register("calibrated")
        folder.write_json("calibration.json", doc)
        _figure(spec, fit, prof, folder)
        folder.write_text("report.md", report_text(doc))
    except BaseException as e:
        with signals_held():
            try:
                save(force_=True)
                kept_line = f"{len(ev.order)} evaluation(s) kept in evaluations.json (run the same command again to go on)"
            except OSError as w:
                kept_line = f"the evaluations could not be written ({w})"
            why = "interrupted" if _signals.is_interrupt(e) else f"stopped by an error ({type(e).__name__})"
            print(f"{shown}: {why}; {kept_line}", file=sys.stderr)
        raise
    finally:
        if client is not None:
            try:
                client.close(timeout=2)
            except Exception:       # noqa: BLE001 - the scheduler may be gone already
                pass
    for w in doc["warnings"]:
        echo(f"warning: {w}")
    echo(f"wrote {shown}: calibration.json, report.md, calibration.png" + (", calibrated/" if doc["ok"] else "")
         + f" ({ev.ran} evaluation(s) run, {len(ev.order)} in all, {wall:.1f} s)")
    if not doc["ok"]:
        print(f"{shown}: the calibration failed: {'; '.join(doc['problems'])} (no calibrated scenes written)",
              file=sys.stderr)
    return doc


def _options(spec):
    from .run import numerical_options
    o = numerical_options(spec.cells, spec.resolution)
    return o["fem2d"] if spec.model == "fem2d" else o["radial"]


def _provenance():
    from .run import provenance
    return provenance()


def _valid_record(e, spec):
    """A kept evaluation that can be taken up: this spec's keys with finite values, a finite
    value >= 0 and an answer (not a failed run) for every scene."""
    try:
        if not (isinstance(e, dict) and isinstance(e.get("x"), dict) and sorted(e["x"]) == sorted(spec.keys)):
            return False
        if not all(_num(v) for v in e["x"].values()):
            return False
        n = len(spec.scenes)
        vals, ocs, walls = e["values"], e["outcomes"], e["walls"]
        return (isinstance(vals, list) and len(vals) == n and all(_num(v) and v >= 0 for v in vals)
                and isinstance(ocs, list) and len(ocs) == n and all(o in ANSWERS for o in ocs)
                and isinstance(walls, list) and len(walls) == n and all(_num(w) for w in walls))
    except (KeyError, TypeError):
        return False


def _document(spec, fit, prof, ev, wall, version):
    sig = one_sigma(spec, fit)
    scenes = {}
    for i, s in enumerate(spec.scenes):
        scenes[s.name] = {"observed": spec.observed[i], "model": float(fit.values[i]),
                          "relative_error": float(fit.values[i] / spec.observed[i] - 1.0),
                          "residual": float(fit.residuals[i]),
                          "outcome": ev.cache[_key(fit.x)]["outcomes"][i],
                          "cone_depth": (ev.cache[_key(fit.x)].get("extras") or [{}] * len(spec.scenes))[i].get("cone_depth"),
                          "observed_depth": s["observed.crater_depth"],
                          "band": None if fit.bands is None else [float(fit.values[i] - fit.bands[i]),
                                                                  float(fit.values[i] + fit.bands[i])],
                          "band_sigma": None if fit.bands is None else float(fit.bands[i])}
    evals = [ev.cache[k] for k in ev.order]
    outcomes = ev.cache[_key(fit.x)]["outcomes"]
    problems, warnings = [], []
    for s, oc in zip(spec.scenes, outcomes):
        if oc in ("camouflet", "fallback"):
            problems.append(f"no crater at the optimum in scene {s.name} ({oc}): the fit has no answer there "
                            "(narrow the bounds to where the model makes a crater)")
        elif oc not in ANSWERS:
            problems.append(f"the model run failed at the optimum in scene {s.name} (outcome {oc})")
    failed = sum(1 for e in evals for oc in e["outcomes"] if oc not in ANSWERS)
    if failed:
        warnings.append(f"{failed} model run(s) on the fit's path failed (counted as radius 0 there; not kept for "
                        "a later run)")
    if not fit.converged:
        warnings.append(f"the fit stopped on its budget (max_evaluations = {spec.max_evaluations}) before its tolerance:"
                        " " + fit.message)
    for k, b in zip(spec.keys, fit.at_bound):
        if b:
            warnings.append(f"{k} ended at a bound of its box ({fit.x[k]:.6g}): the optimum may lie outside; its "
                            "one-sigma interval is conditional on the bound")
    if fit.p_value is not None and fit.p_value < 0.01:
        warnings.append(f"chi^2 = {fit.chi2:.3g} for {fit.dof} degree(s) of freedom (p = {fit.p_value:.2g}): the model "
                        "does not fit the observations within sigma, and the bands are too narrow")
    return {"ok": not problems, "problems": problems, "warnings": warnings, "converged": fit.converged,
            "passes": fit.passes, "step": fit.step,
            "chi2": fit.chi2, "dof": fit.dof, "p_value": fit.p_value,
            "spec": spec.path, "fingerprint": spec.fingerprint, "model": spec.model, "cells": spec.cells,
            "resolution": spec.resolution, "target": spec.target, "sigma": spec.sigma, "set": spec.fixed,
            "fit": spec.fit, "best": dict(fit.x), "start": fit.start, "scan": fit.scanned,
            "at_bound": dict(zip(spec.keys, fit.at_bound)), "one_sigma": sig, "scenes": scenes,
            "cost": fit.cost, "status": fit.status, "message": fit.message, "nfev": fit.nfev,
            "covariance": {"coordinates": spec.coordinates(), "s2": fit.s2,
                           "matrix": None if fit.covariance is None else fit.covariance.tolist(),
                           "why_none": fit.why_no_covariance},
            "jacobian": {"coordinates": spec.coordinates(), "rows": [s.name for s in spec.scenes],
                         "matrix": fit.jacobian.tolist()},
            "profiles": {k: {"x": v[0], "objective": v[1]} for k, v in prof.items()},
            "evaluations": evals, "evaluation_count": len(evals),
            "evaluation_wall_time": float(sum(sum(e["walls"]) for e in evals)),
            "wall_time": wall, "code_version": version, "provenance": _provenance(),
            "options": _options(spec),
            "observed_source": spec.observed_source}


def _write_calibrated(spec, fit, out, force):
    from .outputs import InPlace
    sub = InPlace(Path(out) / "calibrated", "calibrate", force=force)
    what = f"calibration: compare calibrate {Path(spec.path).name} ({spec.model}, {spec.target} fitted to " \
           f"{', '.join(s.name for s in spec.scenes)}; calibration.json)"
    for s in spec.scenes:
        c = s.replace(**fit.x)
        src = dict(c.source)
        for k in spec.keys:
            src[k] = what
        for k in spec.fixed:
            src[k] = f"set by the calibration spec {Path(spec.path).name}"
        c = type(c)(values=c.values, path=c.path, source=src)
        sub.write_text(f"{s.name}.toml", f"# {s.name}, calibrated by compare calibrate {Path(spec.path).name}\n"
                       + c.to_toml())


def _figure(spec, fit, prof, folder):
    try:
        from matplotlib.figure import Figure
    except ImportError:                 # matplotlib is an extra: the numbers are written all the same
        return
    from .figures import save
    n = len(spec.keys)
    fig = Figure(figsize=(4.2 * (1 + n), 3.4))
    axes = fig.subplots(1, 1 + n)
    ax = axes[0]
    names = [s.name for s in spec.scenes]
    rel = [100 * (v / o - 1) for v, o in zip(fit.values, spec.observed)]
    err = None if fit.bands is None else [100 * b / o for b, o in zip(fit.bands, spec.observed)]
    ax.bar(range(len(names)), rel, yerr=err, color="tab:blue", capsize=3)
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xticks(range(len(names)), names, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel(f"{spec.target}: model / observed - 1 [%]")
    ax.set_title("residuals at the optimum (one-sigma bands)", fontsize=9)
    for i, k in enumerate(spec.keys):
        a = axes[1 + i]
        if k in prof:
            xs, ys = prof[k]
            a.plot(xs, ys, "o-", ms=3)
            if spec.fit[k]["log"]:
                a.set_xscale("log")
        a.axvline(fit.x[k], color="tab:red", lw=0.8)
        a.tick_params(axis="x", which="both", labelsize=7, rotation=30)
        a.set_xlabel(k)
        a.set_ylabel("objective 0.5 |r|^2")
        a.set_title("objective along the key through the optimum", fontsize=9)
    fig.tight_layout()
    save(fig, folder / "calibration.png")
    folder.register("calibration.png")


def report_text(doc) -> str:
    lines = [f"# Calibration: {Path(doc['spec']).name}", "",
             f"Model {doc['model']} ({'cells ' + str(doc['cells']) if doc['model'] != 'fem2d' else doc['resolution']}),"
             f" {doc['target']} fitted to the observed crater radius of {len(doc['scenes'])} scene(s); "
             f"{doc['evaluation_count']} evaluations, {doc['wall_time']:.1f} s ({doc['message']}).", "",
             "| key | start | best | one-sigma | at a bound |", "|---|---|---|---|---|"]
    for k, v in doc["best"].items():
        s = doc["one_sigma"][k] if doc["one_sigma"] else None
        lines.append(f"| {k} | {doc['start'][k]:.6g} | {v:.6g} | "
                     + (f"{s[0]:.4g} to {s[1]:.4g}" if s else "-") + f" | {'yes' if doc['at_bound'][k] else 'no'} |")
    if doc["problems"]:
        lines += ["", "**The calibration failed:** " + "; ".join(doc["problems"]) + ". No calibrated scenes were written."]
    for w in doc["warnings"]:
        lines += ["", f"Warning: {w}."]
    if doc["chi2"] is not None and doc["dof"] > 0:
        lines += ["", f"chi^2 = {doc['chi2']:.4g} for {doc['dof']} degree(s) of freedom (p = {doc['p_value']:.3g})."]
    if doc["covariance"]["matrix"] is None:
        lines += ["", f"No covariance: {doc['covariance']['why_none']}."]
    elif len(doc["scenes"]) == len(doc["best"]):
        lines += ["", "As many scenes as keys: the fit passes through the observations, so each scene's band is its "
                  "own sigma; the keys' intervals are what the fit tells."]
    lines += ["", "| scene | observed [m] | model [m] | error | one-sigma band [m] | outcome |", "|---|---|---|---|---|---|"]
    for name, s in doc["scenes"].items():
        b = s["band"]
        lines.append(f"| {name} | {s['observed']:.4g} | {s['model']:.4g} | {100 * s['relative_error']:+.2f}% | "
                     + (f"{b[0]:.4g} to {b[1]:.4g}" if b else "-") + f" | {s['outcome']} |")
    lines += ["", "![residuals and the objective around the optimum](calibration.png)", "",
              ("The calibrated scenes are in calibrated/; every" if doc["ok"] else "Every")
              + " evaluation, with its wall time, is in calibration.json (" + ", ".join(f"{k} {v}" for k, v in doc["code_version"].items()) + ").", ""]
    return "\n".join(lines)
