"""Scenes: shipped ones load with provenance for every number; bad files give clear messages."""
import math

import pytest

import radial
from radial.scene import SCHEMA, SceneError, load_scene, scene_names

SHIPPED = ["sand-404", "sand-230", "schooner", "sedan", "pre-schooner-2", "teapot-ess", "jangle-uncle", "chagan"]


def test_shipped_scenes_exist():
    assert set(SHIPPED) <= set(scene_names())


@pytest.mark.parametrize("name", SHIPPED)
def test_every_number_has_a_source(name):
    import tomllib
    s = load_scene(name)
    raw = tomllib.loads(open(s.path, encoding="utf-8").read())
    given = [f"{sec}.{k}" for sec, tab in raw.items() if isinstance(tab, dict) and sec != "source" for k in tab]
    missing = [k for k in given if k not in s.source]
    assert not missing, f"{name}: no [source] entry for {missing}"
    assert "scene" in s.source


@pytest.mark.parametrize("name", SHIPPED)
def test_toml_round_trip(name, tmp_path):
    s = load_scene(name)
    p = tmp_path / "s.toml"
    p.write_text(s.to_toml())
    assert load_scene(p).values == s.values


def write(tmp_path, text):
    p = tmp_path / "scene.toml"
    p.write_text(text)
    return p


BASE = open(radial.scene.shipped_scene_path("sand-404"), encoding="utf-8").read()


def bad(tmp_path, old, new):
    assert old in BASE
    return write(tmp_path, BASE.replace(old, new, 1))


@pytest.mark.parametrize("old,new,words", [
    ("depth = 0.078 ", "# no depth ", ["charge.depth", "missing"]),
    ("friction = 0.78 ", "frictoin = 0.78 ", ["medium.frictoin", "medium.friction"]),
    ("density = 1520.0 ", 'density = "heavy" ', ["medium.density", "heavy", "number"]),
    ("density = 1520.0 ", "density = nan ", ["medium.density", "nan", "finite"]),
    ("density = 1520.0 ", "density = inf ", ["medium.density", "inf", "finite"]),
    ("density = 1520.0 ", "density = -1.0 ", ["medium.density", "-1.0", "> 0"]),
    ("shear_modulus = 3.1e5 ", "shear_modulus = 0.0 ", ["medium.shear_modulus", "> 0"]),
    ("depth = 0.078 ", "depth = 0.02 ", ["charge.cavity_radius", "charge.depth"]),
    ("theta_max_deg = 89.5 ", "theta_max_deg = 90.0 ", ["model.theta_max_deg", "< 90"]),
    ("breakdown_rise = 0.5 ", "breakdown_rise = 0.0 ", ["model.breakdown_rise", "> 0"]),
    ("breakdown_rise = 0.5 ", "breakdown_rise = 2.5 ", ["model.breakdown_rise", "<= 2"]),
    ("gas_fraction = 0.0 ", "gas_fraction = 0.1 ", ["gas_fraction", "cavity_pressure"]),
])
def test_bad_values_name_file_key_and_rule(tmp_path, old, new, words):
    p = bad(tmp_path, old, new)
    with pytest.raises(SceneError) as e:
        load_scene(p)
    msg = str(e.value)
    assert str(p) in msg
    for w in words:
        assert w in msg, (w, msg)


def test_unknown_table_and_nested_key(tmp_path):
    with pytest.raises(SceneError, match=r"unknown table \[mediumm\]"):
        load_scene(write(tmp_path, BASE + "\n[mediumm]\nx = 1\n"))


def test_not_toml_and_unreadable(tmp_path):
    with pytest.raises(SceneError, match="not valid TOML"):
        load_scene(write(tmp_path, "name = [unclosed"))
    p = tmp_path / "bin.toml"
    p.write_bytes(b"\xff\xfe\x00\x01")
    with pytest.raises(SceneError, match="not a text"):
        load_scene(p)
    d = tmp_path / "adir.toml"
    d.mkdir()
    with pytest.raises(SceneError, match="cannot read"):
        load_scene(d)


def test_unknown_scene_name_suggests():
    with pytest.raises(SceneError, match="Did you mean 'schooner'"):
        load_scene("schooer")


def test_replace_validates():
    s = load_scene("sand-404")
    assert s.replace(**{"medium.friction": 0.5})["medium.friction"] == 0.5
    with pytest.raises(SceneError, match="medium.friction"):
        s.replace(**{"medium.friction": -1})
    with pytest.raises(SceneError, match="unknown key 'medium.fricton'.*medium.friction"):
        s.replace(**{"medium.fricton": 0.5})


def test_energy_and_gas_fraction_give_the_cavity_pressure():
    """Without charge.cavity_pressure, p1(0) is the internal energy beta E of an ideal gas
    filling the sphere of radius r1 (READING.md, section 4): p1 = 3 (gamma - 1) beta E /
    (4 pi r1^3), written here. The history's first row is the state at t = 0, before any
    expansion, so it must hold to round-off; a wrong factor (gamma instead of gamma - 1, the
    OCR's gamma - 4, a missing beta) fails. The gas then holds beta E in the cavity's whole sphere; after the one step it
    has expanded: lower."""
    s = load_scene("schooner")
    E, beta, g, r1 = s["charge.energy"], s["charge.gas_fraction"], s["charge.gamma"], s["charge.cavity_radius"]
    assert s["charge.cavity_pressure"] is None and 0 < beta < 1 and E > 0
    p1 = 3 * (g - 1) * beta * E / (4 * math.pi * r1 ** 3)
    r = radial.solve(s, 20, max_steps=1, history=True)
    h = r.history
    assert r.outcome == "step_limit" and r.steps == 1
    assert h["time"][0] == 0.0
    assert h["cavity_pressure"][0] == pytest.approx(p1, rel=1e-12)
    assert h["cavity_volume"][0] == pytest.approx(4 / 3 * math.pi * r1 ** 3, rel=1e-12)   # the whole sphere
    assert h["gas_energy"][0] == pytest.approx(beta * E, rel=1e-12)                      # holds beta E
    assert r.cavity_pressure < p1


def test_scene_format_doc_lists_every_key():
    import pathlib
    doc = pathlib.Path(__file__).parents[1] / "docs" / "scene-format.md"
    text = doc.read_text()
    for k in SCHEMA:
        assert f"`{k.dotted}`" in text, k.dotted
