"""`compare decompose`: the chain of fem2d's switches from the reference to the radial model.

CI's part: the bookkeeping against a stand-in fem2d.solve whose R+ is known for every set of
switches (parts, sums, failed links, no crater, Ctrl-C, the output policy), and the real
chain of sand-404 on a mesh one step coarser than the coarse preset (XCOARSE of
tests/test_fem2d_hard_cases.py, about half a minute for its seven fem2d runs)."""
import csv
import inspect
import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import fem2d
import radial
from compare.cli import main
from compare.decompose import SWITCHES, TOLERANCE_PP, chain, run_decompose
from compare.outputs import MARKER
from radial.problem import Profile
from test_outputs import one_line_error, read_only, snapshot

SAND = radial.load_scene("sand-404")
H = SAND["charge.depth"]
THETA0 = SAND["model.theta_max_deg"]
XCOARSE = dict(n_up=12, n_down=4, growth=1.44 ** 2)

# the switches of the chain, link by link, written out (not taken from compare.decompose)
CHAIN_SWITCHES = [
    dict(kinematics="free", deviator="full", cone=None, overburden=True, initial="field"),
    dict(kinematics="radial", deviator="full", cone=None, overburden=True, initial="field"),
    dict(kinematics="radial", deviator="ray-shear", cone=None, overburden=True, initial="field"),
    dict(kinematics="radial", deviator="ray-shear", cone=THETA0, overburden=True, initial="field"),
    dict(kinematics="radial", deviator="ray-shear", cone=THETA0, overburden=False, initial="field"),
    dict(kinematics="radial", deviator="ray-shear", cone=THETA0, overburden=False, initial="point-mass"),
]
CONSISTENT_FEM = dict(kinematics="radial", deviator="full", cone=THETA0, overburden=True, initial="field")

# the stand-in's R+ [m]: 0.1 for the full continuum, times a factor for each switch turned on
FACTORS = {("kinematics", "radial"): 1.10, ("deviator", "ray-shear"): 0.95, ("cone", THETA0): 1.02,
           ("overburden", False): 1.05, ("initial", "point-mass"): 0.98}


def stand_in_radius(sw):
    r = 0.1
    for (k, v), f in FACTORS.items():
        if sw[k] == v:
            r *= f
    return r


def surface(rise, extent, n=60):
    x = np.linspace(0.0, 2 * extent, n)
    return x, rise * np.clip(1 - (x / extent) ** 2, 0.0, None)


class StandIn:
    """fem2d.solve with its switches: R+ from stand_in_radius, a parabolic dome whose extent is
    R+; `fail` maps a switch setting (key, value), or a whole set of switches (a dict's items
    as a frozenset), to an exception or an outcome word; every call recorded."""

    def __init__(self, fail=None, no_crater=None):
        self.calls, self.fail, self.no_crater, self.meshes = [], fail or {}, no_crater or {}, []

    def __call__(self, scene, resolution="coarse", *, profile_rises=(1 / 6, 1 / 3, 1 / 2), profile_times=(),
                 frame_times=(), progress=None, kinematics="free", deviator="full", cone=None, overburden=True,
                 initial="field", mesh=None):
        sw = dict(kinematics=kinematics, deviator=deviator, cone=cone, overburden=overburden, initial=initial)
        self.calls.append(sw)
        self.meshes.append(mesh)
        outcome = "ejection"
        for cond, what in self.fail.items():
            if (cond == frozenset(sw.items())) if isinstance(cond, frozenset) else sw[cond[0]] == cond[1]:
                if isinstance(what, BaseException):
                    raise what
                outcome = what
        R = stand_in_radius(sw)
        if any(sw[k] == v for k, v in self.no_crater):
            outcome, R = "camouflet", 0.0
        if outcome not in ("ejection",):
            R = 0.0
        profiles = [Profile(time=0.01 * f, rise=f * H, label=radial.problem.rise_label(f),
                            x=surface(f * H, R or 0.05)[0], z=surface(f * H, R or 0.05)[1]) for f in profile_rises]
        return SimpleNamespace(outcome=outcome, crater_radius=R, crater_radius_final=1.1 * R, breakdown_time=0.02,
                               apex_velocity=3.0, wall_time=1.5, dofs=1234, steps=10, notes=[], volume_drift=1e-6,
                               profiles=profiles, mesh=mesh or "conformal")


