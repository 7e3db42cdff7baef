"""Directional crossing costs: junction zones, portals, regrets and integer potentials.

Each end region has a *zone*, its junction disc (the union of the maximal discs centred on its
skeleton cells, + ``ZONE_MARGIN`` cells): where corridors meet the discs touch the border
between every pair of them, so a route that changes corridor there passes through the zone even
when it cuts the corner. Crossing corridor c from end region A to B has a *regret*: the best path
that reaches A's zone however it likes (cost from the start g), stays in c's cells until it
enters B's zone, then goes on to the goal (cost to goal h), against the best path through A's
zone. A crossing costs ``max(0, P(A) - P(B) + regret)`` with P the cost to goal at each region's
portal: the potentials telescope, so a sequence costs the optimum plus its regrets, and the
optimal route has regret 0 (docs/corridors.md).
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from filterplan.corridors._kernels import crossing_window
from filterplan.corridors.geometry import junction_zone
from filterplan.corridors.skeleton import SkeletonDistance
from filterplan.corridors.topology import Topology
from filterplan.maps.grid import CostGrid

__all__ = [
    "ZONE_MARGIN",
    "Zone",
    "CrossingCost",
    "junction_zones",
    "crossing_regrets",
    "crossing_costs",
]

#: cells added to the radius of an end region's maximal discs to make its zone
ZONE_MARGIN = 2.0


@dataclass(frozen=True)
class Zone:
    """An end region's junction disc: where routes switch from one corridor to the next."""

    y0: int
    x0: int
    mask: np.ndarray  # bool, the disc's bounding box from (x0, y0)

    @property
    def box(self) -> tuple[slice, slice]:
        """The disc's bounding box as (rows, columns) slices of the map."""
        return (
            slice(self.y0, self.y0 + self.mask.shape[0]),
            slice(self.x0, self.x0 + self.mask.shape[1]),
        )

    def window(self, a: np.ndarray) -> np.ndarray:
        """The part of a map-sized array under the disc's bounding box."""
        return a[self.y0 : self.y0 + self.mask.shape[0], self.x0 : self.x0 + self.mask.shape[1]]


@dataclass(frozen=True)
class CrossingCost:
    """A corridor's costs both ways: plan units and regrets (seconds), a -> b and b -> a."""

    units: int
    units_back: int
    regret: float
    regret_back: float


