"""The corridor update operator: a plan re-costed for cells now known to be blocked.

The paper names it and leaves it open. Here it keeps the plan's topology (end regions,
corridors, their cells and cross-cuts), its region and its absolute cost bound, and does again
only what a blockage can change: the two navigation functions inside the region (two bounded
sweeps), the corridors' through costs at their cuts and regrets, the crossing and connection
costs and the count. A corridor is kept while a way round the blockage remains inside it (its
cost rises) and dropped when the blockage cuts it (no path steps across its cut) or when no
sequence through it stays within the bound. A blockage never becomes a new choice: it is an obstacle
inside a corridor, its route goes round it. Cuts that separate nothing any more (the cut-away
corridor's, and those of corridors left on no cycle) are lifted, and the updated plan is mended
as a new one is (:func:`filterplan.corridors.optimum.optimum_first`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from filterplan.corridors.connections import Kept, connection_costs
from filterplan.corridors.costs import (
    bridge_regrets,
    crossing_costs,
    crossing_regrets,
    path_trees,
)
from filterplan.corridors.optimum import optimum_first
from filterplan.corridors.recount import plan_topology, recounted
from filterplan.corridors.topology import Topology
from filterplan.errors import InputError, NoPathError
from filterplan.maps.grid import CostGrid

if TYPE_CHECKING:
    from filterplan.corridors.model import Corridor, CorridorPlan

__all__ = ["update_plan", "renamed"]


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
    from filterplan.navigation import extract_path, navigation_function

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
    trees = path_trees(inner, g, h, plan.bound)
    kept = Kept({}, part, cut)  # the sweeps the connection costs reuse
    regrets = crossing_regrets(
        inner, usable, part, cut, topo, g, h, optimal, max(plan.bound - optimal, 0.0), trees,
        kept.throughs,
    )  # fmt: skip
    never = plan.bound - optimal + 1.0
    cut_through = _cut_by(blocked, part, usable, topo)
    for k in cut_through:
        regrets[k] = (never, never)
    released = _released(topo, cut_through)
    left = Topology(
        topo.regions, [c for k, c in enumerate(topo.corridors) if k not in cut_through],
        topo.start, topo.goal,
    )  # fmt: skip
    for i, k in enumerate(k for k in range(len(topo.corridors)) if k not in cut_through):
        if k in released:  # on no cycle now: crossed towards the goal at no regret
            regrets[k] = bridge_regrets(left, i, plan.bound - optimal)
    portals = np.array([r.rep for r in topo.regions], dtype=np.int64).reshape(-1, 2)
    margin_units = int((plan.bound - optimal) * plan.cost_scale)
    costs, pot = crossing_costs(topo, regrets, portals, h, plan.cost_scale, margin_units)
    later = recounted(plan, topo, costs, h, optimal, released=released)
    # a blockage can make a cut misread the new optimum as a planning run can: mended alike
    path = np.asarray(extract_path(inner, h, plan.start).cells, dtype=np.int64)
    later = optimum_first(later, inner, path[::-1] if tuple(path[0]) != plan.start else path, h)
    return connection_costs(later, inner, usable, g, h, trees, kept)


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


def _released(topo: Topology, cut_through: list[int]) -> set[int]:
    """Corridors whose cuts no longer separate anything: those the blockage cuts (no route
    passes through them) and those that are on no cycle once these are gone (a replan on the
    blocked map would give them no cut: every route takes them or none does)."""
    from filterplan.corridors.cuts import bridges

    gone = set(cut_through)
    left = [k for k in range(len(topo.corridors)) if k not in gone]
    ends = [(topo.corridors[k].a, topo.corridors[k].b) for k in left]
    return gone | {left[i] for i in bridges(ends)}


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
