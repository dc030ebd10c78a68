"""The skill test (docs/validation.md, "Skill"): each model calibrated the same way on the same
training craters, then run on the craters it was not fitted to, beside the empirical
baselines.

    python scripts/skill.py [--out runs/skill] [--no-fem] [--workers N]

Field: each model's kinetic fraction alpha is fitted to Schooner's observed final crater
radius (the shipped specs calibrate-field, calibrate-field-consistent, calibrate-field-fem2d),
then every other field event is run with that alpha (its other keys as its scene says), and
again at alpha -+ one sigma of the fit for the band. Baselines: Glasstone & Dolan's Fig.
6.72 curve of the event's medium, and Schooner's observed radius scaled by (W / 31 kt)^(1/3)
and ^(1/3.4) (depth ignored).

Sand: the two rows of Table 1 at hand, one left out at a time: the shear modulus mu (one
key in [1e3, 1e7] Pa, log-scaled; theta0 at the schema's default of 85 deg, which neither
row chose) fitted to the measured R+/H of one row (sigma 0.2%, the rounding of its two decimals), from the best of
a 5-point scan of the box (compare calibrate's `scan`), the other row predicted, and again
at the ends of mu's one-sigma interval for the band. Baseline: the training row's R+/H.
(The paper's two further rows are held back by the project for independent validation.)

Calibrations are kept in --out/<spec>/ and taken up when run again (compare calibrate's
resuming); the table is printed as markdown and written to --out/skill.json."""
import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

import radial
from compare.calibrate import (CalibrationSpec, calibration_spec_path, evaluate_chunk, load_calibration_spec,
                               one_sigma, run_calibration)
from compare.match import glasstone_radius
from compare.names import MODEL_LABELS
from compare.sweep import _run_pool

# the measured R+/H of Table 1 are given to two decimals: a rounding of +-0.005, one sigma
# 0.0029 / 1.5-1.9, about 0.2%; a floor of the measurement's error, the only one known
SAND_SIGMA = 0.002
FIELD_TRAIN = "schooner"
FIELD_TEST = ("sedan", "pre-schooner-2", "teapot-ess", "jangle-uncle", "chagan")
FIELD_SPECS = {"radial": "calibrate-field", "radial_consistent": "calibrate-field-consistent",
               "fem2d": "calibrate-field-fem2d"}
KT = 4.184e12


def quiet(*a, **k):
    pass


def run_points(model, items, workers, target="crater_radius_final"):
    """[(tag, scene, {key: value})] -> {tag: (value, outcome, wall)}."""
    args = (model, 200, "coarse", target)
    packed = [[(tag, s.to_dict(), s.path, x)] for tag, s, x in items]
    got = {}

    def take(res):
        for tag, v, oc, w, extra in res:
            got[tag] = (v, oc, w, extra)
    if model == "fem2d" and workers > 1 and len(packed) > 1:
        _run_pool(workers, args, packed, take, fn=evaluate_chunk)
    else:
        for c in packed:
            take(evaluate_chunk(*args, c))
    return got


def field(out, models, workers):
    rows = {}
    for m in models:
        spec_path = calibration_spec_path(FIELD_SPECS[m])
        t0 = time.perf_counter()
        doc = run_calibration(spec_path, out / FIELD_SPECS[m], workers=workers if m == "fem2d" else 1, echo=quiet)
        t_cal = doc["evaluation_wall_time"]
        spec = load_calibration_spec(spec_path)
        key = "charge.kinetic_fraction"
        a = doc["best"][key]
        lo, hi = doc["one_sigma"][key] if doc["one_sigma"] else (a, a)
        items = []
        for name in FIELD_TEST:
            s = radial.load_scene(name).replace(**spec.fixed) if spec.fixed else radial.load_scene(name)
            for tag, val in (("best", a), ("lo", lo), ("hi", hi)):
                items.append(((name, tag), s, {key: val}))
        t1 = time.perf_counter()
        got = run_points(spec.model, items, workers)
        t_pred = sum(g[2] for (n, tag), g in got.items() if tag == "best")
        rows[m] = {"fitted": {key: a}, "one_sigma": {key: [lo, hi]}, "calibration_time": t_cal,
                   "train": doc["scenes"][FIELD_TRAIN],
                   "calibration_wall": t1 - t0, "calibration_ok": doc["ok"], "warnings": doc["warnings"],
                   "prediction_time": t_pred, "events": {}}
        for name in FIELD_TEST:
            obs = radial.load_scene(name)["observed.crater_radius"]
            v, oc, w, extra = got[(name, "best")]
            band = sorted([got[(name, "lo")][0], got[(name, "hi")][0]])
            rows[m]["events"][name] = {"observed": obs, "model": v, "outcome": oc, "error": v / obs - 1,
                                       "band": band, "wall": w, "cone_depth": extra["cone_depth"],
                                       "observed_depth": radial.load_scene(name)["observed.crater_depth"]}
        print(f"field, {m}: alpha = {a:.4f} ({lo:.4f} to {hi:.4f}); calibration {t_cal:.1f} s of model time, "
              f"predictions {t_pred:.1f} s", file=sys.stderr)
    base = {}
    s0 = radial.load_scene(FIELD_TRAIN)
    W0, R0 = s0["charge.energy"] / KT, s0["observed.crater_radius"]
    for label, f in (("Glasstone Fig. 6.72", None), ("cube-root from Schooner", 1 / 3), ("W^(1/3.4) from Schooner", 1 / 3.4)):
        base[label] = {}
        for name in FIELD_TEST:
            s = radial.load_scene(name)
            W = s["charge.energy"] / KT
            if f is None:
                v = glasstone_radius(s["medium.glasstone_curve"], s["charge.energy"], s["charge.depth"])
                v = float("nan") if v is None else float(v)
            else:
                v = R0 * (W / W0) ** f
            base[label][name] = {"observed": s["observed.crater_radius"], "model": v,
                                 "error": v / s["observed.crater_radius"] - 1}
    return rows, base


