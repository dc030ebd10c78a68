"""The energy-consistent radial variant (model.variant = "consistent", docs/theory.md): its
energy budget, the sign of friction's effect, the thin-shell limit where it must agree with the
paper's equations, and the paper variant left as it was."""
import numpy as np
import pytest

import radial


def consistent(name, **kw):
    return radial.load_scene(name).replace(**{"model.variant": "consistent", **kw})


def budget(res):
    h = res.history
    lhs = h["gas_work"] - h["ambient_work"]
    ke = h["field_kinetic_energy"] - h["field_kinetic_energy"][0]
    rhs = ke + h["gravity_energy"] + h["shear_elastic_energy"] + h["plastic_dissipation"]
    return h, float(np.max(np.abs(lhs - rhs)) / np.max(np.abs(lhs)))


def test_energy_budget_closes_with_every_term_of_the_right_sign():
    res = radial.solve(consistent("sand-404"), 200, history=True)
    assert res.outcome == "ejection"
    h, err = budget(res)
    assert err < 1e-4
    assert np.all(h["gas_work"] >= 0) and h["gas_work"][-1] > 0
    assert np.all(h["shear_elastic_energy"] >= 0)
    # the plastic work never decreases by more than round-off of the trapezoidal count
    assert np.all(np.diff(h["plastic_dissipation"]) >= -1e-5 * h["plastic_dissipation"][-1])
    assert h["plastic_dissipation"][-1] > 0.1 * h["gas_work"][-1]


def test_energy_error_falls_with_the_step():
    errs = [budget(radial.solve(consistent("sand-404"), 100, history=True, cfl=c, motion=m))[1]
            for c, m in ((0.75, 0.003), (0.1, 0.0003))]
    assert errs[1] < errs[0] / 10


@pytest.mark.parametrize("name", ["sand-404", "schooner"])
@pytest.mark.parametrize("theta0", [85.0, 89.5, 89.9])
def test_friction_never_enlarges_the_crater(name, theta0):
    sc = consistent(name, **{"model.theta_max_deg": theta0})
    with_f = radial.solve(sc, 100)
    without = radial.solve(sc.replace(**{"medium.friction": 0.0, "medium.cohesion": 0.0}), 100)
    assert without.outcome == "ejection"
    assert with_f.crater_radius <= without.crater_radius


def test_thin_shell_frictionless_limit_is_the_papers():
    """For a thin shell the field's inertia is the point mass's (C1) and the two variants'
    equations coincide: the breakdown times converge as the shell thins."""
    diffs = []
    for frac in (0.6, 0.8, 0.9):
        kw = {"charge.cavity_radius": frac * 0.078, "charge.charge_radius": frac * 0.078,
              "medium.friction": 0.0, "medium.cohesion": 0.0, "ambient.gravity": 0.0,
              "model.theta_max_deg": 30.0}
        base = radial.load_scene("sand-404").replace(**kw)
        tp = radial.solve(base, 100).breakdown_time
        tc = radial.solve(base.replace(**{"model.variant": "consistent"}), 100).breakdown_time
        diffs.append(abs(tc / tp - 1))
    assert diffs[2] < diffs[1] < diffs[0]
    assert diffs[2] < 0.05


def test_the_paper_variant_is_the_default_and_unchanged():
    sc = radial.load_scene("sand-404")
    assert sc["model.variant"] == "paper"
    a = radial.solve(sc, 200)
    b = radial.solve(sc.replace(**{"model.variant": "paper"}), 200)
    c = radial.solve(consistent("sand-404"), 200)
    assert a.crater_radius == b.crater_radius
    assert abs(c.crater_radius / a.crater_radius - 1) > 0.05
