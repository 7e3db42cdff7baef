"""The last stage: the corridor plan model from the planner's drafts.

Corridors are oriented (entry = the end with the higher cost to goal) and named (``c1..cN`` by
decreasing cost to goal at the entry, end regions ``rstart``, ``rgoal``, ``r1..rM``), annotated
(widths, terrain shares, unknown fraction, redundancy), and written with their connections and
the cell partition into a :class:`~filterplan.corridors.model.CorridorPlan`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from filterplan.corridors.cuts import Cuts
from filterplan.corridors.enumeration import SequenceCounts
from filterplan.corridors.geometry import boundaries, width_profile
from filterplan.corridors.model import (
    BACKWARD,
    FORWARD,
    Connection,
    Corridor,
    CorridorPlan,
    EndRegion,
    MapInfo,
    RouteChoiceInfo,
    labels_encode,
    rle_encode,
)
from filterplan.corridors.partition import voronoi_partition
from filterplan.corridors.region import NavigationRegion
from filterplan.corridors.significance import RouteChoices
from filterplan.corridors.simplify import Counted, directions
from filterplan.corridors.skeleton import SkeletonDistance
from filterplan.corridors.topology import Topology
from filterplan.maps.grid import CostGrid

__all__ = ["Oriented", "orient", "assemble", "trivial_plan"]


@dataclass(frozen=True)
class Oriented:
    """A corridor of the drafts, oriented: ``k`` its draft index, ``flip`` if b -> a is entry."""

    k: int
    entry: int
    exit: int
    cells: np.ndarray
    flip: bool


def orient(topo: Topology, hv) -> list[Oriented]:
    """Corridors with entry = the end of higher cost to goal, in naming order (c1, c2, ...)."""
    out = []
    for k, c in enumerate(topo.corridors):
        flip = hv(c.b) > hv(c.a)
        if flip:
            out.append(Oriented(k, c.b, c.a, c.cells[::-1], True))
        else:
            out.append(Oriented(k, c.a, c.b, c.cells, False))
    key = lambda o: (-hv(o.entry), -hv(o.exit), tuple(o.cells[0]), tuple(o.cells[-1]))  # noqa: E731
    return sorted(out, key=key)


def _region_ids(topo: Topology, order: list[Oriented], hv) -> dict[int, str]:
    si, gi = topo.start, topo.goal
    used = {r for o in order for r in (o.entry, o.exit)} | {si, gi}
    others = sorted(
        (r for r in used if r not in (si, gi)), key=lambda r: (-hv(r), topo.regions[r].rep[::-1])
    )
    rid = {si: "rstart", gi: "rgoal"}
    for n, r in enumerate(others, start=1):
        rid[r] = f"r{n}"
    return rid


def _shares(grid: CostGrid, labels: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, dict]:
    """Per corridor label: cell count, unknown cells, and terrain class shares."""
    flat = labels.ravel()
    inside = flat >= 0
    area = np.bincount(flat[inside], minlength=n)
    unk = np.bincount(flat[inside], weights=grid.unknown_mask.ravel()[inside], minlength=n)
    shares: dict[int, dict[str, float]] = {}
    names = grid.class_table.names() if grid.class_table is not None else None
    if names is not None and grid.classes is not None and n:
        values, cls = np.unique(grid.classes.ravel()[inside], return_inverse=True)
        keys, cnt = np.unique(flat[inside].astype(np.int64) * len(values) + cls, return_counts=True)
        for kk, cn in zip(keys.tolist(), cnt.tolist(), strict=True):
            m, ci = divmod(kk, len(values))
            name = names.get(int(values[ci]), str(values[ci]))
            d = shares.setdefault(m, {})
            d[name] = d.get(name, 0.0) + cn / float(area[m])
    return area, unk, shares


def _median_terrain(grid: CostGrid, cells: np.ndarray) -> dict[str, float]:
    """Terrain shares along a median (a tiny corridor whose every cell is shared)."""
    if grid.class_table is None or grid.classes is None:
        return {}
    names = grid.class_table.names()
    vals, cnt = np.unique(grid.classes[cells[:, 1], cells[:, 0]], return_counts=True)
    return {names.get(int(v), str(v)): c / len(cells) for v, c in zip(vals, cnt, strict=True)}


@dataclass(frozen=True)
class _Context:
    """What every corridor's record is read from."""

    grid: CostGrid
    counted: Counted
    rid: dict[int, str]
    dist: SkeletonDistance
    hv: Callable[[int], float]
    scale: float
    area: np.ndarray
    unknown: np.ndarray
    shares: dict[int, dict[str, float]]