def sand(models, workers):
    rows = {}
    names = ("sand-404", "sand-230")
    for m in models:
        rows[m] = {"folds": {}}
        for train, test in (names, names[::-1]):
            s_train = radial.load_scene(train)
            fixed = {"model.variant": "consistent" if m == "radial_consistent" else "paper"} if m != "fem2d" else {}
            if m != "fem2d":
                fixed["model.theta_max_deg"] = 85.0
            sc = s_train.replace(**fixed) if fixed else s_train
            spec = CalibrationSpec(f"<sand, {m}, train {train}>", "fem2d" if m == "fem2d" else "radial", 200, "coarse",
                                   [sc], "crater_radius", SAND_SIGMA, fixed,
                                   {"medium.shear_modulus": {"low": 1e3, "high": 1e7, "log": True}},
                                   [s_train["observed.crater_radius"]], "Table 1 measured", 0,
                                   30 if m == "fem2d" else 200, 0.02, 5e-3 if m == "fem2d" else 1e-10, scan=5)
            from compare.calibrate import _Evaluator, least_squares_fit
            ev = _Evaluator(spec, workers=workers if m == "fem2d" else 1)
            t0 = time.perf_counter()
            fit = least_squares_fit(spec, ev)
            t_cal = sum(sum(e["walls"]) for e in ev.cache.values())
            s_test = radial.load_scene(test)
            st = s_test.replace(**fixed) if fixed else s_test
            iv = one_sigma(spec, fit)
            lo, hi = iv["medium.shear_modulus"] if iv else (fit.x["medium.shear_modulus"],) * 2
            got = run_points(spec.model, [(test, st, fit.x), ((test, "lo"), st, {"medium.shear_modulus": lo}),
                                          ((test, "hi"), st, {"medium.shear_modulus": hi})], workers,
                             target="crater_radius")
            v, oc, w, _ = got[test]
            band = sorted([got[(test, "lo")][0], got[(test, "hi")][0], v])
            obs = s_test["observed.crater_radius"]
            rows[m]["folds"][f"{train} -> {test}"] = {
                "mu": fit.x["medium.shear_modulus"], "train_error": float(fit.values[0] / s_train["observed.crater_radius"] - 1),
                "observed": obs, "model": v, "outcome": oc, "error": v / obs - 1, "calibration_time": t_cal,
                "calibration_wall": time.perf_counter() - t0, "prediction_time": w, "evaluations": len(ev.cache),
                "converged": fit.converged, "at_bound": fit.at_bound[0], "mu_one_sigma": [lo, hi],
                "band": [band[0], band[-1]]}
            print(f"sand, {m}, {train} -> {test}: mu = {fit.x['medium.shear_modulus']:.4g} Pa, predicted "
                  f"{v / s_test['charge.depth']:.3f} H against {obs / s_test['charge.depth']:.3f} H", file=sys.stderr)
    base = {"training row's R+/H": {}}
    for train, test in (names, names[::-1]):
        a, b = radial.load_scene(train), radial.load_scene(test)
        v = a["observed.crater_radius"] / a["charge.depth"] * b["charge.depth"]
        base["training row's R+/H"][f"{train} -> {test}"] = {"observed": b["observed.crater_radius"], "model": v,
                                                             "error": v / b["observed.crater_radius"] - 1}
    return rows, base


def pct(x):
    return "-" if x is None or not math.isfinite(x) else f"{100 * x:+.1f}%"


