"""compare/match.py on hand-made cases whose answers are known without the code: profiles offset
by a known height, radii and times in known ratios, heaps of known shape, Glasstone's curve read
from ../shared/data/cratering.md and the empirical ejecta law in closed form.

The fake results below carry only the attributes match.py reads; no model runs. Every expected
number is written out here (not taken from match.py), so a sign flip, a swapped reference or
an offset in match.py changes an asserted number."""
import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from compare.match import (compare_results, empirical_ejecta, glasstone_radius, heap_at, heap_difference,
                           history_l2, match_profiles, profile_difference)


@dataclass
class Prof:
    label: str
    time: float
    x: np.ndarray
    z: np.ndarray


@dataclass
class Res:
    crater_radius: float = 1.0
    crater_radius_final: float = 1.0
    breakdown_time: float = 1.0
    apex_velocity: float = 1.0
    ejected_mass: float = 1.0
    wall_time: float = 1.0
    profiles: list = field(default_factory=list)
    history: dict | None = None
    heap_x: np.ndarray | None = None
    heap_h: np.ndarray | None = None


def triangle(x, h=0.3, w=0.5):
    """A piecewise-linear dome: h (1 - x / w) for x < w, 0 beyond (linear interpolation of it
    is exact on any grid that has a node at w)."""
    return h * np.clip(1.0 - x / w, 0.0, None)


# ----------------------------------------------------------------------------- profiles

def test_profiles_offset_by_a_constant_height():
    """a = b + delta everywhere: max and RMS difference are delta / H, and the dome extends
    over the whole profile (a stands above 1% of the rise everywhere). The grids differ and a
    is given unsorted, so the sort and the interpolation are exercised (both exact here)."""
    H, delta = 2.0, 0.05
    xb = np.linspace(0.0, 1.0, 5)
    xa = np.linspace(0.0, 1.0, 21)[::-1].copy()                  # unsorted: descending
    d = profile_difference(Prof("a", 0, xa, triangle(xa) + delta), Prof("b", 0, xb, triangle(xb)), H)
    assert d["max_over_H"] == pytest.approx(delta / H, rel=1e-12)
    assert d["rms_over_H"] == pytest.approx(delta / H, rel=1e-12)
    assert d["extent"] == pytest.approx(1.0, rel=1e-15)


def test_profiles_of_different_height_over_the_dome_only():
    """a = 1.1 b, b a triangle of height h and half-width w = 0.5 sampled every 0.05: the dome
    ends at the last sample above 1% of the rise, x = 0.45 (not at the end of the profile,
    where both are 0). The difference 0.1 h (1 - x / w) has its maximum 0.1 h on the axis and
    the RMS 0.1 h sqrt((u0^2 + u0 u1 + u1^2) / 3) over [0, 0.45] (u0 = 1, u1 = 0.1; the
    integral, to O(1/n) with n = 20000 points)."""
    H, h = 0.5, 0.3
    x = np.linspace(0.0, 1.0, 21)
    a, b = Prof("a", 0, x, 1.1 * triangle(x, h)), Prof("b", 0, x, triangle(x, h))
    d = profile_difference(a, b, H, n=20000)
    assert d["extent"] == pytest.approx(0.45, rel=1e-12)
    assert d["max_over_H"] == pytest.approx(0.1 * h / H, rel=1e-12)
    u0, u1 = 1.0, 1.0 - 0.45 / 0.5
    assert d["rms_over_H"] == pytest.approx(0.1 * h / H * math.sqrt((u0 * u0 + u0 * u1 + u1 * u1) / 3), rel=1e-4)
    # the same in the other order: the difference is an absolute value
    assert profile_difference(b, a, H, n=20000)["max_over_H"] == pytest.approx(0.1 * h / H, rel=1e-12)


