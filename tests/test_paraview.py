"""The ParaView side of the VTK output: the radial frames' view window (the first view shows
the dome, and the fields say what the window cut) and open_in_paraview.py (compiles, names
the series that exist, runs on a stand-in paraview.simple; with pvbatch installed, really
runs and saves a picture)."""
import os
import runpy
import shutil
import subprocess
import sys
import types
import xml.etree.ElementTree as ET

import numpy as np
import pytest

meshio = pytest.importorskip("meshio")

import radial                                                     # noqa: E402
from compare.names import radial_scene                            # noqa: E402
from compare.vtk import (VIEW_WINDOW, radial_frame_mesh, write_paraview_script,  # noqa: E402
                         write_radial_series)
from radial.scene import load_scene                               # noqa: E402


@pytest.fixture(scope="module")
def sand():
    """sand-404's radial variants at cells = 100, frames at 0, tb/2, tb (tb: the paper
    variant's breakdown) with the cavity and ambient pressures, as compare/run.py keeps them."""
    scene = load_scene("sand-404")
    tb = radial.solve(scene, cells=100).breakdown_time
    out = {}
    for model in ("radial", "radial_consistent"):
        r = radial.solve(radial_scene(scene, model), cells=100, history=True, frame_times=[0.0, 0.5 * tb, tb])
        for t, st in r.frames:
            st["p1"] = float(np.interp(t, r.history["time"], r.history["cavity_pressure"]))
            st["p2"] = scene["ambient.pressure"]
        out[model] = r
    return scene["charge.depth"], out


def _pvd_files(pvd):
    return [d.get("file") for d in ET.parse(pvd).getroot().iter("DataSet")]


@pytest.fixture(scope="module")
def folder(sand, tmp_path_factory):
    """The two radial series, written as compare run writes them."""
    H, runs = sand
    out = tmp_path_factory.mktemp("vtk")
    for model, r in runs.items():
        write_radial_series(r.theta, r.frames, H, out, model)
    return out


def test_the_first_view_shows_the_dome(sand, folder):
    """Every drawn point lies within VIEW_WINDOW * H of the axis (whole rays: out to 115 H);
    the rays cut there are marked on their nodes and cells, with their whole outer radius."""
    H, runs = sand
    r = runs["radial"]
    W = VIEW_WINDOW * H
    names = _pvd_files(folder / "radial.pvd")
    assert names == [f"radial_{k:04d}.vtu" for k in range(len(r.frames))]
    for name, (t, st) in zip(names, r.frames):
        m = meshio.read(folder / name)
        x, z = m.points[:, 0], m.points[:, 1]
        assert x.min() >= 0 and x.max() <= W * (1 + 1e-12) and x.max() > 0.99 * W
        assert z.min() >= -H * (1 + 1e-9) and z.max() <= 0.6 * H            # the dome rises by H/2
        th = np.radians(m.point_data["theta_deg"])
        beyond = m.point_data["ray_r2"] * np.sin(th) > W
        assert beyond.any() and not beyond.all()
        assert np.array_equal(m.point_data["clipped"] == 1, beyond)
        assert np.all(m.point_data["drawn_fraction"][beyond] < 1)
        assert np.all(m.point_data["drawn_fraction"][~beyond] == 1)
        assert np.allclose(np.unique(m.point_data["ray_r2"]), np.unique(st["r2"]))
        assert set(np.unique(m.cell_data["clipped"][0])) == {0, 1}
        fd = m.field_data
        assert float(fd["view_window_H"][0]) == VIEW_WINDOW and np.isclose(float(fd["view_window_m"][0]), W)
        assert int(fd["rays_clipped"][0]) == int(np.sum(st["r2"] * np.sin(r.theta) > W)) > 0
        assert int(fd["rays"][0]) == r.theta.size
        assert "rays cut at that distance" in (folder / name).read_text(errors="replace")
    # the whole rays, as before the window: the grazing rays reach ~115 H from the axis
    full = radial_frame_mesh(r.theta, r.frames[-1][1], H, window=None)
    cut = meshio.read(folder / names[-1])
    assert full.points[:, 0].max() > 100 * H and not full.point_data["clipped"].any()
    assert full.points.shape == cut.points.shape
    # the rays inside the window are drawn as before, node for node, with the same fields
    keep = cut.point_data["clipped"] == 0
    assert np.allclose(full.points[keep], cut.points[keep])
    for key in ("v_r", "pressure", "tau0"):
        assert np.allclose(full.point_data[key][keep], cut.point_data[key][keep])
    # a cut ray keeps its fields of the whole ray: v_r = Q / r^2 and the pressure of (3.5) at its nodes
    first = np.arange(0, len(keep), 9)                      # each ray's node at the cavity (n_radial = 8)
    assert np.allclose(full.point_data["v_r"][first], cut.point_data["v_r"][first])
    assert np.allclose(full.point_data["pressure"][first], cut.point_data["pressure"][first])


