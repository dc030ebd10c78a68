"""SuperLU's own ordering (MMD of A^T + A, as fem2d uses it) against METIS's nested dissection
(pymetis, `pip install pymetis`) for fem2d's Newton tangents: the factorisation of Schooner's
first dome tangent (coarse and medium, best of 5, with the solve error against the solution
refined in extended precision), then, with --runs, whole Schooner coarse runs alternating
between the two in one process (docs/performance.md, "What was tried and did not pay").

The nested dissection is computed once a sparsity pattern and given to SuperLU as the natural
order on the permuted tangent (symmetric mode, as fem2d's own), with the same equilibration.

    python benchmarks/bench_ordering.py [--runs 2]
"""
import argparse
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import fem2d
from bench_factor import refined, tangent
from fem2d.stepper import LinearSolver, equilibrated


class NestedDissection(LinearSolver):
    """LinearSolver (SuperLU, equilibrated, symmetric mode) on METIS's ordering."""

    def __init__(self):
        super().__init__("superlu")
        self._nd = None

    def _ordering(self, A):
        nd = self._nd
        if nd is not None and np.array_equal(nd[0], A.indptr) and np.array_equal(nd[1], A.indices):
            return nd
        import pymetis
        n = A.shape[0]
        G = sp.csr_matrix((np.ones(A.nnz), A.indices, A.indptr), shape=A.shape)
        G = (G + G.T).tocsr()
        G.setdiag(0)
        G.eliminate_zeros()
        perm = np.asarray(pymetis.nested_dissection(pymetis.CSRAdjacency(G.indptr, G.indices))[0], dtype=np.int64)
        T = sp.csc_matrix((np.arange(1, A.nnz + 1, dtype=float), A.indices, A.indptr), shape=(n, n))[perm][:, perm]
        T = T.tocsc()
        T.sort_indices()
        assert T.nnz == A.nnz
        self._nd = (A.indptr.copy(), A.indices.copy(), perm, T.data.astype(np.int64) - 1, T.indptr.copy(),
                    T.indices.copy())
        return self._nd

    def factor(self, A):
        As, self._scale = equilibrated(A)
        _, _, self._perm, order, ptr, ind = self._ordering(As)
        Ap = sp.csc_matrix((As.data[order], ind, ptr), shape=As.shape)
        try:
            self.lu = spla.splu(Ap, permc_spec="NATURAL", diag_pivot_thresh=self.pivot_threshold,
                                options=dict(SymmetricMode=True))
        except RuntimeError as e:
            raise fem2d.stepper.StepFailed(f"the tangent cannot be factorised ({e})") from None

    def solve(self, b):
        dr, dc = self._scale
        y = np.empty(b.shape, dtype=float)
        if np.ndim(b) == 2:
            y[self._perm] = self.lu.solve((dr[:, None] * b)[self._perm])
            return dc[:, None] * y
        y[self._perm] = self.lu.solve((dr * b)[self._perm])          # P A P^T (P x) = P b
        return dc * y


def best(f, n=5):
    ts = []
    for _ in range(n):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return min(ts)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=0, help="whole Schooner coarse runs of each ordering")
    a = ap.parse_args(argv)
    for res in ("coarse", "medium"):
        K, b, n_u = tangent("schooner", res)
        exact = refined(K, b)
        for label, lin in (("MMD(A^T+A), SuperLU's", LinearSolver("superlu")), ("METIS nested dissection", NestedDissection())):
            lin.factor(K)
            t = best(lambda: lin.factor(K))
            x = lin.solve(b)
            e = [np.linalg.norm(x[s] - exact[s]) / np.linalg.norm(exact[s]) for s in (slice(0, n_u), slice(n_u, None))]
            fill = lin.lu.L.nnz + lin.lu.U.nnz
            print(f"schooner {res} {label:24s} factorisation {t * 1e3:7.1f} ms, fill {fill}, solve error "
                  f"{e[0]:.1e} / {e[1]:.1e}", flush=True)
    import fem2d.stepper as stepper
    plain = stepper.LinearSolver
    for k in range(a.runs):
        for label, cls in (("MMD", plain), ("METIS", lambda kind="auto": NestedDissection())):
            stepper.LinearSolver = cls
            try:
                t = time.perf_counter()
                r = fem2d.solve("schooner", "coarse", progress=False)
            finally:
                stepper.LinearSolver = plain
            h = r.history
            print(f"run {k + 1} {label}: {time.perf_counter() - t:.1f} s, {r.steps} steps, {sum(h['newton'])} Newton, "
                  f"{sum(h['factorisations'])} factorisations, R+ {r.crater_radius:.6g} m", flush=True)


if __name__ == "__main__":
    main()