def test_profile_extent_stops_at_the_shorter_profile():
    """a raised by 0.1 over [0, 2], b over [0, 1]: the comparison stops at x = 1, the end of b
    (beyond it b is not known); a difference beyond x = 1 (a's bump at 1.5) is not counted."""
    xa = np.linspace(0.0, 2.0, 41)
    za = 0.1 + 0.5 * (np.abs(xa - 1.5) < 0.2)
    xb = np.linspace(0.0, 1.0, 11)
    d = profile_difference(Prof("a", 0, xa, za), Prof("b", 0, xb, np.zeros_like(xb)), H=1.0)
    assert d["extent"] == pytest.approx(1.0, rel=1e-15)
    assert d["max_over_H"] == pytest.approx(0.1, rel=1e-12)


def test_match_profiles_pairs_by_label():
    """Only the labels in both lists are paired, in the radial list's order, with each model's
    own time and profile object; the differences are those of the pair (offsets 0.01 and 0.02)."""
    x = np.linspace(0.0, 1.0, 11)
    z = triangle(x)
    rad = [Prof("H/6", 1.0, x, z), Prof("H/3", 2.0, x, z + 0.01), Prof("t=0.5", 0.5, x, z + 0.02)]
    fem = [Prof("t=0.5", 0.55, x, z), Prof("H/2", 3.3, x, z), Prof("H/3", 2.2, x, z)]
    pairs = match_profiles(rad, fem, H=0.1)
    assert [p["label"] for p in pairs] == ["H/3", "t=0.5"]
    h3, tp = pairs
    assert h3["radial"] is rad[1] and h3["fem2d"] is fem[2]
    assert (h3["time_radial"], h3["time_fem2d"]) == (2.0, 2.2)
    assert (tp["time_radial"], tp["time_fem2d"]) == (0.5, 0.55)
    assert h3["max_over_H"] == pytest.approx(0.1, rel=1e-12)
    assert tp["max_over_H"] == pytest.approx(0.2, rel=1e-12)


# ----------------------------------------------------------------------------- histories

def test_history_l2_is_relative_to_the_second_history():
    """y_a = 2 y_b: the difference equals y_b, so the L2 difference relative to b is 1; the
    other way round it is 1/2 (the reference is the second argument)."""
    t = np.linspace(0.0, 1.0, 30)
    y = 1.0 + t ** 2
    assert history_l2(t, 2 * y, t, y) == pytest.approx(1.0, rel=1e-12)
    assert history_l2(t, y, t, 2 * y) == pytest.approx(0.5, rel=1e-12)


def test_history_l2_over_the_common_span_only():
    """a = 1.1 on [0.5, 3]; b = 100 on [0, 0.5) and 1 on [0.5, 2]: only the common span
    [0.5, 2] counts, where the difference is 0.1 exactly (b's 100 before 0.5 would change it);
    histories that do not overlap give NaN."""
    tb = np.array([0.0, 0.4999999, 0.5, 2.0])
    yb = np.array([100.0, 100.0, 1.0, 1.0])
    ta, ya = np.array([0.5, 3.0]), np.array([1.1, 1.1])
    assert history_l2(ta, ya, tb, yb) == pytest.approx(0.1, rel=1e-12)
    assert history_l2(tb, yb, ta, ya) == pytest.approx(0.1 / 1.1, rel=1e-12)
    assert math.isnan(history_l2(np.array([3.0, 4.0]), ya, tb, yb))


# ----------------------------------------------------------------------------- Glasstone

FT, KT = 0.3048, 4.184e12          # foot [m]; 1 kt TNT [J] (../shared/data/cratering.md)


def test_glasstone_radius_at_1_kt_reads_the_curve():
    """At 1 kt the scaling factor is 1: the radius is the curve value in feet, 0.3048 m each
    (cratering.md: dry soil 0 -> 61 ft, 40 -> 136 ft, 60 -> 143 ft; hard rock 186 -> 0)."""
    assert glasstone_radius("dry soil", KT, 0.0) == pytest.approx(61 * FT, rel=1e-12)
    assert glasstone_radius("dry soil", KT, 40 * FT) == pytest.approx(136 * FT, rel=1e-12)
    assert glasstone_radius("dry soil", KT, 50 * FT) == pytest.approx(139.5 * FT, rel=1e-12)  # halfway
    assert glasstone_radius("dry hard rock", KT, 186 * FT) == pytest.approx(0.0, abs=1e-12)


