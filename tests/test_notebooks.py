"""Issue 29 item 5: the researcher's notebook (examples/notebooks/lqr_on_the_twin.ipynb) runs from a clean kernel:
the twin linearized, an LQR on the valve flow designed with python-control, run as a controller, compared with the
built-ins on the default job and an ISO 8608 road, one rig parameter swept; its verdict as it states it."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOK = ROOT / "examples" / "notebooks" / "lqr_on_the_twin.ipynb"


@pytest.mark.slow
def test_the_lqr_notebook_runs_and_its_lqr_matches_the_best_fixed_voltage(tmp_path, monkeypatch):
    import nbformat
    from nbclient import NotebookClient

    monkeypatch.setenv("TWIN_REPO", str(ROOT))  # the notebook runs in a scratch folder, its figures there
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    NotebookClient(notebook, timeout=1200, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    printed = "".join(out.get("text", "") for cell in notebook.cells if cell.cell_type == "code" for out in cell.get("outputs", []))
    verdicts = re.findall(
        r"^(default job|ISO 8608 class C road): the (LQR at [\d.]+ V) (beats|matches|does not reach) the best fixed voltage .*\(([-+][\d.]+) %\)",
        printed,
        re.M,
    )
    assert len(verdicts) == 2, printed
    for place, _, word, change in verdicts:  # the LQR linearized at the open valve stays with it: within 2 % of it
        assert word in ("beats", "matches") and abs(float(change)) <= 2.0, (place, word, change)
    assert "holds the valve fully open" in printed
    assert (tmp_path / "figures" / "lqr_comfort.png").stat().st_size > 30_000
