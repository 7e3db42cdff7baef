"""`plan_corridors`: from a cost grid to a corridor plan.

region (two bounded navigation functions) -> skeleton -> corridors (repaired medians, split where
the cost to goal is not monotonic, very short ones contracted) -> junction zones and directional
crossing costs (potential drop + regret) -> exact count of the near-optimal sequences -> removal
of everything no sequence uses -> merges to a fixed point -> annotations (docs/corridors.md).
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit
from scipy import ndimage

from filterplan.corridors.enumeration import (
    Crossing,
    SequenceCounts,
    count_sequences,
    min_cost_to,
    paused_gc,
)
from filterplan.corridors.geometry import (
    boundaries,
    junction_zone,
    median_cost,
    repair_median,
    turning_points,
    width_profile,
)
from filterplan.corridors.model import (
    BACKWARD,
    FORWARD,
    Connection,
    Corridor,
    CorridorPlan,
    EndRegion,
    MapInfo,
    choose_cost_scale,
    rle_encode,
)
from filterplan.corridors.region import DEFAULT_MIN_HOLE_AREA, NavigationRegion, navigation_region
from filterplan.corridors.skeleton import attach_to_skeleton, medial_skeleton, skeleton_graph
from filterplan.errors import FilterplanError, InputError
from filterplan.maps.grid import CostGrid

__all__ = ["plan_corridors", "PlanningResult", "ZONE_MARGIN", "warm_up"]

#: cells added to the radius of an end region's maximal discs to make its zone (docs/corridors.md)
ZONE_MARGIN = 2.0


@dataclass
class _Region:
    cells: np.ndarray
    kind: str
    rep: tuple[int, int]
    portal: tuple[int, int] | None = None


@dataclass
class _Corr:
    a: int
    b: int
    cells: np.ndarray  # a -> b
    cost: float = 0.0  # crossing a -> b (see _crossing_costs)
    cost_back: float = 0.0  # crossing b -> a
    median_cost: float = 0.0
    length: float = 0.0
    units: int = 0
    units_back: int = 0
    regret: float | None = None  # a -> b, see _crossing_costs (None: not measured)
    regret_back: float | None = None
    directions: list[int] = field(default_factory=list)


@dataclass
class PlanningResult:
    """A plan with the intermediate arrays, for figures and analyses."""

    plan: CorridorPlan
    region: NavigationRegion
    skeleton: np.ndarray
    corridor_of_cell: np.ndarray  # int (H, W): index into plan.corridors, -1 outside


def plan_corridors(
    grid: CostGrid,
    start: Any,
    goal: Any,
    margin: str | float = "10%",
    **options: Any,
) -> CorridorPlan:
    """The corridor plan of every near-optimal path from ``start`` to ``goal`` (cells (x, y)).

    ``margin``: seconds (``25.0``), a share of the optimum (``"10%"``) or ``"2sigma"``. Options:
    ``min_hole_area`` (cells, default 13), ``monotonic_tolerance`` (seconds),
    ``simplify`` (default True), ``cost_scale`` (plan units per second).
    """
    return plan_corridors_full(grid, start, goal, margin, **options).plan


def plan_corridors_full(
    grid: CostGrid,
    start: Any,
    goal: Any,
    margin: str | float = "10%",
    *,
    min_hole_area: int = DEFAULT_MIN_HOLE_AREA,
    monotonic_tolerance: float | None = None,
    simplify: bool = True,
    cost_scale: float | None = None,
) -> PlanningResult:
    """:func:`plan_corridors`, also returning the region, skeleton and cell-to-corridor map."""
    with paused_gc():
        return _plan(
            grid, start, goal, margin, min_hole_area, monotonic_tolerance, simplify, cost_scale
        )


def _plan(
    grid: CostGrid,
    start: Any,
    goal: Any,
    margin: str | float,
    min_hole_area: int,
    monotonic_tolerance: float | None,
    simplify: bool,
    cost_scale: float | None,
) -> PlanningResult:
    from filterplan.navigation import extract_path

    if not isinstance(grid, CostGrid):
        raise InputError(f"grid must be a CostGrid, got {type(grid).__name__}")
    if min_hole_area < 0:
        raise InputError(f"min_hole_area must be >= 0, got {min_hole_area}")
    start = grid.check_cell(start, "start")
    goal = grid.check_cell(goal, "goal")
    reg = navigation_region(grid, start, goal, margin, min_hole_area=min_hole_area)
    options = {
        "min_hole_area": min_hole_area,
        "monotonic_tolerance": monotonic_tolerance,
        "simplify": simplify,
    }
    scale = cost_scale if cost_scale is not None else choose_cost_scale(reg.margin_s)
    if not (scale > 0 and math.isfinite(scale)):
        raise InputError(f"cost_scale must be > 0, got {cost_scale!r}")
    h = reg.to_goal

    if start == goal:
        regions = [_Region(np.array([start]), "start", start)]
        return _finish(
            grid,
            reg,
            start,
            goal,
            regions,
            [],
            0,
            0,
            scale,
            options,
            np.zeros(grid.shape, bool),
            SequenceCounts(1, 0, []),
            np.zeros(grid.shape),
        )

    path = np.asarray(extract_path(grid, h, start).cells, dtype=np.int64)[::-1]
    usable = reg.mask & grid.passable & np.isfinite(h) & np.isfinite(reg.from_start)
    skel, dist = medial_skeleton(reg.mask)
    skel = attach_to_skeleton(skel, grid, usable, [start, goal], path)
    # the partition of the region among skeleton cells is only needed for crossing costs:
    # it is computed (compiled, without the GIL) while the corridors are being built
    pool = ThreadPoolExecutor(max_workers=1)
    near_job = pool.submit(nearest_skeleton, skel, reg.mask)
    pool.shutdown(wait=False)
    dist = _SkeletonDistance(dist, skel)
    sg = skeleton_graph(skel, dist, [start, goal])

    regions: list[_Region] = []
    for cells in sg.clusters:
        cs = {tuple(c) for c in cells.tolist()}
        if start in cs:
            regions.append(_Region(cells, "start", start))
        elif goal in cs:
            regions.append(_Region(cells, "goal", goal))
        else:
            k = int(np.argmax(dist(cells)))
            regions.append(_Region(cells, "crossroad", tuple(cells[k].tolist())))
    si = next((i for i, r in enumerate(regions) if r.kind == "start"), None)
    gi = next((i for i, r in enumerate(regions) if r.kind == "goal"), None)
    if si is None or gi is None:  # pragma: no cover - forced nodes guarantee both
        raise FilterplanError("internal error: start or goal not on the skeleton")

    tol = monotonic_tolerance
    if tol is None:
        finite = grid.cost[usable]
        tol = 1.5 * grid.resolution * float(np.median(finite)) if finite.size else 0.0
    corrs: list[_Corr] = []
    for br in sg.branches:
        cells = repair_median(grid, usable, br.cells)
        if cells is None or len(cells) < 2:
            continue
        cuts = turning_points(h[cells[:, 1], cells[:, 0]], tol)
        a = br.a
        prev = 0
        for k in [*cuts, len(cells) - 1]:
            if k == len(cells) - 1:
                b = br.b
            else:
                b = len(regions)
                regions.append(_Region(cells[k : k + 1], "split", tuple(cells[k].tolist())))
            piece = cells[prev : k + 1]
            if len(piece) >= 2 and a != b:
                corrs.append(_Corr(a, b, piece))
            a, prev = b, k

    if simplify:
        corrs = _contract_short(corrs, regions, dist, si, gi)
    for c in corrs:
        c.median_cost, c.length = median_cost(grid, c.cells)
    used = {r for c in corrs for r in (c.a, c.b)} | {si, gi}
    portals, zones = _zones(regions, dist, usable, reg.total, si, gi, used)
    near = near_job.result()
    _crossing_costs(
        grid,
        usable,
        reg.mask,
        near,
        corrs,
        regions,
        (si, gi),
        zones,
        reg.from_start,
        h,
        reg.margin_s,
    )
    pot = _potentials(corrs, portals, h, scale, gi)
    for c in corrs:
        c.units = max(0, int(pot[c.a] - pot[c.b]) + int(round(c.regret * scale)))
        c.units_back = max(0, int(pot[c.b] - pot[c.a]) + int(round(c.regret_back * scale)))
        c.cost = c.units / scale
        c.cost_back = c.units_back / scale
    margin_units = int(math.floor(reg.margin_s * scale + 1e-9))

    counts, best, bound_units = _count(corrs, si, gi, margin_units, int(pot[si]))
    corrs, counts = _prune(corrs, counts)
    while simplify:
        step = _merge_pass(corrs, regions, h, si, gi, grid, usable)
        if step is None:
            break
        merged, remap, joins = step
        carried = _reindex(counts, remap, joins, merged)
        if carried is None:  # pragma: no cover - merging never changes routes
            before = counts.total
            counts, best, bound_units = _count(
                merged, si, gi, margin_units, bound_units=bound_units
            )
            if counts.total != before:
                raise FilterplanError(
                    f"internal error: simplification changed the count {before} -> {counts.total}"
                )
        else:
            counts = carried
        corrs, counts = _prune(merged, counts)
    return _finish(
        grid,
        reg,
        start,
        goal,
        regions,
        corrs,
        best,
        bound_units,
        scale,
        options,
        skel,
        counts,
        dist,
        near,
        si=si,
        gi=gi,
    )


class _SkeletonDistance:
    """Border distances with those of every skeleton cell computed once, in one query.

    End regions, zones, contraction and widths ask for distances of skeleton cells hundreds of
    times; one k-d tree query for all of them replaces those calls. Other cells (repaired
    medians) go to the tree.
    """

    def __init__(self, dist: Any, skel: np.ndarray) -> None:
        self._dist = dist
        self._map = np.full(skel.shape, np.nan)
        ys, xs = np.nonzero(skel)
        if ys.size:
            self._map[ys, xs] = dist(np.stack([xs, ys], axis=1))

    def __call__(self, cells: np.ndarray) -> np.ndarray:
        cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        out = self._map[cells[:, 1], cells[:, 0]]
        missing = np.isnan(out)
        if missing.any():
            out[missing] = self._dist(cells[missing])
        return out


def warm_up() -> None:
    """Compile (or load from numba's cache) every kernel a plan uses, on a small map.

    The first plan in a fresh installation otherwise spends some 20 s compiling; ``make``
    runs this once at installation so that users never wait for it.
    """
    from filterplan.navigation import warm_up as warm_navigation

    warm_navigation()
    cost = np.ones((40, 60))
    cost[8:16, 20:40] = np.inf
    cost[24:32, 10:25] = np.inf
    cost[24:32, 35:50] = np.inf
    plan_corridors(CostGrid(cost), (2, 20), (57, 20), "30%", min_hole_area=0)


def nearest_skeleton(skel: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
    """Flat index of the nearest skeleton cell for every cell.

    With ``mask``, nearest *through* the mask (a chamfer 5-7 distance, within 8 % of the
    Euclidean one), -1 outside it: a cell never belongs to a skeleton branch on the other
    side of an obstacle, and only the region is visited (faster than a whole-map transform).
    Without, the Euclidean nearest (one feature transform of the whole map).
    """
    if mask is None:
        _, idx = ndimage.distance_transform_edt(~skel, return_indices=True)
        return (idx[0].astype(np.int64) * skel.shape[1] + idx[1]).astype(np.int64)
    mask = np.ascontiguousarray(mask | skel, dtype=np.bool_)
    near = _geodesic_nearest(np.ascontiguousarray(skel, dtype=np.bool_), mask)
    lost = mask & (near < 0)
    if lost.any():  # pragma: no cover - every part of a region holds skeleton cells
        euclid = nearest_skeleton(skel)
        near[lost] = euclid[lost]
    return near


@njit(cache=True, nogil=True)
def _geodesic_nearest(skel, mask):  # pragma: no cover - compiled
    hh, ww = skel.shape
    # a padded grid (one blocked cell round the map) needs no bounds checks
    pw = ww + 2
    n = (hh + 2) * pw
    inside = np.zeros(n, dtype=np.bool_)
    for y in range(hh):
        for x in range(ww):
            inside[(y + 1) * pw + x + 1] = mask[y, x]
    src = np.full(n, -1, dtype=np.int32)  # padded index of the nearest skeleton cell
    dist = np.full(n, np.iinfo(np.int32).max, dtype=np.int32)
    offs = np.array([-pw - 1, -pw, -pw + 1, -1, 1, pw - 1, pw, pw + 1], dtype=np.int64)
    wts = np.array([7, 5, 7, 5, 5, 7, 5, 7], dtype=np.int32)
    # a ring of 8 FIFO buckets: with weights 5 and 7 every live key is within 7 of the least
    cap = 4096
    buf = np.empty((8, cap), dtype=np.int32)
    head = np.zeros(8, dtype=np.int64)
    tail = np.zeros(8, dtype=np.int64)
    live = 0
    for y in range(hh):
        for x in range(ww):
            if skel[y, x]:
                f = (y + 1) * pw + x + 1
                dist[f] = 0
                src[f] = f
                if tail[0] == buf.shape[1]:
                    grown = np.empty((8, 2 * buf.shape[1]), dtype=np.int32)
                    grown[:, : buf.shape[1]] = buf
                    buf = grown
                buf[0, tail[0]] = f
                tail[0] += 1
                live += 1
    d = 0
    while live > 0:
        b = d & 7
        k = head[b]
        while k < tail[b]:
            f = buf[b, k]
            k += 1
            live -= 1
            if dist[f] != d:
                continue
            s0 = src[f]
            for j in range(8):
                g = f + offs[j]
                nd = d + wts[j]
                if inside[g] and nd < dist[g]:
                    dist[g] = nd
                    src[g] = s0
                    nb = nd & 7
                    if tail[nb] == buf.shape[1]:
                        if nb == b:
                            head[b] = k  # keep the entries still to be read
                        used = tail[nb] - head[nb]
                        if head[nb] > 0:  # compact before growing
                            buf[nb, :used] = buf[nb, head[nb] : tail[nb]].copy()
                            if nb == b:
                                k -= head[nb]
                            head[nb] = 0
                            tail[nb] = used
                        if tail[nb] == buf.shape[1]:
                            grown = np.empty((8, 2 * buf.shape[1]), dtype=np.int32)
                            grown[:, : buf.shape[1]] = buf
                            buf = grown
                    buf[nb, tail[nb]] = g
                    tail[nb] += 1
                    live += 1
        head[b] = 0
        tail[b] = 0
        d += 1
    near = np.full((hh, ww), -1, dtype=np.int64)
    for y in range(hh):
        for x in range(ww):
            q = src[(y + 1) * pw + x + 1]
            if q >= 0:
                qy = q // pw - 1
                near[y, x] = qy * ww + (q - (qy + 1) * pw - 1)
    return near


def voronoi_partition(
    near: np.ndarray,
    medians: list[np.ndarray],
    mask: np.ndarray,
    skel: np.ndarray | None = None,
) -> np.ndarray:
    """Index of the median owning each cell of ``mask`` (-1 elsewhere).

    A cell belongs to the median that holds its nearest skeleton cell. With ``skel``, skeleton
    cells on no median (pruned spurs) first take the label of the median they hang off, so
    the corridors' cells cover the region; without, such cells belong to no corridor.
    """
    from filterplan.corridors.skeleton import spread_labels

    h, w = mask.shape
    lab = np.zeros((h, w), dtype=np.int32)
    for n, cells in enumerate(medians, start=1):
        lab[cells[:, 1], cells[:, 0]] = n
    if skel is not None:
        spread_labels(skel, lab)
    return np.where(mask, lab.ravel()[near] - 1, -1).astype(np.int32)


def _crossing_costs(
    grid: CostGrid,
    usable: np.ndarray,
    mask: np.ndarray,
    near: np.ndarray,
    corrs: list,
    regions: list[_Region],
    protected: tuple[int, ...],
    zones: list,
    g: np.ndarray,
    h: np.ndarray,
    margin_s: float,
) -> None:
    """The regret of crossing each corridor in each direction (``c.regret``, ``c.regret_back``).

    Crossing c from end region A to end region B: the best path that reaches A's zone (its
    junction disc, :func:`_zones`) however it likes (cost g), then stays in c's cells (the
    region cells nearest to its median, its dead-end spurs and the Voronoi cells of its two
    end regions, plus a 2-cell margin) until it enters B's zone, then goes on to the goal (cost
    to goal h); its regret is what that path loses against the best path through A's zone.
    The previous crossing of a sequence ends exactly where the best path through A's zone
    starts, so the regrets of a sequence add up to what its route loses against the optimum;
    the optimal route has regret 0 (see :func:`_potentials` for the costs built on them).
    A regret above the margin puts the crossing on no sequence; it is then only known to
    exceed the margin and is recorded as margin + 1 s.
    """
    from concurrent.futures import ThreadPoolExecutor

    from filterplan.navigation import _kernels, half_steps

    half_orth, half_diag = half_steps(grid.resolution)
    part = voronoi_partition(near, [c.cells for c in corrs], mask)
    boxes = ndimage.find_objects(part + 1)
    hh, ww = grid.shape
    lab = np.zeros(hh * ww, dtype=np.int32)
    for r, reg in enumerate(regions):
        lab[reg.cells[:, 1] * ww + reg.cells[:, 0]] = r + 1
    lab = lab[near].reshape(hh, ww)  # end region owning each cell's nearest skeleton cell
    lab[~mask] = 0
    region_boxes = ndimage.find_objects(lab)
    # regrets are against the best path through the whole disc, however it gets there
    t_all = g + h
    best_through = {
        r: float(np.min(z.window(t_all)[z.mask], initial=np.inf))
        for r, z in enumerate(zones)
        if z is not None
    }
    degree: dict[int, int] = {}
    for c in corrs:
        degree[c.a] = degree.get(c.a, 0) + 1
        degree[c.b] = degree.get(c.b, 0) + 1
    spurs_at: dict[int, list[int]] = {}
    for k, c in enumerate(corrs):
        for end, other in ((c.a, c.b), (c.b, c.a)):
            if degree[end] == 1 and end not in protected:
                spurs_at.setdefault(other, []).append(k)
    too_much = margin_s + 1.0

    def measure(k: int) -> tuple[float | None, float | None]:
        c = corrs[k]
        labels = sorted({k, *spurs_at.get(c.a, ()), *spurs_at.get(c.b, ())})
        # the window holds every cell the path may use (zone cells outside it do not matter)
        ys = [int(c.cells[:, 1].min()), int(c.cells[:, 1].max()) + 1]
        xs = [int(c.cells[:, 0].min()), int(c.cells[:, 0].max()) + 1]
        for box in [boxes[j] if j < len(boxes) else None for j in labels] + [
            region_boxes[r] if r < len(region_boxes) else None for r in (c.a, c.b)
        ]:
            if box is not None:
                ys += [box[0].start, box[0].stop]
                xs += [box[1].start, box[1].stop]
        y0, y1 = max(0, min(ys) - 3), min(hh, max(ys) + 3)
        x0, x1 = max(0, min(xs) - 3), min(ww, max(xs) + 3)
        za, zb = zones[c.a], zones[c.b]
        # The path stays in this corridor's cells and its ends' own (Voronoi) cells, 2 cells
        # more; the discs only say where it may start and end. Letting it through the whole
        # discs would let it skip the corridor where two discs overlap.
        win = (slice(y0, y1), slice(x0, x1))
        sub_cost, pot, seeds_a, init_a, into_b, seeds_b, init_b, into_a = _crossing_window(
            part[win],
            lab[win],
            usable[win],
            grid.cost[win],
            g[win],
            h[win],
            np.asarray(labels, dtype=np.int32),
            c.a + 1,
            c.b + 1,
            za.mask,
            za.y0 - y0,
            za.x0 - x0,
            zb.mask,
            zb.y0 - y0,
            zb.x0 - x0,
            c.cells[:, 1] - y0,
            c.cells[:, 0] - x0,
        )
        out: list[float | None] = []
        for seeds, init, target, r in (
            (seeds_a, init_a, into_b, c.a),
            (seeds_b, init_b, into_a, c.b),
        ):
            ref = best_through[r]
            if not seeds.size or not math.isfinite(ref):
                out.append(None)
                continue
            # A* towards the goal (h is consistent on any restriction of the grid); paths
            # costing more than ref + margin are of no use and never expanded
            through = _kernels.astar_to_targets(
                sub_cost,
                x1 - x0,
                seeds,
                init,
                half_orth,
                half_diag,
                pot,
                target,
                ref + margin_s,
                np.full(sub_cost.shape[0], np.inf),
            )
            out.append(max(0.0, through - ref) if math.isfinite(through) else too_much)
        return out[0], out[1]

    # the kernels release the GIL: two corridors at a time on two cores
    with ThreadPoolExecutor(max_workers=2) as pool:
        for c, (fwd, back) in zip(corrs, pool.map(measure, range(len(corrs))), strict=True):
            c.regret, c.regret_back = fwd, back


@njit(cache=True, nogil=True)
def _crossing_window(
    part, lab, usable, cost, g, h, labels, a1, b1, za, zay, zax, zb, zby, zbx, med_y, med_x
):  # pragma: no cover - compiled
    """One corridor's search window, flattened: step costs (+inf off the allowed cells), the
    cost to goal as A* heuristic, and for each direction the seeds (cells of the start disc,
    at their cost from the start) and the target cells (of the end disc)."""
    hh, ww = part.shape
    n = hh * ww
    own = np.zeros((hh, ww), dtype=np.bool_)
    for y in range(hh):
        for x in range(ww):
            p = part[y, x]
            hit = lab[y, x] == a1 or lab[y, x] == b1
            if not hit and p >= 0:
                for q in labels:
                    if p == q:
                        hit = True
                        break
            own[y, x] = hit
    # dilation by 2 steps of 4-connectivity (what scipy's binary_dilation(iterations=2) does),
    # painted from the own cells (a fraction of the window)
    allowed = np.zeros(n, dtype=np.bool_)
    for y in range(hh):
        for x in range(ww):
            if not own[y, x]:
                continue
            for dy in range(-2, 3):
                yy = y + dy
                if yy < 0 or yy >= hh:
                    continue
                r = 2 - abs(dy)
                for dx in range(-r, r + 1):
                    xx = x + dx
                    if 0 <= xx < ww and usable[yy, xx]:
                        allowed[yy * ww + xx] = True
    for k in range(med_y.shape[0]):
        if usable[med_y[k], med_x[k]]:
            allowed[med_y[k] * ww + med_x[k]] = True
    sub_cost = np.full(n, np.inf)
    pot = np.full(n, np.inf)
    in_a = np.zeros(n, dtype=np.bool_)
    in_b = np.zeros(n, dtype=np.bool_)
    na = 0
    nb = 0
    for y in range(hh):
        for x in range(ww):
            f = y * ww + x
            if not allowed[f]:
                continue
            sub_cost[f] = cost[y, x]
            pot[f] = h[y, x]
            ya, xa = y - zay, x - zax
            if 0 <= ya < za.shape[0] and 0 <= xa < za.shape[1] and za[ya, xa]:
                in_a[f] = True
                na += 1
            yb, xb = y - zby, x - zbx
            if 0 <= yb < zb.shape[0] and 0 <= xb < zb.shape[1] and zb[yb, xb]:
                in_b[f] = True
                nb += 1
    seeds_a = np.empty(na, dtype=np.int64)
    init_a = np.empty(na)
    seeds_b = np.empty(nb, dtype=np.int64)
    init_b = np.empty(nb)
    ka = 0
    kb = 0
    for f in range(n):
        y = f // ww
        x = f - y * ww
        t = g[y, x] + h[y, x]
        if in_a[f] and t < np.inf:
            seeds_a[ka] = f
            init_a[ka] = g[y, x]
            ka += 1
        if in_b[f] and t < np.inf:
            seeds_b[kb] = f
            init_b[kb] = g[y, x]
            kb += 1
    return sub_cost, pot, seeds_a[:ka], init_a[:ka], in_b, seeds_b[:kb], init_b[:kb], in_a


def _contract_short(
    corrs: list[_Corr], regions: list[_Region], dist: Any, si: int, gi: int
) -> list[_Corr]:
    """Drop very short corridors: no longer than the junction disc of either end is wide.

    Such a corridor is part of one crossroads the skeleton happened to draw as two nodes
    (two close junctions, a stub between a junction and a split point): a route through it
    is the same passage as a route that ignores it, and counting it would make zig-zags
    through it separate sequences. Its two end regions become one (cells: both, plus the
    corridor's median); corridors that then start and end in the same region are dropped
    (a loop back to where it started is on no sequence). Shortest first; a merged region
    never grows wider than its widest disc, so chains of junctions do not fuse into one;
    start and goal are never joined.
    """
    parent = list(range(len(regions)))

    def root(r: int) -> int:
        while parent[r] != r:
            parent[r] = parent[parent[r]]
            r = parent[r]
        return r

    radius = [float(np.max(dist(reg.cells.reshape(-1, 2)), initial=0.0)) for reg in regions]
    cells_of = {r: [reg.cells.reshape(-1, 2)] for r, reg in enumerate(regions)}
    rad_of = dict(enumerate(radius))
    gone: set[int] = set()
    for k in sorted(range(len(corrs)), key=lambda k: (len(corrs[k].cells), k)):
        c = corrs[k]
        if len(c.cells) - 1 > min(radius[c.a], radius[c.b]) + 2.0:
            continue
        ra, rb = root(c.a), root(c.b)
        if ra == rb or {ra, rb} == {root(si), root(gi)}:
            continue
        merged = np.concatenate([*cells_of[ra], *cells_of[rb], c.cells])
        r = max(rad_of[ra], rad_of[rb])
        if np.ptp(merged, axis=0).max() > 2.0 * r + 4.0:
            continue
        if rb in (si, gi):  # the start and goal regions stay the roots of their groups
            ra, rb = rb, ra
        parent[rb] = ra
        cells_of[ra] = [merged]
        rad_of[ra] = r
        gone.add(k)
    if not gone:
        return corrs
    for r0, parts in cells_of.items():
        if root(r0) != r0 or len(parts) == 1 and parts[0] is regions[r0].cells:
            continue
        reg = regions[r0]
        reg.cells = np.unique(parts[0], axis=0)
        if reg.kind not in ("start", "goal"):
            d = dist(reg.cells)
            reg.rep = tuple(reg.cells[int(np.argmax(d))].tolist())
            reg.kind = "crossroad"
    out = []
    for k, c in enumerate(corrs):
        if k in gone:
            continue
        c.a, c.b = root(c.a), root(c.b)
        if c.a != c.b:
            out.append(c)
    return out


@dataclass
class _Zone:
    """An end region's junction disc: where routes switch from one corridor to the next."""

    y0: int
    x0: int
    mask: np.ndarray  # bool, the disc's bounding box from (x0, y0)

    def window(self, a: np.ndarray) -> np.ndarray:
        """The part of a map-sized array under the disc's bounding box."""
        return a[self.y0 : self.y0 + self.mask.shape[0], self.x0 : self.x0 + self.mask.shape[1]]


def _zones(
    regions: list[_Region],
    dist: Any,
    usable: np.ndarray,
    total: np.ndarray,
    si: int,
    gi: int,
    used: set[int] | None = None,
) -> tuple[np.ndarray, list[_Zone | None]]:
    """Each end region's zone and portal.

    The zone is the union of the maximal discs centred on the region's skeleton cells (radius:
    the distance to the region's border, + 2 cells). Where corridors meet, the discs touch the
    border between every pair of them, so a route that changes corridor there passes through
    the zone even when it cuts the corner; the Voronoi cells of a junction are much smaller
    and good paths often miss them. The portal is the zone's drivable cell with the lowest
    T = g + h (start and goal are their own portals); it only serves as the region's
    reference point (its cost to goal is the region's potential, :func:`_potentials`).
    """
    portals = np.array([reg.rep for reg in regions], dtype=np.int64).reshape(-1, 2)
    zones: list[_Zone | None] = []
    for r, reg in enumerate(regions):
        if used is not None and r not in used:
            zones.append(None)  # merged into another region, or on no corridor
            continue
        cells = reg.cells.reshape(-1, 2)
        y0, x0, mask = junction_zone(cells, dist(cells) + ZONE_MARGIN, usable)
        y1, x1 = y0 + mask.shape[0], x0 + mask.shape[1]
        zones.append(_Zone(y0, x0, mask))
        if r in (si, gi) or not mask.any():
            continue
        t = np.where(mask, total[y0:y1, x0:x1], np.inf)
        k = int(np.argmin(t))
        portals[r] = (x0 + k % t.shape[1], y0 + k // t.shape[1])
    for r, reg in enumerate(regions):
        reg.portal = (int(portals[r, 0]), int(portals[r, 1]))
    return portals, zones


def _potentials(
    corrs: list[_Corr],
    portals: np.ndarray,
    h: np.ndarray,
    scale: float,
    gi: int,
) -> np.ndarray:
    """Integer potential (plan units) of every end region: the cost to goal at its portal.

    A crossing A -> B costs max(0, P(A) - P(B) + regret): along a sequence the potentials
    telescope, so it costs the optimum plus its regrets, and more only where a crossing
    would otherwise be negative — an uphill step between overlapping junction discs, which
    is how a route zig-zags through tiny corridors that are really one passage.
    Where a regret could not be measured, the median's travel time stands in for the cost.
    """
    p0 = np.rint(h[portals[:, 1], portals[:, 0]] * scale)
    p0 = np.where(np.isfinite(p0), p0, 0).astype(np.int64)
    p0[gi] = 0
    for c in corrs:
        if c.regret is None:
            c.regret = max(0.0, c.median_cost - float(p0[c.a] - p0[c.b]) / scale)
        if c.regret_back is None:
            c.regret_back = max(0.0, c.median_cost - float(p0[c.b] - p0[c.a]) / scale)
    return p0


def _crossings(corrs: list[_Corr]) -> list[Crossing]:
    out = []
    for k, c in enumerate(corrs):
        out.append(Crossing(str(k), FORWARD, f"R{c.a}", f"R{c.b}", c.units))
        out.append(Crossing(str(k), BACKWARD, f"R{c.b}", f"R{c.a}", c.units_back))
    return out


def _count(
    corrs: list[_Corr],
    si: int,
    gi: int,
    margin_units: int,
    optimum_units: int | None = None,
    bound_units: int | None = None,
) -> tuple[SequenceCounts, int, int]:
    """Count the sequences; the bound is the optimum + margin in plan units.

    Sequence costs are >= the optimum by construction (telescoping potentials + regrets
    >= 0). Should the cheapest sequence still cost more than optimum + margin (a corridor
    graph that cannot represent the best grid paths), the bound becomes best + margin, so
    that the plan never comes out empty; ``best_cost_units`` shows when that happened.
    """
    cs = _crossings(corrs)
    s, g = f"R{si}", f"R{gi}"
    if bound_units is None:
        h = min_cost_to(cs, g)
        if s not in h:
            raise FilterplanError("internal error: the corridor graph does not join start and goal")
        best = h[s]
        fits = optimum_units is not None and best <= optimum_units + margin_units
        bound_units = (optimum_units if fits else best) + margin_units
    counts = count_sequences(cs, s, g, bound_units)
    if counts.best_cost is None:  # pragma: no cover
        raise FilterplanError("internal error: no corridor sequence within the bound")
    for k, c in enumerate(corrs):
        c.directions = [
            d for j, d in ((2 * k, FORWARD), (2 * k + 1, BACKWARD)) if counts.crossing_usage[j]
        ]
    return counts, counts.best_cost, bound_units


def _prune(corrs: list[_Corr], counts: SequenceCounts) -> tuple[list[_Corr], SequenceCounts]:
    """Drop corridors no sequence uses; counts are re-indexed for the corridors kept."""
    keep = [k for k, c in enumerate(corrs) if c.directions]
    if len(keep) == len(corrs):
        return corrs, counts
    # removing unused corridors changes no count: only the indices move
    new = {k: n for n, k in enumerate(keep)}

    def idx(i: int) -> int:
        k, d = divmod(i, 2)
        return 2 * new[k] + d

    usage = [0] * (2 * len(keep))
    for i, u in enumerate(counts.crossing_usage):
        if u:
            usage[idx(i)] = u
    conn = {(idx(a), idx(b)): u for (a, b), u in counts.connection_usage.items()}
    pruned = SequenceCounts(counts.total, counts.best_cost, usage, conn)
    return [corrs[k] for k in keep], pruned


def _merge_pass(
    corrs: list[_Corr],
    regions: list[_Region],
    h: np.ndarray,
    si: int,
    gi: int,
    grid: CostGrid,
    usable: np.ndarray,
) -> tuple[list[_Corr], dict[int, int], list[tuple[int, int, int, int]]] | None:
    """Merge end regions joining exactly two corridors, where the result stays monotonic.

    Returns the new corridors, the map from old to new crossing indices and, per merge, the
    crossing indices (c1 toward r, c2 away from r, c2 toward r, c1 away from r).
    """
    ends: dict[int, list[int]] = {}
    for k, c in enumerate(corrs):
        ends.setdefault(c.a, []).append(k)
        ends.setdefault(c.b, []).append(k)

    def hv(r: int) -> float:
        x, y = regions[r].rep
        return float(h[y, x])

    taken: set[int] = set()
    merged: list[_Corr] = []
    joins: list[tuple[int, int, int, int]] = []
    for r in sorted(ends):
        ks = ends[r]
        if r in (si, gi) or len(ks) != 2 or ks[0] == ks[1] or taken & set(ks):
            continue
        c1, c2 = corrs[ks[0]], corrs[ks[1]]
        far1 = c1.a if c1.b == r else c1.b
        far2 = c2.a if c2.b == r else c2.b
        if far1 in (far2, r) or far2 == r:
            continue
        if not (hv(far1) - hv(r)) * (hv(r) - hv(far2)) > 0:
            continue  # r is an extremum of the cost to goal: merging would undo the split
        p1 = c1.cells if c1.b == r else c1.cells[::-1]
        p2 = c2.cells if c2.a == r else c2.cells[::-1]
        # both pieces end on a cell of end region r, not always the same one
        bridge = _bridge(regions[r].cells, tuple(p1[-1]), tuple(p2[0]))
        if bridge is None:  # an end moved off the region's cells: join the gap by a detour
            joined = repair_median(grid, usable, np.concatenate([p1, p2]))
            if joined is None:
                continue
        else:
            joined = np.concatenate([p1[:-1], bridge, p2[1:]])
        m = _Corr(far1, far2, joined)
        f1 = c1.b == r  # c1 crossed forward (a -> b) on the way far1 -> r
        f2 = c2.a == r
        m.cost = (c1.cost if f1 else c1.cost_back) + (c2.cost if f2 else c2.cost_back)
        m.cost_back = (c1.cost_back if f1 else c1.cost) + (c2.cost_back if f2 else c2.cost)
        r1 = (c1.regret if f1 else c1.regret_back) or 0.0
        r2 = (c2.regret if f2 else c2.regret_back) or 0.0
        b1 = (c1.regret_back if f1 else c1.regret) or 0.0
        b2 = (c2.regret_back if f2 else c2.regret) or 0.0
        m.regret, m.regret_back = r1 + r2, b1 + b2
        m.median_cost = c1.median_cost + c2.median_cost
        m.length = c1.length + c2.length
        m.units = (c1.units if f1 else c1.units_back) + (c2.units if f2 else c2.units_back)
        m.units_back = (c1.units_back if f1 else c1.units) + (c2.units_back if f2 else c2.units)
        taken.update(ks)
        merged.append(m)
        # crossing indices (2k: a -> b, 2k+1: b -> a) of c1, c2 and how they map onto m
        toward1, away1 = 2 * ks[0] + (0 if f1 else 1), 2 * ks[0] + (1 if f1 else 0)
        away2, toward2 = 2 * ks[1] + (0 if f2 else 1), 2 * ks[1] + (1 if f2 else 0)
        joins.append((toward1, away2, toward2, away1))
    if not merged:
        return None
    # merges in one pass touch disjoint corridors, so they are independent of each other
    kept = [k for k in range(len(corrs)) if k not in taken]
    remap: dict[int, int] = {}
    for n, k in enumerate(kept):
        remap[2 * k], remap[2 * k + 1] = 2 * n, 2 * n + 1
    for n, (t1, a2, t2, a1) in enumerate(joins, start=len(kept)):
        remap[t1] = remap[a2] = 2 * n  # far1 -> r -> far2 is m forward
        remap[t2] = remap[a1] = 2 * n + 1
    return [corrs[k] for k in kept] + merged, remap, joins


def _reindex(
    counts: SequenceCounts, remap: dict[int, int], joins: list, corrs: list[_Corr]
) -> SequenceCounts | None:
    """The counts after a merge pass, without counting again (None if they do not carry over).

    Every sequence reaching a merged region through one of its two corridors leaves through
    the other (it cannot go back), so the merged corridor's usage is either part's, the
    connections inside the merged regions vanish and the others are renamed.
    """
    old = counts.crossing_usage
    for t1, a2, t2, a1 in joins:
        if old[t1] != old[a2] or old[t2] != old[a1]:  # pragma: no cover - see docstring
            return None
    usage = [0] * (2 * len(corrs))
    for i, u in enumerate(old):
        if u and i in remap:
            usage[remap[i]] = u
    inside = {(t1, a2) for t1, a2, _, _ in joins} | {(t2, a1) for _, _, t2, a1 in joins}
    conn: dict[tuple[int, int], int] = {}
    for (i1, i2), u in counts.connection_usage.items():
        if (i1, i2) not in inside:
            key = (remap[i1], remap[i2])
            conn[key] = conn.get(key, 0) + u
    for k, c in enumerate(corrs):
        c.directions = [d for j, d in ((2 * k, FORWARD), (2 * k + 1, BACKWARD)) if usage[j]]
    return SequenceCounts(counts.total, counts.best_cost, usage, conn)


def _bridge(cells: np.ndarray, a: tuple, b: tuple) -> np.ndarray | None:
    """Shortest 8-connected chain of an end region's cells from cell a to cell b."""
    a = (int(a[0]), int(a[1]))
    b = (int(b[0]), int(b[1]))
    if a == b:
        return np.asarray([a], dtype=np.int64)
    inside = {(int(x), int(y)) for x, y in cells.tolist()} | {a, b}
    prev = {a: None}
    queue = [a]
    for cur in queue:
        if cur == b:
            break
        x, y = cur
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                nxt = (x + dx, y + dy)
                if nxt in inside and nxt not in prev:
                    prev[nxt] = cur
                    queue.append(nxt)
    if b not in prev:
        return None
    chain = [b]
    while prev[chain[-1]] is not None:
        chain.append(prev[chain[-1]])
    return np.asarray(chain[::-1], dtype=np.int64)


def _finish(
    grid: CostGrid,
    reg: NavigationRegion,
    start: tuple[int, int],
    goal: tuple[int, int],
    regions: list[_Region],
    corrs: list[_Corr],
    best_units: int,
    bound_units: int,
    scale: float,
    options: dict[str, Any],
    skel: np.ndarray,
    counts: SequenceCounts,
    dist: Any,
    near: np.ndarray | None = None,
    si: int = 0,
    gi: int = 0,
) -> PlanningResult:
    h = reg.to_goal

    def hv(r: int) -> float:
        x, y = regions[r].rep
        v = float(h[y, x])
        return v if math.isfinite(v) else float(reg.bound)

    # orient every corridor: entry = the end with the higher cost to goal
    oriented = []
    for k, c in enumerate(corrs):
        flip = hv(c.b) > hv(c.a)
        dirs = c.directions
        if flip:
            oriented.append((k, c.b, c.a, c.cells[::-1], [-d for d in dirs]))
        else:
            oriented.append((k, c.a, c.b, c.cells, list(dirs)))
    used = sorted({r for _, a, b, _, _ in oriented for r in (a, b)} | {si, gi})
    others = sorted(
        (r for r in used if r not in (si, gi)), key=lambda r: (-hv(r), regions[r].rep[::-1])
    )
    rid = {si: "rstart", gi: "rgoal"}
    for n, r in enumerate(others, start=1):
        rid[r] = f"r{n}"
    order = sorted(oriented, key=lambda o: (-hv(o[1]), -hv(o[2]), tuple(o[3][0]), tuple(o[3][-1])))
    cid = {o[0]: f"c{n}" for n, o in enumerate(order, start=1)}

    # cells of each corridor: region cells nearest to its median (a discrete Voronoi partition)
    if near is None:
        corridor_of_cell = np.full(grid.shape, -1, dtype=np.int32)
    else:
        corridor_of_cell = voronoi_partition(near, [o[3] for o in order], reg.mask, skel)
    for n, o in enumerate(order):  # a median's own cells always belong to its corridor
        corridor_of_cell[o[3][:, 1], o[3][:, 0]] = n
    unknown = grid.unknown_mask
    names = grid.class_table.names() if grid.class_table is not None else None
    flat_lab = corridor_of_cell.ravel()
    inside = flat_lab >= 0
    area = np.bincount(flat_lab[inside], minlength=len(order))
    unk = np.bincount(flat_lab[inside], weights=unknown.ravel()[inside], minlength=len(order))
    shares: dict[int, dict[str, float]] = {}
    if names is not None and grid.classes is not None and order:
        values, cls = np.unique(grid.classes.ravel()[inside], return_inverse=True)
        key = flat_lab[inside].astype(np.int64) * len(values) + cls
        keys, cnt = np.unique(key, return_counts=True)
        for kk, cn in zip(keys.tolist(), cnt.tolist(), strict=True):
            n, ci = divmod(kk, len(values))
            name = names.get(int(values[ci]), str(values[ci]))
            d = shares.setdefault(n, {})
            d[name] = d.get(name, 0.0) + cn / float(area[n])

    total = counts.total
    usage_of = {}
    for j, u in enumerate(counts.crossing_usage):
        k, d = divmod(j, 2)
        usage_of[(k, FORWARD if d == 0 else BACKWARD)] = u
    # direction as seen in the final, oriented corridor
    flip_of = {k: (hv(corrs[k].b) > hv(corrs[k].a)) for k, *_ in order}
    corridors: list[Corridor] = []
    for n, (k, a, b, cells, dirs) in enumerate(order):
        world = grid.cell_to_world(cells)
        width = width_profile(dist, cells, grid.resolution)
        left, right = boundaries(world, width)
        terrain = shares.get(n, {})
        if not terrain and names is not None and grid.classes is not None:
            # a tiny corridor whose every cell is shared with its neighbours: use its median
            vals, cnt = np.unique(grid.classes[cells[:, 1], cells[:, 0]], return_counts=True)
            terrain = {
                names.get(int(v), str(v)): c / len(cells) for v, c in zip(vals, cnt, strict=True)
            }
        c = corrs[k]
        red = sum(usage_of.get((k, d), 0) for d in (FORWARD, BACKWARD))
        corridors.append(
            Corridor(
                id=cid[k],
                entry=rid[a],
                exit=rid[b],
                median=[tuple(p) for p in cells.tolist()],
                median_world=[tuple(p) for p in world.tolist()],
                left=[tuple(p) for p in left.tolist()],
                right=[tuple(p) for p in right.tolist()],
                width=width.tolist(),
                length=c.length,
                cost=c.cost_back if flip_of[k] else c.cost,
                backward_cost=c.cost if flip_of[k] else c.cost_back,
                regret=float((c.regret_back if flip_of[k] else c.regret) or 0.0),
                backward_regret=float((c.regret if flip_of[k] else c.regret_back) or 0.0),
                median_cost=c.median_cost,
                cost_units=c.units_back if flip_of[k] else c.units,
                backward_cost_units=c.units if flip_of[k] else c.units_back,
                cost_to_goal_entry=hv(a),
                cost_to_goal_exit=hv(b),
                directions=sorted(dirs, reverse=True),
                min_width=float(width.min()),
                mean_width=float(width.mean()),
                unknown_fraction=float(unk[n] / area[n])
                if area[n]
                else float(unknown[cells[:, 1], cells[:, 0]].mean()),
                terrain=dict(sorted(terrain.items())),
                redundancy=int(red),
                critical=bool(total and red == total),
            )
        )
    by_k = {k: corridors[n] for n, (k, *_rest) in enumerate(order)}
    connections = []
    for (i1, i2), u in sorted(counts.connection_usage.items()):
        k1, d1 = divmod(i1, 2)
        k2, d2 = divmod(i2, 2)
        dir1 = (FORWARD if d1 == 0 else BACKWARD) * (-1 if flip_of[k1] else 1)
        dir2 = (FORWARD if d2 == 0 else BACKWARD) * (-1 if flip_of[k2] else 1)
        c1, c2 = by_k[k1], by_k[k2]
        connections.append(
            Connection(
                region=c1.ends(dir1)[1],
                from_corridor=c1.id,
                from_direction=dir1,
                to_corridor=c2.id,
                to_direction=dir2,
                usage=int(u),
                turn_angle=_turn_angle(c1, dir1, c2, dir2),
            )
        )
    connections.sort(key=lambda k: (k.region, k.from_corridor, k.to_corridor))
    end_regions = []
    for r in used:
        x, y = regions[r].rep
        touching = sorted(
            {c.id for c in corridors if rid[r] in (c.entry, c.exit)}, key=lambda s: int(s[1:])
        )
        kind = regions[r].kind
        if kind == "crossroad" and len(touching) <= 1:
            kind = "dead_end"
        end_regions.append(
            EndRegion(
                id=rid[r],
                kind=kind,
                cell=(int(x), int(y)),
                world=tuple(grid.cell_to_world((x, y)).tolist()),
                cells=[tuple(p) for p in regions[r].cells.tolist()],
                portal=regions[r].portal or (int(x), int(y)),
                cost_to_goal=hv(r),
                corridors=touching,
            )
        )
    end_regions.sort(key=lambda e: (e.id != "rstart", e.id != "rgoal", len(e.id), e.id))
    corridors.sort(key=lambda c: int(c.id[1:]))
    plan = CorridorPlan(
        map=MapInfo(
            name=grid.name,
            width=grid.width,
            height=grid.height,
            resolution=grid.resolution,
            origin=grid.origin,
            yaw=grid.yaw,
            crs=grid.crs,
        ),
        start=start,
        goal=goal,
        start_region=rid.get(si, "rstart") if start != goal else "rstart",
        goal_region=rid.get(gi, "rgoal") if start != goal else "rstart",
        margin=str(reg.margin),
        margin_s=reg.margin_s,
        optimal_cost=reg.optimal,
        bound=reg.bound,
        cost_scale=float(scale),
        best_cost_units=int(best_units),
        sequence_bound_units=int(bound_units),
        num_sequences=int(total),
        corridors=corridors,
        end_regions=end_regions,
        connections=connections,
        region_rle=rle_encode(reg.mask),
        options=options,
    )
    return PlanningResult(plan=plan, region=reg, skeleton=skel, corridor_of_cell=corridor_of_cell)


def _turn_angle(c1: Corridor, d1: int, c2: Corridor, d2: int) -> float:
    """Angle (degrees) between the direction of arrival and the direction of departure."""
    p1 = np.asarray(c1.median_world if d1 == FORWARD else c1.median_world[::-1])
    p2 = np.asarray(c2.median_world if d2 == FORWARD else c2.median_world[::-1])
    k1 = max(0, len(p1) - 6)
    k2 = min(len(p2) - 1, 5)
    v1 = p1[-1] - p1[k1]
    v2 = p2[k2] - p2[0]
    n1, n2 = np.linalg.norm(v1), np.linalg.norm(v2)
    if n1 == 0 or n2 == 0:
        return 0.0
    cos = float(np.clip(np.dot(v1, v2) / (n1 * n2), -1.0, 1.0))
    return round(math.degrees(math.acos(cos)), 6)
