"""Routes for the rover and what uncertain regions do to them.

- :func:`corridor_route`: the cheapest path staying inside given corridors (and given cells).
- :func:`crossing_hits`: for every crossing of a plan, the uncertain regions on it: where along
  it the rover sees each one, and what the crossing costs when it is blocked (a way round inside
  the corridor, or +inf when the region cuts it).
- :func:`place_marks`: where a route reaches each end region of its sequence (the first cell of
  the region's junction zone), so that the rover knows when a crossing is done.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any, Final

import numpy as np
from scipy import ndimage

from filterplan.corridors.model import CorridorPlan
from filterplan.manager.decisions import Hit
from filterplan.manager.regions import UncertainRegion
from filterplan.maps.grid import CostGrid

__all__ = [
    "corridor_route",
    "crossing_hits",
    "crossing_passable",
    "route_hits",
    "anchors",
    "region_cuts",
    "place_marks",
    "route_cost",
    "ROUTES",
]

#: the route rule the rover drives by (``CorridorPlan.route``'s ``by``): round the route choices
#: as each sequence's chain goes, so that a link across an open junction is no wall to the
#: sequences that do not use it (docs/corridors.md, "Accuracy")
ROUTES: Final = "homotopy"


def corridor_route(
    grid: CostGrid,
    corridor_of_cell: np.ndarray,
    k: int | Sequence[int],
    a: Any,
    b: Any,
    blocked: np.ndarray | None = None,
    *,
    pad: int = 2,
    reach: int = 3,
    via: Any = (),
):
    """The best path from ``a`` to ``b`` (a cell, or a list of cells: the cheapest to reach)
    staying in corridor(s) ``k`` (their cells, ``pad`` more, ``reach`` cells round the ends,
    and the ``via`` cells with ``pad`` more), avoiding ``blocked``; None when there is none."""
    from filterplan.navigation import extract_path, navigation_function
    from filterplan.navigation.paths import GridPath

    a = (int(a[0]), int(a[1]))
    many = len(b) > 0 and not isinstance(b[0], int | np.integer)
    # targets and via cells come by the thousand (junction zones): handled as arrays
    targets = np.asarray(b if many else [b], dtype=np.int64).reshape(-1, 2)
    ks = [k] if isinstance(k, int | np.integer) else list(k)
    part = np.isin(corridor_of_cell, ks)
    if len(via):
        v = np.asarray(via, dtype=np.int64).reshape(-1, 2)
        part[v[:, 1], v[:, 0]] = True
    ys, xs = np.nonzero(part)
    m = pad + reach + 1
    h, w = grid.shape
    px = np.concatenate([xs, [a[0]], targets[:, 0]])
    py = np.concatenate([ys, [a[1]], targets[:, 1]])
    x0, x1 = max(0, int(px.min()) - m), min(w, int(px.max()) + m + 1)
    y0, y1 = max(0, int(py.min()) - m), min(h, int(py.max()) + m + 1)
    own = ndimage.binary_dilation(part[y0:y1, x0:x1], iterations=pad) if pad else part[y0:y1, x0:x1]
    ends = np.zeros_like(own)
    pts = np.concatenate([[a], targets]) - np.array([x0, y0])
    ends[pts[:, 1], pts[:, 0]] = True  # every point is inside the window by construction
    r = np.arange(-reach, reach + 1)
    disc = r[:, None] ** 2 + r[None, :] ** 2 <= reach * reach
    own |= ndimage.binary_dilation(ends, structure=disc)
    allowed = own & np.isfinite(grid.cost[y0:y1, x0:x1])
    if blocked is not None:
        allowed &= ~blocked[y0:y1, x0:x1]
    la = (a[0] - x0, a[1] - y0)
    local = targets - np.array([x0, y0])
    local = local[allowed[local[:, 1], local[:, 0]]]
    if not allowed[la[1], la[0]] or not len(local):
        return None
    if ((local[:, 0] == la[0]) & (local[:, 1] == la[1])).any():
        return GridPath(cells=[a], cost=0.0)
    sub = CostGrid(np.where(allowed, grid.cost[y0:y1, x0:x1], np.inf), resolution=grid.resolution)
    stop = tuple(local[0].tolist()) if len(local) == 1 else None
    nav = navigation_function(sub, la, stop_at=stop)
    # the cheapest target, ties broken by (x, y)
    k0 = int(np.lexsort((local[:, 1], local[:, 0], nav[local[:, 1], local[:, 0]]))[0])
    best = (int(local[k0, 0]), int(local[k0, 1]))
    if not np.isfinite(nav[best[1], best[0]]):
        return None
    p = extract_path(sub, nav, best)
    return GridPath(cells=[(x + x0, y + y0) for x, y in p.cells], cost=p.cost)


def anchors(plan: CorridorPlan, grid: CostGrid, regions: Iterable[UncertainRegion]):
    """Place -> the cell the decision model measures it from: its representative cell, or
    the nearest cell of its zone that no uncertain region covers and that is passable."""
    avoid = ~np.isfinite(grid.cost)
    for r in regions:
        avoid |= r.mask(grid.shape)
    return {q.id: _anchor(plan, q.id, avoid) for q in plan.end_regions}


def _anchor(plan: CorridorPlan, place: str, avoid: np.ndarray) -> tuple[int, int]:
    """The cell a crossing is measured from or to at an end region: its representative cell
    (the start or goal cell for those), or the nearest cell of its zone outside ``avoid``."""
    if place == plan.start_region:
        cell = tuple(plan.start)
    elif place == plan.goal_region:
        cell = tuple(plan.goal)
    else:
        cell = tuple(plan.end_region[place].cell)
    if not avoid[cell[1], cell[0]]:
        return (int(cell[0]), int(cell[1]))
    z = plan.zones[place]
    z = z[~avoid[z[:, 1], z[:, 0]]]
    if not len(z):
        return (int(cell[0]), int(cell[1]))
    k = int(np.argmin(np.hypot(z[:, 0] - cell[0], z[:, 1] - cell[1])))
    return (int(z[k, 0]), int(z[k, 1]))


def _tube_way(grid, tube, a, b, blocked):
    """Cheapest path from cell ``a`` to cell ``b`` inside ``tube`` (minus ``blocked``): its
    cost and cells, or (inf, None)."""
    from filterplan.navigation import extract_path, navigation_function

    ys, xs = np.nonzero(tube)
    x0, y0 = int(min(xs.min(), a[0], b[0])), int(min(ys.min(), a[1], b[1]))
    x1 = int(max(xs.max(), a[0], b[0])) + 1
    y1 = int(max(ys.max(), a[1], b[1])) + 1
    allowed = tube[y0:y1, x0:x1].copy()
    allowed[a[1] - y0, a[0] - x0] = allowed[b[1] - y0, b[0] - x0] = True
    if blocked is not None:
        allowed &= ~blocked[y0:y1, x0:x1]
    if not (allowed[a[1] - y0, a[0] - x0] and allowed[b[1] - y0, b[0] - x0]):
        return math.inf, None
    if not (np.isfinite(grid.cost[a[1], a[0]]) and np.isfinite(grid.cost[b[1], b[0]])):
        return math.inf, None
    sub = CostGrid(np.where(allowed, grid.cost[y0:y1, x0:x1], np.inf), resolution=grid.resolution)
    la, lb = (a[0] - x0, a[1] - y0), (b[0] - x0, b[1] - y0)
    nav = navigation_function(sub, la, stop_at=lb)
    if not np.isfinite(nav[lb[1], lb[0]]):
        return math.inf, None
    p = extract_path(sub, nav, lb)
    cells = np.asarray(p.cells, dtype=np.int64).reshape(-1, 2) + np.array([x0, y0])
    return float(p.cost), (cells, nav[cells[:, 1] - y0, cells[:, 0] - x0])


def crossing_hits(
    plan: CorridorPlan,
    grid: CostGrid,
    regions: Iterable[UncertainRegion],
    *,
    sensing_range: float = 2.0,
    partition: np.ndarray | None = None,
) -> dict[tuple[str, int], tuple[Hit, ...]]:
    """(corridor, direction) -> the uncertain regions on that crossing, by where they come
    into sight.

    A crossing is measured from the representative cell of the end region it leaves to that of
    the one it reaches, through its tube (the corridor's cells and both end zones): consecutive
    crossings meet at those cells, so what a region adds to each crossing adds up along a
    sequence, counted once. A region whose cells meet the tube is on the crossing when blocking
    it makes that way dearer: ``blocked_cost`` is the crossing's cost plus the difference, or
    inf when no way through the tube is left (the region cuts it). The rover sees the region
    from that way at ``sensing_range`` metres (at least the next cell): ``share`` is the part
    of the crossing driven by then.
    """
    specs = list(regions)
    if not specs:
        return {}
    part = plan.corridor_partition() if partition is None else partition
    zones = plan.zones
    reach = max(float(sensing_range), 1.5 * grid.resolution) / grid.resolution
    found: dict[tuple[str, int], list[Hit]] = {}
    masks = {r.name: r.mask(part.shape) for r in specs}
    every = np.zeros(part.shape, dtype=bool)
    for m in masks.values():
        every |= m
    for k, c in enumerate(plan.corridors):
        tube = part == k
        for q in (c.entry, c.exit):
            tube[zones[q][:, 1], zones[q][:, 0]] = True
        meets = [r for r in specs if (masks[r.name] & tube).any()]
        for d in c.directions if meets else ():
            src, dst = c.ends(d)
            # measured between cells no region covers, so that blocking one moves neither end
            avoid = every | ~np.isfinite(grid.cost)
            a, b = _anchor(plan, src, avoid), _anchor(plan, dst, avoid)
            base, way = _tube_way(grid, tube, a, b, None)
            if way is None:
                continue
            cells, along = way
            for r in meets:
                cost_r, _ = _tube_way(grid, tube, a, b, masks[r.name])
                extra = cost_r - base
                if extra <= 1e-9 and not r.contains(cells).any():
                    continue  # blocking it changes nothing on this crossing
                seen = np.flatnonzero(r.distance(cells) <= reach)
                share = float(along[seen[0]] / base) if seen.size and base > 0 else 1.0
                late = math.inf
                if math.isfinite(cost_r) and seen.size:
                    # the rover drove the free way until it saw the region, then goes round
                    at = (int(cells[seen[0], 0]), int(cells[seen[0], 1]))
                    rest, _ = _tube_way(grid, tube, at, b, masks[r.name])
                    late = float(along[seen[0]]) + rest
                late_extra = max(extra, late - base) if math.isfinite(late) else extra
                if late_extra <= 1e-9:
                    # a way round known in advance may cost nothing (ties on the grid), yet a
                    # region on the way seen only from close by means a detour: late_cost
                    continue
                cost = float(c.cost_of(d))
                hit = Hit(r.name, share, cost + extra, cost + late_extra)
                found.setdefault((c.id, d), []).append(hit)
    for key, hit in route_hits(plan, grid, specs, reach=reach):
        found[key] = _merged(found.get(key, []), hit)
    return {k: tuple(sorted(v, key=lambda h: (h.share, h.region))) for k, v in found.items()}


def _merged(hits: list[Hit], new: Hit) -> list[Hit]:
    """A crossing's hits with ``new`` in: for a region already on it, the dearer costs and
    the earlier sight."""
    same = [h for h in hits if h.region == new.region]
    if not same:
        return [*hits, new]
    h = same[0]
    merged = Hit(
        h.region,
        min(h.share, new.share),
        max(h.blocked_cost, new.blocked_cost),
        max(h.cost_if_seen(), new.cost_if_seen()),
    )
    return [merged if x is h else x for x in hits]


def route_hits(
    plan: CorridorPlan,
    grid: CostGrid,
    regions: Sequence[UncertainRegion],
    *,
    reach: float = 2.0,
) -> list[tuple[tuple[str, int], Hit]]:
    """The uncertain regions on the best sequence's route, as hits on the crossing along
    which the route meets each, measured on the route itself.

    A crossing is measured between the representative cells of its end regions, but a route
    cuts the corners of a wide junction zone: a region in such a corner lies on no measured
    way, yet blocking it sends the rover round. Here ``blocked_cost`` is the crossing's cost
    plus what the sequence's route costs more once the region is known blocked, the late cost
    what it costs more when the rover drove the route until the region came into sight
    (``reach`` cells) and goes round from there. Whether a region cuts a crossing stays the
    tube's to say (:func:`crossing_hits`): a region that leaves the sequence no route is left
    out here.

    >>> route_hits(plan, grid, regions)  # doctest: +SKIP
    [(('c4', 1), Hit(region='p4', share=0.93, blocked_cost=520.1, late_cost=528.4))]
    """
    from filterplan.errors import NoPathError

    if not regions:
        return []
    try:
        best = next(iter(plan.sequences(1)))
        route = plan.route(best, grid, by=ROUTES)
    except (NoPathError, StopIteration):
        return []
    seq = list(zip(best.corridors, best.directions, strict=True))
    cells = np.asarray(route.cells, dtype=np.int64).reshape(-1, 2)
    cum = route_cost(grid, cells)
    places = [plan.corridor[c].ends(d)[1] for c, d in seq]
    marks = place_marks(plan, cells, places)
    ends = np.maximum.accumulate([m if m >= 0 else 0 for m in marks])  # a skipped junction
    out = []
    for r in regions:
        inside = np.flatnonzero(r.contains(cells))
        if not inside.size or r.contains(np.array([plan.start, plan.goal])).any():
            continue
        free = grid.copy(cost=np.where(r.mask(grid.shape), np.inf, grid.cost))  # as known_grid
        j = min(int(np.searchsorted(ends, inside[0])), len(seq) - 1)  # the crossing meeting it
        seen = int(np.flatnonzero(r.distance(cells) <= reach)[0])
        js = min(int(np.searchsorted(ends, seen)), j)
        lo = int(ends[j - 1]) if j else 0
        try:
            known = plan.route(seq, free, by=ROUTES).cost - route.cost
        except NoPathError:
            continue
        try:
            rest = plan.route(seq[js:], free, start=tuple(cells[seen]), by=ROUTES).cost
            late = max(known, float(cum[seen]) + rest - route.cost)
        except NoPathError:
            late = known
        if max(known, late) <= 1e-9:
            continue
        span = float(cum[int(ends[j])] - cum[lo])
        share = float(np.clip((cum[seen] - cum[lo]) / span, 0.0, 1.0)) if span > 0 else 0.0
        c, d = seq[j]
        cost = float(plan.corridor[c].cost_of(d))
        out.append(((c, d), Hit(r.name, share, cost + known, cost + max(known, late))))
    return out


def crossing_passable(
    plan: CorridorPlan, grid: CostGrid, crossing: tuple[str, int], *, start: Any = None
) -> bool:
    """Whether a crossing's tube still joins its two end regions on ``grid`` (from ``start``,
    a cell, instead of the end region it leaves)."""
    cid, d = crossing
    c = plan.corridor[cid]
    part = plan.corridor_partition()
    tube = part == plan.corridors.index(c)
    zones = plan.zones
    for q in (c.entry, c.exit):
        tube[zones[q][:, 1], zones[q][:, 0]] = True
    src, dst = c.ends(d)
    free = np.zeros(grid.shape, dtype=bool)
    a = tuple(start) if start is not None else _anchor(plan, src, free)
    b = _anchor(plan, dst, ~np.isfinite(grid.cost))
    cost, _ = _tube_way(grid, tube, (int(a[0]), int(a[1])), b, None)
    return math.isfinite(cost)


def region_cuts(hits: dict[tuple[str, int], tuple[Hit, ...]]) -> dict[str, set[str]]:
    """Region -> corridors it cuts (no way round inside them when it is blocked)."""
    out: dict[str, set[str]] = {}
    for (cid, _), hs in hits.items():
        for h in hs:
            out.setdefault(h.region, set())
            if not math.isfinite(h.blocked_cost):
                out[h.region].add(cid)
    return out


def place_marks(plan: CorridorPlan, cells: np.ndarray, places: Sequence[str]) -> list[int]:
    """For each place of a sequence after the first, in order, the index of the first cell of
    ``cells`` (a route of the sequence) inside that place's zone, after the previous mark, or
    -1 when the route never enters it (a route through the corridors of a sequence may skip a
    junction); the goal's mark is the route's last cell."""
    arr = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    w = plan.map.width
    ids = arr[:, 1] * w + arr[:, 0]
    zones = plan.zones
    marks, lo = [], 0
    for q in places:
        if q == plan.goal_region:
            marks.append(len(arr) - 1)
            lo = len(arr) - 1
            continue
        z = zones[q]
        inside = np.flatnonzero(np.isin(ids[lo:], z[:, 1] * w + z[:, 0]))
        if inside.size:
            lo += int(inside[0])
            marks.append(lo)
        else:
            marks.append(-1)
    return marks


def route_cost(grid: CostGrid, cells: Any) -> np.ndarray:
    """Cumulative cost along a cell chain on ``grid``: element i = cost from cell 0 to cell i."""
    from filterplan.navigation import step_costs

    arr = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    return np.concatenate([[0.0], np.cumsum(step_costs(grid, arr))]) if len(arr) else np.zeros(1)
