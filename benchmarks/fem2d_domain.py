"""How far the fixed far boundary of the dome runs must be: crater radius and breakdown time of
the finite-element reference with the far circle at 6, 8, 10 and 12 H (coarse mesh).

    python benchmarks/fem2d_domain.py [scene ...]        # a few minutes per scene
"""
import sys

import fem2d.dome as D


def main(names):
    print("| scene | far / H | R+ [m] | R_final [m] | breakdown [s] | change of R+ vs the largest | DOFs | wall [s] |")
    print("|---|---|---|---|---|---|---|---|")
    for name in names:
        rows = []
        for far in (6.0, 8.0, 10.0, 12.0):
            r = D.solve(name, "coarse", far=far, progress=False)
            rows.append((far, r))
        ref = rows[-1][1].crater_radius
        for far, r in rows:
            print(f"| {name} | {far:g} | {r.crater_radius:.5g} | {r.crater_radius_final:.5g} | {r.breakdown_time:.5g} | "
                  f"{100 * (r.crater_radius / ref - 1):+.2f}% | {r.dofs} | {r.wall_time:.0f} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:] or ["sand-404", "schooner"])