@pytest.fixture
def stand_in(monkeypatch):
    def install(**kw):
        s = StandIn(**kw)
        monkeypatch.setattr(fem2d, "solve", s)
        return s
    return install


def links_by_key(d):
    return {e["key"]: e for e in d["links"]}


def test_the_chain_adds_one_switch_a_link():
    links = chain(SAND, cells=120)
    fem = [lk.switches for lk in links if lk.model == "fem2d" and lk.chain]
    assert fem == CHAIN_SWITCHES
    assert [lk.model for lk in links] == ["fem2d"] * 6 + ["radial", "fem2d", "radial_consistent"]
    assert links[7].switches == CONSISTENT_FEM and not links[7].chain and not links[8].chain
    assert links[6].switches == {"variant": "paper", "cells": 120}
    assert links[8].switches == {"variant": "consistent", "cells": 120}


def test_parts_add_up_to_the_gap(tmp_path, stand_in, capsys):
    s = stand_in()
    out = tmp_path / "d"
    assert main(["decompose", "sand-404", "--cells", "80", "--out", str(out)]) == 0
    # fem2d got the switches of each link (and only those that differ from its defaults)
    assert s.calls == CHAIN_SWITCHES + [CONSISTENT_FEM]
    d = json.loads((out / "decompose.json").read_text())
    assert d["complete"] is True and d["scene"] == "sand-404" and d["resolution"] == "coarse"
    es = d["links"]
    assert [e["index"] for e in es] == list(range(9))
    assert [e["switches"] for e in es[:6]] == CHAIN_SWITCHES and es[7]["switches"] == CONSISTENT_FEM
    # the numbers by hand
    R = [0.1, 0.11, 0.11 * 0.95, 0.11 * 0.95 * 1.02, 0.11 * 0.95 * 1.02 * 1.05, 0.11 * 0.95 * 1.02 * 1.05 * 0.98]
    R.append(radial.solve(SAND, 80).crater_radius)
    for k in range(7):
        assert es[k]["crater_radius"] == pytest.approx(R[k], rel=1e-12), k
    expect = [None] + [100 * (R[k] - R[k - 1]) / 0.1 for k in range(1, 7)]
    for k in range(1, 7):
        assert es[k]["part_pp"] == pytest.approx(expect[k], abs=1e-9), k
    assert es[0]["part_pp"] is None and es[1]["part_pp"] == pytest.approx(10.0)
    sm = d["summary"]
    assert sm["status"] == "ok" and sm["total_gap_pp"] == pytest.approx(100 * (R[6] / 0.1 - 1))
    assert sm["sum_of_parts_pp"] == pytest.approx(sm["total_gap_pp"], abs=1e-9)
    assert abs(sm["difference_pp"]) < TOLERANCE_PP
    assert es[7]["vs_reference_pp"] == pytest.approx(100 * (0.1 * 1.10 * 1.02 / 0.1 - 1))
    assert es[8]["crater_radius"] == pytest.approx(radial.solve(SAND.replace(**{"model.variant": "consistent"}),
                                                                80).crater_radius)
    # the profile of each link against link 0's: the stand-in's domes differ in extent only
    x0, z0 = surface(H / 2, 0.1)
    x1, z1 = surface(H / 2, 0.11)
    xs = np.linspace(0, min(x0.max(), x1.max()), 2000)
    want = np.max(np.abs(np.interp(xs, x1, z1) - np.interp(xs, x0, z0))) / H
    assert es[0]["profile_max_diff_over_H"] == 0.0
    assert es[1]["profile_diff_over_H"]["H/2"] == pytest.approx(want, rel=0.02)
    # the table, the csv, the figure
    md = (out / "decompose.md").read_text()
    rows = {ln.split("|")[1].strip(): [c.strip() for c in ln.strip("|").split("|")] for ln in md.splitlines()
            if ln.startswith("| ") and ln.split("|")[1].strip()}
    assert rows["1"][1] == "radial kinematics" and rows["1"][8] == f"{expect[1]:+.2f}"
    assert rows["6"][4] == f"{R[6]:.4g}" and rows["6"][8] == f"{expect[6]:+.2f}"
    assert {"a", "b"} <= set(rows)
    assert f"{sm['total_gap_pp']:+.2f}" in md and "within 2 pp" in md
    table = list(csv.DictReader(open(out / "decompose.csv")))
    assert [r["row"] for r in table] == ["0", "1", "2", "3", "4", "5", "6", "a", "b"]
    assert table[3]["cone"] == f"{THETA0:.9g}" and table[5]["initial"] == "point-mass" and table[6]["variant"] == "paper"
    assert float(table[2]["part_pp"]) == pytest.approx(expect[2], abs=1e-6)
    import matplotlib.image as mpimg
    img = mpimg.imread(out / "decompose.png")
    assert img.shape[0] > 200 and np.ptp(img[..., :3]) > 0.1
    assert "![" in md and "decompose.png" in md
    # a progress line per link on stderr
    err = capsys.readouterr().err
    assert sum(1 for ln in err.splitlines() if ln.startswith("decompose sand-404 [") and "R+" in ln) == 9
    assert json.loads((out / MARKER).read_text())["command"] == "decompose"


