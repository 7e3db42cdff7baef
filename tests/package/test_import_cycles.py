"""No import cycles in src/filterplan, counting every import a module can execute.

The graph is built from the source (AST), not from what happens to be imported at run time:
every ``import`` and ``from ... import`` of every module counts, at module level or inside a
function, a method or a ``try``; only ``if TYPE_CHECKING:`` blocks, which never run, are left
out. A package's lazy exports (its ``__init__.pyi`` stub, see :mod:`filterplan._lazy`) are
imports of that package too: asking the package for the name imports the module.
"""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

import filterplan

SRC = Path(filterplan.__file__).resolve().parent
PACKAGE = "filterplan"


def _module_name(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, list[Path]]:
    """Module name -> its source files (``__init__.py`` and, for lazy packages, the stub)."""
    found: dict[str, list[Path]] = {}
    for p in sorted(SRC.rglob("*.py")) + sorted(SRC.rglob("__init__.pyi")):
        if "_domains" in p.parts:
            continue
        found.setdefault(_module_name(p), []).append(p)
    return found


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    out: list[ast.Import | ast.ImportFrom] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import | ast.ImportFrom):
            out.append(node)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return out


def _targets(
    node: ast.Import | ast.ImportFrom, module: str, is_package: bool, known: set[str]
) -> set[str]:
    """The filterplan modules an import statement executes (the deepest one that exists)."""
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
    else:
        if node.level:
            base = module.split(".")
            base = base if is_package else base[:-1]
            base = base[: len(base) - (node.level - 1)]
            prefix = ".".join(base + ([node.module] if node.module else []))
        else:
            prefix = node.module or ""
        names = [f"{prefix}.{a.name}" for a in node.names]
        names = [n if n in known else prefix for n in names]
    out = set()
    for name in names:
        while name and name not in known:
            name = name.rpartition(".")[0]
        if name.split(".")[0] == PACKAGE and name:
            out.add(name)
    return out


def import_graph() -> nx.DiGraph:
    """Directed graph module -> module it imports (filterplan modules only)."""
    modules = _modules()
    known = set(modules)
    g = nx.DiGraph()
    g.add_nodes_from(known)
    for name, files in modules.items():
        is_package = files[0].name.startswith("__init__")
        for f in files:
            for node in _imports(ast.parse(f.read_text(), str(f))):
                for target in _targets(node, name, is_package, known):
                    if target != name:
                        g.add_edge(name, target, line=f"{f.name}:{node.lineno}")
    return g


def _describe(g: nx.DiGraph, cycle: list[str]) -> str:
    steps = [
        f"{a} -> {b} ({g.edges[a, b]['line']})"
        for a, b in zip(cycle, cycle[1:] + cycle[:1], strict=True)
    ]
    return "; ".join(steps)


def test_graph_sees_function_level_and_relative_imports():
    g = import_graph()
    # demo.py imports everything inside main(): those edges must be there
    assert g.has_edge("filterplan.demo", "filterplan.corridors.plan")
    assert g.has_edge("filterplan.demo", "filterplan.symbolic")
    # the CLI registers the stage commands by name at start-up
    assert g.number_of_edges() > 200


def test_no_import_cycles():
    g = import_graph()
    bad = []
    for scc in nx.strongly_connected_components(g):
        if len(scc) < 2:
            continue
        bad.append(_describe(g, [a for a, _ in nx.find_cycle(g.subgraph(scc))]))
    assert not bad, "import cycles:\n" + "\n".join(bad)


def test_a_cycle_is_caught():
    # the check itself: a function-level import back into a module's importer is a cycle
    g = import_graph()
    assert nx.is_directed_acyclic_graph(g)
    g.add_edge("filterplan.errors", "filterplan.cli", line="errors.py:1")
    assert not nx.is_directed_acyclic_graph(g)
