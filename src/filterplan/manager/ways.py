"""The routes of the rover's options: what each move open now stands for on the map.

An option of the decision model is one crossing (the one at hand, the rest of the crossing under
way, or the way back inside it). What the rover would drive is the option's *sequence* — that
crossing, then the cheapest way on in the crossing graph — and that sequence's *route*: one grid
path from the rover's cell through the sequence's corridors (``CorridorPlan.route``), on the map
as known. :class:`OptionRoutes` finds them for one execution and keeps them for the situation;
:class:`Leg` is the route the rover is driving.

>>> from filterplan.manager.decisions import Edge, Graph
>>> g = Graph([Edge(("a", 1), "s", "m", 5.0), Edge(("b", 1), "m", "g", 5.0),
...            Edge(("c", 1), "s", "g", 12.0)], "g")
>>> continuation(g, "s", frozenset())
[('a', 1), ('b', 1)]
>>> continuation(g, "s", frozenset(), came_by="a")  # not back into the corridor just crossed
[('c', 1)]
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from filterplan.errors import InputError, NoPathError
from filterplan.manager.decisions import Edge, Graph
from filterplan.manager.routing import ROUTES, crossing_passable, route_cost
from filterplan.maps.grid import CostGrid
from filterplan.navigation.paths import GridPath, step_costs

if TYPE_CHECKING:  # the routes are the executor's rover's
    from filterplan.manager.executor import Executor

__all__ = ["Leg", "OptionRoutes", "continuation", "is_stale", "WAYS_MEASURED"]

Cell = tuple[int, int]
Label = tuple[str, int]
#: ways on whose routes an option is measured by (the cheapest few by crossing costs)
WAYS_MEASURED = 3


@dataclass
class Leg:
    """The rover's current route and where along it each crossing of its sequence ends."""

    seq: list[Label]
    cells: np.ndarray
    marks: list[int]
    places: list[str]  # place reached at each mark
    back: bool = False  # the first crossing turns back inside the corridor under way
    chosen: tuple = ()  # the sequence as chosen (before junctions the route skips were merged)


def is_stale(leg: Leg, cell: Cell, grid: CostGrid) -> bool:
    """Whether ``leg`` no longer starts at ``cell`` or runs into a cell of ``grid`` known
    blocked (or diagonally past one): its route must be made again."""
    cells = leg.cells
    if not len(cells) or tuple(cells[0]) != cell:
        return True
    try:
        step_costs(grid, cells)
    except InputError:
        return True
    return False


def continuation(
    graph: Graph, start: str, blocked: frozenset, came_by: str | None = None
) -> list[Label]:
    """The cheapest way on from ``start`` to the goal, not back into the corridor just crossed
    (a well-formed sequence), visiting no place twice."""
    dist, _ = graph.shortest(blocked)
    seq: list[Label] = []
    place, seen = start, set()
    while place != graph.goal and place not in seen:
        seen.add(place)
        ways = [
            e
            for e in graph.out.get(place, [])
            if e.key[0] != came_by
            and e.dst not in seen
            and math.isfinite(e.cost_given(blocked) + dist.get(e.dst, math.inf))
        ]
        if not ways:
            break
        e = min(ways, key=lambda e: (e.cost_given(blocked) + dist[e.dst], e.key))
        seq.append(e.key)
        came_by, place = e.key[0], e.dst
    return seq


