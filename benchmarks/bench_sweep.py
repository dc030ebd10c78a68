"""Throughput of radial-only sweeps (issue 7: at least 500 variants per second at 200 cells).

    python benchmarks/bench_sweep.py [--samples 4000]

A Latin hypercube of sand-404 over friction, depth, shear modulus and theta0 (the ranges of
the sensitivity study, docs/studies.md) at 200 cells:
first the same variants one after another in this process (the baseline: radial.solve and
nothing else), then `compare sweep` with its process pool on every core, then with one
worker (in process); variants per second of each, and the pool's speed-up against the baseline.
"""
import argparse
import os
import tempfile
import time
from pathlib import Path

import radial
from compare.sweep import load_spec, run_sweep

SPEC = """
base = "sand-404"
models = ["radial"]
cells = 200
[vary]
"medium.friction" = [0.5, 1.0]
"charge.depth" = [0.06, 0.1]
"medium.shear_modulus" = {{low = 1.55e5, high = 6.2e5, log = true}}
"model.theta_max_deg" = [89.0, 89.9]
[design]
kind = "lhs"
samples = {n}
seed = 1
"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=4000)
    a = ap.parse_args()
    d = Path(tempfile.mkdtemp())
    (d / "bench.toml").write_text(SPEC.format(n=a.samples))
    spec = load_spec(d / "bench.toml")
    radial.solve("sand-404", 200)                        # compile / load the kernel
    t = time.perf_counter()
    for var in spec.variants:
        radial.solve(spec.base.replace(**var), 200)
    base = time.perf_counter() - t
    print(f"cores: {os.cpu_count()}; {a.samples} variants at 200 cells")
    print(f"baseline, radial.solve in a loop: {a.samples / base:.0f} variants/s ({base:.2f} s)")
    for workers in (os.cpu_count(), 1):
        s = run_sweep(spec, d / f"w{workers}", workers=workers, echo=lambda *x: None, progress=False)
        print(f"compare sweep, {workers} worker(s): {s['rate']:.0f} variants/s ({s['wall_time']:.2f} s), "
              f"{s['rate'] * base / a.samples:.2f} x the baseline")


if __name__ == "__main__":
    main()
