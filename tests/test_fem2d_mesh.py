"""Tests of the structured cavity-to-surface meshes of fem2d.mesh (geometry, tags, quality)."""
import math

import numpy as np
import pytest

skfem = pytest.importorskip("skfem")
pytest.importorskip("scipy")

from fem2d.mesh import (  # noqa: E402
    BOUNDARY_NAMES,
    RayMeshSpec,
    boundary_facets_by_vertices,
    distances_along_rays,
    quality,
    ray_angles,
    ray_mesh,
    ray_mesh_from_curves,
    signed_areas,
)

H, A, RF = 0.078, 0.033, 0.35  # the typical spec
TYPICAL = dict(n_theta_up=40, n_theta_down=12, n_r=30)


def exact_area(H, a, Rf):
    """Half-plane area: the far disk below z = 0 (minus its segment above), minus the cavity."""
    segment = Rf ** 2 * math.acos(H / Rf) - H * math.sqrt(Rf ** 2 - H ** 2)
    return 0.5 * (math.pi * Rf ** 2 - segment) - 0.5 * math.pi * a ** 2


def exact_volume(H, a, Rf):
    """Volume of revolution: the ball below z = 0 (minus the cap of height Rf - H), minus the
    cavity ball."""
    h = Rf - H
    cap = math.pi * h ** 2 * (3 * Rf - h) / 3
    return 4 / 3 * math.pi * Rf ** 3 - cap - 4 / 3 * math.pi * a ** 3


def area_and_volume(mesh):
    """Total area and 2 pi int r dA (exact per triangle: area times centroid radius)."""
    Ak = signed_areas(mesh.p, mesh.t)
    rc = mesh.p[0, mesh.t].mean(axis=0)
    return Ak.sum(), 2 * math.pi * np.sum(Ak * rc)


def facet_length(mesh, facets):
    """Total length of the given facets."""
    f = mesh.facets[:, facets]
    return float(np.hypot(*(mesh.p[:, f[1]] - mesh.p[:, f[0]])).sum())


@pytest.fixture(scope="module")
def typical():
    return ray_mesh(RayMeshSpec(H, A, RF, **TYPICAL))


@pytest.fixture(scope="module")
def typical_rays():
    return ray_mesh(RayMeshSpec(H, A, RF, **TYPICAL, method="rays"))


# ----------------------------------------------------------------------------- spec


@pytest.mark.parametrize("field,kw", [
    ("H", dict(H=-1.0)),
    ("a", dict(a=0.09)),  # a >= H
    ("a", dict(a=0.0)),
    ("Rf", dict(Rf=0.05)),  # Rf <= H
    ("n_theta_up", dict(n_theta_up=1)),
    ("n_theta_down", dict(n_theta_down=2.5)),
    ("n_r", dict(n_r=0)),
    ("max_growth", dict(max_growth=0.9)),
    ("method", dict(method="delaunay")),
    ("first_layer_factor", dict(first_layer_factor=0.0)),
])
def test_spec_validation_names_the_field(field, kw):
    args = dict(H=H, a=A, Rf=RF, **TYPICAL)
    args.update(kw)
    with pytest.raises(ValueError, match=rf"RayMeshSpec\.{field}\b"):
        RayMeshSpec(**args)


def test_from_angular_size_meets_the_targets():
    spec = RayMeshSpec.from_angular_size(H, A, RF, math.radians(3), math.radians(6), 20)
    rm = ray_mesh(spec)
    dxi = np.diff(rm.xi)
    # xi_c comes from a coarse solve: the steps meet the targets to within its error
    assert math.pi * dxi[:rm.i_corner].max() <= 1.01 * math.radians(3)
    assert math.pi * dxi[rm.i_corner:].max() <= 1.01 * math.radians(6)
    # and not much finer than asked
    assert math.pi * dxi[:rm.i_corner].max() > 0.9 * math.radians(3)
    spec_r = RayMeshSpec.from_angular_size(H, A, RF, 0.05, 0.1, 10, method="rays")
    ts = math.acos(H / RF)
    assert spec_r.n_theta_up == math.ceil(ts / 0.05)
    assert spec_r.n_theta_down == math.ceil((math.pi - ts) / 0.1)


