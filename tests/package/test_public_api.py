"""The public API: one list per package (its ``__init__.pyi``), every name resolving, lazily.

A package's ``__init__.pyi`` is the single source of truth for what it exports: the type
checker reads it, and ``filterplan._lazy.attach_stub`` turns the same lines into the lazy
table at run time. These tests keep the two sides honest.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import subprocess
import sys
from pathlib import Path

import pytest

import filterplan
from filterplan._lazy import stub_table

SRC = Path(filterplan.__file__).resolve().parent


def _packages() -> list[str]:
    out = []
    for init in sorted(SRC.rglob("__init__.py")):
        if "_domains" in init.parts:
            continue
        rel = init.parent.relative_to(SRC.parent)
        out.append(".".join(rel.parts))
    return out


STUBBED = _packages()


def _stub(package: str) -> Path:
    return Path(importlib.import_module(package).__file__).with_suffix(".pyi")


@pytest.mark.parametrize("package", STUBBED)
def test_every_package_lists_its_names_once_in_a_stub(package):
    stub = _stub(package)
    assert stub.is_file(), f"{package} has no __init__.pyi"
    init = stub.with_suffix(".py").read_text()
    # the stub is the only list: no second table, no __all__ literal, no TYPE_CHECKING block
    for leftover in ("_EXPORTS", "TYPE_CHECKING", "lazy_exports", "__all__ = ["):
        assert leftover not in init, f"{package}/__init__.py still has {leftover}"
    assert "attach_stub(__name__, __file__)" in init


@pytest.mark.parametrize("package", STUBBED)
def test_every_listed_name_resolves_to_its_module(package):
    pkg = importlib.import_module(package)
    table = stub_table(package, _stub(package))
    assert sorted(dir(pkg)) == sorted(pkg.__all__)
    assert set(table) <= set(pkg.__all__)
    for name, module in table.items():
        value = getattr(pkg, name)
        if module.endswith(":"):
            assert inspect.ismodule(value) and value.__name__ == module[:-1]
            continue
        assert value is getattr(importlib.import_module(module), name), name
        through_package = hasattr(importlib.import_module(module), "__path__")
        if (inspect.isclass(value) or inspect.isfunction(value)) and not through_package:
            # listed where it is defined, so that the stub's types are the real ones
            assert value.__module__ == module, (name, value.__module__)
        # and public in that module too
        mod_all = getattr(importlib.import_module(module), "__all__", None)
        if mod_all is not None:
            assert name in mod_all, f"{name} is not in {module}.__all__"


def test_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="has no attribute 'nope'"):
        _ = filterplan.nope  # type: ignore[attr-defined]


def test_top_level_has_what_users_call():
    # plans with by-products, routes and updates, export, solve, missions, files, errors
    wanted = {
        "plan_corridors",
        "plan_corridors_full",
        "PlanOptions",
        "PlanningResult",
        "CorridorPlan",
        "read_plan",
        "sequence_route",
        "update_plan",
        "plan_to_geojson",
        "plan_to_nav2_route",
        "to_problem",
        "write_pddl",
        "solve",
        "top_k",
        "load_scenario",
        "run_mission",
        "load_map",
        "InputError",
        "NoPathError",
        "__version__",
    }
    assert wanted <= set(filterplan.__all__)


def test_stub_mistakes_are_named(tmp_path):
    bad = tmp_path / "__init__.pyi"
    bad.write_text("from filterplan.maps.grid import CostGrid\n")
    with pytest.raises(ValueError, match="only relative"):
        stub_table("filterplan", bad)
    bad.write_text("from .maps.grid import CostGrid\n")
    with pytest.raises(ValueError, match="import CostGrid as CostGrid"):
        stub_table("filterplan", bad)
    bad.write_text("from .a import x as x\nfrom .b import x as x\n")
    with pytest.raises(ValueError, match="x is listed twice"):
        stub_table("filterplan", bad)


def test_stubs_parse_as_python_and_name_existing_modules():
    for package in STUBBED:
        tree = ast.parse(_stub(package).read_text())
        for node in tree.body:
            if isinstance(node, ast.ImportFrom) and node.module:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                importlib.util.find_spec(".".join([*base, node.module]))


def test_importing_every_package_stays_light():
    code = (
        "import sys\n"
        f"for p in {STUBBED!r}: __import__(p)\n"
        "heavy = [m for m in ('numpy', 'numba', 'pydantic', 'scipy', 'unified_planning',"
        " 'matplotlib', 'dask', 'networkx', 'PIL', 'yaml') if m in sys.modules]\n"
        "print(heavy)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]", r.stdout
