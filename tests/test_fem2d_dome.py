"""The finite-element dome stage of a whole scene, at the coarse preset."""
import math

import numpy as np
import pytest

import fem2d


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


def test_vtk_written_only_when_asked(sand, tmp_path):
    meshio = pytest.importorskip("meshio")
    assert not list(tmp_path.iterdir())
    pvd = sand.write_vtk(tmp_path / "v")
    files = sorted((tmp_path / "v").glob("fem2d_*.vtu"))
    assert pvd.exists() and len(files) == len(sand.frames) + 1
    m = meshio.read(files[-1])
    assert {"velocity", "pressure", "initial_position"} <= set(m.point_data)
    assert {"sqrtJ2", "plastic_strain", "yielding"} <= set(m.cell_data)
    assert f'timestep="{float(sand.history["time"][-1])!r}"' in pvd.read_text()
