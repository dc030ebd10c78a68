"""The ballistic stage (section 5) on cases worked by hand."""
import math

import numpy as np
import pytest

from radial.ballistics import (ballistic_stage, crater_from_margin, flight_distance, heap_from_segments,
                               is_ejected, slope_corrected_radius)


def test_ejection_test_matches_5_1_for_a_ray():
    g, H, theta = 9.81, 10.0, math.radians(30)
    r0 = 8.0
    z = r0 * math.cos(theta) - H                       # below the surface
    need = math.sqrt(2 * g * (H - r0 * math.cos(theta))) / math.cos(theta)   # (5.1) at equality
    for v0, expect in ((0.99 * need, False), (1.01 * need, True)):
        assert bool(is_ejected(z, v0 * math.cos(theta), g)) is expect
    assert not is_ejected(z, -20.0, g)                 # moving down: not thrown out
    assert is_ejected(0.5, 0.1, g)                     # already above the surface


def test_flight_distance_matches_5_2():
    g, H, theta, r0, v0 = 9.81, 10.0, math.radians(40), 9.0, 25.0
    w, u = v0 * math.cos(theta), v0 * math.sin(theta)
    L = flight_distance(r0 * math.sin(theta), r0 * math.cos(theta) - H, u, w, g)
    expect = r0 * math.sin(theta) + v0 * math.sin(theta) * (
        v0 * math.cos(theta) + math.sqrt((v0 * math.cos(theta)) ** 2 - 2 * g * (H - r0 * math.cos(theta)))) / g
    assert L == pytest.approx(expect, rel=1e-14)
    # a projectile launched from the ground at 45 deg: range v^2 / g
    assert flight_distance(0.0, 0.0, 10 / math.sqrt(2), 10 / math.sqrt(2), g) == pytest.approx(100 / g)


def test_theta_plus_interpolates_the_margin():
    ang = np.array([0.0, 0.1, 0.2, 0.3])
    margin = np.array([3.0, 2.0, 1.0, -1.0])
    assert crater_from_margin(ang, margin, margin >= 0) == pytest.approx(0.25)
    assert crater_from_margin(ang, margin, np.zeros(4, bool)) == 0.0
    assert crater_from_margin(ang, margin, np.ones(4, bool)) == 0.3


def test_slope_correction_keeps_the_volume_and_is_continuous():
    H, k = 10.0, 0.6
    phi = math.atan(k)
    tp = math.radians(50)                               # wall at 40 deg > 31 deg: slumps
    R, applied = slope_corrected_radius(H, tp, k)
    assert applied
    # cone volume with the apex at the charge: pi H^3 tan^2 / 3 = pi R^3 tan(phi) / 3
    assert math.pi * R ** 3 * math.tan(phi) / 3 == pytest.approx(math.pi * H ** 3 * math.tan(tp) ** 2 / 3)
    assert R > H * math.tan(tp)
    edge = math.pi / 2 - phi                            # wall exactly at phi
    lo = slope_corrected_radius(H, edge - 1e-9, k)[0]
    hi = slope_corrected_radius(H, edge + 1e-9, k)[0]
    assert lo == pytest.approx(hi, rel=1e-6)
    assert slope_corrected_radius(H, math.radians(70), k) == (pytest.approx(H * math.tan(math.radians(70))), False)
    assert slope_corrected_radius(H, tp, 0.0)[1] is False


def test_heap_conserves_mass_and_adds_overlapping_layers():
    rho1 = 1500.0
    edges = np.linspace(0, 10, 201)
    # two pieces landing on the same annulus add up
    h = heap_from_segments([2.0, 5.0], [5.0, 2.0], [1000.0, 500.0], rho1, edges)
    x = 0.5 * (edges[1:] + edges[:-1])
    inside = (x > 2.0) & (x < 5.0)
    assert h[inside] == pytest.approx(np.full(inside.sum(), 1500.0 / rho1 / (math.pi * (25 - 4))))
    assert np.all(h[x > 5.05] == 0)
    vol = np.sum(h * math.pi * (edges[1:] ** 2 - edges[:-1] ** 2))
    assert vol == pytest.approx(1500.0 / rho1)


def test_ballistic_stage_heap_mass_equals_ejected_mass():
    n = 101
    theta = np.linspace(0, 1.2, n)
    H, g = 10.0, 9.81
    r0 = np.full(n, 9.0)
    v0 = 40.0 * np.cos(theta) ** 2
    mass = 100.0 * np.sin(theta) + 1.0
    b = ballistic_stage(theta, r0 * np.sin(theta), r0 * np.cos(theta) - H, v0 * np.sin(theta), v0 * np.cos(theta),
                        mass, H=H, g=g, friction=0.7, rho1=1600.0, heap=True)
    assert 0 < b.theta_plus < 1.2
    vol = np.sum(b.heap_h * math.pi * (b.heap_edges[1:] ** 2 - b.heap_edges[:-1] ** 2))
    assert vol * 1600.0 == pytest.approx(b.ejected_mass, rel=1e-9)
