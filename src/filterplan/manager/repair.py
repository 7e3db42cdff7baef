"""Repair: what the plan manager does to its plans when the world turns out other than planned.

- :func:`regraft`: the rover's pending plan (its open choices) is replaced by the near-optimal
  continuations from where it is, without the crossings known to be cut.
- :func:`replan`: when no crossing of the corridor plan leads on, corridors are planned again
  from the rover's cell on the map as the rover now knows it.
- :class:`Fallback`: what a replan would cost from a place, for the decision model's worlds with
  no way left inside the plan (the grid's cost to the goal with those regions blocked).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from filterplan.errors import InputError
from filterplan.manager.build import (
    REACH_GOAL,
    CorridorContext,
    attach_influences,
    graft_automaton,
)
from filterplan.manager.model import PlanGraph
from filterplan.manager.regions import UncertainRegion
from filterplan.maps.grid import CostGrid

__all__ = ["regraft", "replan", "Fallback", "known_grid"]

Cell = tuple[int, int]


def known_grid(grid: CostGrid, regions: Sequence[UncertainRegion], blocked: Iterable[str]):
    """The map as the rover knows it: the cells of the regions known blocked are obstacles."""
    names = set(blocked)
    if not names:
        return grid
    m = np.zeros(grid.shape, dtype=bool)
    for r in regions:
        if r.name in names:
            m |= r.mask(grid.shape)
    return grid.copy(cost=np.where(m, np.inf, grid.cost))


def regraft(
    pg: PlanGraph,
    ctx: CorridorContext,
    place: str,
    after: str,
    *,
    robot: str,
    exclude: Sequence[tuple[str, int]] = (),
    first: tuple[str, int] | None = None,
    priors: dict[str, float] | None = None,
) -> bool:
    """Replace the rover's pending tasks and choices by the continuations from ``place`` after
    event ``after``; with ``first``, only those starting with that crossing (one is made when
    no near-optimal one does). Returns False when the plan has no continuation at all."""
    for ch in pg.choices():
        if pg.node(ch).get("robot") == robot:
            pg.g.remove_node(ch)
    pg.remove_pending(robot)
    goal_event = pg.event_of(REACH_GOAL, "success")
    try:
        auto = ctx.automaton(place, exclude)
    except InputError:
        auto = None
    if first is not None and (auto is None or first not in auto.transitions[auto.root]):
        # the rover takes a crossing no near-optimal continuation starts with: that crossing,
        # then the continuations from where it leads
        cid, d = first
        dst = ctx.plan.corridor[cid].ends(d)[1]
        try:
            rest = ctx.automaton(dst, exclude)
        except InputError:
            rest = None
        from filterplan.manager.automaton import Automaton

        trans: dict[int, dict[tuple[str, int], int]]
        if dst == ctx.plan.goal_region:
            trans, accept, child = {0: {}}, {0}, 0
        elif rest is None:
            return False
        else:
            trans, accept, child = dict(rest.transitions), set(rest.accept), rest.root
        root = max(trans) + 1
        trans[root] = {first: child}
        auto = Automaton(root, trans, accept, {root: place})
    elif auto is not None and first is not None:
        auto.transitions[auto.root] = {first: auto.transitions[auto.root][first]}
    if auto is None or not auto.transitions[auto.root]:
        return False
    graft_automaton(pg, ctx, auto, after, goal_event, robot=robot)
    attach_influences(pg, ctx.blocks, priors or {}, robot=robot)
    return True


def replan(
    grid: CostGrid,
    cell: Cell,
    goal: Cell,
    margin: Any,
    regions: Sequence[UncertainRegion],
    *,
    generation: int,
    sensing_range: float,
) -> CorridorContext:
    """A new corridor plan from ``cell`` on ``grid`` (the map as known: blocked regions are
    obstacles), with the regions still unknown on its crossings; NoPathError when none."""
    from filterplan.corridors.plan import plan_corridors_full

    unknown = grid.unknown_mask.copy()
    for r in regions:
        unknown |= r.mask(grid.shape)
    g = grid.copy(unknown=unknown)
    result = plan_corridors_full(g, cell, goal, margin)
    return CorridorContext.from_plan(
        result.plan, grid, regions, generation=generation, sensing_range=sensing_range
    )


class Fallback:
    """Seconds to the goal from a cell once the given regions are known blocked, on the map
    (an estimate of replanning: the grid's optimum, unknown regions presumed clear).

    One navigation function from the goal per set of blocked regions, cached.
    """

    def __init__(self, grid: CostGrid, regions: Sequence[UncertainRegion], goal: Cell) -> None:
        self.grid = grid
        self.regions = list(regions)
        self.goal = (int(goal[0]), int(goal[1]))
        self._nav: dict[frozenset, np.ndarray] = {}
        self._labels: dict[frozenset, np.ndarray] = {}

    def cost(self, cell: Cell, blocked: Iterable[str]) -> float:
        """Grid cost to the goal from ``cell`` with the ``blocked`` regions as obstacles."""
        from filterplan.navigation import navigation_function

        key = frozenset(blocked)
        nav = self._nav.get(key)
        if nav is None:
            nav = navigation_function(known_grid(self.grid, self.regions, key), self.goal)
            self._nav[key] = nav
        v = float(nav[int(cell[1]), int(cell[0])])
        return v if math.isfinite(v) else math.inf

    def reachable(self, cell: Cell, blocked: Iterable[str]) -> bool:
        """Whether the goal can be reached from ``cell`` with the ``blocked`` regions as
        obstacles: one 4-connected labelling per set (without corner cutting a diagonal step
        needs both orthogonal neighbours free, so 4-connectivity is exactly reachability)."""
        from scipy import ndimage

        key = frozenset(blocked)
        labels = self._labels.get(key)
        if labels is None:
            free = np.isfinite(known_grid(self.grid, self.regions, key).cost)
            labels = ndimage.label(free)[0]
            self._labels[key] = labels
        g = labels[self.goal[1], self.goal[0]]
        return bool(g != 0 and labels[int(cell[1]), int(cell[0])] == g)
