"""Tests of fem2d.transfer: point location in isoparametric meshes and field transfer between meshes."""
import json
import os
import subprocess
import sys
import textwrap

import matplotlib  # noqa: F401  (the test extra has it: the locator's fast path is tested here)
import numpy as np
import pytest

skfem = pytest.importorskip("skfem")
pytest.importorskip("scipy")

from fem2d.transfer import (  # noqa: E402
    Locator,
    QuadratureTransfer,
    conserved_remap_check,
    integrate_r,
    interpolation_matrix,
    project_reference,
    quadrature_points,
    transfer_nodal,
    transfer_quadrature,
    transfer_quadrature_nearest,
)

C = np.array([0.0, -0.5])          # centre of the half annulus (on the axis r = 0)
A_IN, R_OUT = 0.3, 1.0              # cavity and far radius


def bases(mesh):
    """Vector P2 and scalar P1 bases as fem2d.assembly.Space builds them."""
    ub = skfem.Basis(mesh, skfem.ElementVector(skfem.ElementTriP2()), intorder=4)
    return ub, ub.with_element(skfem.ElementTriP1())


def polar_mesh(n_rho, n_theta, a=A_IN, R=R_OUT, curved=True, jitter=0.0, seed=0):
    """Half annulus a <= |x - c| <= R, r >= 0 about c; curved: every node (mid-side ones too) mapped
    from a (rho, theta) tensor grid, so all edges are curved (isoparametric P2)."""
    rho = np.linspace(a, R, n_rho + 1)
    th = np.linspace(0.0, np.pi, n_theta + 1)
    m = skfem.MeshTri.init_tensor(rho, th)
    if jitter:
        rng = np.random.default_rng(seed)
        p = m.p.copy()
        inner = np.ones(p.shape[1], bool)
        inner[m.boundary_nodes()] = False
        p[:, inner] += jitter * rng.uniform(-1, 1, (2, inner.sum())) \
            * np.array([[(R - a) / n_rho], [np.pi / n_theta]])
        m = skfem.MeshTri(p, m.t)

    def polar(q):
        return np.stack([q[0] * np.sin(q[1]), C[1] - q[0] * np.cos(q[1])])

    if curved:
        m2 = skfem.MeshTri2.from_mesh(m)
        dl = polar(m2.doflocs)
        dl[0, np.abs(dl[0]) < 1e-14] = 0.0
        return skfem.MeshTri2(dl, m2.t, sort_t=False)
    p = polar(m.p)
    p[0, np.abs(p[0]) < 1e-14] = 0.0
    return skfem.MeshTri2.from_mesh(skfem.MeshTri(p, m.t))


def rect_mesh(nx, ny, jitter=0.0, seed=0, grade=1.0):
    """Straight-edged MeshTri2 of the rectangle [0, 1] x [-1, 0], interior vertices jittered."""
    x = np.linspace(0.0, 1.0, nx + 1) ** grade
    y = np.linspace(-1.0, 0.0, ny + 1)
    m = skfem.MeshTri.init_tensor(x, y)
    if jitter:
        rng = np.random.default_rng(seed)
        p = m.p.copy()
        inner = np.ones(p.shape[1], bool)
        inner[m.boundary_nodes()] = False
        p[:, inner] += jitter * rng.uniform(-1, 1, (2, inner.sum())) * np.array([[1 / nx], [1 / ny]])
        m = skfem.MeshTri(p, m.t)
    return skfem.MeshTri2.from_mesh(m)


def vec_dofs(ub, fun):
    """Nodal dof vector of the vector P2 field fun(x) -> (2, n) (each component at its dofs)."""
    u = np.zeros(ub.N)
    for c, idx in enumerate(ub.split_indices()):
        u[idx] = fun(ub.doflocs[:, idx])[c]
    return u


def quad_field(x):
    r, z = x
    return np.stack([0.3 + 1.2 * r - 0.7 * z + 0.9 * r * r - 0.4 * r * z + 0.25 * z * z,
                     -0.1 + 0.5 * r + 2.0 * z - 0.6 * r * r + 1.1 * r * z - 0.8 * z * z])


def lin_field(x):
    r, z = x
    return np.stack([0.3 + 1.2 * r - 0.7 * z, -0.1 + 0.5 * r + 2.0 * z])


