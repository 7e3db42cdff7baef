"""The planner-comparison notebooks run top to bottom (small settings in the tests) and are
committed either stripped or executed at full size."""

from __future__ import annotations

from pathlib import Path

import pytest

NOTEBOOKS = Path(__file__).resolve().parents[2] / "docs" / "notebooks"
NAMES = ("alternatives", "stability", "missions")


def test_notebooks_are_stored_stripped_or_run_at_full_size():
    """A committed notebook is either without outputs or executed top to bottom at full size
    (``make notebooks``): never a quick run, a partial run or one that failed."""
    import nbformat

    for name in NAMES:
        nb = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
        nbformat.validate(nb)
        code = [c for c in nb.cells if c.cell_type == "code"]
        assert code, name
        # the parameter cell: QUICK unless FILTERPLAN_NOTEBOOK_FULL=1
        assert "QUICK" in code[0].source and "FILTERPLAN_NOTEBOOK_FULL" in code[0].source
        if all(not c.outputs and c.execution_count is None for c in code):
            continue
        counts = [c.execution_count for c in code]
        assert None not in counts and counts == sorted(counts), f"{name}: a partial run"
        outputs = [o for c in code for o in c.outputs]
        assert not [o for o in outputs if o.output_type == "error"], f"{name}: a cell failed"
        assert "QUICK = False" in "".join(o.get("text", "") for o in code[0].outputs), name
        assert any("image/png" in o.get("data", {}) for o in outputs), f"{name}: no figure"


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_notebook_runs(name, tmp_path, shared_data):
    import nbformat

    from filterplan.bench.runner import run_notebooks

    if name == "missions":
        pytest.importorskip("filterplan.missions.run")
    (out,) = run_notebooks(NOTEBOOKS, tmp_path, names=[name], full=False, timeout=600)
    nb = nbformat.read(out, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(c.execution_count is not None for c in code)
    outputs = [o for c in code for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    assert "QUICK = True" in "".join(o.get("text", "") for o in code[0].outputs)
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 2, "the notebook shows its figures"
    assert (tmp_path / name / "results.csv").is_file()
