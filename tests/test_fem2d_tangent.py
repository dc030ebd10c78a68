"""The assembled Newton tangent of fem2d against a central difference of its residual, on the
Schooner coarse mesh at the start of the dome stage, with a displacement increment large enough
that a quarter of the points yield (so that the plastic branch of the return map counts)."""
import numpy as np
import pytest

from fem2d import dome
from fem2d.stepper import Simulation
from radial import load_scene


@pytest.fixture(scope="module")
def sim():
    scene = load_scene("schooner")
    setup, _ = dome.scene_setup(scene)
    rm, spec, _ = dome.scene_mesh(scene, "coarse")
    return Simulation(rm.quadratic(), setup, velocity=dome.initial_velocity(scene, spec.Rf))


def _unknowns(sim, amp, rng):
    st = sim.state
    pat = st.pattern
    du = amp * rng.standard_normal(pat.Nu)
    du[~pat.free[:pat.Nu]] = 0.0
    return np.concatenate([du, st.p, [st.p1]])


def test_tangent_is_the_derivative_of_the_residual(sim):
    rng = np.random.default_rng(2)
    st, pat, dt = sim.state, sim.state.pattern, 1e-3
    x = _unknowns(sim, 1e-3, rng)
    ev = sim._evaluate(st, x, dt, tangent=False)
    assert ev["m"]["plastic"].mean() > 0.1
    K = ev["tangent"]()                 # built after the residual, as modified Newton asks for it
    assert abs(K - sim._evaluate(st, x, dt, tangent=True)["K"]).max() == 0.0
    v = np.zeros_like(x)
    v[pat.free] = rng.standard_normal(pat.n_red)
    v[:pat.Nu] *= 1e-3
    v[pat.Nu:] *= 1e-3 * np.abs(x[pat.Nu:]).max()
    eps = 1e-6
    fd = ((sim._evaluate(st, x + eps * v, dt, tangent=False)["R"]
           - sim._evaluate(st, x - eps * v, dt, tangent=False)["R"]) / (2 * eps))[pat.free]
    assert np.linalg.norm(K @ v[pat.free] - fd) < 1e-8 * np.linalg.norm(fd)


def test_element_stiffness_is_the_einsum_sum(sim):
    sp_ = sim.state.space
    nel, nq = sp_.w.shape
    A = np.random.default_rng(3).standard_normal((5, 5, nel, nq))
    ref = np.einsum("ajeq,abeq,bkeq,eq->jke", sp_.B, A, sp_.B, sp_.w)
    K = sp_.stiffness_local(np.ascontiguousarray(np.moveaxis(A, (0, 1), (2, 3))))
    assert K.shape == (12, 12, nel)
    assert np.abs(K - ref).max() < 1e-12 * np.abs(ref).max()


def test_compiled_contractions_are_the_einsum_sums(sim):
    """Space.g_of and Space.forces_of (compiled element-major loops) against the einsum sums
    over the basis they replace."""
    sp_ = sim.state.space
    nel, nq = sp_.w.shape
    rng = np.random.default_rng(4)
    du = rng.standard_normal(sp_.ub.N)
    g = sp_.g_of(du)
    ref = np.einsum("ajeq,je->aeq", sp_.B, du[sp_.edofs])
    assert g.shape == (5, nel, nq) and np.abs(g - ref).max() < 1e-13 * np.abs(ref).max()
    P1, P2 = rng.standard_normal((2, 5, nel, nq))
    f1, f2 = sp_.forces_of(P1, P2)
    for P, f in ((P1, f1), (P2, f2)):
        ref = np.einsum("ajeq,aeq,eq->je", sp_.B, P, sp_.w)
        assert f.shape == (12, nel) and np.abs(f - ref).max() < 1e-13 * np.abs(ref).max()


def test_pressure_values_and_numbering_are_skfems(sim):
    """Space.psi and Space.pdofs (taken from the reference element and the vertices, without
    building the P1 basis) are what skfem's P1 basis of the same geometry gives."""
    sp_ = sim.state.space
    from skfem import ElementTriP1
    pb = sp_.ub.with_element(ElementTriP1())
    assert np.array_equal(sp_.pdofs, pb.element_dofs)
    assert np.array_equal(sp_.psi, np.array([np.asarray(pb.basis[k][0]) for k in range(3)]))
    assert sp_.pb.N == pb.N