def random_in_annulus(n, rng, a=A_IN, R=R_OUT):
    rho = np.sqrt(rng.uniform(a * a, R * R, n))
    th = rng.uniform(0, np.pi, n)
    return np.stack([rho * np.sin(th), C[1] - rho * np.cos(th)])


# ----------------------------------------------------------------------------- location


def test_geometry_and_inverse_match_skfem_mapping():
    mesh = polar_mesh(4, 6)
    loc = Locator(mesh)
    assert loc.curved.all()
    rng = np.random.default_rng(1)
    E = rng.integers(0, mesh.t.shape[1], 200)
    X = project_reference(rng.uniform(0.02, 0.9, (2, 200)) * 0.9)
    x = mesh.mapping().F(X[:, :, None], tind=E)[:, :, 0]
    assert np.abs(loc._F(X, E) - x).max() < 1e-14
    J = mesh.mapping().DF(X[:, :, None], tind=E)[:, :, :, 0]
    assert np.abs(loc.jacobian(X, E) - J).max() < 1e-13
    Xs = mesh.mapping().invF(x[:, :, None], tind=E)[:, :, 0]    # skfem's Newton, inside points
    assert np.abs(loc.invert(x, E) - Xs).max() < 1e-10
    assert np.abs(loc.invert(x, E) - X).max() < 1e-12


def test_locate_recovers_element_and_reference_coordinates_in_curved_mesh():
    mesh = polar_mesh(5, 8)
    loc = Locator(mesh)
    rng = np.random.default_rng(2)
    n = 3000
    E = rng.integers(0, mesh.t.shape[1], n)
    X = rng.dirichlet([2.0, 2.0, 2.0], n).T[1:]                  # well inside the triangle
    x = loc._F(X, E)
    res = loc.locate(x)
    assert np.array_equal(res.element, E)
    assert np.abs(res.ref - X).max() < 1e-11
    assert res.inside.all() and np.abs(res.distance).max() == 0.0
    # points in the slivers between the chords and the curved far boundary: missed by the
    # straight triangles, found by the fallback
    far = np.isclose(np.linalg.norm(mesh.p - C[:, None], axis=0), R_OUT)
    ids = np.nonzero(far[mesh.t].sum(axis=0) == 2)[0]
    k = np.argmax(far[mesh.t[:, ids]] == 0, axis=0)               # the vertex off the boundary
    # reference point near the middle of the boundary edge: the edge opposite vertex k
    edge_mid = {0: (0.5, 0.5), 1: (0.0, 0.5), 2: (0.5, 0.0)}
    Xb = np.array([edge_mid[int(kk)] for kk in k]).T
    Xin = Xb + 0.01 * (np.array([[0, 1, 0], [0, 0, 1]])[:, k] - Xb)
    xs = loc._F(Xin, ids)
    assert np.all(loc.trifinder(xs[0], xs[1]) == -1)              # outside the chords
    res = loc.locate(xs)
    assert np.array_equal(res.element, ids) and res.inside.all()
    assert np.abs(res.ref - Xin).max() < 1e-11


def test_project_reference_is_the_nearest_point_of_the_triangle():
    rng = np.random.default_rng(3)
    X = rng.uniform(-1.5, 2.5, (2, 600))
    g = np.linspace(0, 1, 101)
    grid = np.array(np.meshgrid(g, g)).reshape(2, -1)
    grid = grid[:, grid.sum(axis=0) <= 1]
    inside = (X.min(axis=0) >= 0) & (X.sum(axis=0) <= 1)
    A = np.array([[1.0, 0.7], [0.2, 2.0]])                        # a sheared physical triangle
    for G in (None, np.broadcast_to((A.T @ A)[:, :, None], (2, 2, X.shape[1]))):
        P = project_reference(X, G)
        assert P.min() >= 0 and (P.sum(axis=0) <= 1 + 1e-15).all()
        M = np.eye(2) if G is None else A
        d = M @ (X[:, :, None] - grid[:, None, :]).reshape(2, -1)
        brute = np.sqrt((d ** 2).sum(axis=0)).reshape(X.shape[1], -1).min(axis=1)
        assert np.all(np.linalg.norm(M @ (P - X), axis=0) <= brute + 1e-12)
        assert np.array_equal(P[:, inside], X[:, inside])


