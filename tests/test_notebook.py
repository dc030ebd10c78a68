"""examples/quickstart.ipynb: it is what examples/make_quickstart.py writes (without outputs), and
it runs from top to bottom in a kernel of this interpreter (nbclient), in a fresh working
folder, with the outputs it should have (about 30 s here, most of it the fem2d coarse run)."""
import importlib.util
import re
import sys
import time
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
NOTEBOOK = EXAMPLES / "quickstart.ipynb"


def _generator():
    spec = importlib.util.spec_from_file_location("make_quickstart", EXAMPLES / "make_quickstart.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_notebook_is_the_generators_and_has_no_outputs():
    pytest.importorskip("nbformat")
    import nbformat
    assert NOTEBOOK.read_text(encoding="utf-8") == _generator().text(), \
        "examples/quickstart.ipynb is out of date: run python examples/make_quickstart.py"
    nb = nbformat.read(NOTEBOOK, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, cell.id


def _outputs(nb, tag):
    cells = [c for c in nb.cells if tag in c.metadata.get("tags", [])]
    assert cells, f"no cell tagged {tag!r}"
    return cells


def _text(cell):
    out = []
    for o in cell.outputs:
        if o.output_type == "stream":
            out.append(o.text)
        elif o.output_type in ("execute_result", "display_data"):
            out.append(o.data.get("text/plain", ""))
    return "".join(out)


def test_the_notebook_runs(tmp_path, monkeypatch):
    for mod in ("nbclient", "nbformat", "ipykernel", "pandas", "matplotlib"):
        pytest.importorskip(mod)
    import nbformat
    from nbclient import NotebookClient

    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp_path))           # the notebook's tempfile.mkdtemp() lands here
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    # "python3" is the kernel of this interpreter: ipykernel's kernelspec, whose "python" jupyter_client
    # replaces by sys.executable; the setup cell prints sys.prefix and the test checks it is this one's
    client = NotebookClient(nb, kernel_name="python3", timeout=300, resources={"metadata": {"path": str(cwd)}})
    t0 = time.perf_counter()
    client.execute()                                       # raises CellExecutionError if a cell raised
    wall = time.perf_counter() - t0
    print(f"\nquickstart.ipynb ran in {wall:.1f} s")
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.execution_count is not None, cell.id
            assert not [o for o in cell.outputs if o.output_type == "error"], cell.id

    setup = _text(_outputs(nb, "setup")[0])
    assert f"sys.prefix {sys.prefix}\n" in setup, (setup, sys.prefix)
    assert f"outputs in {tmp_path}" in setup                # the temporary folder, not the repository

    (fem,) = _outputs(nb, "fem2d")
    assert "fem2d reference, coarse" in _text(fem) and "outcome ejection" in _text(fem)
    shown = [o for o in fem.outputs if (o.output_type == "stream" and o.name == "stderr" and "fem2d" in o.text)
             or (o.output_type == "display_data" and "application/vnd.jupyter.widget-view+json" in o.data)]
    assert shown, "fem2d's progress was not shown"

    figures = _outputs(nb, "figure")
    assert len(figures) == 5
    for cell in figures:
        assert any(o.output_type == "display_data" and "image/png" in o.data for o in cell.outputs), cell.id

    (sweep,) = _outputs(nb, "sweep-frame")
    html = next(o.data["text/html"] for o in sweep.outputs if o.output_type == "execute_result")
    body = html.split("<tbody>", 1)[1].split("</tbody>", 1)[0]
    assert len(re.findall(r"<tr\b", body)) == 12            # 4 frictions x 3 depths
    assert "radial_crater_radius_final" in html and "ejection" in html

    (cal,) = _outputs(nb, "calibration-frame")
    text = _text(cal)
    assert "medium.shear_modulus" in text and "model.theta_max_deg" in text and "sigma_low" in text
    assert not list(cwd.iterdir())                          # nothing written in the working folder
