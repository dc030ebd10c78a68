"""Speed of the radial solver, with baselines measured in the same run.

    python benchmarks/bench_radial.py [--scene sand-404] [--cells 200] [--json]

Measures, on one core (the solver is single-threaded):
1. one solve after JIT warm-up (median of many);
2. a fresh process with a warm numba cache: import radial and solve once (median of 5);
3. baselines: the same semi-discrete frictionless system integrated by scipy's solve_ivp
   (DOP853) and one solve with numba disabled (pure Python), each against the solver on the
   same frictionless scene, so the speed is a ratio measured here and now.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time


import radial


def time_solve(scene, cells, repeat_s=2.0, **kw):
    radial.solve(scene, cells, **kw)                    # warm-up (JIT or cache load)
    times = []
    t_end = time.perf_counter() + repeat_s
    while time.perf_counter() < t_end or len(times) < 20:
        t0 = time.perf_counter()
        radial.solve(scene, cells, **kw)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), len(times)


def fresh_process(scene_name, cells, runs=5):
    code = (f"import time; t0 = time.perf_counter(); import radial; "
            f"r = radial.solve({scene_name!r}, {cells}); print(time.perf_counter() - t0)")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)   # fills the cache
    out = []
    for _ in range(runs):
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
        out.append((time.perf_counter() - t0, float(p.stdout)))
    return statistics.median(o[0] for o in out), statistics.median(o[1] for o in out)


def solve_ivp_baseline(scene, cells):
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
    from test_radial_verification import frictionless_reference
    r = radial.solve(scene, cells)
    t = 0.5 * r.breakdown_time
    t0 = time.perf_counter()
    frictionless_reference(scene, r.theta, t)
    return time.perf_counter() - t0, t


def pure_python(scene_name, cells):
    code = (f"import time, radial; s = radial.load_scene({scene_name!r}).replace(**{{'medium.friction': 0.0}}); "
            f"t0 = time.perf_counter(); radial.solve(s, {cells}); print(time.perf_counter() - t0)")
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    p = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, env=env)
    return float(p.stdout)


def main():
    ap = argparse.ArgumentParser(description="speed of the radial solver")
    ap.add_argument("--scene", default="sand-404")
    ap.add_argument("--cells", type=int, default=200)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--no-python", action="store_true", help="skip the slow pure-Python baseline")
    a = ap.parse_args()
    s = radial.load_scene(a.scene)
    r = radial.solve(s, a.cells)
    med, n = time_solve(s, a.cells)
    fr = s.replace(**{"medium.friction": 0.0, "medium.cohesion": 0.0})
    med_fr, _ = time_solve(fr, a.cells)
    fresh_wall, fresh_inner = fresh_process(a.scene, a.cells)
    ivp, ivp_t = solve_ivp_baseline(fr, a.cells)
    # the solver up to the same time, for a like-for-like ratio with solve_ivp
    fr_t = fr.replace(**{"model.max_time": ivp_t})
    med_fr_t, _ = time_solve(fr_t, a.cells, repeat_s=1.0)
    res = {
        "scene": a.scene, "cells": a.cells, "steps": r.steps, "outcome": r.outcome,
        "solve_median_s": med, "solves_timed": n,
        "ns_per_node_step": med / r.steps / (a.cells + 1) * 1e9,
        "frictionless_solve_median_s": med_fr,
        "fresh_process_wall_s": fresh_wall, "fresh_process_import_and_solve_s": fresh_inner,
        "solve_ivp_frictionless_s": ivp, "radial_frictionless_same_span_s": med_fr_t,
        "speedup_vs_solve_ivp": ivp / med_fr_t,
    }
    if not a.no_python:
        py = pure_python(a.scene, a.cells)
        res["pure_python_frictionless_s"] = py
        res["speedup_vs_pure_python"] = py / med_fr
    if a.json:
        print(json.dumps(res, indent=2))
        return
    print(f"{a.scene}, {a.cells} cells, {r.steps} steps ({r.outcome})")
    print(f"  one solve after warm-up (median of {n}):     {med * 1e3:.3f} ms "
          f"({res['ns_per_node_step']:.1f} ns per node and step)")
    print(f"  frictionless solve:                          {med_fr * 1e3:.3f} ms")
    print(f"  fresh process, warm cache, import + solve:   {fresh_inner:.3f} s "
          f"(whole process {fresh_wall:.3f} s)")
    print(f"  baseline solve_ivp (DOP853) frictionless, same rays, to t = {ivp_t:.4g} s: {ivp:.3f} s "
          f"-> radial {res['speedup_vs_solve_ivp']:.0f}x faster ({med_fr_t * 1e3:.3f} ms)")
    if not a.no_python:
        print(f"  baseline pure Python (NUMBA_DISABLE_JIT=1), frictionless: {py:.2f} s "
              f"-> {res['speedup_vs_pure_python']:.0f}x")


if __name__ == "__main__":
    main()