def test_revolved_frames_keep_the_window(sand):
    H, runs = sand
    r = runs["radial"]
    m = radial_frame_mesh(r.theta, r.frames[-1][1], H, revolve=8)
    rr = np.hypot(m.points[:, 0], m.points[:, 1])
    assert rr.max() <= VIEW_WINDOW * H * (1 + 1e-9)
    assert m.cells[0].type == "hexahedron" and len(m.cell_data["clipped"][0]) == len(m.cells[0].data)


def test_the_script_names_the_series_that_exist(folder, sand):
    H, _ = sand
    series = {"radial": "radial.pvd", "radial_consistent": "radial_consistent.pvd", "fem2d": "fem2d.pvd"}
    path = write_paraview_script(folder, series, H)
    assert path == folder / "open_in_paraview.py"
    text = path.read_text()
    compile(text, str(path), "exec")
    assert "'radial.pvd'" in text and "'radial_consistent.pvd'" in text
    assert "fem2d.pvd'" not in text                          # not written here: not named
    assert f"H = {H!r}" in text and "'v_r'" in text
    assert write_paraview_script(folder, None, H).read_text() == text     # the same, found by itself
    assert write_paraview_script(folder / "nowhere", None, H) is None
    with pytest.raises(ValueError, match="charge depth"):
        write_paraview_script(folder, series, None)
    with pytest.raises(ValueError, match="no field"):
        write_paraview_script(folder, {"other": "radial.pvd"}, H)


# ----------------------------------------------------------------- a stand-in paraview.simple
# the paraview.simple names the script may call: each checked in ParaView 5.11's simple.py
# (functions) or its proxy definitions (readers, sources, filters)
SIMPLE_NAMES = {"_DisableFirstRenderCameraReset", "PVDReader", "GetAnimationScene", "CreateLayout",
                "SetActiveView", "AnnotateTime", "CreateView", "Slice", "Transform", "Show", "ColorBy",
                "GetColorTransferFunction", "GetScalarBar", "Text", "AddCameraLink", "Render",
                "SaveScreenshot"}


# the proxies' methods the script calls (the rest of a proxy's capitalised names are
# properties or sub-proxies: SliceType, Transform)
PROXY_METHODS = {"SplitHorizontal", "AssignView", "UpdatePipeline", "GetDataInformation",
                 "SetScalarBarVisibility", "RescaleTransferFunction", "UpdateAnimationUsingDataTimeSteps"}


class _Proxy:
    def __init__(self, log, kind, **props):
        arrays = _Arrays()
        self.__dict__.update(_log=log, _kind=kind, Format="Time: {time:f}", TimestepValues=[0.0, 1.0],
                             PointData=arrays, CellData=arrays)
        self.__dict__.update(props)

    def __getattr__(self, name):
        if name in PROXY_METHODS:
            return lambda *a, **k: self._log.append((f"{self._kind}.{name}", a)) or _Info()
        if name.startswith("_"):
            raise AttributeError(name)
        sub = _Proxy(self._log, f"{self._kind}.{name}")
        self.__dict__[name] = sub
        return sub


class _Info:
    def GetBounds(self):
        return (0.0, 1.0, -1.0, 0.0, 0.0, 0.0)

    def GetRange(self, component=0):
        return (0.0, 1.0)


class _Arrays(dict):
    def __init__(self):
        super().__init__(v_r=_Info(), plastic_strain=_Info())


def _stub_paraview(log):
    simple = types.ModuleType("paraview.simple")
    for name in SIMPLE_NAMES:
        def call(*a, _name=name, **k):
            log.append((_name, a, k))
            return _Proxy(log, _name, **k)
        setattr(simple, name, call)
    pkg = types.ModuleType("paraview")
    pkg.simple, pkg.fromGUI = simple, False
    return {"paraview": pkg, "paraview.simple": simple}


