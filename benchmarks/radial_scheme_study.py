"""The choices of the radial scheme, measured: grid kind, numerical viscosity, Courant number.

    python benchmarks/radial_scheme_study.py          # about two minutes

1. R+ at 200 cells against 6400 cells, for the wave-adapted and the uniform grid and
   visc = 0, 0.05, 0.1 (sand-404 and schooner);
2. monotone convergence: R+ from 100 to 1600 cells with and without viscosity;
3. the largest stable Courant number for each viscosity (sand-404, 6400 cells, first 2 ms:
   unstable runs show grid-scale noise in v0 above 1e-3 m/s).
"""
import numpy as np

import radial


def main():
    print("## 1. R+ error at 200 cells against 6400 cells (same grid kind and viscosity)")
    print("| scene | grid | visc | R+(200) [m] | R+(6400) [m] | error |")
    print("|---|---|---|---|---|---|")
    for name in ("sand-404", "schooner"):
        for grid in ("wave", "uniform"):
            for visc in (0.0, 0.05, 0.1):
                kw = dict(grid=grid, visc=visc, cfl=0.65)
                a = radial.solve(name, 200, **kw).crater_radius
                b = radial.solve(name, 6400, **kw).crater_radius
                print(f"| {name} | {grid} | {visc:g} | {a:.5g} | {b:.5g} | {100 * (a / b - 1):+.3f}% |")
    print("\n## 2. R+ [m] of sand-404 from 100 to 1600 cells (wave grid)")
    cells = (100, 200, 400, 800, 1600)
    print("| visc | " + " | ".join(map(str, cells)) + " | monotone |")
    print("|---|" + "---|" * len(cells) + "---|")
    for visc in (0.0, 0.05):
        R = np.array([radial.solve("sand-404", c, visc=visc).crater_radius for c in cells])
        print(f"| {visc:g} | " + " | ".join(f"{x:.6f}" for x in R) + f" | {bool(np.all(np.diff(R) < 0))} |")
    print("\n## 3. stability: sand-404, 6400 cells, 2 ms")
    s = radial.load_scene("sand-404").replace(**{"model.max_time": 0.002})
    cfls = (0.7, 0.8, 0.85, 0.9, 0.95)
    print("| visc | " + " | ".join(f"cfl {c}" for c in cfls) + " | solve() allows |")
    print("|---|" + "---|" * len(cfls) + "---|")
    import radial.solver as rs
    limit = rs.cfl_limit
    rs.cfl_limit = lambda visc: 1.0           # measure past the limit that solve() enforces
    for visc in (0.0, 0.05, 0.1, 0.15):
        row = []
        for c in cfls:
            r = radial.solve(s, 6400, visc=visc, cfl=c, frame_times=[0.0019])
            v = r.frames[-1][1]["v0"] if r.frames else None
            ok = v is not None and np.max(np.abs(v[2:] - 2 * v[1:-1] + v[:-2])) < 1e-3
            row.append(("stable" if ok else "UNSTABLE") + (" (refused)" if c > limit(visc) else ""))
        print(f"| {visc:g} | " + " | ".join(row) + f" | limit {limit(visc):.3f}")
    rs.cfl_limit = limit


if __name__ == "__main__":
    main()
