"""Optimal grid paths read off a navigation function, and the cost of any cell chain."""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict

from filterplan.errors import InputError, NoPathError
from filterplan.maps.grid import CostGrid
from filterplan.navigation import _kernels
from filterplan.navigation.dijkstra import _check_bound, _nav_to_target, half_steps

__all__ = ["GridPath", "extract_path", "shortest_path", "step_costs", "path_cost"]


class GridPath(BaseModel):
    """A chain of 8-connected cells (x, y) from start to goal and its travel cost (seconds).

    Examples
    --------
    >>> from filterplan.navigation import GridPath
    >>> GridPath(cells=[(0, 0), (1, 1)], cost=1.414).length_cells
    2
    """

    model_config = ConfigDict(frozen=True)

    cells: list[tuple[int, int]]
    cost: float

    @property
    def length_cells(self) -> int:
        """Number of cells, start and goal included."""
        return len(self.cells)

    def world(self, grid: CostGrid) -> np.ndarray:
        """(n, 2) world coordinates (metres) of the cell centres."""
        return grid.cell_to_world(np.asarray(self.cells, dtype=np.int64).reshape(-1, 2))


def extract_path(grid: CostGrid, nav: Any, target: Any) -> GridPath:
    """The optimal path from the source of ``nav`` to ``target``, by descending ``nav``.

    Parameters
    ----------
    grid : CostGrid
    nav : numpy.ndarray
        A navigation function of ``grid`` (:func:`~filterplan.navigation.navigation_function`).
    target : (x, y)

    Raises
    ------
    NoPathError
        If ``nav`` is +inf at the target.

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.maps import CostGrid
    >>> from filterplan.navigation import extract_path, navigation_function
    >>> grid = CostGrid(np.ones((2, 4)))
    >>> extract_path(grid, navigation_function(grid, (0, 0)), (3, 0)).cells
    [(0, 0), (1, 0), (2, 0), (3, 0)]
    """
    tx, ty = grid.check_cell(target, "target")
    nav_a = np.ascontiguousarray(nav, dtype=np.float64)
    if nav_a.shape != grid.shape:
        raise InputError(f"navigation function has shape {nav_a.shape}, the grid has {grid.shape}")
    value = float(nav_a[ty, tx])
    if not np.isfinite(value):
        raise NoPathError(f"target ({tx}, {ty}) cannot be reached from the source")
    half_orth, half_diag = half_steps(grid.resolution)
    cost = np.ascontiguousarray(grid.cost, dtype=np.float64)
    cells = _kernels.descend(cost, nav_a, tx, ty, half_orth, half_diag)
    if cells.shape[0] == 0:
        raise InputError(
            f"the navigation function does not belong to this grid (descent from ({tx}, {ty}) "
            "found no cheaper neighbour)"
        )
    return GridPath(cells=[(int(x), int(y)) for x, y in cells], cost=value)


def shortest_path(grid: CostGrid, start: Any, goal: Any, *, bound: float | None = None) -> GridPath:
    """An optimal path from ``start`` to ``goal`` (cells (x, y)).

    Parameters
    ----------
    grid : CostGrid
    start, goal : (x, y)
    bound : float, optional
        No path costing more is searched for.

    Returns
    -------
    GridPath
        The cells, start and goal included, and the cost in seconds.

    Raises
    ------
    NoPathError
        When the goal cannot be reached (within ``bound``).

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.maps import CostGrid
    >>> from filterplan.navigation import shortest_path
    >>> path = shortest_path(CostGrid(np.ones((3, 3))), (0, 0), (2, 2))
    >>> path.cells, round(path.cost, 3)
    ([(0, 0), (1, 1), (2, 2)], 2.828)
    """
    s = grid.check_cell(start, "start")
    g = grid.check_cell(goal, "goal")
    b = _check_bound(bound)
    if s == g:
        return GridPath(cells=[s], cost=0.0)
    nav = _nav_to_target(grid, s, g, b)
    if not np.isfinite(nav[g[1], g[0]]):
        within = "" if bound is None else f" within cost bound {bound:g}"
        raise NoPathError(
            f"goal ({g[0]}, {g[1]}) cannot be reached from start ({s[0]}, {s[1]}){within}"
        )
    return extract_path(grid, nav, g)


def step_costs(grid: CostGrid, cells: Any) -> np.ndarray:
    """Cost of each consecutive step of a chain of cells (x, y); InputError if a step is illegal."""
    try:
        arr = np.asarray(cells)
        if arr.size == 0:
            return np.zeros(0)
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise ValueError
        ints = arr.astype(np.int64)
        if not np.array_equal(ints, arr):
            raise ValueError
    except (TypeError, ValueError):
        raise InputError("cells must be a sequence of (x, y) integer pairs") from None
    x, y = ints[:, 0], ints[:, 1]
    outside = (x < 0) | (y < 0) | (x >= grid.width) | (y >= grid.height)
    if outside.any():
        i = int(np.argmax(outside))
        raise InputError(
            f"cell {i} ({x[i]}, {y[i]}) is outside the map "
            f"(width {grid.width}, height {grid.height})"
        )
    c = grid.cost[y, x]
    blocked = ~np.isfinite(c)
    if blocked.any():
        i = int(np.argmax(blocked))
        raise InputError(f"cell {i} ({x[i]}, {y[i]}) is inside an obstacle")
    dx = np.abs(np.diff(x))
    dy = np.abs(np.diff(y))
    bad = np.maximum(dx, dy) != 1
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(
            f"cells {i} ({x[i]}, {y[i]}) and {i + 1} ({x[i + 1]}, {y[i + 1]}) are not 8-neighbours"
        )
    diag = (dx == 1) & (dy == 1)
    # A diagonal passes between (x_b, y_a) and (x_a, y_b); both must be passable.
    corner = diag & ~(np.isfinite(grid.cost[y[:-1], x[1:]]) & np.isfinite(grid.cost[y[1:], x[:-1]]))
    if corner.any():
        i = int(np.argmax(corner))
        raise InputError(
            f"diagonal step from cell {i} ({x[i]}, {y[i]}) to ({x[i + 1]}, {y[i + 1]}) "
            "cuts the corner of an obstacle"
        )
    half_orth, half_diag = half_steps(grid.resolution)
    return (c[:-1] + c[1:]) * np.where(diag, half_diag, half_orth)


def path_cost(grid: CostGrid, cells: Any) -> float:
    """Total travel cost of a chain of cells (the sum of its step costs)."""
    steps = step_costs(grid, cells)
    # Summed in order, as Dijkstra accumulates, so an extracted path matches nav exactly.
    return float(np.cumsum(steps)[-1]) if steps.size else 0.0
