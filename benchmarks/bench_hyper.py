"""The cost of the grid-scale viscosity `hyper` (docs/theory.md) in one solve of sand-404 at 200
cells: 1.5 s of solves with hyper = 0 and with the default, alternating, three times, in one
process; the mean time of a solve [ms] of each round.

    taskset -c 1 python benchmarks/bench_hyper.py
"""
import time

import radial


def main():
    s = radial.load_scene("sand-404")
    default = radial.solve.__kwdefaults__["hyper"]
    for h in (0.0, default):
        radial.solve(s, 200, hyper=h)                     # compile / load
    res = {0.0: [], default: []}
    for _ in range(3):
        for h in res:
            t = time.perf_counter()
            n = 0
            while time.perf_counter() - t < 1.5:
                radial.solve(s, 200, hyper=h)
                n += 1
            res[h].append((time.perf_counter() - t) / n * 1e3)
    for h, v in res.items():
        print(f"hyper = {h:g}: " + ", ".join(f"{x:.3f}" for x in v) + " ms")


if __name__ == "__main__":
    main()
