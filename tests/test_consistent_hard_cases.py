"""The hard-case suite of tests/test_hard_cases.py (docs/limits.md) for the consistent radial
variant: an outcome word and finite numbers in every case, the known limits, refinement that
converges, and the same bad-input behaviour."""
import subprocess
import sys

import hypothesis
import numpy as np
import pytest

import radial
from radial.scene import SceneError
from test_hard_cases import DRAWS, P1, drawn_scene, finite

SAND = radial.load_scene("sand-404").replace(**{"model.variant": "consistent"})


def refined(scene, key="crater_radius", cells=(50, 100, 200, 400)):
    rs = [finite(radial.solve(scene, n)) for n in cells]
    return np.array([getattr(r, key) for r in rs]), rs


@pytest.mark.parametrize("name", ["sand-404", "sand-230", "schooner"])
def test_converges_in_cells(name):
    """Measured (docs/limits.md, "The consistent radial variant"): from 200 to 800 cells R+ moves
    by 1.1% (sand-404), 1.8% (sand-230), 0.2% (Schooner)."""
    vals, rs = refined(radial.load_scene(name).replace(**{"model.variant": "consistent"}), cells=(200, 400, 800))
    assert all(r.outcome == "ejection" for r in rs)
    assert np.ptp(vals) / vals[-1] < 0.025, vals


def test_points_converge():
    """8 Gauss points a ray (the default) within 2% of 32 (measured: -0.9% sand-404); 2 points
    are 11% off (the test can fail)."""
    R = {q: radial.solve(SAND, 200, points=q).crater_radius for q in (2, 8, 32)}
    assert abs(R[8] / R[32] - 1) < 0.02
    assert abs(R[2] / R[32] - 1) > 0.05


@pytest.mark.parametrize("depth_over_H", [3.0, 10.0])
def test_deep_charge_is_a_camouflet(depth_over_H):
    s = SAND.replace(**{"charge.depth": depth_over_H * SAND["charge.depth"]})
    _, rs = refined(s, "breakdown_time", cells=(50, 100))
    assert all(r.outcome == "camouflet" for r in rs)


def test_strong_medium_throws_nothing():
    for name in ("sand-404", "schooner"):
        s = radial.load_scene(name).replace(**{"model.variant": "consistent"})
        r = finite(radial.solve(s.replace(**{"medium.cohesion": 1e3 * s["charge.cavity_pressure"]
                                              if s["charge.cavity_pressure"] else 1e8,
                                              "medium.shear_modulus": 1e10}), 100))
        assert r.outcome == "camouflet" and r.crater_radius == 0.0


@pytest.mark.parametrize("changes", [
    {"medium.friction": 0.0}, {"medium.friction": 1.5}, {"ambient.pressure": 0.0},
    {"charge.gamma": 1.05}, {"charge.gamma": 5.0 / 3.0}, {"ambient.pressure": P1 / 1e6},
], ids=["k0", "k1.5", "vacuum", "gamma1.05", "gamma5/3", "p1/p2=1e6"])
def test_extremes_end_with_a_word_and_converge(changes):
    vals, rs = refined(SAND.replace(**changes), cells=(50, 100, 200))
    words = {r.outcome for r in rs}
    assert len(words) == 1
    if words == {"ejection"}:
        assert abs(vals[1] / vals[2] - 1) < 0.02


def test_known_limits_of_the_gas_and_the_ambient():
    vac = radial.solve(SAND.replace(**{"ambient.pressure": 0.0}), 100).crater_radius
    far = radial.solve(SAND.replace(**{"ambient.pressure": P1 / 1e6}), 100).crater_radius
    assert far == pytest.approx(vac, rel=1e-4)


def test_a_bad_variant_is_refused_with_the_key_and_the_choices(tmp_path):
    with pytest.raises(SceneError, match=r"model\.variant.*'paper', 'consistent'"):
        SAND.replace(**{"model.variant": "consistant"})
    f = tmp_path / "bad.toml"
    f.write_text(radial.load_scene("sand-404").to_toml().replace('variant = "paper"', 'variant = "best"'))
    assert 'variant = "best"' in f.read_text()
    p = subprocess.run([sys.executable, "-m", "compare.cli", "run", str(f), "--only", "radial",
                        "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert p.returncode == 2 and "model.variant" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "o").exists()


@hypothesis.settings(max_examples=40, deadline=None, derandomize=True,
                     suppress_health_check=list(hypothesis.HealthCheck))
@hypothesis.given(**DRAWS)
def test_every_draw_ends_with_a_word_and_finite_numbers(**draw):
    r = finite(radial.solve(drawn_scene(SAND, **draw), 40, max_steps=50_000))
    assert r.steps <= 50_000