class OptionRoutes:
    """The sequences and routes of one execution's options (``executor.routes``)."""

    def __init__(self, ex: Executor) -> None:
        self.ex = ex
        self._cache: dict[tuple, GridPath | None] = {}
        #: the rest of the route under way, when it was an option's route (:meth:`_carry_on`)
        self.carrying: GridPath | None = None

    def of(self, e: Edge, blocked: frozenset) -> tuple[list[Label], GridPath | None]:
        """The sequence option ``e`` stands for (its crossing, then the cheapest way on) and
        its route from the rover's cell on the map as known (None when there is none).
        Crossings that the known blockages together cut (each alone leaves them open) are
        found here and left out of the decision model (``executor.cut``)."""
        ex = self.ex
        back = e.key[0] == "back"
        if e.key[0] in ("fwd", "back"):
            _, cid, d = e.key
            first: Label = (cid, -d if back else d)
        else:
            first = e.key
        grid = ex.knowledge.grid()
        seq: list[Label] = [first]
        for _ in range(len(ex.ctx.plan.crossings) + 1):
            seq = [first, *continuation(ex.situation.model(), e.dst, blocked, first[0])]
            found = self._cached(seq, grid, blocked, back)
            if found is not None:
                seq, route = self._cheaper_way(first, e, seq, found, blocked, back)
                return seq, self._carry_on(seq, route, grid, back)
            cut = next(
                (
                    n
                    for n, x in enumerate(seq)
                    if not crossing_passable(ex.ctx.plan, grid, x, start=None if n else ex.cell)
                ),
                None,
            )
            if cut is None or cut == 0:
                return seq, None
            ex.cut_crossing(seq[cut])
        return seq, None  # pragma: no cover - each round leaves a crossing out

    def _cheaper_way(
        self,
        first: Label,
        e: Edge,
        seq: list[Label],
        route: GridPath,
        blocked: frozenset,
        back: bool,
    ) -> tuple[list[Label], GridPath]:
        """The option's sequence and route: of its few cheapest ways on by crossing costs, the
        one whose route is cheapest, among those that meet no uncertain region the cheapest
        way does not (the rollouts valued that one's risks)."""
        ways = self.ex.situation.model().ways(e.dst, blocked, first[0], WAYS_MEASURED)
        if len(ways) < 2:
            return seq, route
        risky = {h.region for w in ways[:1] for x in w for h in x.hits}
        grid = self.ex.knowledge.grid()
        for way in ways[1:]:
            if not {h.region for x in way for h in x.hits} <= risky:
                continue
            alt = [first, *(x.key for x in way)]
            r = self._cached(alt, grid, blocked, back)
            if r is not None and r.cost < route.cost - 1e-9:
                seq, route = alt, r
        return seq, route

    def _cached(
        self, seq: list[Label], grid: CostGrid, blocked: frozenset, back: bool
    ) -> GridPath | None:
        """``_route`` of ``seq`` from the rover's cell, kept for the situation (the last 256):
        options are valued again at every decision, mostly from where the rover was."""
        ex = self.ex
        key = (tuple(seq), ex.cell, blocked, ex.ctx.generation)
        if key not in self._cache:
            try:
                self._cache[key] = self._route(seq, grid, back)
            except NoPathError:
                self._cache[key] = None
            while len(self._cache) > 256:
                self._cache.pop(next(iter(self._cache)))
        return self._cache.get(key)

    def _carry_on(self, seq: list[Label], route: GridPath, grid: CostGrid, back: bool) -> GridPath:
        """The rest of the route under way instead of ``route`` when ``seq`` is what is left of
        the sequence being driven and the rest is cheaper: a route from here through the
        remaining corridors alone may not use the cells of those already crossed (or of a
        junction the route skipped) that the route under way runs through."""
        leg = self.ex.leg
        if back or leg is None or not len(leg.cells) or is_stale(leg, self.ex.cell, grid):
            return route
        chosen = tuple(leg.chosen)
        if not any(tuple(seq) == chosen[i:] for i in range(len(chosen))):
            return route
        cost = float(route_cost(grid, leg.cells)[-1])
        if cost >= route.cost - 1e-9:
            return route
        cells = [(int(x), int(y)) for x, y in leg.cells.tolist()]
        self.carrying = GridPath(cells=cells, cost=cost)
        return self.carrying

    def _route(self, seq: list[Label], grid: CostGrid, back: bool) -> GridPath:
        """The route of ``seq`` from the rover's cell. Turning back means driving back the way
        it came to where the crossing began, then the route of the rest from there (a route
        through the whole sequence's corridors could simply carry on)."""
        ex = self.ex
        plan = ex.ctx.plan
        cid, d = seq[-1]
        if plan.corridor[cid].ends(d)[1] != plan.goal_region:
            raise NoPathError("the sequence does not reach the goal")  # no way on from there
        if not back:
            try:
                return plan.route(seq, grid, start=ex.cell, by=ROUTES)
            except NoPathError:
                came = ex.arrived_by
                if came is None or came not in plan.corridor or any(c == came for c, _ in seq):
                    raise
                # the rover may still stand in the corridor it came by (a short one whose
                # cross-cut runs between it and the rest of the junction): its cells are room too
                return plan.route([(came, 1), *seq], grid, start=ex.cell, by=ROUTES)
        cells = np.asarray(ex.driven[::-1], dtype=np.int64).reshape(-1, 2)
        # back to where the rover left the zone of the end region it came from
        cid, d = seq[0]
        zone = plan.zones[plan.corridor[cid].ends(d)[1]]
        w = plan.map.width
        inside = np.flatnonzero(np.isin(cells[:, 1] * w + cells[:, 0], zone[:, 1] * w + zone[:, 0]))
        cells = cells[: int(inside[0]) + 1] if inside.size else cells
        cost = float(route_cost(grid, cells)[-1])
        rest = plan.route(seq[1:], grid, start=tuple(cells[-1]), by=ROUTES) if seq[1:] else None
        tail = [] if rest is None else [tuple(c) for c in rest.cells[1:]]
        extra = 0.0 if rest is None else rest.cost
        return GridPath(cells=[tuple(c) for c in cells.tolist()] + tail, cost=cost + extra)