def test_the_mesh_option_reaches_every_fem2d_link_and_is_recorded(tmp_path, stand_in):
    """--mesh rays: every fem2d link runs on the rays mesh (fem2d.solve(..., mesh="rays")), and
    decompose.json, .csv and .md say so; without it fem2d gets no mesh (its default)."""
    s = stand_in()
    assert main(["decompose", "sand-404", "--cells", "50", "--out", str(tmp_path / "c")]) == 0
    assert s.meshes == [None] * 7                       # fem2d's own default: no mesh= passed
    d = json.loads((tmp_path / "c" / "decompose.json").read_text())
    assert d["mesh"] == "conformal" and "mesh lines" not in (tmp_path / "c" / "decompose.md").read_text()
    s = stand_in()
    assert main(["decompose", "sand-404", "--cells", "50", "--mesh", "rays", "--out", str(tmp_path / "r")]) == 0
    assert s.meshes == ["rays"] * 7 and s.calls == CHAIN_SWITCHES + [CONSISTENT_FEM]
    d = json.loads((tmp_path / "r" / "decompose.json").read_text())
    assert d["mesh"] == "rays"
    assert [e.get("mesh") for e in d["links"] if e["model"] == "fem2d"] == ["rays"] * 7
    assert "mesh lines rays" in (tmp_path / "r" / "decompose.md").read_text()
    table = list(csv.DictReader(open(tmp_path / "r" / "decompose.csv")))
    assert [r["mesh"] for r in table if r["model"] == "fem2d"] == ["rays"] * 7
    # a link whose solve raises still says which mesh it was asked to run on
    stand_in(fail={("deviator", "ray-shear"): RuntimeError("Newton")})
    assert main(["decompose", "sand-404", "--cells", "50", "--mesh", "rays", "--out", str(tmp_path / "f")]) == 1
    d = json.loads((tmp_path / "f" / "decompose.json").read_text())
    failed = [e for e in d["links"] if e["outcome"] == "error"]
    assert failed and all(e["mesh"] == "rays" for e in failed), failed