def _corridor(ctx: _Context, o: Oriented, n: int) -> Corridor:
    """The n-th corridor's record (0-based; its id is c{n+1})."""
    grid, draft = ctx.grid, ctx.counted.topo.corridors[o.k]
    w, counts = ctx.counted.costs[o.k], ctx.counted.counts
    world = grid.cell_to_world(o.cells)
    width = width_profile(ctx.dist, o.cells, grid.resolution)
    left, right = boundaries(world, width)
    fwd = (w.units_back, w.regret_back) if o.flip else (w.units, w.regret)
    back = (w.units, w.regret) if o.flip else (w.units_back, w.regret_back)
    usage = counts.crossing_usage[2 * o.k] + counts.crossing_usage[2 * o.k + 1]
    area = int(ctx.area[n])
    terrain = ctx.shares.get(n) or _median_terrain(grid, o.cells)
    return Corridor(
        id=f"c{n + 1}",
        entry=ctx.rid[o.entry],
        exit=ctx.rid[o.exit],
        median=[tuple(p) for p in o.cells.tolist()],
        median_world=[tuple(p) for p in world.tolist()],
        left=[tuple(p) for p in left.tolist()],
        right=[tuple(p) for p in right.tolist()],
        width=width.tolist(),
        length=draft.length,
        cost=fwd[0] / ctx.scale,
        backward_cost=back[0] / ctx.scale,
        regret=float(fwd[1]),
        backward_regret=float(back[1]),
        median_cost=draft.median_cost,
        cost_units=int(fwd[0]),
        backward_cost_units=int(back[0]),
        cost_to_goal_entry=ctx.hv(o.entry),
        cost_to_goal_exit=ctx.hv(o.exit),
        directions=sorted([-d if o.flip else d for d in directions(counts, o.k)], reverse=True),
        min_width=float(width.min()),
        mean_width=float(width.mean()),
        unknown_fraction=float(ctx.unknown[n] / area)
        if area
        else float(grid.unknown_mask[o.cells[:, 1], o.cells[:, 0]].mean()),
        terrain=dict(sorted(terrain.items())),
        redundancy=int(usage),
        critical=bool(counts.total and usage == counts.total),
    )


def _connections(counts: SequenceCounts, by_k: dict[int, Corridor], flip: dict[int, bool]):
    out = []
    for (i1, i2), u in sorted(counts.connection_usage.items()):
        k1, d1 = divmod(i1, 2)
        k2, d2 = divmod(i2, 2)
        dir1 = (FORWARD if d1 == 0 else BACKWARD) * (-1 if flip[k1] else 1)
        dir2 = (FORWARD if d2 == 0 else BACKWARD) * (-1 if flip[k2] else 1)
        c1, c2 = by_k[k1], by_k[k2]
        turn = _turn_angle(c1, dir1, c2, dir2)
        out.append(Connection.chaining(c1, dir1, c2, dir2, usage=u, turn_angle=turn))
    return sorted(out, key=lambda k: (k.region, k.from_corridor, k.to_corridor))


def _end_regions(grid, topo: Topology, rid, corridors: list[Corridor], portals, hv):
    out = []
    for r, name in rid.items():
        reg = topo.regions[r]
        x, y = reg.rep
        touching = sorted(
            {c.id for c in corridors if name in (c.entry, c.exit)}, key=lambda s: int(s[1:])
        )
        kind = reg.kind
        if kind == "crossroad" and len(touching) <= 1:
            kind = "dead_end"
        px, py = (int(portals[r][0]), int(portals[r][1])) if portals is not None else (x, y)
        out.append(
            EndRegion(
                id=name,
                kind=kind,
                cell=(int(x), int(y)),
                world=tuple(grid.cell_to_world((x, y)).tolist()),
                cells=[tuple(p) for p in reg.cells.tolist()],
                portal=(px, py),
                cost_to_goal=hv(r),
                corridors=touching,
            )
        )
    return sorted(out, key=lambda e: (e.id != "rstart", e.id != "rgoal", len(e.id), e.id))


def _map_info(grid: CostGrid) -> MapInfo:
    return MapInfo(
        name=grid.name,
        width=grid.width,
        height=grid.height,
        resolution=grid.resolution,
        origin=grid.origin,
        yaw=grid.yaw,
        crs=grid.crs,
    )