# ----------------------------------------------------------------------------- geometry


@pytest.mark.parametrize("which", ["typical", "typical_rays"])
def test_all_triangles_counter_clockwise(which, request):
    rm = request.getfixturevalue(which)
    assert np.all(signed_areas(rm.mesh.p, rm.mesh.t) > 0)
    q = quality(rm.mesh)
    assert q["n_inverted"] == 0 and q["min_area"] > 0


def test_index_and_boundary_vertices_exact(typical):
    rm, spec = typical, RayMeshSpec(H, A, RF, **TYPICAL)
    p, idx, c = rm.mesh.p, rm.index, rm.centre
    nt = TYPICAL["n_theta_up"] + TYPICAL["n_theta_down"] + 1
    assert idx.shape == (nt, TYPICAL["n_r"] + 1)
    assert np.array_equal(np.sort(idx.ravel()), np.arange(p.shape[1]))
    assert rm.i_corner == TYPICAL["n_theta_up"]
    assert np.allclose(np.hypot(p[0, idx[:, 0]], p[1, idx[:, 0]] - c[1]), A, rtol=0, atol=1e-15)
    assert np.all(p[1, idx[:rm.i_corner + 1, -1]] == 0.0)
    far = idx[rm.i_corner:, -1]
    assert np.allclose(np.hypot(p[0, far], p[1, far] - c[1]), RF, rtol=0, atol=1e-15)
    rc, zc = p[:, rm.corner_vertex]
    assert zc == 0.0 and rc == pytest.approx(spec.corner[0], rel=1e-15)
    assert np.all(p[0, idx[0]] == 0.0) and np.all(p[0, idx[-1]] == 0.0)
    assert np.all(p[0] >= 0.0)


def chord_segments(P, c, R):
    """Area and volume of revolution of the circular segments cut off by the chords of the
    polyline P (2, n) of points on the circle |x - c| = R."""
    phi = np.arctan2(P[0], P[1] - c[1])
    d = np.abs(np.diff(phi))
    area = 0.5 * R ** 2 * (d - np.sin(d))
    dist = 4 * R * np.sin(d / 2) ** 3 / (3 * (d - np.sin(d)))  # centroid from c (Pappus)
    r_centroid = dist * np.sin(0.5 * (phi[1:] + phi[:-1]))
    return area.sum(), 2 * math.pi * np.sum(area * r_centroid)


def chord_deficits(rm):
    """(far area, far volume, cavity area, cavity volume) of the chord segments of rm."""
    p, idx, c = rm.mesh.p, rm.index, rm.centre
    return (*chord_segments(p[:, idx[rm.i_corner:, -1]], c, RF),
            *chord_segments(p[:, idx[:, 0]], c, A))


@pytest.mark.parametrize("which", ["typical", "typical_rays"])
def test_mesh_is_the_domain_minus_the_chord_segments(which, request):
    """The triangles tile exactly the domain with circular boundaries replaced by chords."""
    rm = request.getfixturevalue(which)
    area, vol = area_and_volume(rm.mesh)
    fa, fv, ca, cv = chord_deficits(rm)
    assert area == pytest.approx(exact_area(H, A, RF) - fa + ca, rel=1e-12)
    assert vol == pytest.approx(exact_volume(H, A, RF) - fv + cv, rel=1e-12)
    # the big far-circle chords next to the corner dominate: ~0.6 % and ~1.2 % (conformal)
    assert area == pytest.approx(exact_area(H, A, RF), rel=1e-2)
    assert vol == pytest.approx(exact_volume(H, A, RF), rel=2e-2)