def test_locate_100k_points():
    """100k random points of a 4800-element curved mesh: all but the boundary slivers found
    inside, each mapped back onto itself by its element's map, and the rest at most the
    boundary error away. (Its speed is measured by benchmarks/bench_locate.py.)"""
    mesh = polar_mesh(40, 60)                                     # 4800 curved elements
    loc = Locator(mesh)
    rng = np.random.default_rng(4)
    x = random_in_annulus(100_000, rng)
    res = loc.locate(x)
    ins = res.inside
    assert ins.mean() > 0.99                                       # all but the boundary slivers
    assert np.abs(loc._F(res.ref[:, ins], res.element[ins]) - x[:, ins]).max() < 1e-11
    # points beyond the (curved P2) boundary are at most the boundary error away
    assert res.distance.max() < 1e-3


# the same location without matplotlib, in a child process where it cannot be imported: the
# trapezoid map is missing, and stage 2 (nearest centroids, Newton, projection) locates every point
_LOCATE_CHILD = textwrap.dedent("""
    import importlib.abc, json, sys
    block = json.loads(sys.argv[1])
    if block:
        class NoMatplotlib(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path, target=None):
                if name == "matplotlib" or name.startswith("matplotlib."):
                    raise ImportError("matplotlib is blocked in this test")
                return None
        sys.meta_path.insert(0, NoMatplotlib())
    import numpy as np
    from fem2d.mesh import RayMeshSpec, ray_mesh
    from fem2d.transfer import Locator
    old = ray_mesh(RayMeshSpec(0.078, 0.033, 0.35, 10, 4, 8)).quadratic()
    new = ray_mesh(RayMeshSpec(0.078, 0.033, 0.35, 13, 5, 10)).quadratic()
    rng = np.random.default_rng(21)
    # the dof locations of another mesh of the domain (what re-meshing locates), and random
    # points of the box around it (inside, in the slivers at curved edges, and outside)
    box = np.stack([rng.uniform(0.0, 0.36, 3000), rng.uniform(-0.43, 0.01, 3000)])
    x = np.concatenate([new.doflocs, box], axis=1)
    loc = Locator(old)
    res = loc.locate(x)
    json.dump(dict(matplotlib_loaded="matplotlib" in sys.modules, trifinder=loc.trifinder is not None,
                   x=x.tolist(), element=res.element.tolist(), ref=res.ref.tolist(), inside=res.inside.tolist(),
                   distance=res.distance.tolist()), sys.stdout)
""")


