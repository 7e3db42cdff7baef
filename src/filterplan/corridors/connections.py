"""Connection costs: what chaining two crossings in an end region costs beyond their own.

A crossing's cost is measured on its own: the best path that crosses the corridor's cut, free
before and after (:mod:`filterplan.corridors.costs`). Two crossings chained in an end region
are not independent. Two rows of obstacles, a way north and a way south round each: the
southern way round the second row costs a little more than the northern one because its best
path comes from the southern way round the first, so a sequence south-south pays that twice,
and one north-south pays nothing for switching sides although its route zig-zags
(docs/corridors.md, "Accuracy").

The *connection cost* of crossing ci into region B followed by crossing cj out of it is
``T - T_i - T_j + T_B``: T the best cost of a path from the start that crosses ci's cut, then
cj's, then goes on to the goal (free before the first cut and after the second, but not back
across either), T_i and T_j the best costs through each cut alone, T_B the best through the
region. It is what the pair's regret has that the two regrets do not, their interaction alone.
T_B is read two ways — the least through cost of the region's crossings, and ``T_j - R_j``
with R_j the regret cj's crossing cost carries — and the smaller correction is kept: they
differ where a cut misreads a crossing (the optimum slips round its end, so T and T_j are both
too high; the first reading cancels that) or where a merge moved the region a regret was
counted from (the second reading is the one the crossing costs add up). A pair whose T is past
the bound is not measured (cost 0).

A sequence's cost without the map is its crossing costs plus the costs of its connections:
exact where only neighbouring crossings interact. Counting and enumeration keep the crossing
costs (additive, integer, exact); a connection cost may be negative.

Two obstacles in a row, the second nearer the north side:

>>> import numpy as np
>>> from filterplan import CostGrid, plan_corridors
>>> cost = np.ones((60, 220))
>>> cost[18:42, 50:70] = np.inf
>>> cost[10:36, 140:160] = np.inf
>>> grid = CostGrid(cost)
>>> plan = plan_corridors(grid, (3, 30), (216, 30), "30%")
>>> [(round(q.crossing_cost, 1), round(q.cost, 1), round(plan.route(q, grid).cost, 1))
...  for q in plan.sequences()]  # crossing costs, with the connections', the route's
[(222.9, 222.9, 222.9), (228.7, 228.7, 228.7), (230.4, 240.3, 240.3), (236.2, 230.4, 230.4)]
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage

from filterplan.corridors.costs import (
    PathTrees,
    Through,
    clear_of_own_cut,
    restore_through,
    through_arrays,
)
from filterplan.corridors.parts import labels_decode, sequence_estimate

if TYPE_CHECKING:
    from filterplan.corridors.model import CorridorPlan
    from filterplan.maps.grid import CostGrid

__all__ = ["connection_costs", "sequence_estimate", "Kept", "MAX_REGION_CELLS"]

#: regions larger than this (cells) get no connection costs: measuring them costs about a
#: quarter of the plan there (forest 4096², 10 %: 18.3 s against 14.4 s), and a 4096² plan
#: must stay within 15 s; every 1024² and 2048² region of the benchmarks is below it
MAX_REGION_CELLS = 1 << 22


def connection_costs(
    plan: CorridorPlan,
    grid: CostGrid,
    usable: np.ndarray,
    g: np.ndarray,
    h: np.ndarray,
    trees: PathTrees,
    kept: Kept | None = None,
) -> CorridorPlan:
    """The plan with each connection's ``cost`` measured (seconds; 0 where not measurable:
    a corridor on no cycle has no cut to measure at).

    ``usable``: the region's passable cells; ``g``, ``h``: cost from the start and to the goal;
    ``trees``: their shortest-path trees (:func:`filterplan.corridors.costs.path_trees`);
    ``kept``: what the crossing costs measured (:class:`Kept`), reused for the corridors that
    came through assembly unchanged. A region of more than ``MAX_REGION_CELLS`` cells is left
    unmeasured (every cost 0).

    A plan made by :func:`filterplan.corridors.plan_corridors` has them measured already
    (the module's example):

    >>> import numpy as np
    >>> from filterplan import CostGrid, plan_corridors
    >>> cost = np.ones((60, 220)); cost[18:42, 50:70] = np.inf; cost[10:36, 140:160] = np.inf
    >>> plan = plan_corridors(CostGrid(cost), (3, 30), (216, 30), "30%")
    >>> [(k.from_corridor, k.to_corridor, round(k.cost, 1)) for k in plan.connections]
    [('c1', 'c3', -5.8), ('c1', 'c4', 0.0), ('c2', 'c3', 9.9), ('c2', 'c4', 0.0)]
    """
    if not plan.connections or int(np.count_nonzero(usable)) > MAX_REGION_CELLS:
        return plan
    labels = _labels(plan)
    throughs = _throughs(plan, grid, usable, g, h, trees, labels, kept)
    index = {c.id: k for k, c in enumerate(plan.corridors)}
    cells = _region_cells(plan)

    ends_of = {
        id(k): (
            (index[k.from_corridor], _way(k.from_direction)),
            (index[k.to_corridor], _way(k.to_direction)),
        )  # fmt: skip
        for k in plan.connections
    }
    alone = {key: t.cost(key[1], math.inf) for key, t in throughs.items()}
    best = _best_through(plan.connections, ends_of, alone)

    def measure(k) -> float:
        ends = ends_of[id(k)]
        ti, tj = throughs.get(ends[0]), throughs.get(ends[1])
        if ti is None or tj is None:
            return 0.0
        a, b = alone[ends[0]], alone[ends[1]]
        if not (math.isfinite(a) and math.isfinite(b)):
            return 0.0
        reach = _junction_reach(plan, k, grid.resolution)
        t = _pair_through(grid, usable, ti, tj, ends, cells[k.region], plan.bound, reach)
        if not math.isfinite(t):
            return 0.0  # past the bound (or the window): not measured
        c = plan.corridor[k.to_corridor]
        regret = c.regret if k.to_direction == 1 else c.backward_regret
        # the best path through the region, read two ways: the least through cost of its
        # crossings, or what cj's regret was counted from; they differ where a cut misreads
        # a crossing or a merge moved the regret's reference, and the smaller correction holds
        return min(t - a - b + best[k.region], t - a - regret, key=abs)

    with ThreadPoolExecutor(max_workers=2) as pool:  # compiled sweeps, without the GIL
        costs = list(pool.map(measure, plan.connections))
    conns = [
        k.model_copy(update={"cost": round(c, 6)})
        for k, c in zip(plan.connections, costs, strict=True)
    ]
    return plan.model_copy(update={"connections": conns})


def _best_through(connections, ends_of, alone) -> dict[str, float]:
    """Per end region: the least cost through a cut of a crossing chained there (the best
    path through the region, as the crossings' regrets count from)."""
    best: dict[str, float] = {}
    for k in connections:
        for end in ends_of[id(k)]:
            best[k.region] = min(best.get(k.region, math.inf), alone.get(end, math.inf))
    return best


def _way(direction: int) -> int:
    """A plan direction as a side index of :class:`Through`: +1 (entry -> exit) is a -> b."""
    return 0 if direction == 1 else 1


def _junction_reach(plan: CorridorPlan, k, resolution: float) -> int:
    """Cells round an end region where two chained crossings' routes may cut the corner: the
    wider corridor's half width at the region, and the zone's margin."""
    from filterplan.corridors.costs import ZONE_MARGIN

    ci, cj = plan.corridor[k.from_corridor], plan.corridor[k.to_corridor]
    wi = ci.width[-1] if k.from_direction == 1 else ci.width[0]
    wj = cj.width[0] if k.to_direction == 1 else cj.width[-1]
    return int(math.ceil(max(wi, wj) / 2 / resolution + ZONE_MARGIN))


def _region_cells(plan: CorridorPlan) -> dict[str, np.ndarray]:
    """Each end region's skeleton cells (k, 2) (x, y)."""
    return {r.id: np.asarray(r.cells, dtype=np.int64).reshape(-1, 2) for r in plan.end_regions}


def _labels(plan: CorridorPlan) -> tuple[np.ndarray, np.ndarray]:
    """Each cell's corridor and cut label (-1: none)."""
    shape = (plan.map.height, plan.map.width)
    return labels_decode(plan.corridor_cells, shape), labels_decode(plan.cuts, shape)


@dataclass
class Kept:
    """The crossing costs' measurements: :class:`~filterplan.corridors.costs.Through` (light)
    per corridor of the topology they were measured on, and its corridor and cut rasters."""

    throughs: dict[int, Through]
    part: np.ndarray
    cut: np.ndarray

    def find(self, k: int, part: np.ndarray, cut: np.ndarray, sizes) -> Through | None:
        """The kept measurement of the corridor that is corridor k of ``part`` and ``cut``
        (the same cells and cut cells), or None."""
        on = cut == k
        labels = np.unique(self.cut[on])
        if labels.size != 1 or int(labels[0]) not in self.throughs:
            return None
        t = int(labels[0])
        if int(np.count_nonzero(self.cut == t)) != int(np.count_nonzero(on)):
            return None
        mine, theirs = sizes
        return self.throughs[t] if mine[k] == theirs[t] else None


def _throughs(
    plan, grid, usable, g, h, trees, labels, kept: Kept | None = None
) -> dict[tuple[int, int], Through]:
    """:func:`through_arrays` of every crossing a measurable connection chains (both its
    corridors have a cut), by (corridor, way); from ``kept`` where the corridor is unchanged."""
    part, cut = labels
    index = {c.id: k for k, c in enumerate(plan.corridors)}
    cut_boxes = ndimage.find_objects(cut + 1) if cut.size else []

    def has_cut(cid: str) -> bool:
        k = index[cid]
        return k < len(cut_boxes) and cut_boxes[k] is not None

    ways: dict[int, set[int]] = {}
    for k in plan.connections:
        if has_cut(k.from_corridor) and has_cut(k.to_corridor):
            ways.setdefault(index[k.from_corridor], set()).add(_way(k.from_direction))
            ways.setdefault(index[k.to_corridor], set()).add(_way(k.to_direction))
    if not ways:
        return {}
    own_boxes = ndimage.find_objects(part + 1)
    out: dict[tuple[int, int], Through] = {}
    cells = _region_cells(plan)
    if kept is not None:
        sizes = (np.bincount(part.ravel() + 1)[1:], np.bincount(kept.part.ravel() + 1)[1:])
        for k in list(ways):
            light = kept.find(k, part, cut, sizes)
            c = plan.corridors[k]
            median = np.asarray(c.median, dtype=np.int64).reshape(-1, 2)
            t = None
            if light is not None:
                t = restore_through(light, usable, part, cut, k, median, cells[c.entry])
            if t is not None:
                out.update({(k, w): t for w in ways.pop(k)})

    def one(kc) -> tuple[int, Through | None]:
        k, clear = kc
        box = own_boxes[k] if k < len(own_boxes) else None
        c = plan.corridors[k]
        median = np.asarray(c.median, dtype=np.int64).reshape(-1, 2)
        t = through_arrays(
            grid, usable, part, box, cut, k, median, g, h, plan.bound, clear, tuple(ways[k]),
            a_cells=cells[c.entry],
        )  # fmt: skip
        return k, t

    if not ways:
        return out
    with ThreadPoolExecutor(max_workers=2) as pool:
        for batch in clear_of_own_cut(grid, cut, trees, sorted(ways)):
            for k, t in pool.map(one, batch):
                if t is not None:
                    out.update({(k, w): t for w in ways[k]})
    return out


def _pair_through(
    grid: CostGrid,
    usable: np.ndarray,
    ti: Through,
    tj: Through,
    ends: tuple[tuple[int, int], tuple[int, int]],
    zone: np.ndarray,
    bound: float,
    reach: int = 0,
) -> float:
    """T of the module docstring for ``ti``'s crossing (corridor, way ``ends[0]``) into the
    end region (its cells (k, 2) in ``zone``) and ``tj``'s (``ends[1]``) out of it; +inf past
    ``bound``.

    Between the two cuts the path keeps to ci's cells past its cut, cj's before its cut and the
    junction round the region (its cells' box grown by ``reach`` cells, the corridors' half
    width there): where a route of the pair goes, and a small part of the window round both."""
    from filterplan.maps.grid import CostGrid
    from filterplan.navigation import navigation_function

    (_, wi), (_, wj) = ends
    zx, zy = zone[:, 0], zone[:, 1]
    y0 = min(ti.win[0].start, tj.win[0].start, int(zy.min()))
    y1 = max(ti.win[0].stop, tj.win[0].stop, int(zy.max()) + 1)
    x0 = min(ti.win[1].start, tj.win[1].start, int(zx.min()))
    x1 = max(ti.win[1].stop, tj.win[1].stop, int(zx.max()) + 1)
    win = (slice(y0, y1), slice(x0, x1))
    room = np.zeros((y1 - y0, x1 - x0), dtype=bool)
    room[
        max(0, int(zy.min()) - reach - y0) : int(zy.max()) + reach + 1 - y0,
        max(0, int(zx.min()) - reach - x0) : int(zx.max()) + reach + 1 - x0,
    ] = True
    for t, past in ((ti, ti.sides[1 - wi]), (tj, tj.sides[wj])):
        ty, tx = t.win[0].start - y0, t.win[1].start - x0
        hh, ww = past.shape
        room[ty : ty + hh, tx : tx + ww] |= past | t.on_cut
    # not back to ci's side of its cut, not on to cj's far side
    for t, side in ((ti, ti.sides[wi]), (tj, tj.sides[1 - wj])):
        ty, tx = t.win[0].start - y0, t.win[1].start - x0
        hh, ww = side.shape
        room[ty : ty + hh, tx : tx + ww] &= ~side
    room &= usable[win]
    # on from a cell of ci's cut costs at most the bound less the least cost to that cut
    approach = ti.to_cut[wi]
    limit = bound - float(np.min(approach))
    ys, xs = np.nonzero(room)
    if ys.size == 0:
        return math.inf
    # the search runs on the room's own box (and one cell more: a diagonal's corners)
    by0, bx0 = max(0, int(ys.min()) - 1), max(0, int(xs.min()) - 1)
    box = (slice(by0, int(ys.max()) + 2), slice(bx0, int(xs.max()) + 2))
    room = room[box]
    seeds_j, init = _cut_cells(tj, y0 + by0, x0 + bx0), tj.on[wj]
    cells_i = _cut_cells(ti, y0 + by0, x0 + bx0)
    keep = np.isfinite(init) & (init <= limit) & _inside(seeds_j, room)
    if not keep.any():
        return math.inf
    hh, ww = room.shape
    cost = grid.cost[y0 + by0 : y0 + by0 + hh, x0 + bx0 : x0 + bx0 + ww]
    sub = CostGrid(np.where(room, cost, np.inf), resolution=grid.resolution)
    d = navigation_function(sub, sources=seeds_j[keep], initial=init[keep], bound=limit)
    at = _inside(cells_i, room)
    if not at.any():
        return math.inf
    best = float(np.min(approach[at] + d[cells_i[at, 1], cells_i[at, 0]]))
    return best if best <= bound else math.inf


def _inside(cells: np.ndarray, room: np.ndarray) -> np.ndarray:
    """Which of ``cells`` (x, y) lie on ``room``'s True cells (False off its box)."""
    x, y = cells[:, 0], cells[:, 1]
    ok = (x >= 0) & (y >= 0) & (x < room.shape[1]) & (y < room.shape[0])
    out = np.zeros(len(cells), dtype=bool)
    out[ok] = room[y[ok], x[ok]]
    return out


def _cut_cells(t: Through, y0: int, x0: int) -> np.ndarray:
    """The cut's usable cells (x, y) relative to a window from (x0, y0)."""
    w = t.on_cut.shape[1]
    ys = t.q // w + t.win[0].start - y0
    xs = t.q % w + t.win[1].start - x0
    return np.stack([xs, ys], axis=1)
