"""Routes inside corridors: the cheapest path that stays in given corridors, and the corridors
an uncertain region cuts (no way round inside them once its cells are obstacles).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from scipy import ndimage

from filterplan.corridors.model import FORWARD, CorridorPlan
from filterplan.manager.regions import UncertainRegion
from filterplan.maps.grid import CostGrid

__all__ = ["corridor_route", "region_blocks", "region_approach", "median_partition"]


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


def median_partition(plan: CorridorPlan) -> np.ndarray:
    """(H, W) int: index of the corridor whose median is nearest, -1 outside the region.

    Rebuilt from the plan itself so that routes and region effects do not depend on how the
    planner partitioned its cells.
    """
    return plan.corridor_partition()


def region_blocks(
    grid: Any,
    plan: CorridorPlan,
    corridor_of_cell: np.ndarray,
    regions: Iterable[UncertainRegion],
) -> dict[str, set[str]]:
    """Region -> corridors it cuts: no path between the corridor's ends stays inside it once
    the region's cells are obstacles (touching a wide corridor on one side is not cutting it)."""
    out: dict[str, set[str]] = {}
    for r in regions:
        m = r.mask(corridor_of_cell.shape)
        touched = np.unique(corridor_of_cell[m])
        cut: set[str] = set()
        for k in touched.tolist():
            if k < 0:
                continue
            c = plan.corridors[k]
            if corridor_route(grid, corridor_of_cell, k, c.median[0], c.median[-1], m) is None:
                cut.add(c.id)
        out[r.name] = cut
    return out


def region_approach(
    plan: CorridorPlan, regions: Iterable[UncertainRegion], blocks: dict[str, set[str]]
) -> dict[tuple[str, str, int], float]:
    """For each region and corridor it cuts, the share of the crossing (each direction) driven
    before the region: where along the median it begins (the median point nearest to it)."""
    out: dict[tuple[str, str, int], float] = {}
    for r in regions:
        x0, y0, x1, y1 = r.rect
        for cid in sorted(blocks.get(r.name, ())):
            med = np.asarray(plan.corridor[cid].median, dtype=float)
            n = len(med) - 1
            if n <= 0:
                continue
            dx = np.maximum(np.maximum(x0 - med[:, 0], med[:, 0] - (x1 - 1)), 0)
            dy = np.maximum(np.maximum(y0 - med[:, 1], med[:, 1] - (y1 - 1)), 0)
            d = np.hypot(dx, dy)
            near = np.flatnonzero(d <= d.min() + 1e-9)
            out[(r.name, cid, FORWARD)] = float(near[0] / n)
            out[(r.name, cid, -FORWARD)] = float((n - near[-1]) / n)
    return out
