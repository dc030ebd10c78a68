"""Issue 15: the consistent radial variant beside the paper variant on the shipped scenes (R+,
breakdown time, steps, wall time, the smallest step of the plastic work, the frictionless R+),
then the energy budget of sand-404 against the time step.

    python scripts/consistent_check.py
"""
import time

import numpy as np

import radial


def budget_error(r):
    h = r.history
    lhs = h["gas_work"] - h["ambient_work"]
    ke = h["field_kinetic_energy"] - h["field_kinetic_energy"][0]
    rhs = ke + h["gravity_energy"] + h["shear_elastic_energy"] + h["plastic_dissipation"]
    return float(np.max(np.abs(lhs - rhs)) / np.max(np.abs(lhs)))


for name in ("sand-404", "sand-230", "schooner", "sedan"):
    sc = radial.load_scene(name)
    print(name)
    for v in ("paper", "consistent"):
        x = sc.replace(**{"model.variant": v})
        radial.solve(x, 200)
        t = time.perf_counter()
        r = radial.solve(x, 200)
        w = time.perf_counter() - t
        d = np.diff(radial.solve(x, 200, history=True).history["plastic_dissipation"])
        r0 = radial.solve(x.replace(**{"medium.friction": 0.0, "medium.cohesion": 0.0}), 200)
        print(f"  {v}: {r.outcome} R+ {r.crater_radius:.4g} tb {r.breakdown_time:.4g} steps {r.steps} "
              f"{w * 1e3:.1f} ms, smallest step of the plastic work {d.min():.2e} J, frictionless R+ "
              f"{r0.crater_radius:.4g}")
sc = radial.load_scene("sand-404").replace(**{"model.variant": "consistent"})
for cells in (100, 200):
    for cfl, mo in ((0.75, 0.003), (0.3, 0.001), (0.1, 0.0003)):
        r = radial.solve(sc, cells, history=True, cfl=cfl, motion=mo)
        print(f"sand-404 consistent, {cells} cells, cfl {cfl}, motion {mo}: R+ {r.crater_radius:.4g}, "
              f"{r.steps} steps, energy budget error {budget_error(r):.2e}")