@pytest.mark.parametrize("method", ["conformal", "rays"])
def test_area_and_volume_errors_converge(method):
    """Chord errors: second order in the line spacing, except that the conformal map's
    corner singularity makes the far-circle cells at the corner ~h^(alpha/pi) and the far
    error O(h^(3 alpha/pi)), alpha = pi - theta_s the corner angle (3 alpha/pi = 1.71 here)."""
    ex_a, ex_v = exact_area(H, A, RF), exact_volume(H, A, RF)
    hs, ea, ev, ec = [], [], [], []
    for k in (1, 2, 4, 8):
        rm = ray_mesh(RayMeshSpec(H, A, RF, 5 * k, 3 * k, 4 * k, method=method, oversample=2))
        area, vol = area_and_volume(rm.mesh)
        hs.append(1.0 / k)
        ea.append(abs(area - ex_a) / ex_a)
        ev.append(abs(vol - ex_v) / ex_v)
        ec.append(chord_deficits(rm)[2])
    slope = {name: np.polyfit(np.log(hs), np.log(e), 1)[0]
             for name, e in (("area", ea), ("volume", ev), ("cavity", ec))}
    assert 1.9 < slope["cavity"] < 2.1, slope
    if method == "rays":
        assert 1.9 < slope["area"] < 2.1 and 1.9 < slope["volume"] < 2.1, slope
    else:
        expected = 3 * (math.pi - math.acos(H / RF)) / math.pi
        assert abs(slope["area"] - expected) < 0.15 and abs(slope["volume"] - expected) < 0.15, \
            slope
    assert ea[-1] < 3e-3 and ev[-1] < 5e-3, (ea, ev)


# ----------------------------------------------------------------------------- boundaries


@pytest.mark.parametrize("which", ["typical", "typical_rays"])
def test_boundary_tags_partition_and_lengths(which, request):
    rm = request.getfixturevalue(which)
    m = rm.mesh
    assert set(m.boundaries) == set(BOUNDARY_NAMES)
    tagged = np.concatenate([m.boundaries[k] for k in BOUNDARY_NAMES])
    assert tagged.size == np.unique(tagged).size  # no facet in two tags
    assert np.array_equal(np.sort(tagged), np.sort(m.boundary_facets()))  # all of them
    n_up, n_dn, n_r = TYPICAL["n_theta_up"], TYPICAL["n_theta_down"], TYPICAL["n_r"]
    assert m.boundaries["cavity"].size == n_up + n_dn
    assert m.boundaries["surface"].size == n_up
    assert m.boundaries["far"].size == n_dn
    assert m.boundaries["axis"].size == 2 * n_r
    ts = math.acos(H / RF)
    L_cav = facet_length(m, m.boundaries["cavity"])
    L_far = facet_length(m, m.boundaries["far"])
    assert L_cav < math.pi * A and L_cav == pytest.approx(math.pi * A, rel=1e-3)  # chords
    assert L_far < RF * (math.pi - ts) and L_far == pytest.approx(RF * (math.pi - ts), rel=3e-3)
    assert facet_length(m, m.boundaries["surface"]) == pytest.approx(
        math.sqrt(RF ** 2 - H ** 2), rel=1e-13)
    # the far circle is centred on the charge: the lower axis piece is Rf - a long
    assert facet_length(m, m.boundaries["axis"]) == pytest.approx((H - A) + (RF - A), rel=1e-13)


def test_axis_vertices_exactly_on_axis_and_vertex_predicate(typical):
    m = typical.mesh
    f = m.facets[:, m.boundaries["axis"]]
    assert np.all(m.p[0, f] == 0.0)
    by_pred = boundary_facets_by_vertices(m, lambda x: x[0] == 0.0)
    assert np.array_equal(np.sort(by_pred), np.sort(m.boundaries["axis"]))
    c = typical.centre
    on_cav = boundary_facets_by_vertices(
        m, lambda x: np.abs(np.hypot(x[0], x[1] - c[1]) - A) < 1e-12)
    assert np.array_equal(np.sort(on_cav), np.sort(m.boundaries["cavity"]))
    # why the vertex test: facet midpoints on the curved wall lie inside the circle
    by_mid = m.facets_satisfying(lambda x: np.abs(np.hypot(x[0], x[1] - c[1]) - A) < 1e-12,
                                 boundaries_only=True)
    assert by_mid.size < on_cav.size


