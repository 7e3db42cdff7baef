"""filterplan: planners as filters.

A path planner that returns the set of near-optimal corridor sequences instead of one path, a
symbolic export that lets a task planner choose among them, and a plan manager that keeps the
choices open until execution reaches them.

Every public name is listed once, in ``__init__.pyi`` (typed there, for type checkers), and
imported lazily from its module on first use: ``import filterplan`` (and the CLI's start-up)
stays light; heavy dependencies load where they are used.

Examples
--------
>>> import numpy as np
>>> import filterplan as fp
>>> grid = fp.CostGrid(np.ones((30, 60)))
>>> plan = fp.plan_corridors(grid, start=(2, 15), goal=(57, 15), margin="10%")
>>> plan.num_sequences, plan.best().corridors
(1, ['c1'])
>>> round(fp.shortest_path(grid, (2, 15), (57, 15)).cost, 1)
55.0
"""

from __future__ import annotations

from filterplan._lazy import attach_stub
from filterplan._numba_cache import configure as _configure_numba_cache

# before any kernel module imports numba: a read-only installed copy must still compile
_configure_numba_cache()

__version__ = "0.1.0"

__getattr__, __dir__, __all__ = attach_stub(__name__, __file__)
