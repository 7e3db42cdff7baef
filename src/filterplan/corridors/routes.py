"""Routes: the best grid path a corridor sequence stands for.

A sequence's *tube* is the set of cells of its corridors and of its end regions' zones; its
route is the cheapest 8-connected path (no corner cutting) from the start to the goal through
the tube's passable cells. The search runs on the tube's bounding box only.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from filterplan.corridors.parts import labels_decode
from filterplan.errors import InputError, NoPathError

if TYPE_CHECKING:
    from filterplan.corridors.model import CorridorPlan, Sequence
    from filterplan.maps.grid import CostGrid
    from filterplan.navigation.paths import GridPath

__all__ = ["sequence_route", "tube_mask"]


def _pairs(plan: CorridorPlan, sequence: Any) -> list[tuple[str, int]]:
    if hasattr(sequence, "corridors") and hasattr(sequence, "directions"):
        pairs = list(zip(sequence.corridors, sequence.directions, strict=True))
    else:
        try:
            pairs = [(str(c), int(d)) for c, d in sequence]
        except (TypeError, ValueError):
            raise InputError(
                "sequence must be a Sequence or (corridor id, direction) pairs"
            ) from None
    for cid, d in pairs:
        if cid not in plan.corridor:
            raise InputError(f"sequence names corridor {cid!r}, which the plan does not have")
        if d not in (1, -1):
            raise InputError(f"direction of {cid} must be 1 or -1, got {d}")
    return pairs


def tube_mask(plan: CorridorPlan, sequence: Any) -> np.ndarray:
    """(H, W) bool: where the routes of a sequence may go.

    The navigation region without the cross-cuts of every corridor the sequence does not use
    (:mod:`filterplan.corridors.cuts`): its routes follow its corridors and may cut corners
    through the ends of others at junctions, but never cross another corridor.

    >>> tube_mask(plan, plan.best()).sum()  # doctest: +SKIP
    50213
    """
    pairs = _pairs(plan, sequence)
    index = {c.id: n for n, c in enumerate(plan.corridors)}
    cut = labels_decode(plan.cuts, (plan.map.height, plan.map.width))
    mine = np.zeros(len(plan.corridors) + 2, dtype=bool)
    mine[[index[cid] for cid, _ in pairs]] = True
    mine[-1] = True  # cut -1: no cut
    mask = plan.region_mask() & mine[cut]
    for cid, _ in pairs:  # a median's own cells always belong to its route's room
        med = np.asarray(plan.corridor[cid].median, dtype=np.int64).reshape(-1, 2)
        mask[med[:, 1], med[:, 0]] = True
    return mask


def sequence_route(
    plan: CorridorPlan,
    sequence: Sequence | list[tuple[str, int]],
    grid: CostGrid,
    *,
    start: Any = None,
) -> GridPath:
    """The cheapest path from ``start`` (default the plan's) to the goal inside the tube.

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> cost = np.ones((40, 60))
    >>> cost[12:28, 25:35] = np.inf                  # a block: one way north, one south
    >>> grid = CostGrid(cost)
    >>> plan = plan_corridors(grid, (2, 20), (57, 20), "30%")
    >>> from filterplan.corridors import sequence_route
    >>> routes = [sequence_route(plan, s, grid) for s in plan.sequences()]
    >>> len({r.cells[len(r.cells) // 2][1] < 20 for r in routes})   # one north, one south
    2
    """
    from filterplan.maps.grid import CostGrid
    from filterplan.navigation.paths import GridPath, shortest_path

    if not isinstance(grid, CostGrid):
        raise InputError(f"grid must be a CostGrid, got {type(grid).__name__}")
    if grid.shape != (plan.map.height, plan.map.width):
        raise InputError(
            f"grid is {grid.width}x{grid.height}, the plan was made on a "
            f"{plan.map.width}x{plan.map.height} map"
        )
    s = plan.start if start is None else grid.check_cell(start, "start")
    g = plan.goal
    mask = tube_mask(plan, sequence)
    mask[s[1], s[0]] = True
    mask[g[1], g[0]] = True
    ys, xs = np.nonzero(mask)
    y0, y1, x0, x1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
    # one cell more each way: a diagonal step may pass a free corner outside the tube
    y0, x0 = max(0, y0 - 1), max(0, x0 - 1)
    y1, x1 = min(grid.height, y1 + 1), min(grid.width, x1 + 1)
    room, cost = mask[y0:y1, x0:x1], grid.cost[y0:y1, x0:x1]
    if not np.isfinite(cost[s[1] - y0, s[0] - x0]):
        raise InputError(f"start {s} is inside an obstacle")
    # free cells outside the tube are dear, not walls: the no-corner-cutting rule is the map's
    # (at a small margin the tube can be one diagonal chain wide); a route on one is no route
    sub = np.where(room, cost, np.where(np.isfinite(cost), _OUTSIDE, np.inf))
    window = CostGrid(sub, resolution=grid.resolution)
    try:
        path = shortest_path(window, (s[0] - x0, s[1] - y0), (g[0] - x0, g[1] - y0))
    except NoPathError:
        path = None
    cells = [] if path is None else [(x + int(x0), y + int(y0)) for x, y in path.cells]
    if path is None or not all(mask[y, x] for x, y in cells):
        raise NoPathError(f"no path from {s} to the goal inside the sequence's corridors")
    return GridPath(cells=cells, cost=path.cost)


#: cost (s/m) of a free cell outside a sequence's tube: never on a route, but not a wall
_OUTSIDE = 1e9  # the largest passable cost a CostGrid takes
