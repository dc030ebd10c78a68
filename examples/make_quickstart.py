"""Write examples/quickstart.ipynb from the cells below (the notebook is generated so that its
source can be reviewed here; it is committed without outputs).

    python examples/make_quickstart.py            # (re)write the notebook
    python examples/make_quickstart.py --check    # exit 1 if the notebook is not what this writes

tests/test_notebook.py runs the notebook (nbclient) and checks it is this script's output. Cells
that the test looks at carry a tag (cell metadata "tags"): setup, fem2d, figure, sweep-frame,
calibration-frame.
"""
from __future__ import annotations

import sys
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

PATH = Path(__file__).with_name("quickstart.ipynb")

CELLS = []


def md(cell_id, text):
    CELLS.append(new_markdown_cell(text.strip("\n"), id=cell_id))


def code(cell_id, text, tags=()):
    meta = {"tags": list(tags)} if tags else {}
    CELLS.append(new_code_cell(text.strip("\n"), id=cell_id, metadata=meta))


md("intro", """
# Quickstart: the radial cratering model and its finite-element reference

This notebook takes the package `ejecta` through one shipped scene, the vacuum-chamber sand
experiment of Guzhov & Korotkov (1975), Table 1 row 1 (`sand-404`):

1. load the scene and look at its values;
2. run the radial model: the paper's equations and the energy-consistent variant;
3. run the axisymmetric finite-element reference `fem2d` on its coarse mesh;
4. draw the dome profiles, the histories, the craters and the ejecta heaps;
5. a small sweep of the radial model over friction and charge depth, as a pandas DataFrame;
6. a small calibration of the radial model to the paper's crater radii.

It runs in about a minute (most of it the finite-element run) and needs the extras `viz` and
`pandas`: `pip install 'ejecta[viz,pandas]'`. Everything is in SI units, angles in degrees.
The notebook is written by `examples/make_quickstart.py`: edit that script, not the notebook.
""")

code("setup", """
import sys
import tempfile
import time
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

import fem2d
import radial
from compare import figures, tables
from compare.calibrate import calibration_spec_path, run_calibration
from compare.names import radial_scene
from compare.sweep import run_sweep
from radial.scene import SCHEMA

print("ejecta", radial.__version__, "on Python", sys.version.split()[0])
print("sys.executable", sys.executable)
print("sys.prefix", sys.prefix)
work = Path(tempfile.mkdtemp(prefix="ejecta-quickstart-"))     # the sweep's and the calibration's outputs
print("outputs in", work)
""", tags=["setup"])

md("scene-md", """
## 1. A scene

A scene is a TOML file with the charge, the medium, the ambient conditions, the model's
settings and the observations (`docs/scene-format.md`). `radial.load_scene` takes a shipped
scene's name or a path, checks every key and fills in the defaults. A scene does not change:
`scene.replace(**{"medium.friction": 0.6})` gives a changed copy.
""")

code("scene", """
scene = radial.load_scene("sand-404")
print(f"{scene.name}: {scene.title}\\n")
units = {k.dotted: k.unit for k in SCHEMA}
for key in ("charge.depth", "charge.cavity_radius", "charge.cavity_pressure", "medium.density",
            "medium.shear_modulus", "medium.cohesion", "medium.friction", "ambient.pressure",
            "ambient.gravity", "model.theta_max_deg", "model.breakdown_rise", "observed.crater_radius"):
    print(f"  {key:24s} {scene[key]:>10g}  {units[key] if units[key] != '1' else ''}")
H = scene["charge.depth"]                      # the charge depth: the length scale of every figure
R_observed = scene["observed.crater_radius"]
print("\\nshipped scenes:", ", ".join(radial.scene_names()))
""")

md("radial-md", """
## 2. The radial model

The radial model (Guzhov & Korotkov 1975; `docs/theory.md`) moves the medium only along rays
from the charge, with Coulomb friction between neighbouring rays, pushed by the adiabatic gas
in the cavity. `radial.solve(scene, cells=200)` integrates the dome stage until the apex has
risen by `model.breakdown_rise` x H, then throws the material out ballistically: the
intermediate crater radius R+ (`crater_radius`), and `crater_radius_final` after the slopes
have slumped. `history=True` keeps the time histories, `profiles=True` the dome at apex rises
H/6, H/3 and H/2, `heap=True` the ejecta heap.

The scene's `model.variant` chooses the paper's equations (`"paper"`) or the
energy-consistent variant (`"consistent"`); `compare.names.radial_scene(scene, model)` sets it
as `compare run` does. Each solve takes a few milliseconds (the first one loads the compiled
kernels).
""")

