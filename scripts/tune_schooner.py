"""Choose Schooner's kinetic fraction alpha so that the final crater radius is near the observed one.

The dome-stage parameters of Schooner are not measured (../shared/data/cratering.md). All but
alpha are fixed in radial/scenes/schooner.toml at values inside the data sheet's ranges; alpha,
the least constrained, is found here by bisection so that the radial model's final
(slope-corrected) crater radius at 200 cells equals the observed apparent radius, 130 m.
The scene ships alpha rounded to two digits.

    python scripts/tune_schooner.py
"""
import radial


def final_radius(scene, alpha, cells=200):
    return radial.solve(scene.replace(**{"charge.kinetic_fraction": alpha}), cells).crater_radius_final


def main():
    s = radial.load_scene("schooner")
    target = s["observed.crater_radius"]
    lo, hi = 0.0, 0.3
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if final_radius(s, mid) < target:
            lo = mid
        else:
            hi = mid
    a = 0.5 * (lo + hi)
    shipped = round(a, 3)
    r = radial.solve(s.replace(**{"charge.kinetic_fraction": shipped}), 200)
    print(f"alpha = {a:.5f} gives R_final = {final_radius(s, a):.2f} m (target {target:g} m)")
    print(f"shipped alpha = {shipped:g}: R+ = {r.crater_radius:.1f} m, R_final = {r.crater_radius_final:.1f} m, "
          f"breakdown {r.breakdown_time:.3f} s, apex velocity {r.apex_velocity:.1f} m/s")


if __name__ == "__main__":
    main()
