"""radial.consistent.inter_ray_pressure_share, the diagnosis of scripts/consistent_fields.py
(docs/validation.md, "The pressure along the rays, point by point"): the inter-ray force's
share of the radial balance that (C6) leaves out, against its closed form for a shear field
tau = A sin(2 theta) / r^3."""
import types

import numpy as np
import pytest

import radial
from radial.consistent import inter_ray_pressure_share
from radial.rays import RaySet


def _field(rays, cr, A=1.0):
    """tau = A sin(2 theta) / r^3 at the half nodes' points of the start, and the closed form
    dp = A (6 cos^2 theta - 2) / 3 [(1/r1^3 - 1/r^3) - w (1/r1^3 - 1/r2^3)] at the node points
    ((1/sin) d(sin sin 2theta)/dtheta = 6 cos^2 theta - 2; int_r1^r dr'/r'^4 = (1/r1^3 - 1/r^3)/3)."""
    rq = np.cbrt(cr.rinit3)
    theta_h = np.append(0.5 * (rays.theta[:-1] + rays.theta[1:]), 0.0)
    r3h = np.ones_like(cr.rinit3)
    r3h[:-1] = 0.5 * (cr.rinit3[:-1] + cr.rinit3[1:])
    tau = A * np.sin(2 * theta_h)[:, None] / r3h
    tau[-1] = 0.0
    r1 = np.cbrt(cr.r1_0_3)[:, None]
    r2 = np.cbrt(cr.r1_0_3 + 3.0 * cr.W.sum(axis=1))[:, None]
    w = (1 / r1 - 1 / rq) / (1 / r1 - 1 / r2)
    c2 = np.cos(rays.theta)[:, None] ** 2
    exact = A * (6 * c2 - 2) / 3 * ((1 / r1 ** 3 - 1 / rq ** 3) - w * (1 / r1 ** 3 - 1 / r2 ** 3))
    return rq, tau, exact


def _error(nq, cells=200):
    sc = radial.load_scene("sand-404")
    rays = RaySet.build(sc, cells, "uniform")
    cr = rays.consistent_arrays(sc.values["charge.cavity_radius"], nq)
    rq, tau, exact = _field(rays, cr)
    dp = inter_ray_pressure_share(rays, cr, rq, tau, "radius")
    inside = rays.theta < np.radians(80)                 # the last rays end far out on the flat ground
    return np.max(np.abs(dp[inside] - exact[inside])) / np.max(np.abs(exact[inside]))


def test_the_share_at_the_radius_converges_to_its_closed_form():
    e16, e32, e64 = _error(16), _error(32), _error(64)
    assert e32 < 0.01
    assert e64 < 0.3 * e32 and e32 < 0.3 * e16              # second order in the points of a ray


def test_on_equally_long_rays_the_label_and_the_radius_agree():
    sc = radial.load_scene("sand-404")
    real = RaySet.build(sc, 100, "uniform")
    fake = types.SimpleNamespace(theta=real.theta, dtheta=real.dtheta, dc=real.dc, rho=real.rho, g=real.g,
                                 M=np.full_like(real.M, real.M[0]))
    cr = RaySet.consistent_arrays(fake, sc.values["charge.cavity_radius"], 16)
    rq, tau, exact = _field(fake, cr)
    by_radius = inter_ray_pressure_share(fake, cr, rq, tau, "radius")
    by_label = inter_ray_pressure_share(fake, cr, rq, tau, "label")
    scale = np.max(np.abs(by_radius))
    assert scale > 0
    assert np.max(np.abs(by_label - by_radius)) < 1e-12 * scale
    # and on the real (flat-ground) rays they do not: the label form holds the rays' change of length
    cr2 = real.consistent_arrays(sc.values["charge.cavity_radius"], 16)
    rq2, tau2, _ = _field(real, cr2)
    d = inter_ray_pressure_share(real, cr2, rq2, tau2, "label") - inter_ray_pressure_share(real, cr2, rq2, tau2)
    assert np.max(np.abs(d)) > 0.1 * np.max(np.abs(inter_ray_pressure_share(real, cr2, rq2, tau2)))


def test_a_bad_form_is_refused():
    sc = radial.load_scene("sand-404")
    rays = RaySet.build(sc, 50, "uniform")
    cr = rays.consistent_arrays(sc.values["charge.cavity_radius"], 8)
    with pytest.raises(ValueError, match="radius"):
        inter_ray_pressure_share(rays, cr, np.cbrt(cr.rinit3), np.zeros_like(cr.rinit3), at="fixed")


def test_the_label_form_sums_to_the_kernels_inter_ray_force(monkeypatch):
    """At the end of kernel chunks of a real run, sum_q flux / dc (the label form) equals the
    inter-ray force G of (C5) that the kernel stored for its last step (the same returned tau and
    geometry), to the cube roots' round-off."""
    from radial import consistent, solver
    from radial.consistent import inter_ray_fluxes
    from radial.kernel import W_R2H
    scene = radial.load_scene("schooner").replace(**{"model.variant": "consistent"})
    rays = RaySet.build(scene, 100, "uniform")
    original = consistent.run_dome_consistent
    errors = []

    def watched(r, cr, par, outs, state, cs, budget):
        status = original(r, cr, par, outs, state, cs, budget)
        n = cs.rq.shape[0]
        G_kernel = state.work[W_R2H, :n]
        if len(errors) < 3 and np.max(np.abs(G_kernel)) > 0:
            G = inter_ray_fluxes(cr, cs.rq, cs.tau, "label").sum(axis=1) / rays.dc
            errors.append(np.max(np.abs(G[:n - 1] - G_kernel[:n - 1])) / np.max(np.abs(G_kernel)))
        return status
    monkeypatch.setattr(consistent, "run_dome_consistent", watched)
    monkeypatch.setattr(solver, "CHUNK_WORK", 1)
    radial.solve(scene, 100, max_steps=200)
    assert len(errors) == 3
    assert max(errors) < 1e-4