code("radial", """
options = dict(cells=200, history=True, profiles=True, heap=True)
rad = radial.solve(radial_scene(scene, "radial"), **options)                # the paper's equations
cons = radial.solve(radial_scene(scene, "radial_consistent"), **options)    # the energy-consistent variant
print("paper variant:", rad.summary(), sep="\\n")
print("\\nconsistent variant:", cons.summary(), sep="\\n")
""")

md("history-md", """
A result's time histories are a dict of arrays (`rad.history`); `tables.history_frame` makes
a DataFrame of them, indexed by time, with the units in `attrs["units"]`. Here every 50th row
of a few columns:
""")

code("history", """
hist = tables.history_frame(rad.history, name="radial")
cols = ["apex_rise", "apex_velocity", "cavity_pressure", "kinetic_energy", "friction_work"]
print({c: hist.attrs["units"][c] for c in ["time"] + cols})
hist[cols].iloc[::50]
""")

md("fem2d-md", """
## 3. The finite-element reference

`fem2d` solves the same scene as an axisymmetric continuum (incompressible, elastic and
Coulomb-plastic, Taylor-Hood elements, remeshed as it deforms; `docs/fem2d.md`) from the same
start to the same breakdown criterion, then applies the same ballistic stage. The `"coarse"`
mesh is `compare run`'s default (within about 0.5% of the finest in the crater radius); it
takes 20 to 40 s here. `progress=True` shows the apex rise as a fraction of the breakdown rise.
""")

code("fem2d", """
t0 = time.perf_counter()
fem = fem2d.solve(scene, resolution="coarse", progress=True)
print(f"fem2d took {time.perf_counter() - t0:.0f} s")
print(fem.summary())
""", tags=["fem2d"])

md("metrics-md", """
The three models' numbers side by side (`result.metrics()` is each model's block of
`compare run`'s metrics.json), with the observed crater radius:
""")

code("metrics", """
results = {"radial": rad, "radial_consistent": cons, "fem2d": fem}
keys = ["outcome", "crater_radius", "crater_radius_final", "breakdown_time", "apex_velocity", "theta_plus_deg",
        "wall_time"]
numbers = pd.DataFrame.from_dict({name: r.metrics() for name, r in results.items()}, orient="index")[keys]
numbers["final / observed"] = numbers["crater_radius_final"] / R_observed
numbers
""")

md("figures-md", """
## 4. Figures

`compare.figures` draws the figures of `compare run`'s report into a matplotlib Axes given as
`ax=` (and returns it), so they can be arranged and changed as you like. `results` is a
mapping {label: result}; the labels `radial`, `radial_consistent` and `fem2d` get the models'
colours. First the dome's surface at the three apex rises:
""")

code("fig-profiles", """
fig, ax = plt.subplots(figsize=(10, 4.5))
figures.plot_profiles(results, H, ax=ax)
ax.set_title(f"{scene.name}: the dome at apex rises H/6, H/3, H/2")
plt.show()
""", tags=["figure"])

md("fig-histories-md", """
The apex rise, the apex velocity and the cavity pressure against time (dotted: each model's
breakdown):
""")

code("fig-histories", """
fig, axs = plt.subplots(1, 3, figsize=(15, 4))
figures.plot_rise(results, H, ax=axs[0])
figures.plot_apex_velocity(results, ax=axs[1])
figures.plot_pressure(results, ax=axs[2])
fig.tight_layout()
plt.show()
""", tags=["figure"])

md("fig-craters-md", """
The crater radii (R+ and after the slope correction) beside the observed one, and the ejecta
heap's thickness against distance. (`plot_heap` also draws the empirical law
0.9 D (R/r)^3.86 when given a crater radius R and depth D; sand-404 has no observed depth.)
""")

code("fig-craters", """
fig, axs = plt.subplots(1, 2, figsize=(14, 4))
figures.plot_craters(results, observed=R_observed, ax=axs[0])
figures.plot_heap(results, ax=axs[1])
fig.tight_layout()
plt.show()
""", tags=["figure"])

md("sweep-md", """
## 5. A sweep

`compare sweep SPEC` runs many variants of a scene (a TOML spec, `docs/studies.md`) on a
process pool or a Dask cluster and writes `results.csv`, a row a variant. Here a grid of four
friction coefficients by three charge depths of the radial model (paper variant), run in this
process (`workers=1`); `tables.sweep_frame` reads the table with its types (numbers as
floats, the outcomes as strings, empty cells as NaN).
""")

