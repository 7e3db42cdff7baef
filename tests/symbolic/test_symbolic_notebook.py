"""docs/notebooks/planners.ipynb: committed with its outputs, and it runs at small size."""

from __future__ import annotations

from pathlib import Path

import pytest

NOTEBOOK = Path(__file__).resolve().parents[2] / "docs" / "notebooks" / "planners.ipynb"
SIX = ("tamer", "fast-downward", "symk", "aries", "enhsp", "pyperplan")


def _code(nb):
    return [c for c in nb.cells if c.cell_type == "code"]


def test_committed_notebook_has_its_outputs():
    import nbformat

    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    code = _code(nb)
    assert all(c.execution_count is not None for c in code)
    assert "QUICK = False" in "".join(o.get("text", "") for o in code[0].outputs)
    text = " ".join(str(o.get("data", {}).get("text/plain", "")) for c in code for o in c.outputs)
    assert all(p in text for p in SIX)


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_notebook_runs_at_small_size(tmp_path):
    import nbformat
    import pandas as pd

    from filterplan.bench.runner import run_notebooks

    (out,) = run_notebooks(NOTEBOOK.parent, tmp_path, names=["planners"], full=False, timeout=900)
    nb = nbformat.read(out, as_version=4)
    code = _code(nb)
    outputs = [o for c in code for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    assert "QUICK = True" in "".join(o.get("text", "") for o in code[0].outputs)
    assert len([o for o in outputs if "image/png" in o.get("data", {})]) >= 2
    df = pd.read_csv(tmp_path / "planners" / "results.csv")
    assert set(df["planner"]) == set(SIX)
    solved = df[df["status"].str.startswith("solved")]
    assert solved["val"].all() and solved["valid"].all()
    optimal = solved[solved["planner"] == "symk"]
    assert (optimal["cost"] == optimal["known"]).all()