def test_the_script_runs_on_a_stand_in_paraview(folder, sand, monkeypatch, capsys):
    """Without ParaView: the script's own logic on a stand-in paraview.simple that has only
    SIMPLE_NAMES. Views side by side, cameras linked, the picture beside the script; where
    __file__ is undefined, the files in the current directory."""
    H, _ = sand
    path = write_paraview_script(folder, None, H)
    log = []
    for key, mod in _stub_paraview(log).items():
        monkeypatch.setitem(sys.modules, key, mod)
    monkeypatch.setattr(sys, "argv", [str(path)])
    runpy.run_path(str(path), run_name="__main__")
    calls = [c[0] for c in log]
    assert calls.count("CreateView") == 2 and calls.count("PVDReader") == 2 and calls.count("AddCameraLink") == 1
    assert "CreateLayout.SplitHorizontal" in calls and calls.count("CreateLayout.AssignView") == 2
    shots = [c for c in log if c[0] == "SaveScreenshot"]
    assert len(shots) == 1 and shots[0][1][0] == str(folder / "paraview_view.png")
    assert [c[2]["FileName"] for c in log if c[0] == "PVDReader"] == [str(folder / "radial.pvd"),
                                                                   str(folder / "radial_consistent.pvd")]
    # __file__ undefined (exec of its text), run from the folder: found there, and said so
    log.clear()
    monkeypatch.chdir(folder)
    monkeypatch.setattr(sys, "argv", ["x"])
    exec(compile(path.read_text(), "<string>", "exec"), {"__name__": "__main__"})
    assert "__file__ is not defined" in capsys.readouterr().out
    assert [c[2]["FileName"] for c in log if c[0] == "PVDReader"][0] == os.path.join(str(folder), "radial.pvd")
    # the GUI (its Python has sys.argv == ['']): the views, no picture
    log.clear()
    monkeypatch.setattr(sys, "argv", [""])
    exec(compile(path.read_text(), str(path), "exec"), {"__name__": "__main__", "__file__": str(path)})
    assert "CreateView" in [c[0] for c in log] and "SaveScreenshot" not in [c[0] for c in log]


# ----------------------------------------------------------------- the real thing
def _fem2d_stand_in(folder, H):
    """A fem2d-like series (triangles over 0 <= r <= 8 H, -9 H <= z <= 0 with the cell field
    plastic_strain): fem2d itself takes longer than this test file may."""
    r, z = np.meshgrid(np.linspace(0, 8 * H, 17), np.linspace(-9 * H, 0, 19))
    pts = np.column_stack([r.ravel(), z.ravel(), np.zeros(r.size)])
    idx = np.arange(r.size).reshape(r.shape)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    tri = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    centre = pts[tri].mean(axis=1)
    eps = np.exp(-np.hypot(centre[:, 0], centre[:, 1] + H) / H)
    for k in range(2):
        meshio.write(folder / f"fem2d_{k:04d}.vtu", meshio.Mesh(pts, [("triangle", tri)],
                                                                 cell_data={"plastic_strain": [eps * k]}))
    (folder / "fem2d.pvd").write_text(
        '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1"><Collection>\n'
        '<DataSet timestep="0.0" file="fem2d_0000.vtu"/>\n<DataSet timestep="0.03" file="fem2d_0001.vtu"/>\n'
        '</Collection></VTKFile>\n')


def test_pvbatch_opens_the_models_side_by_side(folder, sand, tmp_path):
    pvbatch = shutil.which("pvbatch")
    if pvbatch is None:
        pytest.skip("ParaView's pvbatch is not installed (Debian: apt install paraview python3-paraview)")
    H, _ = sand
    work = tmp_path / "pv"
    shutil.copytree(folder, work)
    _fem2d_stand_in(work, H)
    script = write_paraview_script(work, None, H)
    assert "'fem2d.pvd'" in script.read_text()
    cmd = [pvbatch, str(script)]
    if not os.environ.get("DISPLAY") and shutil.which("xvfb-run"):   # a pvbatch built for X needs a display
        cmd = ["xvfb-run", "-a", "-s", "-screen 0 1920x1080x24"] + cmd
    for attempt in range(2):                                # once more if the X server did not come up
        p = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=120)
        if p.returncode == 0 or "bad X server connection" not in p.stdout + p.stderr:
            break
    if p.returncode != 0 and "bad X server connection" in p.stdout + p.stderr:
        pytest.skip("pvbatch needs an X display here: install xvfb (apt install xvfb) or a ParaView built "
                    "for offscreen rendering")
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    shot = work / "paraview_view.png"
    assert shot.exists(), p.stdout
    import matplotlib.image as mpimg
    img = mpimg.imread(shot)[..., :3]
    assert img.shape[:2] == (600, 1800)
    background = img[2, img.shape[1] // 2]                  # the views' background
    for k in range(3):                                      # each view has drawn something coloured
        view = img[:, k * 600 + 5:(k + 1) * 600 - 5]
        coloured = np.abs(view - background).max(axis=-1) > 0.15
        assert coloured.mean() > 0.1, f"view {k} is (nearly) blank"
