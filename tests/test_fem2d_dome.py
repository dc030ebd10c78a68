"""The finite-element dome stage of a whole scene, at the coarse preset."""
import math

import numpy as np
import pytest

import fem2d
import radial


@pytest.fixture(scope="module")
def sand():
    return fem2d.solve("sand-404", resolution="coarse", progress=False)


def test_sand_reaches_breakdown_with_a_crater(sand):
    r = sand
    H = r.scene["charge.depth"]
    assert r.outcome == "ejection"
    assert r.apex_rise == pytest.approx(0.5 * H, rel=1e-9)
    assert 0 < r.crater_radius < 5 * H and math.isfinite(r.crater_radius_final)
    assert r.breakdown_time > 0 and r.apex_velocity > 0


def test_sand_volume_and_energy(sand):
    assert abs(sand.volume_drift) < 1e-4
    assert sand.energy_error < 0.02
    h = sand.history
    # the Lagrangian steps keep the volume to round-off; only a remesh (new boundary nodes on the
    # old curved boundary) may change it, and then by less than the whole-run bound
    jump = np.abs(np.diff(h["volume"])) / h["volume"][0]
    assert np.count_nonzero(jump > 1e-9) <= sand.remeshes
    assert np.all(jump < 1e-5)          # remeshes conserve the volume to the old curve (remesh.conserve_volume)


def test_sand_observables(sand):
    labels = [p.label for p in sand.profiles]
    assert labels == ["H/6", "H/3", "H/2"]
    H = sand.scene["charge.depth"]
    for p, f in zip(sand.profiles, (1 / 6, 1 / 3, 1 / 2)):
        assert p.z[0] == pytest.approx(f * H, rel=1e-6)
    assert sand.heap_h is not None and np.all(sand.heap_h >= 0)
    assert sand.ejected_mass > 0
    m = sand.metrics()
    for k in ("outcome", "crater_radius", "crater_radius_final", "breakdown_time", "apex_velocity", "dofs",
              "volume_drift", "wall_time"):
        assert k in m


def test_bad_resolution_is_refused():
    with pytest.raises(ValueError, match="coarse, medium, fine"):
        fem2d.solve("sand-404", resolution="ultra")


@pytest.mark.slow
def test_schooner_coarse():
    r = fem2d.solve("schooner", resolution="coarse", progress=False)
    assert r.outcome == "ejection" and r.crater_radius > 0
    assert abs(r.volume_drift) < 1e-4 and r.energy_error < 0.02


def test_sand_mesh_never_degenerates(sand):
    # every accepted step is checked for inverted elements (StepFailed); the worst element met
    # over the run, remeshes included, stays well shaped
    assert sand.min_jacobian_ratio > 0.1 and sand.min_angle_deg > 5.0
    assert sand.remeshes >= 1                                # the coarse sand run needs new meshes


def test_persistent_step_failure_ends_the_run_with_a_message(monkeypatch):
    from fem2d.stepper import Simulation, StepFailed
    real = Simulation.step
    calls = {"n": 0, "ok": 0, "refused": 0}

    def failing(self, dt, *a, **k):
        calls["n"] += 1
        if calls["n"] > 5:
            calls["refused"] += 1
            raise StepFailed(f"t = {self.state.t:.6g} s: Newton did not converge (test)")
        out = real(self, dt, *a, **k)
        calls["ok"] += 1
        return out

    monkeypatch.setattr(Simulation, "step", failing)
    r = fem2d.solve("sand-404", resolution="coarse", progress=False)
    assert r.outcome == "failed"
    assert r.steps == calls["ok"] >= 3 and len(r.history["time"]) == r.steps + 1   # what was computed is kept
    assert calls["refused"] == 11                                  # the step was cut and retried 10 times
    note = " ".join(r.notes)
    assert f"step {r.steps + 1}" in note and "t = " in note and "failed after 10 cuts" in note
    assert r.crater_radius == 0.0
    assert r.breakdown_fields["time"] == r.history["time"][-1]     # the last good frame is kept


def test_vtk_written_only_when_asked(sand, tmp_path):
    """fem2d writes no file; compare.vtk writes its frames (the layers point one way)."""
    meshio = pytest.importorskip("meshio")
    from compare.vtk import write_fem_result
    assert not list(tmp_path.iterdir())
    pvd = write_fem_result(sand, tmp_path / "v")
    files = sorted((tmp_path / "v").glob("fem2d_*.vtu"))
    assert pvd.exists() and len(files) == len(sand.frames) + 1
    m = meshio.read(files[-1])
    assert {"velocity", "pressure", "initial_position"} <= set(m.point_data)
    assert {"sqrtJ2", "plastic_strain", "yielding"} <= set(m.cell_data)
    assert f'timestep="{float(sand.history["time"][-1])!r}"' in pvd.read_text()


def test_a_failed_step_is_cut_and_retried(monkeypatch):
    """A step whose Newton iteration diverges is refused, dt halved and the step retried; the
    run then goes on to breakdown as if nothing had happened (a short dome: 0.1 H)."""
    from fem2d.stepper import Simulation, StepFailed
    real = Simulation.step
    tried, done = [], []

    def flaky(self, dt, *a, **k):
        tried.append(dt)
        if len(tried) in (4, 5):                            # the fourth try fails, and its first retry
            raise StepFailed(f"t = {self.state.t:.6g} s: Newton diverged (test)")
        out = real(self, dt, *a, **k)                       # (the first steps may fail on their own)
        done.append(dt)
        return out

    monkeypatch.setattr(Simulation, "step", flaky)
    s = radial.load_scene("sand-404").replace(**{"model.breakdown_rise": 0.1})
    r = fem2d.solve(s, resolution="coarse", progress=False)
    assert r.outcome in ("ejection", "fallback") and r.apex_rise == pytest.approx(0.1 * s["charge.depth"])
    assert tried[4] == pytest.approx(0.5 * tried[3]) and tried[5] == pytest.approx(0.25 * tried[3])
    assert r.steps == len(done) and tried[5] in done         # what was accepted after the cuts
    assert np.allclose(r.history["dt"][1:], done)
    assert all(np.isfinite(r.history[k]).all() for k in ("apex_rise", "cavity_pressure", "volume"))
    assert not any("failed" in n for n in r.notes)


def test_interrupt_returns_the_last_finished_step(monkeypatch):
    """Ctrl-C inside a step: fem2d.Interrupted (a KeyboardInterrupt) carrying the result up
    to the last finished step, its history and frames consistent with it."""
    from fem2d.stepper import Simulation
    real = Simulation.step
    n = {"calls": 0}

    def interrupted(self, dt, *a, **k):
        n["calls"] += 1
        if n["calls"] == 6:
            raise KeyboardInterrupt
        return real(self, dt, *a, **k)

    monkeypatch.setattr(Simulation, "step", interrupted)
    with pytest.raises(fem2d.Interrupted) as e:
        fem2d.solve("sand-404", resolution="coarse", progress=False, frame_times=[0.0, 1e-5, 1.0])
    r = e.value.result
    assert isinstance(e.value, KeyboardInterrupt)
    assert r.outcome == "interrupted" and r.steps == 5 and r.crater_radius == 0.0
    assert all(len(v) == r.steps + 1 for v in r.history.values())
    assert r.breakdown_time == pytest.approx(r.history["time"][-1])
    times = [f["time"] for f in r.frames]                      # only frames up to the last finished step
    assert times[0] == 0.0 and all(t <= r.breakdown_time for t in times) and 1.0 not in times
    assert r.breakdown_fields["time"] == r.history["time"][-1]
    assert "interrupted at t = " in " ".join(r.notes)