def test_p2_basis_and_cavity_facet_basis(typical):
    m = typical.mesh
    basis = skfem.Basis(m, skfem.ElementTriP2())
    assert basis.N == m.p.shape[1] + m.facets.shape[1]
    fb = skfem.FacetBasis(m, skfem.ElementTriP2(), facets=m.boundaries["cavity"])
    length = skfem.Functional(lambda w: 1.0 + 0.0 * w.x[0]).assemble(fb)
    assert length == pytest.approx(facet_length(m, m.boundaries["cavity"]), rel=1e-12)
    assert m.boundaries["cavity"].size == TYPICAL["n_theta_up"] + TYPICAL["n_theta_down"]


def test_quadratic_mesh_with_curved_edges():
    """MeshTri2 with the boundary midpoints on the circles: same tags, positive Jacobians,
    and an area error orders of magnitude below the straight mesh's, converging faster."""
    ex = exact_area(H, A, RF)
    hs, e2 = [], []
    for k in (1, 2, 4):
        rm = ray_mesh(RayMeshSpec(H, A, RF, 5 * k, 3 * k, 4 * k, oversample=2))
        m2 = rm.quadratic()
        assert isinstance(m2, skfem.MeshTri2)
        assert np.array_equal(m2.t, rm.mesh.t)
        for name in BOUNDARY_NAMES:
            assert np.array_equal(m2.boundaries[name], rm.mesh.boundaries[name])
        X = np.array([[1 / 3, 0.05, 0.9, 0.05], [1 / 3, 0.05, 0.05, 0.9]])
        assert m2._mapping().detDF(X).min() > 0
        nv = rm.mesh.p.shape[1]
        mid = m2.doflocs[:, nv + m2.boundaries["far"]]
        assert np.allclose(np.hypot(mid[0], mid[1] - rm.centre[1]), RF, rtol=1e-14)
        basis = skfem.Basis(m2, skfem.ElementTriP2(), intorder=6)
        area = skfem.Functional(lambda w: 1.0 + 0.0 * w.x[0]).assemble(basis)
        straight = area_and_volume(rm.mesh)[0]
        assert abs(area - ex) < 1e-2 * abs(straight - ex)
        hs.append(1.0 / k)
        e2.append(abs(area - ex))
    assert np.polyfit(np.log(hs), np.log(e2), 1)[0] > 2.8


# ----------------------------------------------------------------------------- quality


def test_quality_typical(typical):
    q = quality(typical.mesh)
    assert q["n_vertices"] == (52 + 1) * 31 and q["n_elements"] == 2 * 52 * 30
    assert q["min_angle_deg"] > 20.0
    assert q["max_angle_deg"] < 125.0
    assert q["max_aspect"] < 4.0
    # the first layer at the cavity is near-square in the upper (dome) part
    fa = typical.first_layer_aspect[1:typical.i_corner]
    assert np.all((fa > 0.8) & (fa < 1.25)), fa
    # and the layers grow by at most max_growth except on the lines next to the corner
    g = np.delete(typical.growth, [typical.i_corner - 1, typical.i_corner,
                                   typical.i_corner + 1, typical.i_corner + 2])
    assert g.max() <= 1.25


def test_straight_rays_make_slivers_at_the_corner(typical, typical_rays):
    """Documents why 'conformal' is the default: straight rays meet the ground at 90 - theta
    degrees, ~13 deg near the corner here."""
    assert quality(typical_rays.mesh)["min_angle_deg"] < 15.0
    assert quality(typical.mesh)["min_angle_deg"] > quality(typical_rays.mesh)["min_angle_deg"]


def test_quality_of_a_known_triangle():
    p = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    m = skfem.MeshTri(p, np.array([[0], [1], [2]]), sort_t=False)
    q = quality(m)
    assert q["min_angle_deg"] == pytest.approx(45.0)
    assert q["max_angle_deg"] == pytest.approx(90.0)
    assert q["max_aspect"] == pytest.approx(math.sqrt(3.0))
    assert q["min_area"] == pytest.approx(0.5)
    assert signed_areas(p, np.array([[0], [2], [1]]))[0] == pytest.approx(-0.5)