def tables(result):
    L = ["### Field: trained on Schooner (alpha fitted), tested on the other events", "",
         "| model | alpha fitted (one sigma) | " + " | ".join(FIELD_TEST) + " | mean abs. error | calibration [s] | "
         "predictions [s] |", "|---" * (len(FIELD_TEST) + 5) + "|"]
    for m, r in result["field"]["models"].items():
        a = r["fitted"]["charge.kinetic_fraction"]
        lo, hi = r["one_sigma"]["charge.kinetic_fraction"]
        cells = []
        errs = []
        for n in FIELD_TEST:
            e = r["events"][n]
            errs.append(abs(e["error"]))
            b = e["band"]
            cells.append(f"{e['model']:.0f} m {pct(e['error'])} [{b[0]:.0f}-{b[1]:.0f}]"
                         + ("" if e["outcome"] == "ejection" else f" ({e['outcome']})"))
        L.append(f"| {MODEL_LABELS.get(m, m)} | {a:.4f} ({lo:.4f}-{hi:.4f}) | " + " | ".join(cells)
                 + f" | {100 * np.mean(errs):.0f}% | {r['calibration_time']:.1f} | {r['prediction_time']:.1f} |")
    for label, ev in result["field"]["baselines"].items():
        errs = [abs(ev[n]["error"]) for n in FIELD_TEST if math.isfinite(ev[n]["error"])]
        L.append(f"| {label} | - | " + " | ".join(f"{ev[n]['model']:.0f} m {pct(ev[n]['error'])}" for n in FIELD_TEST)
                 + f" | {100 * np.mean(errs):.0f}% | - | - |")
    L.append("| observed | | " + " | ".join(f"{radial.load_scene(n)['observed.crater_radius']:g} m" for n in FIELD_TEST)
             + " | | | |")
    L += ["", "### Depth: the models' cone depth against the observed (apparent) depth", "",
          "| model | " + " | ".join((FIELD_TRAIN + " (training)",) + FIELD_TEST) + " |", "|---" * (len(FIELD_TEST) + 2) + "|"]
    for m, r in result["field"]["models"].items():
        cells = []
        for n, e in [(FIELD_TRAIN, r["train"])] + [(n, r["events"][n]) for n in FIELD_TEST]:
            d, o = e.get("cone_depth"), e.get("observed_depth")
            cells.append("-" if d is None else (f"{d:.0f} m ({pct(d / o - 1)})" if d > 0 and o else "no crater"))
        L.append(f"| {MODEL_LABELS.get(m, m)} | " + " | ".join(cells) + " |")
    L.append("| observed | " + " | ".join(f"{radial.load_scene(n)['observed.crater_depth']:g} m"
                                         for n in (FIELD_TRAIN,) + FIELD_TEST) + " |")
    if "sand" in result:
        folds = list(next(iter(result["sand"]["models"].values()))["folds"])
        L += ["", "### Sand: one row of Table 1 left out (mu fitted to the other's measured R+/H)", "",
              "| model | " + " | ".join(f"{f}: mu, predicted R+/H (error)" for f in folds) + " | mean abs. error | "
              "calibration [s] |", "|---" * (len(folds) + 3) + "|"]
        for m, r in result["sand"]["models"].items():
            cells, errs, tc = [], [], 0.0
            for f in folds:
                e = r["folds"][f]
                H = radial.load_scene(f.split(" -> ")[1])["charge.depth"]
                b = e.get("band") or [e["model"]] * 2
                cells.append(f"{e['mu']:.3g} Pa, {e['model'] / H:.3f} [{b[0] / H:.3f}-{b[1] / H:.3f}] "
                             f"({pct(e['error'])}; training {pct(e['train_error'])})"
                             + ("" if e["outcome"] == "ejection" else f" ({e['outcome']})"))
                errs.append(abs(e["error"]))
                tc += e["calibration_time"]
            L.append(f"| {MODEL_LABELS.get(m, m)} | " + " | ".join(cells) + f" | {100 * np.mean(errs):.1f}% | {tc:.1f} |")
        for label, ev in result["sand"]["baselines"].items():
            L.append(f"| {label} | " + " | ".join(f"{ev[f]['model'] / radial.load_scene(f.split(' -> ')[1])['charge.depth']:.3f}"
                                                 f" ({pct(ev[f]['error'])})" for f in folds)
                     + f" | {100 * np.mean([abs(ev[f]['error']) for f in folds]):.1f}% | - |")
    return "\n".join(L)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("runs/skill"))
    ap.add_argument("--no-fem", action="store_true", help="leave fem2d out (seconds instead of about half an hour)")
    ap.add_argument("--no-sand", action="store_true")
    ap.add_argument("--only-sand", action="store_true", help="run the sand part again, keep the field part of "
                    "--out/skill.json")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    models = ["radial", "radial_consistent"] + ([] if a.no_fem else ["fem2d"])
    a.out.mkdir(parents=True, exist_ok=True)
    if a.only_sand:
        result = {"field": json.loads((a.out / "skill.json").read_text())["field"]}
    else:
        rows, base = field(a.out, models, a.workers)
        result = {"field": {"models": rows, "baselines": base}}
    if not a.no_sand:
        srows, sbase = sand(models, a.workers)
        result["sand"] = {"models": srows, "baselines": sbase}
    from compare.outputs import write_json
    write_json(a.out / "skill.json", result)
    print(tables(result))


if __name__ == "__main__":
    main()
