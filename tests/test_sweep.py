"""`compare sweep`: specs, designs, the process pool, a Dask cluster, resuming."""
import json

import pytest

from compare.cli import main
from compare.sweep import SpecError, load_spec, read_table, run_sweep

SPEC = """
base = "sand-404"
models = ["radial"]
cells = 60
[vary]
"medium.friction" = [0.4, 1.0]
"charge.depth" = {low = 0.06, high = 0.1, log = true}
"model.theta_max_deg" = {values = [88.0, 89.5]}
[design]
kind = "lhs"
samples = 40
seed = 7
"""


def spec_file(tmp_path, text=SPEC, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def quiet(*a, **k):
    pass


def test_lhs_design_fills_every_stratum(tmp_path):
    s = load_spec(spec_file(tmp_path))
    assert len(s.variants) == 40
    k = sorted(v["medium.friction"] for v in s.variants)
    strata = [int((x - 0.4) / 0.6 * 40) for x in k]
    assert strata == list(range(40))                       # one variant in each of the 40 strata
    assert {v["model.theta_max_deg"] for v in s.variants} == {88.0, 89.5}
    assert load_spec(spec_file(tmp_path)).variants == s.variants          # the seed fixes it


def test_grid_and_one_at_a_time(tmp_path):
    g = load_spec(spec_file(tmp_path, SPEC.replace('kind = "lhs"', 'kind = "grid"').replace("samples = 40", "samples = 3")))
    assert len(g.variants) == 3 * 3 * 2
    o = load_spec(spec_file(tmp_path, SPEC.replace('kind = "lhs"', 'kind = "oat"')))
    assert o.variants[0] == {} and len(o.variants) == 1 + 2 + 2 + 2


@pytest.mark.parametrize("old,new,words", [
    ('"medium.friction" = [0.4, 1.0]', '"medium.frictoin" = [0.4, 1.0]', ["medium.frictoin", "medium.friction"]),
    ('"medium.friction" = [0.4, 1.0]', '"medium.friction" = [1.0, 0.4]', ["medium.friction", "[low, high]"]),
    ('"medium.friction" = [0.4, 1.0]', '"medium.friction" = [-1.0, 0.4]', ["variant", "medium.friction", ">= 0"]),
    ('kind = "lhs"', 'kind = "sobol"', ["design.kind", "lhs"]),
    ('samples = 40', 'samples = 0', ["design.samples"]),
    ('models = ["radial"]', 'models = ["radial", "fem3d"]', ["models", "fem2d"]),
    ('cells = 60', 'cels = 60', ["cels", "cells"]),
    ('base = "sand-404"', 'base = "sand-999"', ["base", "sand-404"]),
])
def test_bad_specs_name_the_file_and_the_key(tmp_path, old, new, words):
    assert old in SPEC
    p = spec_file(tmp_path, SPEC.replace(old, new))
    with pytest.raises(SpecError) as e:
        load_spec(p)
    msg = str(e.value)
    assert str(p) in msg
    for w in words:
        assert w in msg, (w, msg)
    assert main(["sweep", str(p), "--out", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o").exists()


def test_pool_and_in_process_give_the_same_table(tmp_path):
    p = spec_file(tmp_path)
    a = run_sweep(p, tmp_path / "pool", workers=2, chunk=5, echo=quiet)
    b = run_sweep(p, tmp_path / "one", workers=1, echo=quiet)
    assert a["complete"] and b["complete"]
    ta, tb = (tmp_path / "pool" / "results.csv").read_text(), (tmp_path / "one" / "results.csv").read_text()
    assert ta == tb
    rows = read_table(tmp_path / "pool" / "results.csv")
    assert [r["variant"] for r in rows] == list(range(40))
    assert all(r["radial_outcome"] == "ejection" and float(r["radial_crater_radius"]) > 0 for r in rows)
    meta = json.loads((tmp_path / "pool" / "sweep.json").read_text())
    assert meta["complete"] and len(meta["wall_times"]) == 40


def test_dask_cluster_gives_the_same_table(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    p = spec_file(tmp_path)
    run_sweep(p, tmp_path / "one", workers=1, echo=quiet)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        assert main(["sweep", str(p), "--out", str(tmp_path / "dask"), "--scheduler", c.scheduler_address]) == 0
    assert (tmp_path / "dask" / "results.csv").read_text() == (tmp_path / "one" / "results.csv").read_text()


def test_unreachable_scheduler_is_a_clear_error(tmp_path, capsys):
    pytest.importorskip("dask.distributed")
    p = spec_file(tmp_path)
    assert main(["sweep", str(p), "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    assert "cannot reach the Dask scheduler" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_interrupted_and_resumed_equals_uninterrupted(tmp_path, monkeypatch, capsys):
    import compare.sweep as S
    p = spec_file(tmp_path)
    run_sweep(p, tmp_path / "whole", workers=1, chunk=4, echo=quiet)
    real = S.run_chunk
    calls = {"n": 0}

    def flaky(*a):
        calls["n"] += 1
        if calls["n"] == 4:
            raise KeyboardInterrupt
        return real(*a)

    monkeypatch.setattr(S, "run_chunk", flaky)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(p, tmp_path / "cut", workers=1, chunk=4, echo=quiet)
    assert "12 of 40 variants kept" in capsys.readouterr().err
    assert len(read_table(tmp_path / "cut" / "results.csv")) == 12
    monkeypatch.setattr(S, "run_chunk", real)
    ran = []
    s = run_sweep(p, tmp_path / "cut", workers=1, chunk=4, echo=ran.append)
    assert s["ran"] == 28 and "12 already in" in ran[0]
    assert (tmp_path / "cut" / "results.csv").read_text() == (tmp_path / "whole" / "results.csv").read_text()


def test_a_folder_of_another_sweep_is_refused(tmp_path):
    p = spec_file(tmp_path)
    run_sweep(p, tmp_path / "o", workers=1, echo=quiet)
    q = spec_file(tmp_path, SPEC.replace("seed = 7", "seed = 8"), "t.toml")
    with pytest.raises(SpecError, match="another sweep"):
        run_sweep(q, tmp_path / "o", workers=1, echo=quiet)


def test_shipped_study_by_name(tmp_path, capsys):
    assert main(["sweep", "sensitivity-sand-404", "--out", str(tmp_path / "s")]) == 0
    rows = read_table(tmp_path / "s" / "results.csv")
    assert len(rows) == 13 and rows[0]["medium.friction"] == "0.78"
    assert main(["sweep", "sensitivity-sand", "--out", str(tmp_path / "x")]) == 2
    assert "Did you mean" in capsys.readouterr().err


def test_progress_shows_done_rate_and_time_left_of_the_variants_run_now():
    """A resumed sweep (20 of 100 variants kept): the rate and the time left count only the
    variants run since the start, the bar and the plain line both say it."""
    import io
    from radial._progress import Progress
    for mode in ("bar", "lines"):
        buf = io.StringIO()
        p = Progress("sweep s", total=100, unit="variants", initial=20, stream=buf, enabled=mode)
        p.t0 -= 2.0                                          # 2 s have passed
        p.update(50, force=True)
        assert p.done == 50 and 3.3 < p.left() < 3.6          # 30 run in 2 s, 50 left: 3.33 s (not 2 s)
        p.close()
        text = buf.getvalue()
        if mode == "lines":
            first = text.splitlines()[0]
            assert "50/100 variants" in first and "/s)" in first and "left" in first, first
        else:
            assert "50/100" in text and "variants/s" in text


def test_too_many_variants_and_unset_optional_keys(tmp_path):
    big = SPEC.replace('kind = "lhs"', 'kind = "grid"').replace("samples = 40", "samples = 2000")
    with pytest.raises(SpecError, match="at most 1000000"):
        load_spec(spec_file(tmp_path, big))
    lst = """base = "sand-404"
models = ["radial"]
cells = 40
[[variants]]
"medium.friction" = 0.5
[[variants]]
"model.max_time" = 1.0
"""
    s = run_sweep(spec_file(tmp_path, lst, "l.toml"), tmp_path / "l", workers=1, echo=quiet)
    rows = read_table(tmp_path / "l" / "results.csv")
    assert s["complete"] and rows[0]["model.max_time"] == "" and rows[1]["medium.friction"] == "0.78"
