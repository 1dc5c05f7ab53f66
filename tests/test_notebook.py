"""examples/dc_motor.ipynb runs in a kernel (nbclient) and converts to HTML (nbconvert); docs/notebook.md's recipe runs."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
nbconvert = pytest.importorskip("nbconvert")

from _readme import run_section, section  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK = ROOT / "examples" / "dc_motor.ipynb"


def test_committed_notebook_has_no_outputs():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(not c.outputs and c.execution_count is None for c in code)


def test_notebook_runs_and_converts_to_html(tmp_path):
    shutil.copy(NOTEBOOK, tmp_path)
    shutil.copy(ROOT / "examples" / "dc_motor.py", tmp_path)
    nb = nbformat.read(tmp_path / NOTEBOOK.name, as_version=4)
    nbclient.NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    html_out = [o.data["text/html"] for o in outputs if o.output_type == "execute_result" and "text/html" in o.data]
    assert any("<h3>DC motor TDE sliding-mode position control" in h for h in html_out)  # the law
    assert any("Inverse-system decoupling of dc_motor" in h for h in html_out)  # the plant
    assert any('<b class="fail">FAIL</b>' in h for h in html_out)  # the weak switching gain
    assert any("python reference: 1000 samples" in h for h in html_out) and any("fmu: 500 samples" in h for h in html_out)
    assert any("image/png" in o.get("data", {}) for o in outputs)  # the plot
    assert (tmp_path / "generated" / "dc_motor" / "dc_motor_smc.c").is_file() and (tmp_path / "dc_motor_step.png").is_file()
    body, _ = nbconvert.HTMLExporter().from_notebook_node(nb)
    assert "Inverse-system decoupling of dc_motor" in body and "data:image/png;base64," in body


def test_docs_recipe_runs(tmp_path):
    shutil.copy(ROOT / "examples" / "dc_motor.py", tmp_path)
    shutil.copy(NOTEBOOK, tmp_path)
    out = run_section(section("Recipe", ROOT / "docs" / "notebook.md"), tmp_path)
    assert out and (tmp_path / "dc_motor.html").stat().st_size > 10_000