def test_glasstone_radius_scales_as_w_to_the_0_3():
    """8 kt, scale s = 8^0.3: depth 50 ft x s reads the curve at 50 ft (halfway between
    136 and 143 ft for dry soil), and the radius is 139.5 ft x s; wet soil at 100 ft x s:
    (192 + 208) / 2 = 200 ft x s."""
    s = 8.0 ** 0.3
    assert glasstone_radius("dry soil", 8 * KT, 50 * FT * s) == pytest.approx(139.5 * FT * s, rel=1e-12)
    assert glasstone_radius("wet soil", 8 * KT, 100 * FT * s) == pytest.approx(200 * FT * s, rel=1e-12)


def test_glasstone_radius_for_schooner_is_the_figure_reading():
    """cratering.md: Fig. 6.72 (dry hard rock) predicts about 126 m for Schooner, 31 kt at
    108 m (by hand: s = 31^0.3 = 2.80, 108 m = 126.5 ft x s, between 120 -> 149 and
    140 -> 142 ft: 146.7 ft x s = 125.3 m)."""
    s = 31.0 ** 0.3
    d = 108.0 / FT / s
    by_hand = (149 + (142 - 149) * (d - 120) / 20) * s * FT
    R = glasstone_radius("dry hard rock", 31 * KT, 108.0)
    assert R == pytest.approx(by_hand, rel=1e-12)
    assert R == pytest.approx(126.0, rel=0.01)


def test_glasstone_radius_outside_the_curve_is_none():
    assert glasstone_radius("dry soil", KT, 201 * FT) is None              # deeper than the curve
    assert glasstone_radius("dry hard rock", KT, 187 * FT) is None
    assert glasstone_radius("granite", KT, 10.0) is None                    # no such curve
    assert glasstone_radius("dry soil", 0.0, 10.0) is None


# ----------------------------------------------------------------------------- ejecta and heaps

def test_empirical_ejecta_is_the_closed_form():
    """0.9 D (R / r)^3.86 from r = 1.8 R on (cratering.md), NaN nearer the crater."""
    R, D = 10.0, 4.0
    r = np.array([0.5 * R, 1.79 * R, 1.8 * R, 2.0 * R, 3.0 * R, 10.0 * R])
    h = empirical_ejecta(r, R, D)
    assert np.isnan(h[:2]).all()
    expect = 0.9 * D * np.array([1 / 1.8, 1 / 2.0, 1 / 3.0, 1 / 10.0]) ** 3.86
    np.testing.assert_allclose(h[2:], expect, rtol=1e-13)
    assert float(empirical_ejecta(2 * R, R, D)) == pytest.approx(0.9 * D / 2 ** 3.86, rel=1e-13)


def test_heap_at_is_the_window_mean():
    """A linear heap: its mean over a window is its value at the centre; a window half past the
    heap's end, where the heap is 0, gets half the height (25 of the 50 sample points fall on
    the heap)."""
    x = np.linspace(1.0, 3.0, 9)
    lin = Res(heap_x=x, heap_h=2.0 - 0.5 * x)
    assert heap_at(lin, 2.0, 0.4) == pytest.approx(1.0, rel=1e-12)
    assert heap_at(lin, 1.5, 0.2) == pytest.approx(1.25, rel=1e-12)
    flat = Res(heap_x=x, heap_h=np.ones_like(x))
    assert heap_at(flat, 3.0, 1.0) == pytest.approx(0.5, rel=1e-12)
    # the window [2.4, 3.2]: 37 of its 50 points (2.4 + 0.8 i / 49 <= 3) are on the heap
    assert heap_at(flat, 2.8, 0.8) == pytest.approx(37 / 50, rel=1e-12)
    assert heap_at(None, 1.0, 1.0) is None
    assert heap_at(Res(), 1.0, 1.0) is None
    assert heap_at(Res(heap_x=np.array([1.0]), heap_h=np.array([1.0])), 1.0, 1.0) is None


