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


def test_pardiso_refactorisation_on_the_kept_ordering():
    """LinearSolver refactorises on the kept ordering while the pattern stays: the solve equals
    that of a fresh solver on the changed values; a new pattern or drop() orders afresh."""
    pytest.importorskip("pypardiso")
    import numpy as np
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from fem2d.stepper import LinearSolver
    rng = np.random.default_rng(3)
    n = 400
    A = sp.random(n, n, density=0.02, random_state=4, format="csr") + sp.eye(n, format="csr") * 10.0
    b = rng.standard_normal(n)
    lin = LinearSolver("pardiso")
    lin.factor(A)
    kept = lin._pattern
    assert kept is not None
    A2 = A.copy()
    A2.data *= 1.0 + 0.3 * rng.standard_normal(A2.nnz)
    calls = []
    orig = lin._pardiso.factorize
    lin._pardiso.factorize = lambda M: (calls.append(1), orig(M))
    lin.factor(A2)
    assert calls == [] and lin._pattern is kept              # the ordering was kept
    x = lin.solve(b)
    fresh = LinearSolver("pardiso")
    fresh.factor(A2)
    assert np.allclose(x, fresh.solve(b), rtol=1e-10, atol=1e-12)
    assert np.linalg.norm(A2 @ x - b) < 1e-10 * np.linalg.norm(b)
    assert not np.allclose(x, spla.spsolve(A.tocsc(), b))    # the new values were used
    lin.factor(A2 + sp.eye(n, k=n // 2, format="csr"))         # a new pattern: ordered afresh
    assert calls == [1]
    lin.drop()
    assert lin.lu is None and lin._pattern is None
    lin.factor(A2)
    assert calls == [1, 1]

