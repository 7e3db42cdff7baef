"""mypy on the package (configuration in pyproject.toml), and the public API typed end to end.

The second test checks what a user's type checker sees through ``import filterplan``: the
names come from ``__init__.pyi`` with their real types (not ``Any``), so a wrong call is an
error and results have the documented types.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("mypy")

ROOT = Path(__file__).resolve().parents[2]

USER_CODE = """
import numpy as np
import filterplan as fp

grid = fp.CostGrid(np.ones((30, 60)))
plan = fp.plan_corridors(grid, (2, 15), (57, 15), "10%", significance=0.5)
reveal_type(plan)
res = fp.plan_corridors_full(grid, (2, 15), (57, 15), min_hole_area=5)
reveal_type(res.plan.num_sequences)
reveal_type(fp.read_plan)
fp.plan_corridors(grid, (2, 15), (57, 15), simplify="no")  # wrong: an error
fp.plan_corridors_full(grid, (2, 15), (57, 15), bogus=1)  # wrong: an error
"""


def _mypy(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "mypy", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )


def test_mypy_passes_on_the_package():
    r = _mypy("--config-file", str(ROOT / "pyproject.toml"))
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]


def test_user_code_sees_real_types(tmp_path):
    (tmp_path / "user.py").write_text(textwrap.dedent(USER_CODE))
    cfg = tmp_path / "mypy.ini"
    cfg.write_text(f"[mypy]\nmypy_path = {ROOT / 'src'}\nplugins = pydantic.mypy\n")
    r = _mypy("--config-file", str(cfg), "--cache-dir", str(tmp_path / "cache"), "user.py",
              cwd=tmp_path)  # fmt: skip
    out = r.stdout.replace("builtins.", "")  # mypy < 2 qualifies builtins
    assert 'user.py:7: note: Revealed type is "filterplan.corridors.model.CorridorPlan"' in out
    assert 'user.py:9: note: Revealed type is "int"' in out, out
    assert "def (path: str | os.PathLike[str], *, max_cells: int =) -> filterplan.corridors" in out
    assert 'Argument "simplify" to "plan_corridors" has incompatible type "str"' in out, out
    assert 'Unexpected keyword argument "bogus" for "plan_corridors_full"' in out, out
    assert r.returncode == 1 and out.count("error:") == 2, out
