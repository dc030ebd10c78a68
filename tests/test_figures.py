"""The figures as functions of results that draw into the caller's Axes (issue 18, point 2):
each draws the result's own numbers, into the Axes it is given, and opens no pyplot figure."""
import numpy as np
import pytest

import radial
from compare import figures
from compare.names import radial_scene

mpl = pytest.importorskip("matplotlib")
from matplotlib.figure import Figure  # noqa: E402


@pytest.fixture(scope="module")
def results():
    s = radial.load_scene("sand-404")
    kw = dict(cells=100, history=True, profiles=True, heap=True)
    return {"radial": radial.solve(s, **kw), "radial_consistent": radial.solve(radial_scene(s, "radial_consistent"), **kw)}


def _ax():
    return Figure().subplots()


def test_each_figure_draws_into_the_given_axes_and_opens_no_pyplot_figure(results):
    import sys
    H = radial.load_scene("sand-404")["charge.depth"]
    calls = [lambda ax: figures.plot_profiles(results, H, ax=ax), lambda ax: figures.plot_rise(results, H, ax=ax),
             lambda ax: figures.plot_apex_velocity(results, ax=ax), lambda ax: figures.plot_pressure(results, ax=ax),
             lambda ax: figures.plot_craters(results, observed=0.1, glasstone=0.12, ax=ax),
             lambda ax: figures.plot_heap(results, R=0.1, D=0.05, ax=ax)]
    for call in calls:
        ax = _ax()
        assert call(ax) is ax
        assert ax.lines or ax.patches
    if "matplotlib.pyplot" in sys.modules:
        assert sys.modules["matplotlib.pyplot"].get_fignums() == []


def test_the_curves_are_the_results_numbers(results):
    H = 0.08
    ax = figures.plot_rise(results, H, ax=_ax())
    rise = [ln for ln in ax.lines if ln.get_label() == "radial (paper)"]
    assert len(rise) == 1
    h = results["radial"].history
    np.testing.assert_array_equal(rise[0].get_xdata(), h["time"])
    np.testing.assert_allclose(rise[0].get_ydata(), np.asarray(h["apex_rise"]) / H)
    ax = figures.plot_craters(results, observed=0.123, ax=_ax())
    heights = [p.get_height() for p in ax.patches]
    assert heights == [results["radial"].crater_radius, results["radial"].crater_radius_final,
                       results["radial_consistent"].crater_radius, results["radial_consistent"].crater_radius_final,
                       0.123]
    assert [t.get_text() for t in ax.get_xticklabels()][-1] == "observed"


def test_the_models_keep_their_colours_and_other_labels_get_their_own(results):
    ax = figures.plot_apex_velocity({"radial": results["radial"], "mine": results["radial_consistent"]}, ax=_ax())
    lines = [ln for ln in ax.lines if not ln.get_label().startswith("_")]
    assert lines[0].get_color() == figures.COLOURS["radial"]
    assert lines[1].get_label() == "mine" and lines[1].get_color() not in figures.COLOURS.values()


def test_without_axes_a_figure_of_no_backend_or_the_callers_pyplot():
    """Without ax=: a Figure of the object API where the caller has not imported pyplot (none
    is imported then); pyplot's own figure where the caller uses pyplot (a notebook: it shows
    inline like the user's other figures)."""
    import subprocess
    import sys
    code = ("import sys, radial\n"
            "from compare import figures\n"
            "r = {'radial': radial.solve(radial.load_scene('sand-404'), cells=40, history=True)}\n"
            "ax = figures.plot_pressure(r)\n"
            "print(ax.get_yscale(), 'matplotlib.pyplot' in sys.modules, ax.figure.canvas.manager is None)\n"
            "import matplotlib.pyplot as plt\n"
            "ax = figures.plot_pressure(r)\n"
            "print(plt.get_fignums() == [ax.figure.number])\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["log", "False", "True", "True"], p.stdout
