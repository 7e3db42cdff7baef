"""The corridor update operator: a plan re-costed for cells now known to be blocked.

The paper names it and leaves it open. Here it keeps the plan's topology (end regions,
corridors, their cells and cross-cuts), its region and its absolute cost bound, and does again
only what a blockage can change: the two navigation functions inside the region (two bounded
sweeps), the corridors' through costs at their cuts and regrets, the crossing costs and the
count. A corridor is kept while a way round the blockage remains inside it (its cost rises)
and dropped when the blockage cuts it (no path steps across its cut) or when no sequence
through it stays within the bound. A blockage never becomes a new choice: it is an obstacle
inside a corridor, its route goes round it.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from filterplan.corridors.costs import crossing_costs, crossing_regrets
from filterplan.corridors.simplify import Counted, directions, prune
from filterplan.corridors.topology import CorridorDraft, RegionDraft, Topology
from filterplan.errors import InputError, NoPathError
from filterplan.maps.grid import CostGrid

if TYPE_CHECKING:
    from filterplan.corridors.model import Corridor, CorridorPlan

__all__ = ["update_plan", "renamed", "plan_topology", "recounted"]


def plan_topology(plan: CorridorPlan) -> tuple[Topology, dict[str, int]]:
    """The plan's end regions and corridors as drafts (region index by id)."""
    ids = {r.id: n for n, r in enumerate(plan.end_regions)}
    regions = [
        RegionDraft(
            np.asarray(r.cells, dtype=np.int64).reshape(-1, 2), r.kind, (r.cell[0], r.cell[1])
        )
        for r in plan.end_regions
    ]
    corrs = [
        CorridorDraft(
            ids[c.entry],
            ids[c.exit],
            np.asarray(c.median, dtype=np.int64).reshape(-1, 2),
            c.median_cost,
            c.length,
            (k,),
        )
        for k, c in enumerate(plan.corridors)
    ]
    return Topology(regions, corrs, ids[plan.start_region], ids[plan.goal_region]), ids


def _blocked_grid(plan: CorridorPlan, blocked: np.ndarray, grid: CostGrid) -> np.ndarray:
    """The grid's costs with the blocked cells and everything outside the region at +inf."""
    if not isinstance(grid, CostGrid):
        raise InputError(f"grid must be a CostGrid, got {type(grid).__name__}")
    shape = (plan.map.height, plan.map.width)
    if grid.shape != shape:
        raise InputError(f"grid has shape {grid.shape}, the plan was made on {shape}")
    mask = np.asarray(blocked)
    if mask.shape != shape or mask.dtype != bool:
        raise InputError(f"blocked must be a boolean array of shape {shape}")
    return np.where(plan.region_mask() & ~mask, grid.cost, np.inf)


def update_plan(plan: CorridorPlan, blocked: np.ndarray, grid: CostGrid) -> CorridorPlan:
    """The plan with ``blocked`` cells (bool (H, W)) as obstacles, its bound and region kept.

    NoPathError when no sequence stays within the bound (replan with a larger margin).

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> cost = np.ones((40, 60))
    >>> cost[12:28, 25:35] = np.inf                  # a block: one way north, one south
    >>> grid = CostGrid(cost)
    >>> plan = plan_corridors(grid, (2, 20), (57, 20), "30%")
    >>> from filterplan.corridors import update_plan
    >>> blocked = np.zeros(grid.shape, bool)
    >>> blocked[:12, 30] = True                      # the northern way turns out blocked
    >>> later = update_plan(plan, blocked, grid)
    >>> later.num_sequences
    1
    """
    from filterplan.navigation import navigation_function

    cost = _blocked_grid(plan, blocked, grid)
    if plan.start == plan.goal or not plan.corridors:
        return plan
    inner = CostGrid(cost, resolution=grid.resolution)
    try:
        h = navigation_function(inner, plan.goal, bound=plan.bound)
        g = navigation_function(inner, plan.start, bound=plan.bound)
    except InputError as exc:  # start or goal itself blocked
        raise NoPathError(f"after the blockage: {exc}") from None
    optimal = float(h[plan.start[1], plan.start[0]])
    if not math.isfinite(optimal):
        raise NoPathError("the blockage leaves no way to the goal inside the plan's region")
    usable = np.isfinite(cost) & np.isfinite(g) & np.isfinite(h)
    topo, _ = plan_topology(plan)
    from filterplan.corridors.parts import labels_decode

    shape = (plan.map.height, plan.map.width)
    part = plan.corridor_partition()
    cut = labels_decode(plan.cuts, shape)
    regrets = crossing_regrets(
        inner, usable, part, cut, topo, g, h, optimal, max(plan.bound - optimal, 0.0)
    )
    never = plan.bound - optimal + 1.0
    for k in _cut_by(blocked, part, usable, topo):
        regrets[k] = (never, never)
    portals = np.array([r.rep for r in topo.regions], dtype=np.int64).reshape(-1, 2)
    margin_units = int((plan.bound - optimal) * plan.cost_scale)
    costs, pot = crossing_costs(topo, regrets, portals, h, plan.cost_scale, margin_units)
    return recounted(plan, topo, costs, h, optimal)


