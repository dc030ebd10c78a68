"""Speed of the consistent radial variant against the paper variant, measured in the same run
(median of 7 solves after one untimed, 200 cells), with the error of each against the finest
answer of its own variant (800 cells, 32 points for the consistent one).

    python scripts/consistent_speed.py
"""
import radial
from compare.timing import median_wall

for name in ("sand-404", "sand-230", "schooner", "sedan"):
    base = radial.load_scene(name)
    row = [name]
    for v, kw, fine in (("paper", {}, {}), ("consistent", {}, {"points": 32}),
                        ("consistent", {"points": 4}, {"points": 32})):
        sc = base.replace(**{"model.variant": v})
        radial.solve(sc, 200, **kw)
        w = median_wall(lambda: radial.solve(sc, 200, **kw), 7)
        r = radial.solve(sc, 200, **kw)
        ref = radial.solve(sc, 800, **fine)
        err = (r.crater_radius / ref.crater_radius - 1) if ref.crater_radius else float("nan")
        row.append(f"{v}{kw.get('points', '')}: {w * 1e3:.2f} ms, {r.steps} steps, R+ {r.crater_radius:.4g} "
                   f"({err:+.2%} vs 800 cells)")
    print(" | ".join(row), flush=True)
