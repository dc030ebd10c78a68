"""The figures that docs/performance.md ("Anderson acceleration") quotes from the situations of
tests/test_fem2d_anderson.py, measured and printed (the tests assert bounds on them):

    python benchmarks/anderson_figures.py [--skip-schooner]

- the linear fixed-point problem: iterations to 1e-12 plain, at depth 5 and at depth 12;
- twenty steps of Schooner's coarse dome stage (dt = 2 ms) plain and at Setup.anderson: the
  iterations of each and how far apart the end states are (velocity against its largest,
  cavity pressure relative).
"""
import argparse
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests"))
import test_fem2d_anderson as t  # noqa: E402  (the tests' own situations)
from fem2d.stepper import Setup  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-schooner", action="store_true")
    a = ap.parse_args(argv)
    A, b, K0 = t._linear_problem()
    rho = max(abs(np.linalg.eigvals(np.eye(b.size) - np.linalg.solve(K0, A))))
    its = {d: t._iterate(A, b, K0, d, 6, iters=1000)[1] for d in (0, 5, 12)}
    print(f"linear problem (n = {b.size}, plain rate {rho:.3f}): iterations to 1e-12: "
          f"plain {its[0]}, depth 5 {its[5]}, depth 12 {its[12]}")
    if a.skip_schooner:
        return
    plain, fast = t._dome_simulation(0), t._dome_simulation(Setup.anderson)
    n = {0: 0, 1: 0}
    for _ in range(20):
        for i, sim in enumerate((plain, fast)):
            n[i] += sim.step(2e-3)["iterations"]
    va, vb = plain.state.v, fast.state.v
    print(f"Schooner coarse, 20 steps of 2 ms: iterations plain {n[0]}, depth {Setup.anderson} {n[1]}; "
          f"end states apart: velocity {np.abs(va - vb).max() / np.abs(va).max():.2g} of its largest, "
          f"cavity pressure {abs(plain.state.p1 / fast.state.p1 - 1):.2g}")


if __name__ == "__main__":
    main()