def test_heap_difference_is_relative_to_fem2d_over_r_to_3r():
    """Relative L2 over [R, 3R]: a heap twice the reference gives 1, half of it 1/2 (the
    reference is fem2d); a heap that stops at 2R while the reference goes on gives
    sqrt(1/2) (100 of the 200 points beyond 2R see 0 against 1); what lies outside [R, 3R]
    (a bump at 0.5 R and at 4 R) does not count."""
    R = 2.0
    x = np.linspace(0.0, 5 * R, 101)
    one = np.ones_like(x)
    ref = Res(heap_x=x, heap_h=one)
    assert heap_difference(Res(heap_x=x, heap_h=2 * one), ref, R) == pytest.approx(1.0, rel=1e-12)
    assert heap_difference(ref, Res(heap_x=x, heap_h=2 * one), R) == pytest.approx(0.5, rel=1e-12)
    xs = np.linspace(0.0, 2 * R, 41)
    assert heap_difference(Res(heap_x=xs, heap_h=np.ones_like(xs)), ref, R) == pytest.approx(math.sqrt(0.5), rel=1e-12)
    # the other way round: the reference is 0 beyond 2R, so its norm is sqrt(1/2) and the
    # difference too: 1
    assert heap_difference(ref, Res(heap_x=xs, heap_h=np.ones_like(xs)), R) == pytest.approx(1.0, rel=1e-12)
    bumps = one + 5.0 * ((np.abs(x - 0.5 * R) < 0.3) | (np.abs(x - 4 * R) < 0.3))
    assert heap_difference(Res(heap_x=x, heap_h=bumps), ref, R) == pytest.approx(0.0, abs=1e-15)
    assert heap_difference(Res(), ref, R) is None
    assert heap_difference(ref, Res(), R) is None
    assert heap_difference(ref, ref, 0.0) is None
    assert heap_difference(ref, Res(heap_x=x, heap_h=0 * one), R) is None


# ----------------------------------------------------------------------------- the whole block

def test_compare_results_on_known_ratios():
    """radial / fem2d - 1 with the radial model 10% larger in R+, 10% smaller in the final
    radius, 1.25 x in the breakdown time, 0.8 x in the apex velocity, 1.5 x in the ejected
    mass; histories a = 2 b (relative L2 1); dome profiles offset by 0.02 at H/6 (max =
    RMS = 0.2 H) and 1.1 x the fem2d one at H/3 (max 0.3 H on the axis; the dome ends at the
    sample x = 0.4, so the RMS is 0.3 H sqrt((1 + 0.2 + 0.04) / 3) = 0.193 H to O(1/400), see
    test_profiles_of_different_height_over_the_dome_only), H = 0.1, so the largest
    max is H/3's and the largest RMS H/6's; and by 0.5 at a time label that both must leave
    out; a heap 1.2 x the reference over [R_final, 3 R_final] = [2.5, 7.5] but not on
    [R+, 2.5) (so R+ in place of R_final changes the answer); speed-up fem2d / radial wall time."""
    H = 0.1
    x = np.linspace(0.0, 1.0, 11)
    z = triangle(x)
    t = np.linspace(0.0, 1.0, 20)
    hx = np.linspace(0.0, 10.0, 101)
    fem = Res(crater_radius=2.0, crater_radius_final=2.5, breakdown_time=0.4, apex_velocity=10.0,
              ejected_mass=100.0, wall_time=30.0, history={"time": t, "apex_velocity": 1 + t, "apex_rise": t},
              profiles=[Prof("H/6", 0.1, x, z), Prof("H/3", 0.2, x, z), Prof("t=0.3", 0.3, x, z)],
              heap_x=hx, heap_h=np.exp(-hx / 5))
    rad = Res(crater_radius=2.2, crater_radius_final=2.25, breakdown_time=0.5, apex_velocity=8.0,
              ejected_mass=150.0, wall_time=0.5, history={"time": t, "apex_velocity": 2 * (1 + t), "apex_rise": 2 * t},
              profiles=[Prof("H/6", 0.11, x, z + 0.02), Prof("H/3", 0.21, x, 1.1 * z),
                        Prof("t=0.3", 0.3, x, z + 0.5)],
              heap_x=hx, heap_h=np.where((hx > 2.45) & (hx < 7.65), 1.2, 1.0) * np.exp(-hx / 5))
    out, pairs = compare_results(rad, fem, {"charge.depth": H})
    assert out["crater_radius_rel_diff"] == pytest.approx(0.1, rel=1e-12)
    assert out["crater_radius_final_rel_diff"] == pytest.approx(-0.1, rel=1e-12)
    assert out["breakdown_time_rel_diff"] == pytest.approx(0.25, rel=1e-12)
    assert out["apex_velocity_rel_diff"] == pytest.approx(-0.2, rel=1e-12)
    assert out["ejected_mass_rel_diff"] == pytest.approx(0.5, rel=1e-12)
    assert out["apex_velocity_history_rel_l2"] == pytest.approx(1.0, rel=1e-12)
    assert out["apex_rise_history_rel_l2"] == pytest.approx(1.0, rel=1e-12)
    assert out["dome_profile_max_diff_over_H"] == pytest.approx(0.3, rel=1e-12)
    assert out["dome_profile_rms_diff_over_H"] == pytest.approx(0.2, rel=1e-12)
    assert out["profiles"]["H/6"]["max_over_H"] == pytest.approx(0.2, rel=1e-12)
    assert out["profiles"]["H/3"]["rms_over_H"] == pytest.approx(0.3 * math.sqrt(1.24 / 3), rel=1e-3)
    assert out["profiles"]["t=0.3"]["max_over_H"] == pytest.approx(5.0, rel=1e-12)
    assert out["profiles"]["H/3"]["time_radial"] == 0.21 and out["profiles"]["H/3"]["time_fem2d"] == 0.2
    assert out["heap_rel_l2"] == pytest.approx(0.2, rel=1e-12)
    assert out["speedup"] == pytest.approx(60.0, rel=1e-12)
    assert [p["label"] for p in pairs] == ["H/6", "H/3", "t=0.3"]


