"""Compiling the navigation kernels ahead of use: ``warm_up`` runs each once on a tiny grid.

numba compiles a kernel on its first call (or loads it from the on-disk cache); calling
:func:`warm_up` at start-up moves that cost out of the first real query.

Examples
--------
>>> from filterplan.navigation.warm import warm_up
>>> warm_up()
"""

from __future__ import annotations

import numpy as np

from filterplan.maps.grid import CostGrid
from filterplan.navigation.dijkstra import cheapest_to_targets, navigation_function
from filterplan.navigation.paths import shortest_path

__all__ = ["warm_up"]


def warm_up() -> None:
    """Compile (or load from numba's cache) every navigation kernel on a tiny grid.

    Examples
    --------
    >>> from filterplan.navigation import warm_up
    >>> warm_up()
    """
    grid = CostGrid([[1.0, 2.0, 1.0], [1.0, np.inf, 1.0], [1.0, 1.0, 3.0]])
    for queue in ("buckets", "heap"):
        navigation_function(grid, (0, 0), queue=queue)
    shortest_path(grid, (0, 0), (2, 2))
    target = np.zeros(grid.shape, dtype=bool)
    target[2, 2] = True
    cheapest_to_targets(grid, [(0, 0)], target, np.zeros(grid.shape))
