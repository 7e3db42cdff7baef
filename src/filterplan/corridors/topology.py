"""End regions and corridors read off the skeleton graph (the planner's working drafts).

Node clusters of the skeleton become end regions (start, goal, crossroads); each branch
becomes a corridor whose median is repaired where it cannot be driven and split where the cost
to goal along it is not monotonic (new end regions of kind ``split``). The drafts are plain,
frozen records: later stages build new ones rather than filling these in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from filterplan.corridors.geometry import median_cost, repair_median, turning_points
from filterplan.corridors.skeleton import SkeletonGraph
from filterplan.errors import FilterplanError
from filterplan.maps.grid import CostGrid

__all__ = [
    "RegionDraft",
    "CorridorDraft",
    "Topology",
    "corridor_topology",
    "joined",
    "monotonic_tolerance",
    "numbered",
]


@dataclass(frozen=True)
class RegionDraft:
    """An end region: its skeleton cells, kind and representative cell (x, y)."""

    cells: np.ndarray
    kind: str
    rep: tuple[int, int]


@dataclass(frozen=True)
class CorridorDraft:
    """A corridor from end region ``a`` to ``b`` (indices) along a median (cells a -> b)."""

    a: int
    b: int
    cells: np.ndarray
    median_cost: float
    length: float
    #: indices of the corridors it was made of when costs were measured (merges join them)
    pieces: tuple[int, ...] = ()


@dataclass(frozen=True)
class Topology:
    """End regions, corridors, and which regions are the start's and the goal's."""

    regions: list[RegionDraft]
    corridors: list[CorridorDraft]
    start: int
    goal: int


def monotonic_tolerance(grid: CostGrid, usable: np.ndarray, value: float | None) -> float:
    """The prominence a cost-to-goal extremum needs to split a corridor (seconds).

    Default: 1.5 cells of travel at the median cell cost of the region.

    >>> monotonic_tolerance(CostGrid(np.ones((3, 3))), np.ones((3, 3), bool), None)
    1.5
    """
    if value is not None:
        return float(value)
    finite = grid.cost[usable]
    return 1.5 * grid.resolution * float(np.median(finite)) if finite.size else 0.0


def _end_regions(
    sg: SkeletonGraph, start: tuple, goal: tuple
) -> tuple[list[RegionDraft], int, int]:
    regions: list[RegionDraft] = []
    si = gi = None
    for cells in sg.clusters:
        cs = {tuple(c) for c in cells.tolist()}
        if start in cs and goal in cs:
            # a few cells apart: the goal is a region of its own, joined by `joined`
            rest = cells[(cells[:, 0] != goal[0]) | (cells[:, 1] != goal[1])]
            si, gi = len(regions), len(regions) + 1
            regions.append(RegionDraft(rest, "start", start))
            regions.append(RegionDraft(np.array([goal]), "goal", goal))
        elif start in cs:
            si = len(regions)
            regions.append(RegionDraft(cells, "start", start))
        elif goal in cs:
            gi = len(regions)
            regions.append(RegionDraft(cells, "goal", goal))
        else:
            k = int(np.argmax(sg.distance(cells)))
            regions.append(RegionDraft(cells, "crossroad", tuple(cells[k].tolist())))
    if si is None or gi is None:  # pragma: no cover - forced nodes guarantee both
        raise FilterplanError("internal error: start or goal not on the skeleton")
    return regions, si, gi


def corridor_topology(
    sg: SkeletonGraph,
    grid: CostGrid,
    usable: np.ndarray,
    to_goal: np.ndarray,
    start: tuple[int, int],
    goal: tuple[int, int],
    tolerance: float,
) -> Topology:
    """End regions and corridors of a skeleton graph, medians repaired and split.

    Along every median the cost to goal must be monotonic (the paper's rule): a median is
    split at the local extrema whose prominence exceeds ``tolerance`` seconds.

    >>> topo = corridor_topology(sg, grid, usable, h, (2, 15), (60, 15), 1.5)  # doctest: +SKIP
    >>> len(topo.corridors)  # doctest: +SKIP
    4
    """
    regions, si, gi = _end_regions(sg, start, goal)
    corrs: list[CorridorDraft] = []
    for br in sg.branches:
        cells = repair_median(grid, usable, br.cells)
        if cells is None or len(cells) < 2:
            continue
        cuts = turning_points(to_goal[cells[:, 1], cells[:, 0]], tolerance)
        a, prev = br.a, 0
        for k in [*cuts, len(cells) - 1]:
            if k == len(cells) - 1:
                b = br.b
            else:
                b = len(regions)
                regions.append(RegionDraft(cells[k : k + 1], "split", tuple(cells[k].tolist())))
            piece = cells[prev : k + 1]
            if len(piece) >= 2 and a != b:
                cost, length = median_cost(grid, piece)
                corrs.append(CorridorDraft(a, b, piece, cost, length))
            a, prev = b, k
    return Topology(regions, corrs, si, gi)


def joined(topo: Topology, grid: CostGrid, path: np.ndarray) -> Topology:
    """The topology, with the optimal path (cells (x, y), start to goal) as a corridor of its
    own if no chain of corridors joins the start and the goal (they are then a few cells apart:
    the skeleton branch between their clusters is too short to be a corridor).

    >>> topo = joined(Topology([start_region, goal_region], [], 0, 1), grid, path)  # doctest: +SKIP
    >>> len(topo.corridors)  # doctest: +SKIP
    1
    """
    nbrs: dict[int, list[int]] = {}
    for c in topo.corridors:
        nbrs.setdefault(c.a, []).append(c.b)
        nbrs.setdefault(c.b, []).append(c.a)
    reach, todo = {topo.start}, [topo.start]
    while todo:
        for y in nbrs.get(todo.pop(), ()):
            if y not in reach:
                reach.add(y)
                todo.append(y)
    if topo.goal in reach or len(path) < 2:
        return topo
    cost, length = median_cost(grid, path)
    direct = CorridorDraft(topo.start, topo.goal, path, cost, length)
    return Topology(topo.regions, [*topo.corridors, direct], topo.start, topo.goal)


def numbered(topo: Topology) -> Topology:
    """The same topology, each corridor made of itself: ``pieces == (its index,)``."""
    corrs = [
        CorridorDraft(c.a, c.b, c.cells, c.median_cost, c.length, (k,))
        for k, c in enumerate(topo.corridors)
    ]
    return Topology(topo.regions, corrs, topo.start, topo.goal)
