"""The navigation region: every cell on some near-optimal path.

T(p) = cost_from_start(p) + cost_to_goal(p) is the cost of the best path forced through p; the
region is the set of cells with T(p) <= bound, bound = optimal + margin.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from filterplan.errors import InputError, NoPathError
from filterplan.maps.grid import CostGrid

# margins are parsed where limits and the CLI can use them without the corridor stage
from filterplan.margins import Margin, parse_margin

__all__ = [
    "Margin",
    "parse_margin",
    "NavigationRegion",
    "navigation_region",
    "plan_region",
    "path_cost_sigma",
    "DEFAULT_MIN_HOLE_AREA",
]

#: Holes in the region smaller than this many cells are filled. 13 cells is a disc of radius 2,
#: the original's setting: smaller islands are map noise, not real alternatives.
DEFAULT_MIN_HOLE_AREA = 13


def path_cost_sigma(grid: CostGrid, cells: np.ndarray) -> float:
    """Standard deviation of a path's cost, cells' cost errors taken as independent.

    A step's cost is L (c_a + c_b) / 2, so its variance is L^2 (s_a^2 + s_b^2) / 4.
    """
    if grid.cost_std is None:
        raise InputError("a sigma margin needs a map with per-cell cost standard deviations")
    c = np.asarray(cells, dtype=np.int64)
    if len(c) < 2:
        return 0.0
    s = grid.cost_std[c[:, 1], c[:, 0]]
    d = np.abs(np.diff(c, axis=0)).sum(axis=1)
    length = np.where(d == 2, math.sqrt(2.0), 1.0) * grid.resolution
    var = (length**2) * (s[:-1] ** 2 + s[1:] ** 2) / 4.0
    return float(math.sqrt(var.sum()))


class NavigationRegion:
    """The two navigation functions, the optimum, the bound and the region mask."""

    __slots__ = ("from_start", "to_goal", "optimal", "margin", "margin_s", "bound", "mask")

    def __init__(self, from_start, to_goal, optimal, margin, margin_s, bound, mask) -> None:
        self.from_start: np.ndarray = from_start
        self.to_goal: np.ndarray = to_goal
        self.optimal: float = optimal
        self.margin: Margin = margin
        self.margin_s: float = margin_s
        self.bound: float = bound
        self.mask: np.ndarray = mask

    @property
    def total(self) -> np.ndarray:
        """T(p): the cost of the best start-goal path through each cell."""
        return self.from_start + self.to_goal


def fill_small_holes(mask: np.ndarray, min_hole_area: int) -> np.ndarray:
    """Fill 4-connected holes (not touching the border) of fewer than ``min_hole_area`` cells."""
    if min_hole_area <= 0:
        return mask
    holes, n = ndimage.label(~mask)
    if n == 0:
        return mask
    sizes = np.bincount(holes.ravel())
    border = np.unique(np.concatenate([holes[0], holes[-1], holes[:, 0], holes[:, -1]]))
    small = sizes < min_hole_area
    small[0] = False
    small[border] = False
    return mask | small[holes]


def plan_region(
    grid: CostGrid,
    start: tuple[int, int],
    goal: tuple[int, int],
    margin: str | float | Margin = "10%",
) -> NavigationRegion:
    """The navigation region a corridor plan is made in: every hole kept.

    Which holes are route choices is the significance rule's decision
    (:func:`filterplan.corridors.significance.route_choices`), made on this region; a hole
    filled here by its area alone would never reach it.

    >>> import numpy as np
    >>> cost = np.ones((20, 30)); cost[9:11, 14:16] = np.inf      # a 2 x 2 rock
    >>> reg = plan_region(CostGrid(cost), (1, 10), (28, 10), "20%")
    >>> bool(reg.mask[9:11, 14:16].any())                           # kept as a hole
    False
    """
    return navigation_region(grid, start, goal, margin, min_hole_area=0)


def navigation_region(
    grid: CostGrid,
    start: tuple[int, int],
    goal: tuple[int, int],
    margin: str | float | Margin = "10%",
    *,
    min_hole_area: int = DEFAULT_MIN_HOLE_AREA,
) -> NavigationRegion:
    """Both navigation functions (bounded), the bound and the near-optimal region's mask."""
    from filterplan.navigation import extract_path, navigation_function

    m = parse_margin(margin)
    start = grid.check_cell(start, "start")
    goal = grid.check_cell(goal, "goal")
    # (source, stop at, bound): a plain bound, or ``then=(ratio, add)`` past the stop cell
    sweeps: list[tuple[tuple[int, int], tuple[int, int] | None, float | tuple[float, float]]]
    if m.kind == "sigma":
        to_goal = navigation_function(grid, goal, stop_at=start)
        optimal = float(to_goal[start[1], start[0]])
        if not math.isfinite(optimal):
            raise NoPathError(f"no path from start {start} to goal {goal}")
        path = extract_path(grid, to_goal, start)
        margin_s = m.seconds(optimal, path_cost_sigma(grid, np.asarray(path.cells)))
        if optimal > 0 and margin_s <= 0:
            raise InputError(f"margin {m} gives a zero margin for this path")
        sweeps = [(goal, None, optimal + margin_s), (start, None, optimal + margin_s)]
    else:
        # each sweep stops at the other end, then goes on to optimal + margin: T(p) <= bound
        # implies both terms <= bound, so nothing beyond the region's ellipse is expanded
        then = (1.0 + m.value, 0.0) if m.kind == "ratio" else (1.0, m.value)
        sweeps = [(goal, start, then), (start, goal, then)]
    # The kernels release the GIL, so the two sweeps run side by side on two cores.
    from concurrent.futures import ThreadPoolExecutor

    def sweep(args):
        src, stop, b = args
        if stop is None:
            return navigation_function(grid, src, bound=b)
        return navigation_function(grid, src, stop_at=stop, then=b)

    with ThreadPoolExecutor(max_workers=2) as pool:
        to_goal, from_start = pool.map(sweep, sweeps)
    optimal = float(to_goal[start[1], start[0]])
    if not math.isfinite(optimal):
        raise NoPathError(f"no path from start {start} to goal {goal}")
    if m.kind != "sigma":
        margin_s = m.seconds(optimal)
    bound = optimal + margin_s
    total = from_start + to_goal
    # a relative tolerance so that cells on the optimal path are never lost to rounding
    mask = total <= bound * (1 + 1e-9) + 1e-12
    mask = fill_small_holes(mask, min_hole_area)
    labels, _ = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
    mask = labels == labels[start[1], start[0]]
    return NavigationRegion(from_start, to_goal, optimal, m, margin_s, bound, mask)
