"""The material update and its tangents, against finite differences and closed forms."""
import numpy as np
import pytest

from fem2d.material import M_VEC, S2, jacobian, piola, return_map, rotate, strain_increment

rng = np.random.default_rng(3)


def fd(f, x, h=1e-7):
    """Central differences of f (returns array (m,)) at x (n,) -> (m, n)."""
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        cols.append((f(x + e) - f(x - e)) / (2 * h))
    return np.array(cols).T


def test_jacobian_and_its_derivative():
    g = 0.1 * rng.standard_normal(5)
    J, dJ = jacobian(g)
    F = np.array([[1 + g[0], g[1], 0], [g[2], 1 + g[3], 0], [0, 0, 1 + g[4]]])
    assert J == pytest.approx(np.linalg.det(F))
    assert np.allclose(dJ, fd(lambda x: np.array([jacobian(x)[0]]), g)[0], atol=1e-7)


def test_strain_increment_tangent_and_small_strain_limit():
    g = 0.1 * rng.standard_normal(5)
    de, w, E = strain_increment(g)
    assert np.allclose(E, fd(lambda x: strain_increment(x)[0], g), atol=1e-6)
    g0 = 1e-7 * rng.standard_normal(5)
    de0, w0, _ = strain_increment(g0)
    assert np.allclose(de0, [g0[0], g0[3], g0[4], (g0[1] + g0[2]) / S2], rtol=1e-5, atol=1e-20)
    assert w0 == pytest.approx(0.5 * (g0[1] - g0[2]), rel=1e-5)


def test_rotation_is_a_rotation():
    s = rng.standard_normal(4)
    r = rotate(s, 0.3)
    assert np.dot(r, r) == pytest.approx(np.dot(s, s))               # invariants kept
    assert r[0] + r[1] == pytest.approx(s[0] + s[1])
    assert r[2] == s[2]


def test_piola_tangents():
    g = 0.1 * rng.standard_normal(5)
    sig = rng.standard_normal(4)
    P, dPds, dPdg = piola(sig, g)
    assert np.allclose(dPds, fd(lambda x: piola(x, g)[0], sig), atol=1e-6)
    assert np.allclose(dPdg, fd(lambda x: piola(sig, x)[0], g), atol=1e-6)
    # P = J sigma F^-T
    F = np.array([[1 + g[0], g[1]], [g[2], 1 + g[3]]])
    S = np.array([[sig[0], sig[3] / S2], [sig[3] / S2, sig[1]]])
    J = np.linalg.det(F) * (1 + g[4])
    P2 = J * S @ np.linalg.inv(F).T
    assert np.allclose(P[:4], [P2[0, 0], P2[0, 1], P2[1, 0], P2[1, 1]])
    assert P[4] == pytest.approx(J * sig[2] / (1 + g[4]))


@pytest.mark.parametrize("state", ["elastic", "plastic"])
def test_return_map_tangent(state):
    mu, c, k = 1.0, (10.0 if state == "elastic" else 0.01), 0.3
    s_old = np.zeros(4)
    g = 0.01 * rng.standard_normal(5)
    p = np.array(0.05)
    out = return_map(s_old, g, p, mu, c, k)
    assert bool(out["plastic"]) is (state == "plastic")
    # ds/dg = D E (the rotation of s_old = 0 does nothing), ds/dp
    num = fd(lambda x: return_map(s_old, x, p, mu, c, k)["s"], g)
    assert np.allclose(np.einsum("ij,jk->ik", out["D"], out["E"]), num, atol=1e-6)
    nump = (return_map(s_old, g, p + 1e-7, mu, c, k)["s"] - return_map(s_old, g, p - 1e-7, mu, c, k)["s"]) / 2e-7
    assert np.allclose(out["dsdp"], nump, atol=1e-6)
    if state == "plastic":
        tau = np.sqrt(np.dot(out["s"], out["s"]) / 2)
        assert tau == pytest.approx(c + k * 0.05)
    assert np.dot(out["s"], M_VEC) == pytest.approx(0.0, abs=1e-14)   # deviatoric