# ----------------------------------------------------------------------------- re-meshing


def dome_geometry(n1=150, n2=120):
    """A deformed geometry: cavity a (1 + 0.25 cos theta), ground raised into a dome
    z = 0.3 H exp(-(r / H)^2); the far circle unchanged."""
    from scipy.optimize import brentq

    c = np.array([0.0, -H])

    def f(r):
        return 0.3 * H * np.exp(-(r / H) ** 2)

    th_c = brentq(lambda t: -H + RF * math.cos(t) - f(RF * math.sin(t)), 0.1, math.pi / 2)
    theta = ray_angles(th_c, n1, n2)
    inner = A * (1 + 0.25 * np.cos(theta))
    r = np.linspace(0.0, RF * math.sin(th_c), 3000)
    poly = np.stack((r, f(r)))
    poly[:, -1] = [RF * math.sin(th_c), -H + RF * math.cos(th_c)]
    outer = np.full(theta.size, RF)
    outer[:n1] = distances_along_rays(c, theta[:n1], poly)
    return c, theta, inner, outer, n1, f


@pytest.mark.parametrize("method", ["conformal", "rays"])
def test_remesh_deformed_geometry(method):
    c, theta, inner, outer, n1, f = dome_geometry()
    # conformal: coarser lines than samples, exact far circle; rays: the samples' own rays
    kw = dict(n_theta_up=30, n_theta_down=10, far_radius=RF) if method == "conformal" else {}
    rm = ray_mesh_from_curves(c, theta, inner, outer, 24, i_corner=n1, method=method, **kw)
    m, idx, p = rm.mesh, rm.index, rm.mesh.p
    assert np.all(signed_areas(p, m.t) > 0)
    assert set(m.boundaries) == set(BOUNDARY_NAMES)
    tagged = np.concatenate([m.boundaries[k] for k in BOUNDARY_NAMES])
    assert tagged.size == np.unique(tagged).size
    assert np.array_equal(np.sort(tagged), np.sort(m.boundary_facets()))
    assert np.all(p[0, m.facets[:, m.boundaries["axis"]]] == 0.0)
    # boundary vertices on the curves: cavity radius law, dome height, far circle
    phi = np.arctan2(p[0, idx[:, 0]], p[1, idx[:, 0]] - c[1])
    s = np.hypot(p[0, idx[:, 0]], p[1, idx[:, 0]] - c[1])
    assert np.allclose(s, A * (1 + 0.25 * np.cos(phi)), rtol=1e-4)
    sv = idx[:rm.i_corner + 1, -1]
    assert np.allclose(p[1, sv], f(p[0, sv]), rtol=0, atol=1e-5)  # the sampled polyline's chords
    poly = c[:, None] + outer * np.stack((np.sin(theta), np.cos(theta)))
    phs = np.arctan2(p[0, sv], p[1, sv] - c[1])
    assert np.allclose(distances_along_rays(c, phs, poly[:, :n1 + 1], multiple="farthest"),
                       np.hypot(p[0, sv], p[1, sv] - c[1]), rtol=1e-12)  # on it exactly
    fv = idx[rm.i_corner:, -1]
    assert np.allclose(np.hypot(p[0, fv], p[1, fv] - c[1]), RF,
                       rtol=1e-15 if method == "conformal" else 1e-4)  # circle / its chords
    assert np.allclose(p[:, rm.corner_vertex], c + outer[n1] * np.array(
        [math.sin(theta[n1]), math.cos(theta[n1])]), rtol=0, atol=1e-15)
    # area: int (s_out^2 - s_in^2) / 2 dtheta of the star-shaped curves
    exact = np.trapezoid(0.5 * (outer ** 2 - inner ** 2), theta)
    # conformal: the coarse far chords at the corner (as for the flat ground) dominate
    assert area_and_volume(m)[0] == pytest.approx(exact, rel=1e-2 if method == "conformal"
                                                  else 1e-4)
    if method == "conformal":
        assert quality(m)["min_angle_deg"] > 20.0