code("sweep", """
spec = work / "friction-depth.toml"
spec.write_text('''
base = "sand-404"
models = ["radial"]
cells = 200
[vary]
"medium.friction" = {values = [0.5, 0.78, 1.0, 1.2]}
"charge.depth" = {values = [0.06, 0.078, 0.1]}
''')
summary = run_sweep(spec, work / "sweep", workers=1, progress=False)
sweep = tables.sweep_frame(work / "sweep")
sweep
""", tags=["sweep-frame"])

code("fig-sweep", """
fig, ax = plt.subplots(figsize=(6.5, 4))
for depth, rows in sweep.groupby("charge.depth"):
    ax.plot(rows["medium.friction"], rows["radial_crater_radius_final"] / depth, "o-", label=f"H = {depth:g} m")
ax.set_xlabel("friction coefficient k")
ax.set_ylabel("final crater radius / H")
ax.set_title("radial model (paper), sand-404 varied")
ax.grid(alpha=0.3)
ax.legend()
plt.show()
""", tags=["figure"])

md("calibration-md", """
## 6. A calibration

`compare calibrate SPEC` fits scene keys of one model to observed crater radii by bounded
least squares and says how well the observations pin them (one-sigma intervals;
`docs/calibration.md`). The shipped spec `calibrate-sand` fits the radial model's shear
modulus mu and edge angle theta0 to the paper's calculated R+ of Table 1 rows 1 and 2
(sand-404, sand-230): about 120 radial solves, a few seconds. `tables.calibration_frame` gives
a row a fitted key; its `attrs["scenes"]` holds each scene's fit.
""")

code("calibration", """
spec = calibration_spec_path("calibrate-sand")
doc = run_calibration(spec, work / "calibration", workers=1)
calibration = tables.calibration_frame(work / "calibration")
calibration
""", tags=["calibration-frame"])

code("calibration-scenes", """
pd.DataFrame(calibration.attrs["scenes"]).T[["observed", "model", "relative_error", "band", "outcome"]]
""")

md("evaluations-md", """
`tables.evaluations_frame` has every evaluation the calibration made (a row a point and
scene): the optimiser's path through the box of the two keys, then, on the two lines through
the fit, the points of the objective's profiles and of the differences for the covariance.
""")

code("fig-evaluations", """
evaluations = tables.evaluations_frame(work / "calibration")
points = evaluations.drop_duplicates("evaluation")
fig, ax = plt.subplots(figsize=(6.5, 4))
dots = ax.scatter(points["medium.shear_modulus"], points["model.theta_max_deg"], c=points["evaluation"], s=14)
ax.plot(calibration.loc["medium.shear_modulus", "value"], calibration.loc["model.theta_max_deg", "value"], "r*",
        ms=14, label="the fit")
ax.set_xscale("log")
ax.set_xlabel("shear modulus mu [Pa]")
ax.set_ylabel("theta0 [deg]")
fig.colorbar(dots, ax=ax, label="evaluation")
ax.legend()
plt.show()
""", tags=["figure"])

md("next", """
## Next

- `compare run sand-404 --out runs/sand-404` runs the three models and writes metrics.json,
  report.md with these figures, VTK series for ParaView and the resolved scene;
  `tables.metrics_frame("runs/sand-404")` reads its metrics.json (or several runs' at once).
- `compare sweep` and `compare calibrate` take the specs of `compare/studies/` by name, or
  your own (`docs/studies.md`, `docs/calibration.md`).
- `docs/limits.md` says where the models are not to be trusted.

The sweep's and the calibration's outputs of this notebook are in the temporary folder printed
at the top.
""")


def notebook():
    nb = new_notebook(cells=CELLS, metadata={
        "kernelspec": {"name": "python3", "display_name": "Python 3 (ipykernel)", "language": "python"},
        "language_info": {"name": "python"}})
    nbformat.validate(nb)
    return nb


def text():
    return nbformat.writes(notebook()) + "\n"


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv == ["--check"]:
        if not PATH.exists() or PATH.read_text(encoding="utf-8") != text():
            print(f"{PATH} is not what {Path(__file__).name} writes: run python {__file__}", file=sys.stderr)
            return 1
        return 0
    if argv:
        print(__doc__, file=sys.stderr)
        return 2
    PATH.write_text(text(), encoding="utf-8")
    print(f"wrote {PATH}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