def assemble(
    grid: CostGrid,
    reg: NavigationRegion,
    start: tuple[int, int],
    goal: tuple[int, int],
    counted: Counted,
    portals: np.ndarray,
    skel: np.ndarray,
    near: np.ndarray,
    dist: SkeletonDistance,
    choices: RouteChoices,
    cuts: Cuts,
    scale: float,
    options: dict,
) -> tuple[CorridorPlan, np.ndarray]:
    """The plan and its cell partition (index into ``plan.corridors``, -1 outside)."""
    topo, counts = counted.topo, counted.counts

    def hv(r: int) -> float:
        x, y = topo.regions[r].rep
        v = float(reg.to_goal[y, x])
        return v if math.isfinite(v) else float(reg.bound)

    order = orient(topo, hv)
    rid = _region_ids(topo, order, hv)
    partition = voronoi_partition(near, [o.cells for o in order], choices.mask, skel)
    for n, o in enumerate(order):  # a median's own cells always belong to its corridor
        partition[o.cells[:, 1], o.cells[:, 0]] = n
    area, unk, shares = _shares(grid, partition, len(order))
    ctx = _Context(grid, counted, rid, dist, hv, scale, area, unk, shares)
    corridors = [_corridor(ctx, o, n) for n, o in enumerate(order)]
    by_k = {o.k: c for o, c in zip(order, corridors, strict=True)}
    flip = {o.k: o.flip for o in order}
    plan = CorridorPlan(
        map=_map_info(grid),
        start=start,
        goal=goal,
        start_region="rstart",
        goal_region="rgoal",
        margin=str(reg.margin),
        margin_s=reg.margin_s,
        optimal_cost=reg.optimal,
        bound=reg.bound,
        cost_scale=float(scale),
        best_cost_units=int(counted.best_units),
        sequence_bound_units=int(counted.bound_units),
        num_sequences=int(counts.total),
        corridors=corridors,
        end_regions=_end_regions(grid, topo, rid, corridors, portals, hv),
        connections=_connections(counts, by_k, flip),
        region_rle=rle_encode(reg.mask),
        corridor_cells=labels_encode(partition),
        cuts=labels_encode(_final_cuts(cuts.own, topo, order)),
        cut_stubs=labels_encode(_final_cuts(cuts.stubs, topo, order)),
        route_choices=_choice_info(choices, grid.resolution),
        options=options,
    )
    return plan, partition


def _final_cuts(cut: np.ndarray, topo: Topology, order: list[Oriented]) -> np.ndarray:
    """Cross-cuts relabelled: the plan's corridor index, or len(corridors) for a corridor
    that no sequence uses (its cut always blocks)."""
    top = max([int(cut.max()) if cut.size else -1] + [p for c in topo.corridors for p in c.pieces])
    lut = np.full(top + 2, len(order), dtype=np.int32)
    lut[-1] = -1  # index -1 (no cut) reads the last entry
    for n, o in enumerate(order):
        for piece in topo.corridors[o.k].pieces:
            lut[piece] = n
    return lut[cut]


def _choice_info(choices: RouteChoices, resolution: float) -> RouteChoiceInfo:
    return RouteChoiceInfo(
        holes=choices.holes,
        kept=choices.kept,
        mean_width=choices.mean_width * resolution,
        threshold=choices.threshold * resolution,
    )


def trivial_plan(
    grid: CostGrid, reg: NavigationRegion, start: tuple[int, int], scale: float, options: dict
) -> CorridorPlan:
    """start == goal: one empty sequence, no corridor."""
    cell = (int(start[0]), int(start[1]))
    region = EndRegion(
        id="rstart",
        kind="start",
        cell=cell,
        world=tuple(grid.cell_to_world(cell).tolist()),
        cells=[cell],
        portal=cell,
        cost_to_goal=0.0,
        corridors=[],
    )
    return CorridorPlan(
        map=_map_info(grid),
        start=cell,
        goal=cell,
        start_region="rstart",
        goal_region="rstart",
        margin=str(reg.margin),
        margin_s=reg.margin_s,
        optimal_cost=reg.optimal,
        bound=reg.bound,
        cost_scale=float(scale),
        best_cost_units=0,
        sequence_bound_units=0,
        num_sequences=1,
        corridors=[],
        end_regions=[region],
        connections=[],
        region_rle=rle_encode(reg.mask),
        corridor_cells=labels_encode(np.full(grid.shape, -1, dtype=np.int32)),
        cuts=labels_encode(np.full(grid.shape, -1, dtype=np.int32)),
        route_choices=RouteChoiceInfo(holes=0, kept=0, mean_width=0.0, threshold=0.0),
        options=options,
    )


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
