"""The notebooks in examples/ run clean (executed with nbclient, as a reader would)."""

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")
pytest.importorskip("panel")

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
NOTEBOOKS = sorted(EXAMPLES.glob("*.ipynb"))


def test_there_is_one_notebook_per_lab():
    from flexlab.labs import LABS

    assert sorted(p.stem for p in NOTEBOOKS) == sorted(LABS)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_the_notebook_runs_clean(path):
    book = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(book, timeout=300, kernel_name="python3",
                                     resources={"metadata": {"path": str(EXAMPLES)}})
    client.execute()
    errors = [o for c in book.cells if c.cell_type == "code" for o in c.outputs
              if o.output_type == "error"]
    assert not errors
    # the last cell embeds the studio: Panel's notebook output, not a text repr
    last = [c for c in book.cells if c.cell_type == "code"][-1]
    kinds = {k for o in last.outputs for k in o.get("data", {})}
    assert "application/vnd.holoviews_exec.v0+json" in kinds or "text/html" in kinds, kinds
