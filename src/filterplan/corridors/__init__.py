"""Corridor plans: from a cost grid to the set of near-optimal corridor sequences.

One module per stage (docs/architecture.md); the names users call are listed in
``__init__.pyi`` and load lazily.

Examples
--------
>>> import numpy as np
>>> from filterplan.corridors import plan_corridors
>>> from filterplan.maps import CostGrid
>>> cost = np.ones((40, 60))
>>> cost[12:28, 25:35] = np.inf                      # a block: a way north and a way south
>>> plan = plan_corridors(CostGrid(cost), (2, 20), (57, 20), "30%")
>>> plan.num_sequences
2
"""

from __future__ import annotations

from filterplan._lazy import attach_stub

__getattr__, __dir__, __all__ = attach_stub(__name__, __file__)
