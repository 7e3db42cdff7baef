"""Lazy public names for packages, with one source of truth: the package's ``__init__.pyi``.

As scikit-image does with ``lazy_loader.attach_stub``, a package lists its public names once,
as imports in a type stub next to its ``__init__.py``::

    # filterplan/maps/__init__.pyi
    from .grid import CostGrid as CostGrid
    from .io import load_map as load_map

and its ``__init__.py`` attaches them::

    __getattr__, __dir__, __all__ = attach_stub(__name__, __file__)

Type checkers read the stub (so every name is typed where it is defined); at run time the
same lines become a table name -> module, and ``import filterplan.maps`` imports nothing until
a name is used. ``from . import sub as sub`` makes a subpackage a lazy attribute.
``tests/package/test_public_api.py`` checks that every listed name resolves.

Examples
--------
>>> import filterplan.maps as maps
>>> "load_map" in maps.__all__
True
>>> maps.load_map.__module__
'filterplan.maps.io'
"""

from __future__ import annotations

import ast
import importlib
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["attach_stub", "stub_table"]


def stub_table(package: str, stub: str | Path) -> dict[str, str]:
    """Public name -> the module that defines it, read from a package's ``__init__.pyi``.

    Only relative ``from .module import name as name`` lines are allowed (and
    ``from . import sub as sub`` for a subpackage), besides annotated names that
    ``__init__.py`` defines itself (``__version__: str``). Anything else in the stub is a
    mistake and raises ValueError naming the line.

    Examples
    --------
    >>> from filterplan._lazy import stub_table
    >>> import filterplan.maps, pathlib
    >>> stub = pathlib.Path(filterplan.maps.__file__).with_suffix(".pyi")
    >>> stub_table("filterplan.maps", stub)["CostGrid"]
    'filterplan.maps.grid'
    """
    return _parse_stub(package, Path(stub))[0]


def _parse_stub(package: str, path: Path) -> tuple[dict[str, str], list[str]]:
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    parts = package.split(".")
    table: dict[str, str] = {}
    own: list[str] = []
    for node in tree.body:
        where = f"{path.name}:{getattr(node, 'lineno', '?')}"
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant):
            continue  # the docstring
        if isinstance(node, ast.ImportFrom) and node.module == "__future__":
            continue
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            own.append(node.target.id)  # defined in __init__.py itself, typed here
            continue
        if not isinstance(node, ast.ImportFrom) or node.level < 1:
            raise ValueError(f"{where}: only relative 'from .x import y as y' lines belong here")
        base = parts[: len(parts) - (node.level - 1)]
        module = ".".join(base + ([node.module] if node.module else []))
        for alias in node.names:
            if alias.asname != alias.name:
                raise ValueError(f"{where}: write 'import {alias.name} as {alias.name}'")
            if alias.name in table:
                raise ValueError(f"{where}: {alias.name} is listed twice")
            # ``from . import sub``: the subpackage itself is the value (marked by a trailing
            # colon: ``from .grid import grid`` would be the attribute of the module)
            table[alias.name] = module if node.module else f"{module}.{alias.name}:"
    return table, own


def attach_stub(
    package: str, init_file: str
) -> tuple[Callable[[str], Any], Callable[[], list[str]], list[str]]:
    """Module ``__getattr__``, ``__dir__`` and ``__all__`` of a package, from its stub.

    Each name is imported from its module on first use and then stored on the package, so the
    second use costs nothing.
    """
    table, own = _parse_stub(package, Path(init_file).with_suffix(".pyi"))
    names = sorted([*table, *own])

    def __getattr__(name: str) -> Any:
        module = table.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        if module.endswith(":"):  # a lazy subpackage or submodule
            value = importlib.import_module(module[:-1])
        else:
            value = getattr(importlib.import_module(module), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return list(names)

    return __getattr__, __dir__, names
