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
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from filterplan.corridors.geometry import junction_zone
from filterplan.corridors.skeleton import SkeletonDistance
from filterplan.corridors.topology import Topology
from filterplan.maps.grid import CostGrid

__all__ = [
    "ZONE_MARGIN",
    "Zone",
    "CrossingCost",
    "junction_zones",
    "PathTrees",
    "path_trees",
    "Through",
    "through_arrays",
    "restore_through",
    "clear_of_own_cut",
    "crossing_regrets",
    "bridge_regrets",
    "crossing_costs",
]

#: cells added to the radius of an end region's maximal discs to make its zone
ZONE_MARGIN = 2.0


def _near(mask: np.ndarray) -> np.ndarray:
    """``mask`` grown by one cell in all eight directions (a separable 3 x 3 dilation).

    >>> _near(np.eye(3, dtype=bool)[:1]).astype(int).tolist()
    [[1, 1, 0]]
    """
    rows = mask.copy()
    rows[1:] |= mask[:-1]
    rows[:-1] |= mask[1:]
    out = rows.copy()
    out[:, 1:] |= rows[:, :-1]
    out[:, :-1] |= rows[:, 1:]
    return out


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


def _sides(
    part: np.ndarray, cut: np.ndarray, k: int, cells: np.ndarray, win: tuple[slice, slice]
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """In a window round corridor k's cut: its cells on the a side and on the b side.

    The corridor's own cells without the cut fall apart into the two sides; the median, drawn
    from a to b, says which is which. None if the median does not cross the cut.
    """
    from scipy import ndimage

    y0, x0 = win[0].start, win[1].start
    own = part[win] == k
    on_cut = cut[win] == k
    lab, _ = ndimage.label(own & ~on_cut)
    med = cells - np.array([x0, y0])
    inside = (
        (med[:, 0] >= 0)
        & (med[:, 1] >= 0)
        & (med[:, 0] < own.shape[1])
        & (med[:, 1] < own.shape[0])
    )  # noqa: E501
    hit = np.flatnonzero(inside)
    hit = hit[on_cut[med[hit, 1], med[hit, 0]]]
    if hit.size == 0:
        return None
    before = [lab[med[j, 1], med[j, 0]] for j in range(hit[0] - 1, -1, -1) if inside[j]]
    after = [lab[med[j, 1], med[j, 0]] for j in range(hit[-1] + 1, len(med)) if inside[j]]
    side_a = next((v for v in before if v), 0)
    side_b = next((v for v in after if v), 0)
    if not side_a or not side_b:
        return None
    if side_a == side_b:
        return _split_along(own & ~on_cut, med, inside, hit) + (on_cut,)
    return lab == side_a, lab == side_b, on_cut


def _split_along(cells: np.ndarray, med: np.ndarray, inside: np.ndarray, hit: np.ndarray):
    """A corridor's cells that go round the end of its cut (a ring round an obstacle that
    the cut does not reach) split by where along the median each cell is nearest (through the
    cells): before the cut is the a side, after it the b side.

    >>> cells = np.ones((1, 5), bool); cells[0, 2] = False
    >>> med = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [4, 0]])
    >>> a, b = _split_along(cells, med, np.ones(5, bool), np.array([2]))
    >>> a.astype(int).tolist(), b.astype(int).tolist()
    ([[1, 1, 0, 0, 0]], [[0, 0, 0, 1, 1]])
    """
    from filterplan.corridors._kernels import geodesic_nearest

    along = np.full(cells.shape, -1, dtype=np.int64)
    keep = np.flatnonzero(inside)
    keep = keep[cells[med[keep, 1], med[keep, 0]]]
    along[med[keep, 1], med[keep, 0]] = keep
    seeds = along >= 0
    near = geodesic_nearest(seeds, np.ascontiguousarray(cells | seeds))
    pos = np.where(cells & (near >= 0), along.ravel()[np.maximum(near, 0)], -1)
    pos = pos.reshape(cells.shape)
    return (pos >= 0) & (pos < hit[0]), pos > hit[-1]


def bridge_regrets(topo: Topology, k: int, margin_s: float) -> tuple[float, float]:
    """A corridor on no cycle: crossed towards the goal's side at no regret, never back.

    >>> from filterplan.corridors.topology import CorridorDraft
    >>> one = CorridorDraft(0, 1, np.zeros((1, 2), dtype=np.int64), 1.0, 1.0, (0,))
    >>> bridge_regrets(Topology([None, None], [one], 0, 1), 0, 10.0)
    (0.0, 11.0)
    """
    import networkx as nx

    c = topo.corridors[k]
    g = nx.MultiGraph()
    g.add_nodes_from(range(len(topo.regions)))
    for j, d in enumerate(topo.corridors):
        if j != k:
            g.add_edge(d.a, d.b)
    reach = nx.node_connected_component(g, topo.start)
    never = margin_s + 1.0
    if topo.goal in reach:
        return never, never  # start and goal on one side: a dead branch
    return (0.0, never) if c.a in reach else (never, 0.0)


@dataclass(frozen=True)
class Through:
    """What :func:`through_arrays` measures round one corridor's cut, per direction (0: a -> b,
    1: b -> a): the best cost from the start to each cut cell arriving from the direction's
    source side (``to_cut``), and on from it to the goal through the other side (``on``)."""

    win: tuple[slice, slice]  # the window round the corridor, on the map
    sides: tuple[np.ndarray, np.ndarray]  # its cells on the a side and on the b side (window)
    on_cut: np.ndarray  # bool, the cut's cells (window)
    q: np.ndarray  # flat window indices of the cut's usable cells
    to_cut: tuple[np.ndarray, np.ndarray]
    on: tuple[np.ndarray, np.ndarray]
    a_cell: np.ndarray | None = None  # (1, 2) a cell of the a side, once the sides are dropped

    def light(self) -> Through:
        """The same without the window-sized side arrays (kept: one cell of the a side, to
        tell the sides apart again), for keeping many."""
        ys, xs = np.nonzero(self.sides[0])
        a_cell = np.array([[xs[0] + self.win[1].start, ys[0] + self.win[0].start]])
        empty = np.zeros((0, 0), dtype=bool)
        return Through(self.win, (empty, empty), empty, self.q, self.to_cut, self.on, a_cell)

    def cost(self, way: int, bound: float) -> float:
        """The best cost through the cut one way (+inf past ``bound``)."""
        best = float(np.min(self.to_cut[way] + self.on[way]))
        return best if best <= bound else math.inf


def _nearer_b(cells: np.ndarray, side_a: np.ndarray, side_b: np.ndarray, win) -> bool:
    """Whether more of ``cells`` (x, y) lie on the b side than on the a side."""
    ys, xs = cells[:, 1] - win[0].start, cells[:, 0] - win[1].start
    ok = (ys >= 0) & (xs >= 0) & (ys < side_a.shape[0]) & (xs < side_a.shape[1])
    ys, xs = ys[ok], xs[ok]
    return int(side_b[ys, xs].sum()) > int(side_a[ys, xs].sum())


def restore_through(light: Through, usable, part, cut, k, median, a_cells=None) -> Through | None:
    """A kept :class:`Through` (``Through.light``) for corridor k of the rasters ``part`` and
    ``cut``, its sides drawn again and put in k's order (a: the end of ``a_cells``, else the
    median's first); None unless the cut's usable cells are the kept ones."""
    win = light.win
    sides = _sides(part, cut, k, median, win)
    if sides is None or light.a_cell is None:
        return None
    side_a, side_b, on_cut = sides
    if a_cells is not None and _nearer_b(a_cells, side_a, side_b, win):
        side_a, side_b = side_b, side_a
    q = np.flatnonzero(on_cut.ravel() & usable[win].ravel())
    if not np.array_equal(q, light.q):
        return None
    x, y = light.a_cell[0, 0] - win[1].start, light.a_cell[0, 1] - win[0].start
    if side_a[y, x]:
        to_cut, on = light.to_cut, light.on
    elif side_b[y, x]:  # measured the other way round
        to_cut, on = light.to_cut[::-1], light.on[::-1]
    else:
        return None
    return Through(win, (side_a, side_b), on_cut, q, (to_cut[0], to_cut[1]), (on[0], on[1]))


def _through(
    grid, usable, part, box, cut, k, c, g, h, bound, clear, keep=None
) -> tuple[float, float] | None:
    """Best cost of a path from the start that crosses corridor k's cut a -> b (and b -> a),
    then goes on to the goal; +inf past ``bound``; None if the cut has no two sides.
    ``keep``: a dict that gets the arrays (:class:`Through`, sides left out) under k."""
    t = through_arrays(grid, usable, part, box, cut, k, c.cells, g, h, bound, clear)
    if t is None:
        return None
    if keep is not None:
        keep[k] = t.light()
    return t.cost(0, bound), t.cost(1, bound)


def through_arrays(
    grid, usable, part, box, cut, k, median, g, h, bound, clear, ways=(0, 1), a_cells=None
) -> Through | None:
    """Round corridor k's cut: the best cost from the start to each cut cell, and on from it to
    the goal, both ways (:class:`Through`); None if the cut has no two sides.

    ``box``: the bounding box of the corridor's own cells (None: it has none); ``median``: its
    cells (n, 2), a to b. ``clear`` says where the optimal path from the start (to the goal)
    does not cross this cut: there g (h) is also the best cost of a path that keeps to that
    side. In a window round the corridor, the best cost to every cut cell from one side is a
    Dijkstra seeded with g at those cells, kept off the other side; the best cost on from the
    cut to the goal likewise with h on the other side; the crossing is the least sum over the
    cut's cells. A path that crossed the cut to get somewhere and crosses back is a U-turn,
    not a crossing. ``ways``: the directions wanted (the others are left +inf); ``a_cells``:
    cells (k, 2) of end region a, when the median may not run from a to b all the way (a
    finished plan's, mended), to tell the sides by.
    """
    from filterplan.navigation import navigation_function

    hh, ww = grid.shape
    if box is None:
        return None  # a corridor left without cells of its own (all its median's neighbours')
    py = 10 + (box[0].stop - box[0].start) // 20
    px = 10 + (box[1].stop - box[1].start) // 20
    win = (
        slice(max(0, box[0].start - py), min(hh, box[0].stop + py)),
        slice(max(0, box[1].start - px), min(ww, box[1].stop + px)),
    )
    sides = _sides(part, cut, k, median, win)
    if sides is None:
        return None
    side_a, side_b, on_cut = sides
    if a_cells is not None and _nearer_b(a_cells, side_a, side_b, win):
        side_a, side_b = side_b, side_a
    ok = usable[win]
    from_start, to_goal = clear.window(win)
    gw, hw = g[win], h[win]
    q = np.flatnonzero(on_cut.ravel() & ok.ravel())
    if q.size == 0:
        return None

    # what a sweep may reach: a path on across the cut costs at least the least cost to goal
    # (from the start) found on the cut, so nothing dearer than bound minus that matters
    h_cut = float(np.min(hw.ravel()[q]))
    g_cut = float(np.min(gw.ravel()[q]))

    def sweep(keep_off: np.ndarray, seeds_ok: np.ndarray, value: np.ndarray, limit) -> np.ndarray:
        room = ok & ~keep_off
        # where the value is already exact, only the cells next to the others matter: they
        # seed the sweep, the rest are final and need no expansion (walls here; a diagonal
        # step's corners are next to its end, so they stay open)
        exact = room & seeds_ok & ~on_cut & np.isfinite(value)
        edge = exact & _near(room & ~exact)
        seeds = np.argwhere(edge)
        if len(seeds) == 0:
            return np.full(q.size, np.inf)
        open_ = room & ~(exact & ~edge)
        sub = CostGrid(np.where(open_, grid.cost[win], np.inf), resolution=grid.resolution)
        init = value[seeds[:, 0], seeds[:, 1]]
        keep = init <= limit
        if not keep.any():
            return np.full(q.size, np.inf)
        d = navigation_function(sub, sources=seeds[keep, ::-1], initial=init[keep], bound=limit)
        return d.ravel()[q]

    to_cut, on = [], []
    for way, (src, dst) in enumerate(((side_a, side_b), (side_b, side_a))):
        if way not in ways:
            to_cut.append(np.full(q.size, np.inf))
            on.append(np.full(q.size, np.inf))
            continue
        to_cut.append(sweep(dst, from_start, gw, bound - h_cut))  # from the start, to the cut
        on.append(sweep(src, to_goal, hw, bound - g_cut))  # from each cut cell on to the goal
    return Through(win, (side_a, side_b), on_cut, q, (to_cut[0], to_cut[1]), (on[0], on[1]))


@dataclass(frozen=True)
class PathTrees:
    """The shortest-path trees of the cost from the start and of the cost to the goal on the
    region's cells, each as (cells parents first, their parents) (:func:`path_trees`)."""

    from_start: tuple[np.ndarray, np.ndarray]
    to_goal: tuple[np.ndarray, np.ndarray]


def path_trees(grid: CostGrid, g: np.ndarray, h: np.ndarray, bound: float) -> PathTrees:
    """The two shortest-path trees :func:`crossing_regrets` walks, on the region's cells.

    They depend on the region alone, so a plan computes them (compiled, without the GIL) while
    its corridors are being built. Only the region's cells (g + h <= bound) are kept: every
    cell of an optimal path from the start (to the goal) to a region cell is a region cell
    too (a small tolerance keeps ties at its edge in).

    >>> from filterplan.navigation import navigation_function
    >>> grid = CostGrid(np.ones((5, 8)))
    >>> g, h = navigation_function(grid, (0, 2)), navigation_function(grid, (7, 2))
    >>> order, par = path_trees(grid, g, h, 7.0).from_start
    >>> int(order[0]), int(par[0]), len(order)  # the start first; at bound 7 only its row
    (16, -1, 8)
    """
    from filterplan.corridors._kernels import tree_order
    from filterplan.navigation import half_steps

    half_orth, half_diag = half_steps(grid.resolution)
    cost = np.ascontiguousarray(grid.cost, dtype=np.float64).ravel()
    total = (np.asarray(g, dtype=np.float64) + np.asarray(h, dtype=np.float64)).ravel()
    inside = np.flatnonzero(total <= bound + 1e-9 * max(1.0, abs(bound)))
    trees = []
    for dist in (g, h):
        d = np.ascontiguousarray(dist, dtype=np.float64).ravel()
        trees.append(tree_order(cost, d, inside, grid.width, half_orth, half_diag))
    return PathTrees(trees[0], trees[1])


def clear_of_own_cut(
    grid: CostGrid, cut: np.ndarray, trees: PathTrees, cut_ids: list[int]
) -> Iterator[list[tuple[int, _Clear]]]:
    """Per corridor with a cut: where the optimal path from the start, and the one to the
    goal, do not cross that cut (bit sets along the two shortest-path trees, 62 cuts a pass,
    yielded pass by pass so that only one pass's bit maps are alive at a time)."""
    from filterplan.corridors._kernels import tree_bits

    flat = np.ascontiguousarray(cut.ravel(), dtype=np.int32)
    both = (trees.from_start, trees.to_goal)
    for at in range(0, len(cut_ids), 62):
        chunk = cut_ids[at : at + 62]
        lut = np.zeros(int(flat.max()) + 2 if flat.size else 1, dtype=np.int64)
        for bit, k in enumerate(chunk):
            lut[k + 1] = 1 << bit  # lut[0]: on no cut
        with ThreadPoolExecutor(max_workers=2) as pool:  # compiled, without the GIL
            jobs = [pool.submit(tree_bits, o, p, flat, lut, flat.size) for o, p in both]
            bits = [job.result() for job in jobs]
        maps = (bits[0].reshape(grid.shape), bits[1].reshape(grid.shape))
        yield [(k, _Clear(maps, bit)) for bit, k in enumerate(chunk)]


class _Clear:
    """Where the optimal paths from the start and to the goal avoid one cut: read per window
    from the two bit maps, never as whole-map arrays per corridor."""

    __slots__ = ("maps", "bit")

    def __init__(self, maps: tuple[np.ndarray, np.ndarray], bit: int) -> None:
        self.maps, self.bit = maps, bit

    def window(self, win: tuple[slice, slice]) -> tuple[np.ndarray, np.ndarray]:
        """(from the start, to the goal): bool arrays of the window."""
        start, goal = self.maps
        return ((start[win] >> self.bit) & 1) == 0, ((goal[win] >> self.bit) & 1) == 0


def crossing_regrets(
    grid: CostGrid,
    usable: np.ndarray,
    part: np.ndarray,
    cut: np.ndarray,
    topo: Topology,
    g: np.ndarray,
    h: np.ndarray,
    optimal: float,
    margin_s: float,
    trees: PathTrees | None = None,
    keep: dict[int, Through] | None = None,
) -> list[tuple[float | None, float | None]]:
    """The regret of crossing each corridor a -> b and b -> a (None: not measurable).

    ``trees``: :func:`path_trees` of g and h at this bound, when already computed; ``keep``: a
    dict that gets each corridor's :class:`Through` (sides left out, ``Through.light``), for
    the connection costs to reuse.

    Crossing corridor c from a to b has a *through cost*: the best path from the start that
    steps across c's cross-cut from its a side to its b side, then on to the goal. The cost from
    the start g and to the goal h are exact, so only the cells round the cut are searched (an A*
    that must step on the cut, seeded with g on the a side, ending on the b side at h). The
    best path through end region a is the least through cost of the corridors that meet there
    (every path through a crosses one of them; the optimum at the start), and the regret is
    what the crossing loses against it. A corridor without a cut (on no cycle) is crossed
    towards the goal at no regret. A regret above the margin puts the crossing on no sequence;
    it is then only known to exceed the margin and is recorded as margin + 1 s.
    """
    bound = optimal + margin_s
    boxes = ndimage.find_objects(cut + 1) if cut.size else []
    cut_ids = [k for k in range(len(topo.corridors)) if k < len(boxes) and boxes[k] is not None]
    through: list[tuple[float, float] | None] = [None] * len(topo.corridors)
    own_boxes = ndimage.find_objects(part + 1)  # each corridor's cells, all in one pass
    if trees is None:
        trees = path_trees(grid, g, h, bound)

    def through_of(kc: tuple[int, _Clear]) -> tuple[float, float] | None:
        k, clear = kc
        box = own_boxes[k] if k < len(own_boxes) else None
        c = topo.corridors[k]
        return _through(grid, usable, part, box, cut, k, c, g, h, bound, clear, keep)

    # the sweeps are compiled and release the GIL: two corridors at a time
    with ThreadPoolExecutor(max_workers=2) as pool:
        for batch in clear_of_own_cut(grid, cut, trees, cut_ids):
            for (k, _), t in zip(batch, pool.map(through_of, batch), strict=True):
                through[k] = t
    best = dict.fromkeys(range(len(topo.regions)), math.inf)
    best[topo.start] = optimal
    for c, t in zip(topo.corridors, through, strict=True):
        for v in t or ():
            if math.isfinite(v):
                best[c.a] = min(best[c.a], v)
                best[c.b] = min(best[c.b], v)
    never = margin_s + 1.0
    out: list[tuple[float | None, float | None]] = []
    for k, (c, t) in enumerate(zip(topo.corridors, through, strict=True)):
        has_cut = k < len(boxes) and boxes[k] is not None
        if t is None:
            out.append((None, None) if has_cut else bridge_regrets(topo, k, margin_s))
            continue
        pair: list[float | None] = []
        for v, r in ((t[0], c.a), (t[1], c.b)):
            if not math.isfinite(v):
                pair.append(never)
            else:
                pair.append(max(0.0, v - best[r]) if math.isfinite(best[r]) else None)
        out.append((pair[0], pair[1]))
    return out


def feasible_potentials(
    p0: np.ndarray, edges: list[tuple[int, int, int]], start: int, goal: int = -1
) -> np.ndarray:
    """The largest potentials P <= p0 with P(b) <= P(a) + w for every edge (a, b, w >= 0).

    A crossing then costs P(a) - P(b) + w >= 0 and the costs still telescope; regions whose
    reference cost to goal would make an uphill crossing negative are lowered just enough
    (a multi-source Dijkstra seeded with p0). The start keeps p0 (it is never re-entered) and
    crossings out of the goal bind nothing (no sequence goes on from there).

    >>> feasible_potentials(np.array([10, 8, 9]), [(0, 1, 0), (1, 2, 0)], 0).tolist()
    [10, 8, 8]
    """
    import heapq

    pot = np.asarray(p0, dtype=np.int64).copy()
    out: dict[int, list[tuple[int, int]]] = {}
    for a, b, w in edges:
        if a != goal:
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
    margin_units: int | None = None,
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
    # a crossing whose regret exceeds the margin is on no sequence: it binds nothing
    edges = [
        (a, b, w)
        for c, (_, _, uf, ub) in zip(topo.corridors, ways, strict=True)
        for a, b, w in ((c.a, c.b, uf), (c.b, c.a, ub))
        if margin_units is None or w <= margin_units
    ]
    pot = feasible_potentials(p0, edges, topo.start, topo.goal)
    out = [
        CrossingCost(
            # >= 0 by construction, but for crossings into the start or out of the goal
            units=max(0, int(pot[c.a] - pot[c.b]) + uf),
            units_back=max(0, int(pot[c.b] - pot[c.a]) + ub),
            regret=fwd,
            regret_back=back,
        )
        for c, (fwd, back, uf, ub) in zip(topo.corridors, ways, strict=True)
    ]
    return out, pot
