"""Exact navigation functions (8-connected Dijkstra in numba) and optimal grid paths.

Names (listed in ``__init__.pyi``) load lazily: the numba kernels are imported on first use.

Examples
--------
>>> import numpy as np
>>> from filterplan.maps import CostGrid
>>> from filterplan.navigation import navigation_function, shortest_path
>>> grid = CostGrid(np.ones((5, 5)))
>>> float(navigation_function(grid, (0, 0))[4, 4])  # four diagonal steps of 1.414 m at 1 s/m
5.656854249492381
>>> shortest_path(grid, (0, 0), (4, 0)).cells
[(0, 0), (1, 0), (2, 0), (3, 0), (4, 0)]
"""

from __future__ import annotations

from filterplan._lazy import attach_stub

__getattr__, __dir__, __all__ = attach_stub(__name__, __file__)
