"""compare.tables and radial._frames: the outputs of real (small) sweeps, calibrations and runs,
and a result's history and profiles, as pandas DataFrames; pandas missing names the extra."""
import csv
import json
import math
import shutil
import subprocess
import sys

import numpy as np
import pytest

pd = pytest.importorskip("pandas")

import radial                                                          # noqa: E402
from compare.calibrate import calibration_spec_path, run_calibration   # noqa: E402
from compare.sweep import run_sweep                                    # noqa: E402
from compare.tables import calibration_frame, evaluations_frame, metrics_frame, sweep_frame  # noqa: E402
from radial._frames import history_frame, profiles_frame               # noqa: E402

# five variants of sand-404 (radial, 60 cells): two frictions, a deeper charge, a charge so deep
# that the dome stops (a camouflet), and a max_time, which the base leaves unset (so that the
# other rows' cells of that column are empty)
SPEC = """
base = "sand-404"
models = ["radial"]
cells = 60
[[variants]]
"medium.friction" = 0.5
[[variants]]
"medium.friction" = 1.2
[[variants]]
"charge.depth" = 0.09
[[variants]]
"charge.depth" = 0.3
[[variants]]
"model.max_time" = 5.0
"""


def quiet(*a, **k):
    pass


@pytest.fixture(scope="module")
def sweep_out(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    spec = d / "small.toml"
    spec.write_text(SPEC)
    summary = run_sweep(spec, d / "out", workers=1, echo=quiet)
    assert summary["complete"]
    return d / "out", summary


@pytest.fixture(scope="module")
def calibration_out(tmp_path_factory):
    """The shipped sand calibration of the radial model (about 2 s: 121 evaluations)."""
    out = tmp_path_factory.mktemp("cal") / "out"
    doc = run_calibration(calibration_spec_path("calibrate-sand"), out, workers=1, echo=quiet)
    return out, doc


def test_sweep_frame_has_the_tables_types_rows_and_values(sweep_out):
    out, summary = sweep_out
    df = sweep_frame(out)
    with open(out / "results.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    cols = list(rows[0])
    assert list(df.columns) == cols
    assert len(df) == len(rows) == summary["variants"] == 5
    assert df["variant"].dtype == np.int64 and list(df["variant"]) == [0, 1, 2, 3, 4]
    for c in ("medium.friction", "charge.depth", "model.max_time"):
        assert df[c].dtype == np.float64, c
    assert pd.api.types.is_string_dtype(df["radial_outcome"])
    for c in cols:
        if c.startswith("radial_") and c != "radial_outcome":
            assert df[c].dtype == np.float64, c
    assert set(df["radial_outcome"]) == {"ejection", "camouflet"}
    assert df["model.max_time"].isna().sum() == 4 and df["model.max_time"].iloc[4] == 5.0
    for i, row in enumerate(rows):                  # every cell: the csv module's reading of it
        for c in cols:
            v, cell = df[c].iloc[i], row[c]
            if c == "radial_outcome":
                assert v == cell
            elif cell == "":
                assert math.isnan(v), (i, c)
            else:
                assert v == float(cell), (i, c, v, cell)
    assert df.attrs["units"]["radial_crater_radius"] == "m"
    assert df.attrs["units"]["charge.depth"] == "m" and df.attrs["units"]["radial_theta_plus_deg"] == "deg"
    assert df.attrs["sweep"]["complete"] and "wall_times" not in df.attrs["sweep"]
    pd.testing.assert_frame_equal(sweep_frame(out / "results.csv"), df)
    pd.testing.assert_frame_equal(sweep_frame(str(out)), df)


def test_sweep_frame_of_run_sweeps_dict(sweep_out):
    out, summary = sweep_out
    assert summary["table"] == str(out / "results.csv")          # run_sweep's summary names its table
    pd.testing.assert_frame_equal(sweep_frame(summary), sweep_frame(out))
    pd.testing.assert_frame_equal(sweep_frame({**summary, "table": None, "out": out}), sweep_frame(out))
    with pytest.raises(TypeError, match="give the folder"):          # a dict that names no folder
        sweep_frame({k: v for k, v in summary.items() if k != "table"})


def test_sweep_frame_of_no_table_says_which_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="results.csv"):
        sweep_frame(tmp_path)


def test_history_frame_equals_the_history():
    r = radial.solve("sand-404", 60, history=True, profiles=True)
    h = r.history
    df = history_frame(h, name="radial")
    assert df.index.name == "time" and np.array_equal(df.index.to_numpy(), h["time"])
    assert list(df.columns) == [k for k in h if k != "time"]
    for k in df.columns:
        assert np.array_equal(df[k].to_numpy(), h[k]), k
    assert df.attrs["name"] == "radial"
    assert set(df.attrs["units"]) == set(h)                  # every radial history has its unit
    assert df.attrs["units"]["cavity_pressure"] == "Pa" and df.attrs["units"]["time"] == "s"
    before = np.array(r.history["apex_rise"], copy=True)
    df["apex_rise"] *= 2                                     # a copy: the result is untouched
    assert np.array_equal(r.history["apex_rise"], before) and not np.array_equal(df["apex_rise"], before)
    p = profiles_frame(r.profiles)
    assert list(p.columns) == ["label", "time", "x", "z"]
    assert len(p) == sum(len(q.x) for q in r.profiles)
    for q in r.profiles:
        part = p[p["label"] == q.label]
        assert np.array_equal(part["x"].to_numpy(), q.x) and np.array_equal(part["z"].to_numpy(), q.z)
        assert (part["time"] == q.time).all()
    assert list(dict.fromkeys(p["label"])) == [q.label for q in r.profiles]
    pd.testing.assert_frame_equal(profiles_frame(r), p)


def test_history_frame_of_a_fem2d_shaped_history():
    """fem2d's columns (fem2d.dome.HISTORY_COLUMNS): counts stay integers, every unit known."""
    from fem2d.dome import HISTORY_COLUMNS
    n = 4
    h = {k: (np.arange(n) if k in ("newton", "factorisations") else np.linspace(0, 1, n) + i)
         for i, k in enumerate(HISTORY_COLUMNS)}
    df = history_frame(h, name="fem2d")
    assert df["newton"].dtype.kind == "i" and df["apex_rise"].dtype == np.float64
    assert set(df.attrs["units"]) == set(HISTORY_COLUMNS)
    with pytest.raises(ValueError, match="history=True"):
        history_frame(None)
    with pytest.raises(ValueError, match="one length"):
        history_frame({"time": np.zeros(3), "apex_rise": np.zeros(2)})


def test_calibration_and_evaluations_frames(calibration_out, tmp_path):
    out, doc = calibration_out
    df = calibration_frame(out)
    keys = list(doc["best"])
    assert list(df.index) == keys == ["medium.shear_modulus", "model.theta_max_deg"]
    for k in keys:
        row = df.loc[k]
        assert row["value"] == doc["best"][k]
        assert row["low"] == doc["fit"][k]["low"] and row["high"] == doc["fit"][k]["high"]
        assert row["sigma_low"] == doc["one_sigma"][k][0] and row["sigma_high"] == doc["one_sigma"][k][1]
        assert row["sigma_low"] <= row["value"] <= row["sigma_high"]
        assert row["sd"] > 0
    assert df.loc["medium.shear_modulus", "log"] and not df.loc["model.theta_max_deg", "log"]
    assert df.loc["medium.shear_modulus", "unit"] == "Pa"
    assert df["value"].dtype == np.float64 and df["at_bound"].dtype == bool
    assert df.attrs["ok"] and df.attrs["model"] == "radial" and set(df.attrs["scenes"]) == {"sand-404", "sand-230"}
    pd.testing.assert_frame_equal(calibration_frame(out / "calibration.json"), df)

    ev = evaluations_frame(out)
    saved = json.loads((out / "evaluations.json").read_text())["evaluations"]
    assert len(ev) == 2 * len(saved) == 2 * doc["evaluation_count"]
    assert list(ev.columns[:4]) == ["evaluation", *keys, "scene"]
    assert list(ev["scene"][:2]) == ["sand-404", "sand-230"]
    assert ev["evaluation"].dtype == np.int64 and ev["value"].dtype == np.float64
    for n, e in enumerate(saved):
        part = ev[ev["evaluation"] == n]
        assert list(part["value"]) == e["values"] and list(part["outcome"]) == e["outcomes"]
        assert all(part[k].iloc[0] == e["x"][k] for k in keys)
    alone = tmp_path / "alone"                    # evaluations.json alone: the names from its spec
    alone.mkdir()
    shutil.copy(out / "evaluations.json", alone)
    pd.testing.assert_frame_equal(evaluations_frame(alone / "evaluations.json"), ev)


def test_metrics_frame_of_two_runs(tmp_path):
    from compare.run import run_scene
    docs = []
    for only in ("radial", "radial_consistent"):
        docs.append(run_scene(radial.load_scene("sand-404"), tmp_path / only, only=only, cells=60, echo=quiet))
    df = metrics_frame([tmp_path / "radial", tmp_path / "radial_consistent" / "metrics.json"])
    assert list(df["model"]) == ["radial", "radial_consistent"] and list(df["run"]) == list(df["model"])
    assert list(df.columns[:3]) == ["run", "scene", "model"] and set(df["scene"]) == {"sand-404"}
    for i, (m, doc) in enumerate(zip(df["model"], docs)):
        for k in ("crater_radius", "crater_radius_final", "breakdown_time", "crater_depth", "apex_velocity"):
            assert df[k].iloc[i] == doc[m][k], (m, k)
            assert df[k].dtype == np.float64
    assert df["steps"].dtype == np.int64 and df["complete"].dtype == bool
    assert pd.api.types.is_string_dtype(df["outcome"]) and df.attrs["units"]["crater_depth"] == "m"
    assert len(metrics_frame(tmp_path / "radial")) == 1


def test_without_pandas_the_error_names_the_extra(monkeypatch, tmp_path, sweep_out):
    monkeypatch.setitem(sys.modules, "pandas", None)          # `import pandas` raises ImportError
    h = {"time": np.zeros(2), "apex_rise": np.zeros(2)}
    for call in (lambda: history_frame(h), lambda: profiles_frame([]), lambda: sweep_frame(sweep_out[0]),
                 lambda: calibration_frame(tmp_path), lambda: evaluations_frame(tmp_path),
                 lambda: metrics_frame(tmp_path)):
        with pytest.raises(ImportError) as e:
            call()
        assert str(e.value) == "pandas is not installed: pip install 'ejecta[pandas]'"


def test_radial_frames_do_not_import_compare():
    code = ("import sys, radial._frames as f; import numpy as np; f.history_units(); "
            "assert not [m for m in sys.modules if m.split('.')[0] in ('compare', 'fem2d')], sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_results_to_frame_is_their_history():
    import radial
    r = radial.solve(radial.load_scene("sand-404"), cells=50, history=True, profiles=True)
    df = r.to_frame()
    np.testing.assert_array_equal(df.index.to_numpy(), r.history["time"])
    for k in ("apex_rise", "apex_velocity", "cavity_pressure"):
        np.testing.assert_array_equal(df[k].to_numpy(), r.history[k])
    pf = r.profiles_frame()
    assert set(pf["label"]) == {p.label for p in r.profiles}
    with pytest.raises(ValueError, match="history=True"):
        radial.solve(radial.load_scene("sand-404"), cells=50).to_frame()
