"""Vectorised assembly for the mixed P2/P1 axisymmetric formulation.

The unknowns of a step are the P2 displacement increment du (the r and z components
interleaved as skfem numbers them), the P1 pressure p and, where the cavity holds a gas, the
cavity pressure p1 (one scalar). Every volume form carries the weight r (2 pi dropped) and the
hoop term du_r / r. Element matrices come from einsum over precomputed arrays of the basis
(the "g-vectors" of the 12 displacement basis functions at the quadrature points); the sparsity
pattern of the reduced (Dirichlet rows and columns removed) system is built once per mesh
topology and every assembly is one bincount into it.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit
from radial._cache import ensure_numba_cache
from skfem import Basis, ElementTriP1, ElementTriP2, ElementVector

from .boundary import facet_nodes

ensure_numba_cache()          # before the jitted functions below are defined

INTORDER = 4
# the residual's contractions as compiled loops (g_of, forces_of); False: numpy's einsum, as
# before 2026-12-17 (the baseline of benchmarks/fem2d_speed.py)
COMPILED = True


class Space:
    """Bases and quadrature data of one geometry (an isoparametric MeshTri2): `ub` the P2 vector
    basis of the displacement increment and the velocity, `pb` the P1 basis of the pressure
    (built when first asked for: a step needs only its values at the points, `psi`, which are
    the reference element's, and its numbering, the vertices, `pdofs`)."""

    def __init__(self, mesh, intorder=INTORDER):
        self.mesh = mesh
        self.ub = Basis(mesh, ElementVector(ElementTriP2()), intorder=intorder)
        ub = self.ub
        xq = np.asarray(ub.global_coordinates())
        self.r = xq[0]                                            # (nel, nq)
        self.z = xq[1]
        self.w = ub.dx * self.r                                   # quadrature weight x r
        nb = ub.Nbfun
        nel, nq = self.r.shape
        # g-vectors (Grr, Grz, Gzr, Gzz, Gtt) of each basis function: (5, nb, nel, nq)
        B = np.zeros((5, nb, nel, nq))
        V = np.zeros((2, nb, nel, nq))
        for j in range(nb):
            phi = ub.basis[j][0]
            g, v = phi.grad, np.asarray(phi)
            B[0, j], B[1, j], B[2, j], B[3, j] = g[0, 0], g[0, 1], g[1, 0], g[1, 1]
            B[4, j] = v[0] / self.r
            V[:, j] = v
        self.B = B
        self.V = V                                                # values (2, nb, nel, nq)
        p1 = ElementTriP1()
        self.psi = np.array([np.broadcast_to(p1.lbasis(ub.X, k)[0], (nel, nq)) for k in range(3)])  # (3, nel, nq)
        self.edofs = ub.element_dofs                              # (12, nel)
        self.pdofs = mesh.t                                       # (3, nel): P1 numbers the vertices

    @property
    def pb(self):
        pb = self.__dict__.get("_pb")
        if pb is None:
            pb = self._pb = self.ub.with_element(ElementTriP1())
        return pb

    @property
    def Bt(self):
        """The g-vectors of the basis element-major, (nel, nq, 5, 12), kept: the layout the
        compiled contractions and the batched stiffness read contiguously."""
        Bt = self.__dict__.get("_Bt")
        if Bt is None:
            Bt = self._Bt = np.ascontiguousarray(self.B.transpose(2, 3, 0, 1))
        return Bt

    # -- fields at the quadrature points --------------------------------------------------------
    def g_of(self, du):
        """g-vectors of a displacement increment at the quadrature points: (5, nel, nq), the sum
        einsum("ajeq,je->aeq", B, du[edofs]) as a compiled element-major loop (_g_of;
        benchmarks/bench_tangent.py times it against the einsum)."""
        if not COMPILED:
            return np.einsum("ajeq,je->aeq", self.B, du[self.edofs])
        return _g_of(self.Bt, np.ascontiguousarray(du[self.edofs].T))

    def forces_of(self, *fields):
        """int P : B r dA of each element for each Piola field P (5, nel, nq): a (12, nel) array
        each, the sum einsum("ajeq,aeq,eq->je", B, P, w) as one compiled element-major pass
        over the basis for all the fields (_forces_of; benchmarks/bench_tangent.py times it
        against two einsums)."""
        if not COMPILED:
            return tuple(np.einsum("ajeq,aeq,eq->je", self.B, P, self.w, optimize=True) for P in fields)
        out = _forces_of(self.Bt, np.stack(fields), self.w)
        return tuple(out[i].T for i in range(len(fields)))

    def vec_of(self, u):
        return np.einsum("ajeq,je->aeq", self.V, u[self.edofs])

    def p_of(self, p):
        return np.einsum("keq,ke->eq", self.psi, p[self.pdofs])

    # -- element vectors and matrices -----------------------------------------------------------
    def stiffness_local(self, A):
        """int B^T A B r dA of each element for a field A of (5, 5) matrices given element-major,
        (nel, nq, 5, 5): (12, 12, nel). Batched matmuls on element-major copies of the basis: the
        same sum as einsum("ajeq,abeq,bkeq,eq->jke"), whose contraction path reshapes large
        temporaries and costs about three times as much (benchmarks/bench_tangent.py)."""
        Bt = self.Bt
        nel, nq = self.w.shape
        AB = A @ Bt
        AB *= self.w[:, :, None, None]
        K = np.swapaxes(Bt.reshape(nel, nq * 5, -1), 1, 2) @ AB.reshape(nel, nq * 5, -1)
        return K.transpose(1, 2, 0)

    def mass_local(self, rho):
        """Consistent mass (12, 12, nel) with weight rho r (kept: a Newton step asks for it at
        every residual evaluation on the same mesh)."""
        cache = self.__dict__.setdefault("_mass_local", {})
        if rho not in cache:
            cache[rho] = rho * np.einsum("ajeq,akeq,eq->jke", self.V, self.V, self.w, optimize=True)
        return cache[rho]

    def mass_matrix(self, rho):
        Me = self.mass_local(rho)
        ed = self.edofs
        rows = np.broadcast_to(ed[:, None, :], Me.shape).ravel()
        cols = np.broadcast_to(ed[None, :, :], Me.shape).ravel()
        return sp.csr_matrix((Me.ravel(), (rows, cols)), shape=(self.ub.N, self.ub.N))

    def load_vector(self, b):
        """int b . w r dA for a body force b (2, nel, nq) -> (N,)."""
        fe = np.einsum("ajeq,aeq,eq->je", self.V, b, self.w)
        return np.bincount(self.edofs.ravel(), weights=fe.ravel(), minlength=self.ub.N)

    def assemble_vector(self, fe, dofs, n):
        return np.bincount(dofs.ravel(), weights=fe.ravel(), minlength=n)

    def volume(self):
        """The medium's volume / 2 pi: int r dA."""
        return float(self.w.sum())


@njit(cache=True)
def _g_of(Bt, duT):
    nel, nq, na, nb = Bt.shape
    out = np.empty((na, nel, nq))
    for e in range(nel):
        for q in range(nq):
            for a in range(na):
                acc = 0.0
                for j in range(nb):
                    acc += Bt[e, q, a, j] * duT[e, j]
                out[a, e, q] = acc
    return out


@njit(cache=True)
def _forces_of(Bt, P, w):
    nel, nq, na, nb = Bt.shape
    nf = P.shape[0]
    out = np.zeros((nf, nel, nb))
    for e in range(nel):
        for q in range(nq):
            wq = w[e, q]
            for f in range(nf):
                for a in range(na):
                    c = P[f, a, e, q] * wq
                    for j in range(nb):
                        out[f, e, j] += Bt[e, q, a, j] * c
    return out


class Pattern:
    """Sparsity pattern of the reduced system [[Kuu, Kup, kuc], [Kpu, 0, 0], [kcu, 0, kcc]] of a
    mesh topology, and the loaded boundaries whose blocks it holds: `names` the pressure loads
    and, with a gas, the cavity (in the order of their Hessian blocks), `pieces` their oriented
    P2 facet dofs {name: (rdofs (3, nf), zdofs (3, nf))} (boundary_pieces), `cavity` the name
    of the gas's boundary (None without a gas: then no p1 unknown)."""

    def __init__(self, space, fixed_u, pieces=None, names=(), cavity=None):
        self.pieces = dict(pieces) if pieces else {}
        self.names = list(names)
        self.cavity = cavity
        self.gas = cavity is not None
        self.Nu, self.Np = space.ub.N, space.pb.N
        self.N = self.Nu + self.Np + (1 if self.gas else 0)
        free = np.ones(self.N, bool)
        free[fixed_u] = False
        self.free = free
        self.red = np.full(self.N, -1, np.int64)
        self.red[free] = np.arange(free.sum())
        self.n_red = int(free.sum())
        ed, pd = space.edofs, space.pdofs + self.Nu
        blocks = [
            (np.broadcast_to(ed[:, None, :], (12, 12, ed.shape[1])), np.broadcast_to(ed[None, :, :], (12, 12, ed.shape[1]))),
            (np.broadcast_to(ed[:, None, :], (12, 3, ed.shape[1])), np.broadcast_to(pd[None, :, :], (12, 3, ed.shape[1]))),
            (np.broadcast_to(pd[:, None, :], (3, 12, ed.shape[1])), np.broadcast_to(ed[None, :, :], (3, 12, ed.shape[1]))),
        ]
        for name in self.names:                      # Hessian blocks of pressure loads: (6, 6, nf)
            rd, zd = self.pieces[name]
            d = np.concatenate([rd, zd])             # (6, nf)
            blocks.append((np.broadcast_to(d[:, None, :], (6, 6, d.shape[1])),
                           np.broadcast_to(d[None, :, :], (6, 6, d.shape[1]))))
        if self.gas:
            rd, zd = self.pieces[cavity]
            d = np.concatenate([rd, zd]).ravel()
            c = np.full_like(d, self.N - 1)
            blocks += [(d, c), (c, d), (np.array([self.N - 1]), np.array([self.N - 1]))]
        rows = np.concatenate([b[0].ravel() for b in blocks])
        cols = np.concatenate([b[1].ravel() for b in blocks])
        rr, cc = self.red[rows], self.red[cols]
        keep = (rr >= 0) & (cc >= 0)
        self.keep = keep
        key = rr[keep] * self.n_red + cc[keep]
        uniq, self.inv = np.unique(key, return_inverse=True)
        r, c = np.divmod(uniq, self.n_red)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(r, minlength=self.n_red))])
        self.indices = c.astype(np.int32)
        self.nnz = uniq.size

    def matrix(self, parts):
        """CSR of the reduced system from the local blocks, in the order of the pattern."""
        data = np.concatenate([np.asarray(p, float).ravel() for p in parts])
        vals = np.bincount(self.inv, weights=data[self.keep], minlength=self.nnz)
        return sp.csr_matrix((vals, self.indices, self.indptr), shape=(self.n_red, self.n_red))


def boundary_pieces(space, names):
    """Oriented P2 facet node dofs of the named boundaries: {name: (rdofs (3, nf), zdofs (3, nf))}."""
    out = {}
    for name in names:
        facets = space.mesh.boundaries[name]
        out[name] = facet_nodes(space.ub, space.mesh, facets)
    return out
