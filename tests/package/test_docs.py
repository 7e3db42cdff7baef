"""Docstring examples run as doctests; the API reference (mkdocs + mkdocstrings) builds.

Every public name of the top level has a docstring with a runnable example (``>>>`` lines
that are not all skipped), except the names listed in ``NO_EXAMPLE_YET`` with the reason.
"""

from __future__ import annotations

import doctest
import importlib
import inspect
import subprocess
import sys
from pathlib import Path

import pytest

import filterplan

ROOT = Path(__file__).resolve().parents[2]

#: modules whose examples run here (each must have at least one)
DOCTEST_MODULES = [
    "filterplan",
    "filterplan._lazy",
    "filterplan.resources",
    "filterplan.files",
    "filterplan.errors",
    "filterplan.maps.grid",
    "filterplan.margins",
    "filterplan.maps",
    "filterplan.maps.io",
    "filterplan.maps.generate",
    "filterplan.navigation",
    "filterplan.navigation.dijkstra",
    "filterplan.navigation.paths",
    "filterplan.navigation.warm",
    "filterplan.corridors",
    "filterplan.corridors.parts",
    "filterplan.corridors.model",
    "filterplan.corridors.routes",
    "filterplan.corridors.update",
    "filterplan.corridors.connections",
    "filterplan.corridors.plan",
    "filterplan.corridors.geojson",
    "filterplan.corridors.nav2_route",
    "filterplan.symbolic",
    "filterplan.symbolic.problems",
    "filterplan.symbolic.pddl",
    "filterplan.symbolic.anml",
    "filterplan.symbolic.engines",
    "filterplan.bench",
    "filterplan.manager",
    "filterplan.manager.build",
    "filterplan.manager.knowledge",
    "filterplan.manager.fleet",
    "filterplan.manager.progress",
    "filterplan.manager.ways",
    "filterplan.missions",
    "filterplan.missions.scenario",
    "filterplan.missions.run",
    "filterplan.missions.family",
]

#: top-level names without a runnable example yet, and why (name -> reason); none at present
NO_EXAMPLE_YET: dict[str, str] = {}

FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


@pytest.mark.parametrize("name", DOCTEST_MODULES)
def test_examples_run(name):
    module = importlib.import_module(name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    tests = finder.find(module, name)
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    out: list[str] = []
    for t in tests:
        runner.run(t, out=out.append)
    result = runner.summarize(verbose=False)
    assert result.attempted > 0, f"{name} has no example"
    assert result.failed == 0, "".join(out)


def _runnable_example(doc: str) -> bool:
    lines = [ln.strip() for ln in doc.splitlines() if ln.strip().startswith(">>>")]
    return any("doctest: +SKIP" not in ln for ln in lines)


def test_every_public_name_has_an_example():
    missing = []
    for name in filterplan.__all__:
        value = getattr(filterplan, name)
        if not (inspect.isclass(value) or inspect.isfunction(value)) or name in NO_EXAMPLE_YET:
            continue
        if not _runnable_example(inspect.getdoc(value) or ""):
            missing.append(name)
    assert not missing, f"no runnable example in the docstring of: {', '.join(sorted(missing))}"


def test_examples_allowlist_is_current():
    assert set(NO_EXAMPLE_YET) <= set(filterplan.__all__)


def test_api_reference_builds(tmp_path):
    pytest.importorskip("mkdocstrings")
    site = tmp_path / "site"
    r = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(site)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    page = (site / "api" / "corridors" / "index.html").read_text()
    # rendered from the docstrings: signature, numpydoc sections, the example
    assert "plan_corridors_full" in page and "PlanningResult" in page
    assert (site / "api" / "index.html").is_file()
    navigation = (site / "api" / "navigation" / "index.html").read_text()
    assert "no corner cutting" in navigation


def test_architecture_names_every_module():
    # docs/architecture.md: each package's row names its modules, and only modules that exist;
    # each top-level module is named somewhere on the page
    import re

    text = (ROOT / "docs" / "architecture.md").read_text()
    src = Path(filterplan.__file__).resolve().parent
    problems = []
    for init in sorted(src.glob("*/__init__.py")):
        pkg = init.parent
        rows = [ln for ln in text.splitlines() if f"| `filterplan.{pkg.name}` |" in ln]
        if len(rows) != 1:
            problems.append(f"{pkg.name}: {len(rows)} table rows")
            continue
        named = set(re.findall(r"`([\w]+\.py)`", rows[0]))
        there = {p.name for p in pkg.glob("*.py")} - {"__init__.py"}
        problems += [f"{pkg.name}/{m} is not named" for m in sorted(there - named)]
        problems += [f"{pkg.name}/{m} is named but does not exist" for m in sorted(named - there)]
    for mod in sorted(src.glob("*.py")):
        if mod.name != "__init__.py" and not (
            f"`{mod.name}`" in text or f"`filterplan.{mod.stem}`" in text
        ):
            problems.append(f"{mod.name} is not named")
    assert not problems, "docs/architecture.md: " + "; ".join(problems)
