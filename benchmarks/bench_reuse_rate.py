"""The modified Newton's `Setup.reuse_rate` (keep the factorised tangent while the residual falls
by this factor an iteration; fem2d.solve(..., reuse_rate=...), the presets' 0.5 or 0.85) raised, so that fewer factorisations are made at
the price of more iterations: Schooner's wall time, work and answer at each rate, one run each
in a fresh process (docs/performance.md, "What was tried").

    taskset -c 1 python benchmarks/bench_reuse_rate.py [--rates 0.5,0.7,0.85] [--resolution coarse]
                                                       [--scene schooner]
"""
import argparse
import json
import subprocess
import sys

RUN = """
import json, time, fem2d
t = time.perf_counter()
r = fem2d.solve(%r, %r, progress=False, reuse_rate=%r)
h = r.history
print(json.dumps(dict(wall=time.perf_counter() - t, steps=len(h["time"]) - 1, newton=int(sum(h["newton"])),
                      factorisations=int(sum(h["factorisations"])), R=r.crater_radius, R_final=r.crater_radius_final,
                      breakdown=r.breakdown_time)))
"""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rates", default="0.5,0.7,0.85")
    ap.add_argument("--resolution", default="coarse")
    ap.add_argument("--scene", default="schooner")
    a = ap.parse_args(argv)
    print("| reuse_rate | wall [s] | ratio | steps | Newton | factorisations | R+ [m] | R_final [m] | breakdown [s] |")
    print("|---|---|---|---|---|---|---|---|---|")
    base = None
    for rate in (float(x) for x in a.rates.split(",")):
        out = subprocess.run([sys.executable, "-c", RUN % (a.scene, a.resolution, rate)], capture_output=True, text=True,
                             check=True).stdout.strip().splitlines()[-1]
        d = json.loads(out)
        base = base or d["wall"]
        print(f"| {rate:g} | {d['wall']:.1f} | {d['wall'] / base:.2f} | {d['steps']} | {d['newton']} | "
              f"{d['factorisations']} | {d['R']:.6g} | {d['R_final']:.6g} | {d['breakdown']:.5g} |", flush=True)


if __name__ == "__main__":
    main()
