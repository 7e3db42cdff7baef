"""Symbolic export of corridor plans (unified-planning) and solving them with real planners.

Names (listed in ``__init__.pyi``) load lazily: ``import filterplan.symbolic`` does not import
unified-planning; the first use of :func:`to_problem`, :func:`solve` and the like does.

Examples
--------
>>> import numpy as np
>>> from filterplan.corridors import plan_corridors
>>> from filterplan.maps import CostGrid
>>> from filterplan.symbolic import solve, to_problem
>>> plan = plan_corridors(CostGrid(np.ones((30, 60))), (2, 15), (57, 15))
>>> result = solve(to_problem(plan, kind="classical"), "tamer")
>>> result.corridors
['c1']
"""

from __future__ import annotations

from filterplan._lazy import attach_stub

__getattr__, __dir__, __all__ = attach_stub(__name__, __file__)
