"""The radial model's verification numbers for docs/verification.md.

    python benchmarks/radial_verification.py            # about half a minute

1. frictionless: apex rise at a fixed time against scipy's solve_ivp on the same rays;
2. energy: gas work - ambient work against the kinetic energy (g = 0, k = c = 0); the gap to
   the energy of the implied field v_r = Q / r^2;
3. the energy budget with friction and gravity, and the two measures of friction;
4. convergence of R+ in the number of cells, with the observed order, for the shipped scenes;
5. facts of the model quoted in docs/theory.md.
"""
import math
import os
import sys

import numpy as np

import radial

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
from test_radial_verification import frictionless_reference  # noqa: E402


def main():
    s = radial.load_scene("sand-404")
    fr = s.replace(**{"medium.friction": 0.0, "medium.cohesion": 0.0})
    print("## 1. frictionless sand-404 against solve_ivp (DOP853, rtol 1e-11), apex rise at t = 10 ms")
    print("| grid | cells | rise [m] | solve_ivp [m] | rel. difference |")
    print("|---|---|---|---|---|")
    for grid in ("wave", "uniform"):
        for n in (50, 200):
            r = radial.solve(fr, n, grid=grid, profiles=True, profile_rises=(), profile_times=[0.01])
            ref = frictionless_reference(fr, r.theta, 0.01)
            print(f"| {grid} | {n} | {r.profiles[-1].rise:.8f} | {ref:.8f} | {r.profiles[-1].rise / ref - 1:+.2e} |")

    print("\n## 2. energy, frictionless and weightless sand-404, 200 cells, at breakdown")
    print("| theta0 [deg] | gas - ambient work [J] | sum m v0^2/2 [J] | rel. difference | field energy / model energy |")
    print("|---|---|---|---|---|")
    for th in (85.0, s["model.theta_max_deg"]):
        w = fr.replace(**{"ambient.gravity": 0.0, "model.theta_max_deg": th})
        h = radial.solve(w, 200, history=True).history
        work = h["gas_work"][-1] - h["ambient_work"][-1]
        ke = h["kinetic_energy"][-1]
        print(f"| {th:g} | {work:.6f} | {ke:.6f} | {ke / work - 1:+.2e} | {h['field_kinetic_energy'][-1] / ke:.4f} |")

    print("\n## 3. energy budget with friction and gravity, 200 cells, at breakdown")
    print("| scene | gas - ambient [J] | kinetic change | gravity | work against inter-ray forces | closes to | "
          "its minimum | friction work (min / end) | plastic dissipation |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in ("sand-404", "sand-230", "schooner", "sedan", "pre-schooner-2"):
        h = radial.solve(name, 200, history=True).history
        lhs = h["gas_work"] - h["ambient_work"]
        rhs = h["kinetic_energy"] - h["kinetic_energy"][0] + h["gravity_energy"] + h["tangential_force_work"]
        err = np.max(np.abs(lhs - rhs)) / lhs[-1]
        print(f"| {name} | {lhs[-1]:.4g} | {h['kinetic_energy'][-1] - h['kinetic_energy'][0]:.4g} | "
              f"{h['gravity_energy'][-1]:.4g} | {h['tangential_force_work'][-1]:.4g} | {err:.1e} | "
              f"{h['tangential_force_work'].min():.3g} | {h['friction_work'].min():.3g} / "
              f"{h['friction_work'][-1]:.4g} | {h['plastic_dissipation'][-1]:.4g} |")

    print("\n## 4. convergence of R+ in cells (finest: 6400 cells)")
    cells = [25, 50, 100, 200, 400, 800, 1600, 3200, 6400]
    print("| scene | " + " | ".join(str(c) for c in cells) + " | observed order (50-400) | N=200 vs finest |")
    print("|---|" + "---|" * len(cells) + "---|---|")
    for name in ("sand-404", "sand-230", "schooner", "sedan", "pre-schooner-2"):
        R = np.array([radial.solve(name, c).crater_radius for c in cells])
        err = np.abs(R[:-1] / R[-1] - 1)
        sel = slice(1, 5)
        p = -np.polyfit(np.log(np.array(cells[sel])), np.log(np.maximum(err[sel], 1e-12)), 1)[0]
        print(f"| {name} | " + " | ".join(f"{x:.5g}" for x in R) + f" | {p:.2f} | {100 * (R[3] / R[-1] - 1):+.3f}% |")


    print("\n## 5. facts of the model (docs/theory.md)")
    r = radial.solve("sand-404", 200, frame_times=[0.003])
    f = r.frames[0][1]
    S = f["r1"] ** 2 + f["r1"] * f["r2"] + f["r2"] ** 2
    opposite = np.mean(np.sign(np.diff(S * f["v0"])) != np.sign(np.diff(f["v0"])))
    print(f"- sand-404 at 3 ms: dQ/dtheta and dv0/dtheta have opposite signs on {100 * opposite:.0f}% of the half nodes")
    for name in ("schooner", "sedan", "pre-schooner-2"):
        sc = radial.load_scene(name)
        h = radial.solve(sc, 200, history=True).history
        E, al, th0 = sc["charge.energy"], sc["charge.kinetic_fraction"], math.radians(sc["model.theta_max_deg"])
        print(f"- {name}: initial field energy / (alpha E (1 - cos theta0) / 2) = "
              f"{h['field_kinetic_energy'][0] / (al * E * (1 - math.cos(th0)) / 2):.4f}")
    for name in ("sand-404", "sand-230", "schooner", "sedan", "pre-schooner-2"):
        r = radial.solve(name, 200)
        print(f"- {name}: smallest r1 / r1(0) at breakdown {r.state['r1'].min() / r.scene['charge.cavity_radius']:.4f}"
              f", largest {r.state['r1'].max() / r.scene['charge.cavity_radius']:.3f}")


if __name__ == "__main__":
    main()