def test_a_failed_link_makes_its_parts_undefined(tmp_path, stand_in, capsys):
    """Link 2 raises: it has no R+, so parts 2 and 3 are undefined (the others are given), the
    sum is marked incomplete, the outputs are written, exit status 1."""
    stand_in(fail={frozenset(CHAIN_SWITCHES[2].items()): RuntimeError("Factor is exactly singular")})
    out = tmp_path / "d"
    assert main(["decompose", "sand-404", "--cells", "40", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "not complete" in err and "link 2" in err and "Traceback" not in err
    d = json.loads((out / "decompose.json").read_text())
    es = d["links"]
    assert es[2]["outcome"] == "error" and "Factor is exactly singular" in es[2]["error"]
    assert es[2]["crater_radius"] is None
    assert es[2]["part_pp"] is None and es[3]["part_pp"] is None
    assert es[1]["part_pp"] == pytest.approx(10.0)
    assert es[4]["part_pp"] == pytest.approx(100 * 0.11 * 0.95 * 1.02 * 0.05 / 0.1)
    assert es[3]["crater_radius"] == pytest.approx(0.11 * 0.95 * 1.02)
    sm = d["summary"]
    assert sm["sum_of_parts_pp"] == pytest.approx(sum(e["part_pp"] for e in es[1:7] if e["part_pp"] is not None))
    assert sm["status"] == "undefined" and any("link 2" in u for u in sm["undefined"])
    assert any("part of link 3" in u for u in sm["undefined"])
    assert sm["total_gap_pp"] is not None
    md = (out / "decompose.md").read_text()
    assert "not complete" in md and "R+ undefined" in md
    assert (out / "decompose.csv").exists() and (out / "decompose.png").exists()


@pytest.mark.parametrize("word", ["failed", "timeout"])
def test_a_link_that_ends_without_an_answer(tmp_path, stand_in, word):
    stand_in(fail={("overburden", False): word})
    out = tmp_path / "d"
    assert main(["decompose", "sand-404", "--cells", "40", "--out", str(out)]) == 1
    es = json.loads((out / "decompose.json").read_text())["links"]
    assert es[4]["outcome"] == word and es[4]["part_pp"] is None and es[5]["part_pp"] is None
    # links 5 on carry overburden=False too: they fail the same way
    assert es[5]["outcome"] == word


def test_a_link_without_a_crater_is_a_defined_part(tmp_path, stand_in):
    """A camouflet at link 5 (R+ = 0) is an answer: the parts still add up, and it is said."""
    stand_in(no_crater={("initial", "point-mass"): None})
    out = tmp_path / "d"
    assert main(["decompose", "sand-404", "--cells", "40", "--out", str(out)]) == 0
    d = json.loads((out / "decompose.json").read_text())
    es = d["links"]
    assert es[5]["outcome"] == "camouflet" and es[5]["crater_radius"] == 0.0
    R4 = 0.11 * 0.95 * 1.02 * 1.05
    assert es[5]["part_pp"] == pytest.approx(-100 * R4 / 0.1)
    assert es[6]["part_pp"] == pytest.approx(100 * es[6]["crater_radius"] / 0.1)
    assert d["summary"]["status"] == "ok"
    assert "no crater (camouflet)" in (out / "decompose.md").read_text()


def test_a_switch_that_changes_nothing_is_said(tmp_path, stand_in, monkeypatch):
    """A link whose run is the previous one's to the last digit (initial = point-mass on a scene
    without an initial velocity field): a part of 0 and a remark."""
    monkeypatch.setitem(FACTORS, ("initial", "point-mass"), 1.0)
    stand_in()
    out = tmp_path / "d"
    assert main(["decompose", "sand-404", "--cells", "40", "--out", str(out)]) == 0
    es = json.loads((out / "decompose.json").read_text())["links"]
    assert es[5]["part_pp"] == 0.0 and "changes nothing" in es[5]["remark"]
    assert not any("changes nothing" in e.get("remark", "") for e in es[:5])
    assert "5 (+ point-mass start): the same run as link 4" in (out / "decompose.md").read_text()


def test_a_reference_without_a_crater_leaves_every_part_undefined(tmp_path, stand_in):
    stand_in(no_crater={("kinematics", "free"): None})
    out = tmp_path / "d"
    assert main(["decompose", "sand-404", "--cells", "40", "--out", str(out)]) == 1
    d = json.loads((out / "decompose.json").read_text())
    assert all(e["part_pp"] is None for e in d["links"])
    assert d["summary"]["total_gap_pp"] is None and "no crater" in d["summary"]["undefined"][0]


def test_ctrl_c_keeps_the_finished_links(tmp_path, stand_in, capsys):
    s = stand_in(fail={("cone", THETA0): KeyboardInterrupt()})
    out = tmp_path / "d"
    assert main(["decompose", "sand-404", "--cells", "40", "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert "interrupted" in err and "Traceback" not in err
    d = json.loads((out / "decompose.json").read_text())
    assert d["complete"] is False and "interrupted" in d
    assert sorted(e["key"] for e in d["links"]) == ["deviator", "kinematics", "radial", "radial_consistent",
                                                     "reference"]
    assert len(s.calls) == 4                                   # nothing ran after the interrupt
    assert "Interrupted" in (out / "decompose.md").read_text()
    assert not (out / "decompose.png").exists()
    assert not [p for p in out.iterdir() if ".part" in p.name]


def test_fem2d_without_the_switches_is_said_before_any_work(tmp_path, monkeypatch, capsys):
    def old_solve(scene, resolution="coarse", *, profile_rises=(), progress=None):
        raise AssertionError("must not run")
    monkeypatch.setattr(fem2d, "solve", old_solve)
    code = main(["decompose", "sand-404", "--out", str(tmp_path / "d")])
    err = capsys.readouterr().err
    assert code == 2 and one_line_error(err) and "kinematics" in err, err
    assert not (tmp_path / "d").exists()


def test_fem2d_without_the_mesh_is_said_when_rays_are_asked(tmp_path, monkeypatch, capsys):
    def solve_without_mesh(scene, resolution="coarse", *, profile_rises=(), progress=None, kinematics="free",
                           deviator="full", cone=None, overburden=True, initial="field"):
        raise AssertionError("must not run")
    monkeypatch.setattr(fem2d, "solve", solve_without_mesh)
    code = main(["decompose", "sand-404", "--mesh", "rays", "--out", str(tmp_path / "d")])
    err = capsys.readouterr().err
    assert code == 2 and one_line_error(err) and "no switch mesh" in err and "mesh=" in err, err
    assert not (tmp_path / "d").exists()


@pytest.mark.parametrize("args,words", [
    (["decompose", "no-such-scene"], ["no-such-scene", "Shipped scenes"]),
    (["decompose", "sand-404", "--resolution", "ultra"], ["coarse, medium, fine"]),
    (["decompose", "sand-404", "--cells", "3"], ["--cells", "10 to 5000"]),
    (["decompose", "sand-404", "--mesh", "ray"], ["--mesh", "conformal, rays", "did you mean 'rays'"]),
])
def test_bad_input_exits_2(tmp_path, monkeypatch, capsys, args, words):
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    err = capsys.readouterr().err
    assert one_line_error(err), err
    for w in words:
        assert w in err, (w, err)
    assert list(tmp_path.iterdir()) == []


def test_a_bad_scene_file_exits_2(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text('name = "x"\n[charge]\ndepth = -1\n')
    assert main(["decompose", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert one_line_error(err) and "charge.depth" in err and str(p) in err
    assert not (tmp_path / "o").exists()


def test_a_users_folder_and_a_read_only_place_are_refused(tmp_path, monkeypatch, stand_in, capsys):
    s = stand_in()
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("my notes")
    before = snapshot(tmp_path)
    for force in ((), ("--force",)):
        code = main(["decompose", "sand-404", "--out", "mine", *force])
        err = capsys.readouterr().err
        assert code == 2 and one_line_error(err) and "notes.txt" in err, err
        assert snapshot(tmp_path) == before
    for out in (".", "..", "mine/notes.txt"):
        code = main(["decompose", "sand-404", "--out", out])
        assert code == 2 and one_line_error(capsys.readouterr().err)
    assert snapshot(tmp_path) == before
    # another command's folder needs --force; then our own folder is taken up again
    assert main(["run", "sand-404", "--only", "radial", "--cells", "20", "--out", "o"]) == 0
    assert main(["decompose", "sand-404", "--cells", "20", "--out", "o"]) == 2
    assert "compare run" in capsys.readouterr().err
    assert main(["decompose", "sand-404", "--cells", "20", "--out", "o", "--force"]) == 0
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == [MARKER, "decompose.csv", "decompose.json",
                                                                  "decompose.md", "decompose.png"]
    n = len(s.calls)
    assert main(["decompose", "sand-404", "--cells", "20", "--out", "o"]) == 0        # its own folder again
    assert len(s.calls) == n + 7
    ro = tmp_path / "ro"
    capsys.readouterr()
    with read_only(ro):
        before = snapshot(tmp_path)
        code = main(["decompose", "sand-404", "--out", str(ro / "d")])
        err = capsys.readouterr().err
        assert code == 2 and one_line_error(err) and ("read-only" in err or "permission denied" in err), err
        assert snapshot(tmp_path) == before


def test_decompose_default_folder(tmp_path, monkeypatch, stand_in):
    stand_in()
    monkeypatch.chdir(tmp_path)
    assert main(["decompose", "sand-404", "--cells", "20"]) == 0
    assert (tmp_path / "runs" / "sand-404-decompose" / "decompose.json").exists()


# -- the real chain ------------------------------------------------------------------------

def _has_switches():
    params = inspect.signature(fem2d.solve).parameters
    return all(k in params for k in SWITCHES)


NEEDS_SWITCHES = pytest.mark.skipif(not _has_switches(), reason="fem2d.solve has no switches yet "
                                    "(branch fem2d-switches)")


@NEEDS_SWITCHES
def test_sand_chain_on_an_extra_coarse_mesh(tmp_path):
    """sand-404, the chain's six fem2d runs on XCOARSE (about 50 s; the rows beside the chain
    left out): every link answers, the parts add up to the gap within 2 pp, each link carries
    its switches and fem2d says it ran with them; the reference is the plain fem2d run (within
    a discretisation error of the coarse preset's R+, tests/data/fem2d_reference.json)."""
    out = tmp_path / "d"
    d = run_decompose(SAND, out, resolution=XCOARSE, cells=100, echo=lambda *a: None, extras=False)
    assert {"decompose.json", "decompose.md", "decompose.csv", "decompose.png"} <= {p.name for p in out.iterdir()}
    es = d["links"]
    assert len(es) == 7 and [e["switches"] for e in es[:6]] == CHAIN_SWITCHES
    for e in es:
        assert e["outcome"] in ("ejection", "fallback", "camouflet"), (e["label"], e["outcome"], e.get("error"))
        assert math.isfinite(e["crater_radius"]) and e["wall_time"] > 0
    for e in es[:6]:
        assert {k: e["switches_used"][k] for k in SWITCHES} == e["switches"]
    ref = json.loads((Path(__file__).parent / "data" / "fem2d_reference.json").read_text())
    assert es[0]["crater_radius"] == pytest.approx(ref["scenes"]["sand-404"]["crater_radius"], rel=0.1)
    assert es[6]["crater_radius"] == pytest.approx(radial.solve(SAND, 100).crater_radius, rel=1e-12)
    sm = d["summary"]
    assert sm["status"] == "ok"
    parts = [e["part_pp"] for e in es[1:7]]
    assert abs(sum(parts) - 100 * (es[6]["crater_radius"] / es[0]["crater_radius"] - 1)) < TOLERANCE_PP
    kept = json.loads((out / "decompose.json").read_text())
    assert kept["complete"] is True and kept["summary"]["total_gap_pp"] == pytest.approx(sm["total_gap_pp"])
    md = (out / "decompose.md").read_text()
    assert f"**{sm['total_gap_pp']:+.2f}**" in md and "beside the chain" not in md


@pytest.mark.slow
@NEEDS_SWITCHES
def test_sand_decompose_at_the_coarse_preset(tmp_path, capsys):
    """The command as documented (coarse, every row): exit 0, link 0 is the pinned coarse
    reference run (tests/data/fem2d_reference.json, within its tolerance against the pinned
    run: a machine's round-off moves it), link 6 the radial model at 200 cells."""
    out = tmp_path / "d"
    assert main(["decompose", "sand-404", "--out", str(out)]) == 0
    d = json.loads((out / "decompose.json").read_text())
    es = d["links"]
    ref = json.loads((Path(__file__).parent / "data" / "fem2d_reference.json").read_text())["scenes"]["sand-404"]
    for k in ("crater_radius", "breakdown_time"):
        assert abs(es[0][k] - ref[k]) / ref["fine"][k] <= ref["tolerance_run"][k], k
    assert es[6]["crater_radius"] == pytest.approx(radial.solve(SAND, 200).crater_radius, rel=1e-12)
    assert len(es) == 9 and d["summary"]["status"] == "ok" and abs(d["summary"]["difference_pp"]) < TOLERANCE_PP


def test_a_file_written_mid_run_says_not_finished_and_an_interrupted_one_says_where():
    """decompose.md is rewritten after every link: while the run is under way (no "interrupted"
    in decompose.json) it says so rather than "Interrupted ()"; after a Ctrl-C it names the
    links done."""
    from compare.decompose import table
    d = json.loads((Path(__file__).resolve().parent.parent / "docs" / "data" / "decompose" / "sand-404.json").read_text())
    d = {**d, "complete": False}
    d.pop("interrupted", None)
    md = table(d)
    assert "**Not finished**: the run is under way" in md and "Interrupted" not in md
    md = table({**d, "interrupted": "after 3 of 9 links"})
    assert "**Interrupted** (after 3 of 9 links)" in md and "Not finished" not in md
    assert "Not finished" not in table({**d, "complete": True}) and "Interrupted" not in table({**d, "complete": True})