def test_ray_mesh_from_curves_matches_ray_mesh_for_straight_rays():
    spec = RayMeshSpec(H, A, RF, 12, 6, 10, method="rays")
    rm = ray_mesh(spec)
    th = ray_angles(spec.theta_s, 12, 6)
    outer = np.where(np.arange(th.size) < 12, H / np.cos(th), RF)
    rm2 = ray_mesh_from_curves(rm.centre, th, np.full(th.size, A), outer, 10, i_corner=12,
                               method="rays")
    assert np.allclose(rm.mesh.p, rm2.mesh.p, rtol=0, atol=1e-14)
    assert np.array_equal(rm.mesh.t, rm2.mesh.t)
    for k in BOUNDARY_NAMES:
        assert np.array_equal(np.sort(rm.mesh.boundaries[k]), np.sort(rm2.mesh.boundaries[k]))


def test_ray_mesh_from_curves_conformal_close_to_ray_mesh():
    spec = RayMeshSpec(H, A, RF, 20, 8, 12)
    rm = ray_mesh(spec)
    th = ray_angles(spec.theta_s, 60, 30)
    outer = np.where(np.arange(th.size) < 60, H / np.cos(th), RF)
    rm2 = ray_mesh_from_curves(rm.centre, th, np.full(th.size, A), outer, 12, i_corner=60,
                               n_theta_up=20, n_theta_down=8)
    d = np.hypot(*(rm.mesh.p - rm2.mesh.p))
    assert d.max() < 0.02 * A  # the polyline curves differ from the circles by chords only


@pytest.mark.parametrize("kw,match", [
    (dict(i_corner=0), "i_corner"),
    (dict(i_corner=5, n_theta_up=1), "n_theta_up"),
    (dict(i_corner=5, method="x"), "method"),
])
def test_ray_mesh_from_curves_validation(kw, match):
    th = ray_angles(1.0, 5, 5)
    with pytest.raises(ValueError, match=match):
        ray_mesh_from_curves([0.0, -H], th, np.full(11, A), np.full(11, RF), 4, **kw)
    with pytest.raises(ValueError, match="theta"):
        ray_mesh_from_curves([0.0, -H], th[1:], np.full(10, A), np.full(10, RF), 4, i_corner=4)
    with pytest.raises(ValueError, match="outer"):
        ray_mesh_from_curves([0.0, -H], th, np.full(11, A), np.full(11, A), 4, i_corner=5)


# ----------------------------------------------------------------------------- distances


def test_distances_along_rays_recovers_a_star_shaped_curve():
    c = np.array([0.0, -H])

    def s(t):
        return A * (1 + 0.3 * np.cos(3 * t) + 0.1 * np.sin(t))

    tk = np.linspace(0.0, 2 * math.pi, 2001)  # closed curve, full plane
    pts = c[:, None] + s(tk) * np.stack((np.sin(tk), np.cos(tk)))
    rng = np.random.default_rng(1)
    tq = rng.uniform(0.0, 2 * math.pi, 200)
    got = distances_along_rays(c, tq, pts)
    assert np.allclose(got, s(tq), rtol=2e-5)  # chord error ~ (dtheta)^2
    got_k = distances_along_rays(c, tk[:-1:7], pts)
    assert np.allclose(got_k, s(tk[:-1:7]), rtol=1e-12)  # at the vertices: exact
    # an open half-plane arc: rays beyond it miss
    half = pts[:, :1001]
    with pytest.raises(ValueError, match="miss"):
        distances_along_rays(c, [4.0], half)
    assert np.isnan(distances_along_rays(c, [4.0], half, missing="nan")[0])
    # a curve crossed twice is not star-shaped
    zigzag = np.array([[0.0, 1.0, 0.0, 2.0], [1.0, 1.0, 2.0, 2.0]])
    with pytest.raises(ValueError, match="star-shaped"):
        distances_along_rays([0.0, 0.0], [0.3], zigzag)
    far = distances_along_rays([0.0, 0.0], [0.3], zigzag, multiple="farthest")[0]
    near = distances_along_rays([0.0, 0.0], [0.3], zigzag, multiple="nearest")[0]
    assert far > near > 0
