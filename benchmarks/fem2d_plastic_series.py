"""Hill and Coulomb cavity benchmarks (fem2d.verify) on a series of meshes (docs/verification.md).

    python benchmarks/fem2d_plastic_series.py [--meshes 12x24,16x32,...]    # about 3 minutes with pypardiso

Each line: the annulus mesh (n_r x n_theta), the DOFs, the relative error of the wall
displacement against the closed forms (Hill, k = 0; Coulomb, k = 0.3) and the wall time."""
import argparse
import time

import fem2d.verify as verify

SERIES = "12x24,16x32,20x40,24x48,32x64,40x80,48x96,64x128"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", default=SERIES, help=f"n_r x n_theta, comma-separated (default {SERIES})")
    args = ap.parse_args(argv)
    for text in args.meshes.split(","):
        n_r, n_theta = (int(x) for x in text.lower().split("x"))
        t0 = time.perf_counter()
        hill = verify.hill((n_r, n_theta))[0]
        coulomb = verify.coulomb((n_r, n_theta))[0]
        print(n_r, n_theta, hill["dofs"], "hill %.3e" % (hill["value"] / hill["reference"] - 1),
              "coulomb %.3e" % (coulomb["value"] / coulomb["reference"] - 1), "%.0fs" % (time.perf_counter() - t0),
              flush=True)


if __name__ == "__main__":
    main()
