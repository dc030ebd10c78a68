"""Outcomes are words, never exceptions; only what is asked for is computed."""
import math

import numpy as np
import pytest

import radial


def test_default_result_keeps_only_the_numbers():
    r = radial.solve("sand-404", 100)
    assert r.history is None and r.profiles == [] and r.frames == [] and r.heap_h is None
    for k in ("crater_radius", "crater_radius_final", "breakdown_time", "apex_velocity"):
        assert math.isfinite(getattr(r, k))
    assert r.outcome in radial.OUTCOMES


def test_profiles_at_the_asked_rises_and_times():
    s = radial.load_scene("sand-404")
    H = s["charge.depth"]
    r = radial.solve(s, 100, profiles=True, profile_times=[0.005], heap=True, history=True)
    labels = [p.label for p in r.profiles]
    assert labels == ["H/6", "H/3", "H/2", "t=0.005"]
    for p, f in zip(r.profiles[:3], (1 / 6, 1 / 3, 1 / 2)):
        assert p.rise == pytest.approx(f * H, rel=1e-9)
        assert p.z[0] == pytest.approx(f * H, rel=1e-9)
        assert abs(p.z[-1]) < 1e-12 * H                  # the edge of the moving region stays put
    t = r.history["time"]
    assert r.profiles[2].time == pytest.approx(r.breakdown_time)
    assert np.all(np.diff(t) > 0)
    # the heap holds the ejected mass
    e = r.heap_edges
    mass = np.sum(r.heap_h * np.pi * (e[1:] ** 2 - e[:-1] ** 2)) * s["medium.heap_density"]
    assert mass == pytest.approx(r.ejected_mass, rel=1e-9)


def test_deep_charge_is_a_camouflet():
    s = radial.load_scene("sand-404").replace(**{"charge.depth": 0.5})
    r = radial.solve(s, 100)
    assert r.outcome == "camouflet"
    assert r.crater_radius == 0.0 and r.crater_radius_final == 0.0
    assert r.apex_velocity == pytest.approx(0.0, abs=1e-9)


def test_strong_medium_throws_nothing():
    s = radial.load_scene("schooner").replace(**{"medium.cohesion": 1e8})
    r = radial.solve(s, 100)
    assert r.outcome == "camouflet" and r.crater_radius == 0.0


def test_max_time_and_max_steps_end_the_run_with_a_word():
    s = radial.load_scene("sand-404")
    r = radial.solve(s.replace(**{"model.max_time": 1e-3}), 100)
    assert r.outcome == "timeout" and r.breakdown_time == pytest.approx(1e-3)
    r = radial.solve(s, 100, max_steps=10)
    assert r.outcome == "step_limit" and r.steps == 10


def test_bad_solver_options_are_refused():
    for kw in ({"cells": 1}, {"cells": 2.5}, {"cfl": 0.99}, {"motion": 0}, {"visc": -1}, {"grid": "fine"}):
        with pytest.raises(radial.SolverOptionError):
            radial.solve("sand-404", **({"cells": 50} | kw))


def test_metrics_have_the_contract_keys():
    m = radial.solve("sand-404", 50).metrics()
    for k in ("outcome", "crater_radius", "crater_radius_final", "breakdown_time", "apex_velocity",
              "cells", "wall_time"):
        assert k in m
