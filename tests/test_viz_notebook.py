"""The example notebook runs headless in a real kernel (nbclient + ipykernel), as a user runs it
(shortened): the Result shows its summary, the figure shows, the live Viewer shows inline as an
iframe of its loopback page, nothing prints meshcat's banner, and no cell fails."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

import piecewise_adaptive as pa

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "ur5_in_a_notebook.ipynb"


def _outputs(cell: nbformat.NotebookNode, kind: str) -> str:
    return "".join(str(out.get("data", {}).get(kind, "")) + str(out.get("text", "")) for out in cell.outputs)


@pytest.mark.slow  # a headless browser or a notebook kernel: 5–11 s
def test_the_example_notebook_runs_and_shows_result_figure_and_viewer(tmp_path: Path) -> None:
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    setup = notebook.cells[1]
    assert "DURATION = 16.0" in setup.source
    setup.source = setup.source.replace("DURATION = 16.0", "DURATION = 1.0")
    NotebookClient(notebook, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(tmp_path)}}).execute()
    code = [c for c in notebook.cells if c.cell_type == "code"]
    assert not [o for c in code for o in c.outputs if o.output_type == "error"]
    assert "RMS ‖q − q_d‖ [rad]" in _outputs(code[1], "text/html")  # Result._repr_html_
    assert _outputs(code[2], "image/png")  # the figure, inline
    assert '<iframe src="http://127.0.0.1:' in _outputs(code[3], "text/html")  # Viewer._repr_html_
    printed = "".join(str(o.get("text", "")) for c in code for o in c.outputs if o.output_type == "stream")
    assert "You can open the visualizer" not in printed
    assert (tmp_path / "ur5_payload_cycle.html").stat().st_size > 1e6


def test_the_result_summary_names_each_mode_and_its_visits() -> None:
    result = pa.load_scenario("thesis_case1_adaptive").replace(duration=0.2).run()
    summary = result._repr_html_()
    assert summary.startswith("<div><b>thesis_case1_adaptive</b>: mode_bank, 0.2 s")
    assert "<td>heavy</td><td>1</td>" in summary
    assert "light" not in summary  # not visited in 0.2 s