def test_compare_results_leaves_out_what_has_no_reference():
    """A fem2d result without a crater, an apex velocity or ejected mass: no relative
    difference of those (no division by zero), the apex velocity None; without histories no
    history keys; without H/ profiles no dome-profile maximum; the heap over R_final = 0: None."""
    fem = Res(crater_radius=0.0, crater_radius_final=0.0, apex_velocity=0.0, ejected_mass=0.0, breakdown_time=2.0)
    rad = Res(crater_radius=1.0, crater_radius_final=1.0, breakdown_time=1.0)
    out, pairs = compare_results(rad, fem, {"charge.depth": 1.0})
    for key in ("crater_radius_rel_diff", "crater_radius_final_rel_diff", "ejected_mass_rel_diff",
                "apex_velocity_history_rel_l2", "apex_rise_history_rel_l2"):
        assert key not in out, key
    assert out["apex_velocity_rel_diff"] is None
    assert out["breakdown_time_rel_diff"] == pytest.approx(-0.5, rel=1e-12)
    assert out["dome_profile_max_diff_over_H"] is None and out["dome_profile_rms_diff_over_H"] is None
    assert out["heap_rel_l2"] is None and pairs == []


def test_the_lip_is_a_mean_over_a_window_not_a_one_bin_caustic_spike():
    """A heap of 1 m with a spike of 100 m in one bin 0.01 R wide (the rays of a caustic of the
    flight distance landing together): the lip is the 0.1 R_final mean around it, 1 + 99 / 10."""
    from types import SimpleNamespace
    import numpy as np
    from compare.match import crater_shape
    x = np.linspace(0.005, 3.0, 300)                       # bins 0.01 wide, R_final = 1
    h = np.ones_like(x)
    h[np.argmin(np.abs(x - 1.5))] = 100.0
    res = SimpleNamespace(outcome="ejection", crater_radius=1.0, crater_radius_final=1.0, heap_x=x, heap_h=h,
                          theta_plus=np.arctan(1.0), slope_corrected=False)
    lip = crater_shape(res, 1.0)["lip_height"]
    assert 1.0 + 99 * 0.01 / 0.1 * 0.8 < lip < 1.0 + 99 * 0.01 / 0.1 * 1.2, lip