def _cut_by(blocked, part, usable, topo: Topology) -> list[int]:
    """Corridors whose two ends the blockage disconnects inside their own cells.

    The through costs cannot see it alone: the cost from the start may reach a corridor's
    cut from behind, round another corridor, and a sequence never does that.
    """
    from scipy import ndimage

    touched = np.unique(part[np.asarray(blocked) & (part >= 0)])
    out = []
    for k in touched.tolist():
        c = topo.corridors[k]
        box = ndimage.find_objects((part == k).astype(np.int8))[0]
        band = (part[box] == k) & usable[box]
        lab, _ = ndimage.label(band)  # 4-connected: a diagonal squeeze is no way round
        y0, x0 = box[0].start, box[1].start
        ends = [
            _end_label(lab, part[box] == k, (p[1] - y0, p[0] - x0))
            for p in (c.cells[0], c.cells[-1])
        ]
        if ends[0] == 0 or ends[0] != ends[1]:
            out.append(k)
    return out


def _end_label(lab: np.ndarray, own: np.ndarray, end: tuple[int, int]) -> int:
    """The component label at a corridor's end (row, col in the box): a median may end in its
    end region, outside the corridor's own cells and even outside their box, so its nearest own
    cell counts; when that one is blocked, the nearest own cell still passable."""
    for cells in (np.argwhere(own), np.argwhere(lab > 0)):
        if not len(cells):
            return 0
        k = int(np.argmin(((cells - np.asarray(end)) ** 2).sum(axis=1)))
        v = int(lab[cells[k, 0], cells[k, 1]])
        if v:
            return v
    return 0


def recounted(plan, topo, costs, h, optimal, bound_units: int | None = None) -> CorridorPlan:
    """The plan with new crossing costs: counted within ``bound_units`` (default the plan's
    own bound), what no sequence uses dropped, corridors renamed c1..cN in their order."""
    from filterplan.corridors.enumeration import count_sequences, min_cost_to
    from filterplan.corridors.simplify import _crossings

    bound = plan.sequence_bound_units if bound_units is None else int(bound_units)
    cs = _crossings(costs, topo.corridors)
    s, t = f"R{topo.start}", f"R{topo.goal}"
    best = min_cost_to(cs, t).get(s)
    if best is None or best > bound:
        raise NoPathError("after the blockage no corridor sequence stays within the plan's bound")
    counts = count_sequences(cs, s, t, bound)
    # a least-cost sequence within the bound exists (best above), so the count found one
    assert counts.best_cost is not None
    counted = prune(Counted(topo, costs, counts, int(counts.best_cost), bound))
    kept = [c.pieces[0] for c in counted.topo.corridors]
    out = _rewritten(plan, counted, kept, h, optimal)
    return (
        out
        if bound == plan.sequence_bound_units
        else out.model_copy(update={"sequence_bound_units": bound})
    )


