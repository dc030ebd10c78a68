"""compare.view3d.render_3d: the rendered 3D view (pyvista off screen) of the dome at
breakdown and the final crater and heap, one row per model."""
from __future__ import annotations

import os
import types

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")
Image = pytest.importorskip("PIL.Image")

import radial                                   # noqa: E402
from compare import view3d                      # noqa: E402
from compare.view3d import render_3d            # noqa: E402
from radial.problem import Profile              # noqa: E402


def _solve(name):
    scene = radial.load_scene(name)
    return radial.solve(scene, cells=100, history=True, profiles=True, frame_times=[0.0, 0.005, 0.01],
                        heap=True), scene["charge.depth"]


@pytest.fixture(scope="module")
def sand():
    return _solve("sand-404")


@pytest.fixture(scope="module")
def schooner():
    return _solve("schooner")


def _pixels(path):
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"), dtype=np.int16)


def _leftovers(folder):
    return sorted(n for n in os.listdir(folder) if "part" in n)


def test_renders_a_png_of_the_requested_size(sand, tmp_path):
    res, H = sand
    assert res.outcome == "ejection" and res.crater_radius_final > 0
    out = render_3d({"radial": res}, H, tmp_path / "view3d.png", title="sand-404", size=(640, 480))
    assert out == tmp_path / "view3d.png" and out.is_file()
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size == (640, 480)
    px = _pixels(out)
    assert px.std() > 10.0                                   # not blank
    colours = np.unique(px.reshape(-1, 3), axis=0)
    assert len(colours) > 50                                 # a colour scale, shading, text
    # the dome (red) and the crater (blue) are both there
    r, g, b = px[..., 0], px[..., 1], px[..., 2]
    assert np.count_nonzero((r > b + 60) & (r > g + 30)) > 200
    assert np.count_nonzero((b > r + 60)) > 200
    assert _leftovers(tmp_path) == []


def test_default_size_one_row_per_model(sand, tmp_path):
    res, H = sand
    out = render_3d({"radial": res, "again": res}, H, tmp_path / "two.png")
    with Image.open(out) as im:
        assert im.size == (view3d.WIDTH, view3d.TITLE_HEIGHT + 2 * view3d.ROW_HEIGHT)


def test_different_scenes_give_different_images(sand, schooner, tmp_path):
    a = render_3d({"radial": sand[0]}, sand[1], tmp_path / "sand.png", size=(600, 300))
    b = render_3d({"radial": schooner[0]}, schooner[1], tmp_path / "schooner.png", size=(600, 300))
    pa, pb = _pixels(a), _pixels(b)
    assert pa.shape == pb.shape
    assert np.mean(np.abs(pa - pb)) > 2.0
    assert np.count_nonzero(np.any(pa != pb, axis=-1)) > 0.05 * pa.shape[0] * pa.shape[1]


def test_profiles_only_and_no_crater(tmp_path):
    """A result with neither a ray state nor a mesh: the dome profile at the largest rise; no
    crater (a camouflet) gives flat ground, and the flat relief is exaggerated."""
    H = 1.0
    x = np.linspace(0.0, 2.0, 50)
    prof = [Profile(time=t, rise=h, label=f"r{h}", x=x, z=h * np.exp(-x ** 2)) for t, h in ((1.0, 0.01), (2.0, 0.02))]
    res = types.SimpleNamespace(outcome="camouflet", crater_radius_final=0.0, heap_x=None, heap_h=None,
                                profiles=prof, breakdown_time=2.0, apex_rise=0.02)
    xd, zd, how = view3d.dome_profile(res, H)
    assert how == "profile r0.02" and zd.max() == pytest.approx(0.02)
    out = render_3d({"camouflet": res}, H, tmp_path / "flat.png", size=(400, 300))
    assert _pixels(out).std() > 5.0


def test_bad_results_raise_and_leave_nothing(sand, tmp_path):
    res, H = sand
    with pytest.raises(ValueError, match="results\\['bad'\\]"):
        render_3d({"radial": res, "bad": object()}, H, tmp_path / "view3d.png")
    with pytest.raises(ValueError):
        render_3d({}, H, tmp_path / "view3d.png")
    assert os.listdir(tmp_path) == []


def test_failure_after_rendering_leaves_no_partial_file(sand, tmp_path, monkeypatch):
    res, H = sand
    target = tmp_path / "view3d.png"
    target.write_bytes(b"the previous figure")

    def fail(src, dst):
        assert os.path.exists(src)                           # the image was written under its temporary name
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(view3d.os, "replace", fail)
    with pytest.raises(OSError, match="No space"):
        render_3d({"radial": res}, H, target, size=(320, 240))
    assert _leftovers(tmp_path) == []
    assert sorted(os.listdir(tmp_path)) == ["view3d.png"]
    assert target.read_bytes() == b"the previous figure"    # an existing figure is left as it was


def test_failure_while_rendering_leaves_nothing(sand, tmp_path, monkeypatch):
    res, H = sand

    def broken(*a, **k):
        raise RuntimeError("render failed")
    monkeypatch.setattr(pv.Plotter, "screenshot", broken)
    with pytest.raises(RuntimeError, match="render failed"):
        render_3d({"radial": res}, H, tmp_path / "view3d.png", size=(320, 240))
    assert os.listdir(tmp_path) == []


def test_no_pyvista_is_a_clear_error(sand, tmp_path, monkeypatch):
    import builtins
    real = builtins.__import__

    def no_pyvista(name, *a, **k):
        if name == "pyvista" or name.startswith("pyvista."):
            raise ImportError("No module named 'pyvista'")
        return real(name, *a, **k)
    monkeypatch.setattr(builtins, "__import__", no_pyvista)
    with pytest.raises(view3d.View3DUnavailable, match="pyvista is not installed"):
        render_3d({"radial": sand[0]}, sand[1], tmp_path / "view3d.png")
    assert os.listdir(tmp_path) == []


def test_vtk_warnings_silenced_and_restored(tmp_path):
    """VTK warns "bad X server connection" once a process, at its first render window, when
    there is no display: a fresh process without DISPLAY, stderr empty, the setting restored."""
    import subprocess
    import sys
    code = (
        "import sys, radial\n"
        "from vtkmodules.vtkCommonCore import vtkObject\n"
        "from compare.view3d import render_3d\n"
        "r = radial.solve('sand-404', cells=20, heap=True)\n"
        "render_3d({'radial': r}, r.scene['charge.depth'], sys.argv[1], size=(320, 240))\n"
        "print('warnings', vtkObject.GetGlobalWarningDisplay())\n")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path / "v.png")], capture_output=True, text=True,
                         env=env, timeout=120, cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "warnings 1"
    assert "bad X server" not in out.stderr and "WARN" not in out.stderr, out.stderr
    assert (tmp_path / "v.png").is_file()
