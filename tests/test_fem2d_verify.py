"""The finite-element core against known answers (fem2d.verify, fast resolution)."""
import pytest

from fem2d import verify


@pytest.mark.parametrize("name", ["deep-cavity", "shell", "hill", "coulomb", "gravity", "ringing", "energy"])
def test_benchmark_fast(name):
    rows = verify.BENCHMARKS[name]("fast")
    for r in rows:
        assert r["passed"], r
        assert r["rel_error"] <= r["tolerance"]


@pytest.mark.slow
def test_hill_fine_within_one_percent():
    (r,) = verify.hill("fine")
    assert r["rel_error"] < 0.01


def test_verify_cli_json(capsys):
    import json
    assert verify.main(["--only", "gravity", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert rows and set(rows[0]) >= {"name", "reference", "value", "rel_error", "tolerance"}


def test_pardiso_gives_the_same_results():
    """pypardiso (optional extra) and SuperLU solve to the same answers (Newton tolerance)."""
    pytest.importorskip("pypardiso")
    import fem2d.stepper as S
    vals = {}
    for kind in ("superlu", "pardiso"):
        orig = S.Setup.__init__

        def init(self, *a, _kind=kind, **k):
            k["solver"] = _kind
            orig(self, *a, **k)
        S.Setup.__init__ = init
        try:
            vals[kind] = [r["value"] for r in verify.hill("fast") + verify.coulomb("fast")]
        finally:
            S.Setup.__init__ = orig
    for x, y in zip(vals["superlu"], vals["pardiso"]):
        assert x == pytest.approx(y, rel=1e-6)