def _locate_in_child(block):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (os.path.dirname(os.path.dirname(
        os.path.abspath(__file__))), os.environ.get("PYTHONPATH")) if p))
    out = subprocess.run([sys.executable, "-c", _LOCATE_CHILD, json.dumps(block)], capture_output=True,
                         text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    return d, {k: np.asarray(d[k]) for k in ("x", "element", "ref", "inside", "distance")}


def test_locate_without_matplotlib_finds_the_same_elements():
    """The locator's fallback when matplotlib cannot be imported (the base install has no
    matplotlib): in a child process whose import of matplotlib raises ImportError, the
    locator has no trapezoid map and stage 2 locates every point; it must find the same
    element, reference coordinates, inside flags and distances as the matplotlib path (run
    in a child process without the block, the same code) for the dof locations of another
    mesh of the domain and random points in and around it; a point on an edge or vertex
    shared by two elements may get either, but then its reference coordinates must be on the
    triangle's edge and its element's map must give the point back (checked here with the
    old mesh's element maps). It can fail: a fallback that misses elements (too few
    candidates, a wrong screen of the straight triangles) or gets other reference coordinates
    gives other answers; and the child checks that matplotlib was really not loaded under
    the block and really used without it."""
    from fem2d.mesh import RayMeshSpec, ray_mesh

    blocked, b = _locate_in_child(True)
    normal, a = _locate_in_child(False)
    assert not blocked["matplotlib_loaded"] and not blocked["trifinder"]
    assert normal["matplotlib_loaded"] and normal["trifinder"]
    assert np.array_equal(a["x"], b["x"])
    ins = a["inside"]
    assert ins.sum() > 0.5 * ins.size and not ins.all()                  # points of both kinds
    assert np.array_equal(b["inside"], ins)
    same = b["element"] == a["element"]
    edge = np.minimum(np.minimum(b["ref"][0], b["ref"][1]), 1.0 - b["ref"][0] - b["ref"][1])
    assert np.all(same | (ins & (np.abs(edge) < 1e-10))), np.flatnonzero(~same)
    assert same.mean() > 0.999, same.mean()
    assert np.abs(b["ref"] - a["ref"])[:, same].max() < 1e-12
    assert np.abs(b["distance"] - a["distance"]).max() < 1e-12
    loc = Locator(ray_mesh(RayMeshSpec(0.078, 0.033, 0.35, 10, 4, 8)).quadratic())
    assert np.abs(loc._F(b["ref"][:, ins], b["element"][ins]) - b["x"][:, ins]).max() < 1e-12


# ----------------------------------------------------------------------------- nodal fields


def test_quadratic_vector_field_p2_exact_between_different_meshes():
    ua, _ = bases(rect_mesh(7, 9, jitter=0.3, seed=5, grade=1.3))
    ub, _ = bases(rect_mesh(11, 6, jitter=0.3, seed=6))
    u_old = vec_dofs(ua, quad_field)
    u_new = transfer_nodal(ua, ub, u_old)
    assert np.abs(u_new - vec_dofs(ub, quad_field)).max() < 1e-12
    back = transfer_nodal(ub, ua, u_new)                          # and back
    assert np.abs(back - u_old).max() < 1e-12


def test_linear_p1_and_quadratic_p2_scalar_exact():
    ma, mb = rect_mesh(6, 8, jitter=0.3, seed=7), rect_mesh(9, 5, jitter=0.3, seed=8)
    _, pa = bases(ma)
    _, pb = bases(mb)
    lin = lambda x: 0.4 - 1.3 * x[0] + 2.1 * x[1]                  # noqa: E731
    p_new = transfer_nodal(pa, pb, lin(pa.doflocs))
    assert np.abs(p_new - lin(pb.doflocs)).max() < 1e-12
    sa = skfem.Basis(ma, skfem.ElementTriP2(), intorder=4)
    sb = skfem.Basis(mb, skfem.ElementTriP2(), intorder=4)
    quad = lambda x: quad_field(x)[1]                              # noqa: E731
    assert np.abs(transfer_nodal(sa, sb, quad(sa.doflocs)) - quad(sb.doflocs)).max() < 1e-12


def test_linear_vector_field_exact_through_curved_elements():
    ua, _ = bases(polar_mesh(5, 8))
    # a different, curved mesh of a sub-domain (every new node inside the old mesh)
    ub, _ = bases(polar_mesh(7, 5, a=A_IN + 0.02, R=R_OUT - 0.02, jitter=0.3))
    u_new = transfer_nodal(ua, ub, vec_dofs(ua, lin_field))
    assert np.abs(u_new - vec_dofs(ub, lin_field)).max() < 1e-12


def test_interpolation_matrix_at_points_against_formula():
    ua, pa = bases(rect_mesh(6, 7, jitter=0.3, seed=9))
    rng = np.random.default_rng(10)
    x = np.stack([rng.uniform(0, 1, 500), rng.uniform(-1, 0, 500)])
    P = interpolation_matrix(ua, x)
    assert P.shape == (1000, ua.N)
    v = P @ vec_dofs(ua, quad_field)
    ex = quad_field(x)
    assert np.abs(v[:500] - ex[0]).max() < 1e-12                  # r values first ...
    assert np.abs(v[500:] - ex[1]).max() < 1e-12                  # ... then z values
    lin = lambda x: 1.0 + 0.5 * x[0] - 2.0 * x[1]                  # noqa: E731
    Pp = interpolation_matrix(pa, x, locator=Locator(pa.mesh))
    assert Pp.shape == (500, pa.N)
    assert np.abs(Pp @ lin(pa.doflocs) - lin(x)).max() < 1e-12
    # curved mesh: linear vector field at random points of the domain
    uc, _ = bases(polar_mesh(4, 6))
    xc = random_in_annulus(400, rng, a=A_IN + 0.01, R=R_OUT - 0.01)
    vc = interpolation_matrix(uc, xc) @ vec_dofs(uc, lin_field)
    assert np.abs(vc - lin_field(xc).ravel()).max() < 1e-12


def test_points_slightly_outside_get_clamped_boundary_values():
    ua, _ = bases(rect_mesh(5, 6, jitter=0.2, seed=11))
    rng = np.random.default_rng(12)
    s = rng.uniform(0, 1, 100)
    xb = np.concatenate([np.stack([np.ones(100), -s]), np.stack([s, np.zeros(100)])], axis=1)
    xo = xb + 1e-6 * np.concatenate([np.tile([[1.0], [0.0]], 100), np.tile([[0.0], [1.0]], 100)],
                                    axis=1)
    loc = Locator(ua.mesh)
    res = loc.locate(xo)
    assert not res.inside.any()
    assert np.allclose(res.distance, 1e-6, rtol=1e-6)
    assert res.ref.min() >= 0 and res.ref.sum(axis=0).max() <= 1 + 1e-15
    v = interpolation_matrix(ua, xo, loc) @ vec_dofs(ua, quad_field)
    assert np.isfinite(v).all()
    assert np.abs(v - quad_field(xb).ravel()).max() < 1e-12       # clamped onto the boundary
    # curved boundary: points on the far arc of the mesh pushed 1e-6 outwards
    uc, _ = bases(polar_mesh(4, 8))
    lc = Locator(uc.mesh)
    far = np.isclose(np.linalg.norm(uc.mesh.p - C[:, None], axis=0), R_OUT)
    ids = np.nonzero(far[uc.mesh.t].sum(axis=0) == 2)[0]
    k = np.argmax(far[uc.mesh.t[:, ids]] == 0, axis=0)
    t = rng.uniform(0.05, 0.95, ids.size)
    edge = {0: ((1, 0), (0, 1)), 1: ((0, 0), (0, 1)), 2: ((0, 0), (1, 0))}  # edge opposite k
    Xb = np.array([(1 - tt) * np.array(edge[int(kk)][0]) + tt * np.array(edge[int(kk)][1])
                   for kk, tt in zip(k, t)]).T
    xb = lc._F(Xb, ids)
    xo = xb + 1e-6 * (xb - C[:, None]) / np.linalg.norm(xb - C[:, None], axis=0)
    res = lc.locate(xo)
    assert not res.inside.any()
    assert np.abs(res.distance - 1e-6).max() < 1e-8
    v = interpolation_matrix(uc, xo, lc) @ vec_dofs(uc, lin_field)
    assert np.isfinite(v).all()
    assert np.abs(v - lin_field(xb).ravel()).max() < 1e-8
    # far outside: still finite, reference coordinates in the triangle
    res = lc.locate(np.array([[2.0, 0.0, 0.5], [0.0, 0.8, -0.5]]))
    assert res.ref.min() >= 0 and res.ref.sum(axis=0).max() <= 1 + 1e-15
    assert not res.inside[:2].any()


def test_transfer_between_ray_meshes():
    from fem2d.mesh import RayMeshSpec, ray_mesh

    old = ray_mesh(RayMeshSpec(0.078, 0.033, 0.35, 10, 4, 8)).quadratic()
    new = ray_mesh(RayMeshSpec(0.078, 0.033, 0.35, 13, 5, 10)).quadratic()
    ua, _ = bases(old)
    ub, _ = bases(new)
    res = Locator(old).locate(ub.doflocs)
    assert res.distance.max() < 1e-3 * 0.35                      # boundary-fit mismatch only
    u_new = transfer_nodal(ua, ub, vec_dofs(ua, lin_field))
    assert np.abs(u_new - vec_dofs(ub, lin_field)).max() < 5e-3 * 0.35


# ----------------------------------------------------------------------------- quadrature data


@pytest.fixture(scope="module")
def annulus_pair():
    ua, _ = bases(polar_mesh(6, 9, jitter=0.3, seed=13))
    ub, _ = bases(polar_mesh(8, 7, jitter=0.3, seed=14))
    return ua, ub


@pytest.mark.parametrize("method", ["lumped", "linear"])
def test_constant_quadrature_data_stays_constant(annulus_pair, method):
    ua, ub = annulus_pair
    nel, nq = ua.dx.shape
    q = np.empty((3, 2, nel, nq))
    q[:] = np.array([1.5, -2.0, 0.0, 7.0, 1e5, -3e-3]).reshape(3, 2, 1, 1)
    out = transfer_quadrature(ua, ub, q, method=method)
    assert out.shape == (3, 2) + ub.dx.shape
    assert np.abs(out - q[..., :1, :1]).max() <= 1e-12 * 1e5


def _linear_errors(method, levels=(1, 2, 4)):
    hs, errs = [], []
    for k in levels:
        ua, _ = bases(polar_mesh(3 * k, 4 * k, jitter=0.2, seed=k))
        ub, _ = bases(polar_mesh(4 * k, 3 * k, jitter=0.2, seed=10 + k))
        f = lambda x: 1.0 + 2.0 * x[0] - 3.0 * x[1]               # noqa: E731
        q = f(np.asarray(ua.global_coordinates()))
        out = transfer_quadrature(ua, ub, q, method=method)
        exact = f(np.asarray(ub.global_coordinates()))
        w = ub.dx * np.asarray(ub.global_coordinates())[0]
        errs.append(np.sqrt(np.sum(w * (out - exact) ** 2) / np.sum(w * exact ** 2)))
        hs.append(1.0 / k)
    return np.array(hs), np.array(errs)


@pytest.mark.parametrize("method,min_order", [("lumped", 0.9), ("linear", 1.5)])
def test_linear_quadrature_data_converges(method, min_order):
    hs, errs = _linear_errors(method)
    order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    print(method, errs, f"order {order:.2f}")
    assert np.all(np.diff(errs) < 0)
    assert order > min_order
    assert errs[-1] < 0.02


@pytest.mark.parametrize("method", ["lumped", "linear"])
def test_bounded_quadrature_data_stays_bounded(annulus_pair, method):
    ua, ub = annulus_pair
    x = np.asarray(ua.global_coordinates())
    rho = np.linalg.norm(x - C[:, None, None], axis=0)
    smooth = np.tanh(40 * (rho - 0.6)) * np.cos(7 * x[1])
    jump = np.where(x[0] + x[1] > -0.3, 1.0, -1.0)
    q = np.stack([smooth, jump, np.clip(3 * np.sin(9 * x[0]), -1, 1)])
    assert q.min() >= -1 and q.max() <= 1
    out = transfer_quadrature(ua, ub, q, method=method)
    assert out.min() >= -1.0 and out.max() <= 1.0
    for k in range(3):
        assert out[k].min() >= q[k].min() and out[k].max() <= q[k].max()
    assert np.ptp(out[1]) > 1.5                                    # not smeared to nothing
    raw = transfer_quadrature(ua, ub, q, method=method, clip=False)   # no round-off guard
    assert raw.min() >= -1 - 1e-13 and raw.max() <= 1 + 1e-13
    assert np.abs(raw - out).max() < 1e-13


def test_lumped_transfer_is_a_convex_combination_and_conserves_on_the_old_mesh(annulus_pair):
    ua, ub = annulus_pair
    T = QuadratureTransfer(ua, ub)
    M = (T.evaluation @ T.projection).tocsr()
    assert M.data.min() >= 0
    assert np.abs(np.asarray(M.sum(axis=1)).ravel() - 1).max() < 1e-13
    # projecting onto P1 with the weight r conserves int q r dA exactly on the old mesh
    x = np.asarray(ua.global_coordinates())
    q = np.exp(x[0]) * np.cos(3 * x[1])
    same = transfer_quadrature(ua, ua, q)
    rep = conserved_remap_check(ua, q, ua, same)
    assert abs(rep["relative"]) < 1e-12
    q = 2.0 + q                                                    # a positive field
    rep = conserved_remap_check(ua, q, ub, transfer_quadrature(ua, ub, q))
    assert abs(rep["relative"]) < 2e-3
    assert abs(rep["volume_new"] / rep["volume_old"] - 1) < 1e-3
    assert abs(rep["volume_old"] - (R_OUT ** 3 - A_IN ** 3) * 2 / 3) < 1e-3   # int r dA


def test_integrate_r_of_dof_vectors(annulus_pair):
    ua, _ = annulus_pair
    pa = ua.with_element(skfem.ElementTriP1())
    ones = np.ones(pa.N)
    assert abs(integrate_r(pa, ones) - integrate_r(pa, np.ones(pa.dx.shape))) < 1e-14


def test_nearest_transfer_of_flags(annulus_pair):
    ua, ub = annulus_pair
    x = np.asarray(ua.global_coordinates())
    flags = x[0] > 0.5
    same = transfer_quadrature_nearest(ua, ua, flags)
    assert same.dtype == bool and np.array_equal(same, flags)
    out = transfer_quadrature_nearest(ua, ub, np.stack([flags, ~flags]))
    assert out.shape == (2,) + ub.dx.shape and out.dtype == bool
    xo, xn = quadrature_points(ua), quadrature_points(ub)
    idx = np.argmin(((xn[:, :, None] - xo[:, None, :]) ** 2).sum(axis=0), axis=1)
    assert np.array_equal(out[0].ravel(), flags.ravel()[idx])
    assert np.array_equal(out[1], ~out[0])