def junction_zones(
    topo: Topology,
    dist: SkeletonDistance,
    usable: np.ndarray,
    total: np.ndarray,
) -> tuple[np.ndarray, list[Zone | None]]:
    """Each end region's zone and portal (the zone's drivable cell of least T = g + h).

    Regions on no corridor get no zone. Start and goal are their own portals.

    >>> portals, zones = junction_zones(topo, dist, usable, total)  # doctest: +SKIP
    """
    used = {r for c in topo.corridors for r in (c.a, c.b)} | {topo.start, topo.goal}
    portals = np.array([reg.rep for reg in topo.regions], dtype=np.int64).reshape(-1, 2)
    zones: list[Zone | None] = []
    for r, reg in enumerate(topo.regions):
        if r not in used:
            zones.append(None)
            continue
        cells = reg.cells.reshape(-1, 2)
        y0, x0, mask = junction_zone(cells, dist(cells) + ZONE_MARGIN, usable)
        zones.append(Zone(y0, x0, mask))
        if r in (topo.start, topo.goal) or not mask.any():
            continue
        t = np.where(mask, total[y0 : y0 + mask.shape[0], x0 : x0 + mask.shape[1]], np.inf)
        k = int(np.argmin(t))
        portals[r] = (x0 + k % t.shape[1], y0 + k // t.shape[1])
    return portals, zones


def _window(cells: np.ndarray, boxes: list, shape: tuple[int, int]) -> tuple[slice, slice]:
    """The bounding box (+3 cells) of a median and of the given boxes (slices or None)."""
    ys = [int(cells[:, 1].min()), int(cells[:, 1].max()) + 1]
    xs = [int(cells[:, 0].min()), int(cells[:, 0].max()) + 1]
    for box in boxes:
        if box is not None:
            ys += [box[0].start, box[0].stop]
            xs += [box[1].start, box[1].stop]
    hh, ww = shape
    return (
        slice(max(0, min(ys) - 3), min(hh, max(ys) + 3)),
        slice(max(0, min(xs) - 3), min(ww, max(xs) + 3)),
    )


def _through(
    sub: CostGrid,
    seeds: np.ndarray,
    init: np.ndarray,
    cut: np.ndarray,
    target: np.ndarray,
    pot: np.ndarray,
    bound: float,
) -> float:
    """Best cost of a path from the seeds (at their initial costs) across the corridor's cut
    (flat cells; none for a dead end) into a target cell, plus the cost to goal there."""
    from filterplan.navigation import cheapest_to_targets, navigation_function

    w = sub.width
    cells = np.stack([seeds % w, seeds // w], axis=1)
    heuristic = pot.reshape(sub.shape)
    targets = target.reshape(sub.shape)
    if cut.size:
        # first to every cell of the cut, then on from there: the path must cross it
        dist = navigation_function(sub, sources=cells, initial=init, bound=bound).ravel()[cut]
        ok = np.isfinite(dist) & np.isfinite(pot[cut])
        if not ok.any():
            return math.inf
        cells, init = np.stack([cut[ok] % w, cut[ok] // w], axis=1), dist[ok]
    return cheapest_to_targets(sub, cells, targets, heuristic, initial=init, bound=bound)


def crossing_regrets(
    grid: CostGrid,
    usable: np.ndarray,
    part: np.ndarray,
    cut: np.ndarray,
    topo: Topology,
    zones: list[Zone | None],
    g: np.ndarray,
    h: np.ndarray,
    margin_s: float,
) -> list[tuple[float | None, float | None]]:
    """The regret of crossing each corridor a -> b and b -> a (None: not measurable).

    The path may use any usable cell but the cross-cuts of other corridors (``cut``,
    :mod:`filterplan.corridors.cuts`), so it crosses this corridor and no other; it starts
    in a's zone at its cost from the start and ends on entering b's zone, then goes on at its
    cost to goal. The search window is the corridor's cells (``part``) and its ends' zones.
    A regret above the margin puts the crossing on no sequence; it is then only known to
    exceed the margin and is recorded as margin + 1 s. The search is an A* (h is consistent
    on any restriction of the grid) that never expands beyond the reference + margin.
    """

    corrs = topo.corridors
    boxes = ndimage.find_objects(part + 1)
    hh, ww = grid.shape
    t_all = g + h
    best_through = {
        r: float(np.min(z.window(t_all)[z.mask], initial=np.inf))
        for r, z in enumerate(zones)
        if z is not None
    }
    too_much = margin_s + 1.0

    def measure(k: int) -> tuple[float | None, float | None]:
        c = corrs[k]
        za, zb = zones[c.a], zones[c.b]
        own = boxes[k] if k < len(boxes) else None
        zbox = [z.box for z in (za, zb)]
        win = _window(c.cells, [own, *zbox], (hh, ww))
        y0, x0 = win[0].start, win[1].start
        sub_cost, pot, seeds_a, init_a, into_b, seeds_b, init_b, into_a = crossing_window(
            cut[win], k, usable[win], grid.cost[win], g[win], h[win],
            za.mask, za.y0 - y0, za.x0 - x0, zb.mask, zb.y0 - y0, zb.x0 - x0,
        )  # fmt: skip
        shape = (win[0].stop - y0, win[1].stop - x0)
        sub = CostGrid(sub_cost.reshape(shape), resolution=grid.resolution)
        own_cut = np.flatnonzero((cut[win].ravel() == k) & np.isfinite(sub_cost))
        out: list[float | None] = []
        ways = ((seeds_a, init_a, into_b, c.a), (seeds_b, init_b, into_a, c.b))
        for seeds, init, target, r in ways:
            ref = best_through[r]
            if not seeds.size or not math.isfinite(ref):
                out.append(None)
                continue
            through = _through(sub, seeds, init, own_cut, target, pot, ref + margin_s)
            out.append(max(0.0, through - ref) if math.isfinite(through) else too_much)
        return out[0], out[1]

    # the kernels release the GIL: two corridors at a time on two cores
    with ThreadPoolExecutor(max_workers=2) as pool:
        return list(pool.map(measure, range(len(corrs))))


def feasible_potentials(
    p0: np.ndarray, edges: list[tuple[int, int, int]], start: int
) -> np.ndarray:
    """The largest potentials P <= p0 with P(b) <= P(a) + w for every edge (a, b, w >= 0).

    A crossing then costs P(a) - P(b) + w >= 0 and the costs still telescope; regions whose
    reference cost to goal would make an uphill crossing negative are lowered just enough
    (a multi-source Dijkstra seeded with p0). The start keeps p0: it is never re-entered.

    >>> feasible_potentials(np.array([10, 8, 9]), [(0, 1, 0), (1, 2, 0)], 0).tolist()
    [10, 8, 8]
    """
    import heapq

    pot = np.asarray(p0, dtype=np.int64).copy()
    out: dict[int, list[tuple[int, int]]] = {}
    for a, b, w in edges:
        out.setdefault(a, []).append((b, w))
    heap = [(int(v), r) for r, v in enumerate(pot)]
    heapq.heapify(heap)
    done = np.zeros(len(pot), dtype=bool)
    while heap:
        v, r = heapq.heappop(heap)
        if done[r] or v != pot[r]:
            continue
        done[r] = True
        for b, w in out.get(r, ()):
            if b != start and v + w < pot[b]:
                pot[b] = v + w
                heapq.heappush(heap, (int(pot[b]), b))
    return pot


def crossing_costs(
    topo: Topology,
    regrets: list[tuple[float | None, float | None]],
    portals: np.ndarray,
    h: np.ndarray,
    scale: float,
) -> tuple[list[CrossingCost], np.ndarray]:
    """Integer costs of every crossing and the regions' potentials (plan units).

    A crossing A -> B costs ``P(A) - P(B) + round(regret * scale)``: the potentials telescope,
    so a sequence costs the optimum plus its regrets, exactly, in units too. P starts as the
    cost to goal at each region's portal (0 at the goal) and is lowered where a crossing would
    otherwise be negative (:func:`feasible_potentials`). Where a regret could not be measured,
    the median's travel time stands in for the cost.
    """
    p0 = np.rint(h[portals[:, 1], portals[:, 0]] * scale)
    p0 = np.where(np.isfinite(p0), p0, 0).astype(np.int64)
    p0[topo.goal] = 0
    ways = []
    for c, (fwd, back) in zip(topo.corridors, regrets, strict=True):
        drop = float(p0[c.a] - p0[c.b]) / scale
        fwd = max(0.0, c.median_cost - drop) if fwd is None else fwd
        back = max(0.0, c.median_cost + drop) if back is None else back
        ways.append((fwd, back, int(round(fwd * scale)), int(round(back * scale))))
    edges = [(c.a, c.b, w[2]) for c, w in zip(topo.corridors, ways, strict=True)]
    edges += [(c.b, c.a, w[3]) for c, w in zip(topo.corridors, ways, strict=True)]
    pot = feasible_potentials(p0, edges, topo.start)
    out = [
        CrossingCost(
            # >= 0 by construction, but for crossings into the start (on no sequence)
            units=max(0, int(pot[c.a] - pot[c.b]) + uf),
            units_back=max(0, int(pot[c.b] - pot[c.a]) + ub),
            regret=fwd,
            regret_back=back,
        )
        for c, (fwd, back, uf, ub) in zip(topo.corridors, ways, strict=True)
    ]
    return out, pot