def _rewritten(plan, counted: Counted, kept: list[int], h, optimal) -> CorridorPlan:
    from filterplan.corridors.parts import Connection, labels_decode, labels_encode

    scale = plan.cost_scale
    total = counted.counts.total
    assert counted.counts.best_cost is not None  # recounted's count found a sequence
    old = plan.corridors

    def hv(cell) -> float:
        v = float(h[cell[1], cell[0]])
        return v if math.isfinite(v) else float(plan.bound)

    corridors: list[Corridor] = []
    for n, k in enumerate(kept):
        c, w = old[k], counted.costs[n]
        use = counted.counts.crossing_usage[2 * n] + counted.counts.crossing_usage[2 * n + 1]
        corridors.append(
            c.model_copy(
                update={
                    "id": f"c{n + 1}",
                    "cost": w.units / scale,
                    "backward_cost": w.units_back / scale,
                    "regret": float(w.regret),
                    "backward_regret": float(w.regret_back),
                    "cost_units": int(w.units),
                    "backward_cost_units": int(w.units_back),
                    "cost_to_goal_entry": hv(c.median[0]),
                    "cost_to_goal_exit": hv(c.median[-1]),
                    "directions": sorted(directions(counted.counts, n), reverse=True),
                    "redundancy": int(use),
                    "critical": bool(total and use == total),
                }
            )
        )
    rename = {old[k].id: corridors[n].id for n, k in enumerate(kept)}
    conns = []
    for (i1, i2), u in sorted(counted.counts.connection_usage.items()):
        (k1, d1), (k2, d2) = divmod(i1, 2), divmod(i2, 2)
        c1, c2 = corridors[k1], corridors[k2]
        dir1, dir2 = (1 if d1 == 0 else -1), (1 if d2 == 0 else -1)
        turn = next(
            (
                x.turn_angle
                for x in plan.connections
                if rename.get(x.from_corridor) == c1.id and rename.get(x.to_corridor) == c2.id
            ),
            0.0,
        )
        conns.append(
            Connection(
                region=c1.ends(dir1)[1],
                from_corridor=c1.id,
                from_direction=dir1,
                to_corridor=c2.id,
                to_direction=dir2,
                usage=int(u),
                turn_angle=turn,
            )
        )
    used = {r for c in corridors for r in (c.entry, c.exit)} | {plan.start_region, plan.goal_region}
    regions = [
        r.model_copy(
            update={
                "corridors": sorted(
                    (c.id for c in corridors if r.id in (c.entry, c.exit)), key=lambda x: int(x[1:])
                ),
                "cost_to_goal": hv(r.cell),
            }
        )
        for r in plan.end_regions
        if r.id in used
    ]
    shape = (plan.map.height, plan.map.width)
    lut = np.full(len(old) + 2, len(corridors), dtype=np.int32)  # dropped: its cut blocks
    lut[-1] = -1
    lut[kept] = np.arange(len(kept), dtype=np.int32)
    part_lut = np.full(len(old) + 1, -1, dtype=np.int32)
    part_lut[kept] = np.arange(len(kept), dtype=np.int32)
    return plan.model_copy(
        update={
            "optimal_cost": optimal,
            "margin_s": max(plan.bound - optimal, 0.0),
            "best_cost_units": int(counted.counts.best_cost),
            "num_sequences": int(total),
            "corridors": corridors,
            "end_regions": regions,
            "connections": sorted(conns, key=lambda k: (k.region, k.from_corridor, k.to_corridor)),
            "corridor_cells": labels_encode(part_lut[plan.corridor_partition()]),
            "cuts": labels_encode(lut[labels_decode(plan.cuts, shape)]),
            "cut_stubs": labels_encode(lut[labels_decode(plan.cut_stubs, shape)])
            if plan.cut_stubs
            else [],
        }
    )


def renamed(before: CorridorPlan, after: CorridorPlan) -> dict[str, str]:
    """Corridor id in ``before`` -> id of the same corridor in ``after``, for the corridors
    both have: an update numbers the corridors it keeps afresh (c1, c2, ...), so an id names
    another corridor once one before it was dropped. Corridors are matched by their medians,
    which an update never changes; both plans must come from one plan by updates.

    >>> import numpy as np
    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> cost = np.ones((40, 60)); cost[12:28, 25:35] = np.inf
    >>> grid = CostGrid(cost)
    >>> plan = plan_corridors(grid, (2, 20), (57, 20), "30%")
    >>> renamed(plan, plan) == {c.id: c.id for c in plan.corridors}
    True
    """

    def key(c: Corridor) -> tuple:
        return (c.entry, c.exit, tuple(map(tuple, c.median)))

    now = {key(c): c.id for c in after.corridors}
    return {c.id: now[key(c)] for c in before.corridors if key(c) in now}
