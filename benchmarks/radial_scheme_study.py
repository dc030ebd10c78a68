"""The choices of the radial scheme, measured: grid kind, numerical viscosity, Courant number.

    python benchmarks/radial_scheme_study.py          # about two minutes

Tables 1 to 3 measure the viscosity alone (hyper = 0), table 4 the grid-scale viscosity.

1. R+ at 200 cells against 6400 cells, for the wave-adapted and the uniform grid and
   visc = 0, 0.05, 0.1 (sand-404 and schooner);
2. monotone convergence: R+ from 100 to 1600 cells with and without viscosity;
3. the largest stable Courant number for each viscosity (sand-404, 6400 cells, first 2 ms:
   unstable runs show grid-scale noise in v0 above 1e-3 m/s);
4. grid-scale noise in plastic flow (Schooner, 200 to 6400 cells) against the grid-scale
   viscosity `hyper`: the excess total variation of v0 at breakdown, (TV - range) / range, and
   the count of its extrema; and the cost of `hyper` in R+ at 200 cells.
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
                kw = dict(grid=grid, visc=visc, cfl=0.65, hyper=0.0)
                a = radial.solve(name, 200, **kw).crater_radius
                b = radial.solve(name, 6400, **kw).crater_radius
                print(f"| {name} | {grid} | {visc:g} | {a:.5g} | {b:.5g} | {100 * (a / b - 1):+.3f}% |")
    print("\n## 2. R+ [m] of sand-404 from 100 to 1600 cells (wave grid)")
    cells = (100, 200, 400, 800, 1600)
    print("| visc | " + " | ".join(map(str, cells)) + " | monotone |")
    print("|---|" + "---|" * len(cells) + "---|")
    for visc in (0.0, 0.05):
        R = np.array([radial.solve("sand-404", c, visc=visc, hyper=0.0).crater_radius for c in cells])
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
            r = radial.solve(s, 6400, visc=visc, cfl=c, hyper=0.0, frame_times=[0.0019])
            v = r.frames[-1][1]["v0"] if r.frames else None
            ok = v is not None and np.max(np.abs(v[2:] - 2 * v[1:-1] + v[:-2])) < 1e-3
            row.append(("stable" if ok else "UNSTABLE") + (" (refused)" if c > limit(visc) else ""))
        print(f"| {visc:g} | " + " | ".join(row) + f" | limit {limit(visc):.3f}")
    print("\n## 3b. the same with the grid-scale viscosity (visc 0.05)")
    print("| hyper | " + " | ".join(f"cfl {c}" for c in cfls) + " |")
    print("|---|" + "---|" * len(cfls))
    for hyper in (0.0, 0.6, 2.0):
        row = []
        for c in cfls:
            r = radial.solve(s, 6400, visc=0.05, hyper=hyper, cfl=c, frame_times=[0.0019])
            v = r.frames[-1][1]["v0"] if r.frames else None
            ok = v is not None and np.max(np.abs(v[2:] - 2 * v[1:-1] + v[:-2])) < 1e-3
            row.append("stable" if ok else "UNSTABLE")
        print(f"| hyper {hyper:g} | " + " | ".join(row) + " |")
    rs.cfl_limit = limit
    print("\n## 4. grid-scale noise at breakdown: excess total variation of v0 (extrema), R+ [m]")
    cells = (200, 800, 1600, 3200, 6400)
    for name in ("schooner", "sand-404"):
        print(f"\n{name}\n\n| hyper | " + " | ".join(f"{c} cells" for c in cells) + " |")
        print("|---|" + "---|" * len(cells))
        for hyper in (0.0, 0.1, 0.2, 0.3, 0.6, 1.0):
            row = []
            for c in cells:
                r = radial.solve(name, c, hyper=hyper)
                v = r.state["v0"]
                dv = np.diff(v)
                tv = (np.sum(np.abs(dv)) - np.ptp(v)) / np.ptp(v)
                ext = int(np.sum(np.diff(np.sign(dv)) != 0))
                row.append(f"{tv:.4f} ({ext}), {r.crater_radius:.6g}")
            print(f"| {hyper:g} | " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
