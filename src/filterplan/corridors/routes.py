"""Routes: the best grid path a corridor sequence stands for.

A sequence's *tube* is the navigation region without the cross-cuts of the corridors it does
not use; its route is the cheapest 8-connected path (no corner cutting) from the start to the
goal through the tube's passable cells that crosses the cuts of its own corridors, each once, in
the sequence's order. Without that last rule a route could slip round the end of its corridor's
cut through a neighbour's cells and stand for another sequence (two sequences, one route, and a
sequence cost that is not its route's). The search runs on the tube's bounding box only.

``by="homotopy"`` asks for the route by homotopy class instead, and ``by="best"`` (the default)
for the cheaper of the two: the cheapest path through the
region's passable cells that goes round the plan's route choices as the sequence's chain of
medians does (its word of ray crossings, :mod:`filterplan.corridors.homotopy`), wherever the
cuts lie — through the cells of a short link the sequence does not use, say, where the cut of
that link is a wall to the tube (docs/corridors.md, "Accuracy", has both measured).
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

#: cut layers from here on are soft: a stub in the cells of a corridor the route also uses
SOFT = 1 << 20
#: how many of the cheapest sequences may own a route by homotopy class by their cuts
LOOKAHEAD = 256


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
    (:mod:`filterplan.corridors.cuts`), nor their stubs through the cells of corridors it does
    not use either: its routes follow its corridors and may cut corners through the ends of
    others at junctions, but never cross another corridor.

    >>> tube_mask(plan, plan.best()).sum()  # doctest: +SKIP
    50213
    """
    return _room(plan, _pairs(plan, sequence))[0]


def _room(plan: CorridorPlan, pairs: list[tuple[str, int]]) -> tuple[np.ndarray, np.ndarray]:
    """The tube of a sequence and its cut layers: k on the cells of the k-th cut it crosses
    (its corridors' cuts in order, each once, stubs included), -1 elsewhere; a stub in the
    cells of another corridor the sequence uses is ``SOFT + k``: crossing it there counts, but
    so does passing it at another time (that corridor's cells are the route's own)."""
    shape = (plan.map.height, plan.map.width)
    n = len(plan.corridors)
    index = {c.id: k for k, c in enumerate(plan.corridors)}
    own = labels_decode(plan.cuts, shape)
    stub = labels_decode(plan.cut_stubs, shape) if plan.cut_stubs else np.full(shape, -1)
    part = labels_decode(plan.corridor_cells, shape)
    used = np.zeros(n + 2, dtype=bool)  # index n: a corridor no sequence uses; -1: none
    used[[index[cid] for cid, _ in pairs]] = True
    mask = plan.region_mask() & _open(used, own, stub, part)
    layer = np.full(shape, -1, dtype=np.int32)
    k = 0
    for cid in dict.fromkeys(cid for cid, _ in pairs):  # a second visit adds no layer
        on = own == index[cid]
        if on.any():  # a corridor on no cycle has no cut
            mine = stub == index[cid]
            layer[on | mine] = k
            layer[mine & used[part]] = SOFT + k
            k += 1
    for cid, _ in pairs:  # a median's own cells always belong to its route's room
        med = np.asarray(plan.corridor[cid].median, dtype=np.int64).reshape(-1, 2)
        mask[med[:, 1], med[:, 0]] = True
    return mask, layer


def sequence_route(
    plan: CorridorPlan,
    sequence: Sequence | list[tuple[str, int]],
    grid: CostGrid,
    *,
    start: Any = None,
    by: str = "best",
) -> GridPath:
    """The cheapest path from ``start`` (default the plan's) to the goal inside the tube
    (``by="cuts"``), round the route choices as the sequence's chain goes
    (``by="homotopy"``: from a ``start`` of its own the chain is joined where the fewest steps
    from there meet it, :func:`filterplan.corridors.homotopy.chain_word`), or the cheaper of
    the two (``by="best"``, the default).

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

    if not isinstance(grid, CostGrid):
        raise InputError(f"grid must be a CostGrid, got {type(grid).__name__}")
    if grid.shape != (plan.map.height, plan.map.width):
        raise InputError(
            f"grid is {grid.width}x{grid.height}, the plan was made on a "
            f"{plan.map.width}x{plan.map.height} map"
        )
    s = plan.start if start is None else grid.check_cell(start, "start")
    pairs = _pairs(plan, sequence)
    if by == "homotopy":
        return _homotopy_route(plan, pairs, grid, s, start)
    if by == "cuts":
        return _tube_route(plan, pairs, grid, s, start)
    if by != "best":
        raise InputError(f"by must be 'best', 'cuts' or 'homotopy', got {by!r}")
    return _best_route(plan, pairs, grid, s, start)


def _open(used: np.ndarray, own: np.ndarray, stub: np.ndarray, part: np.ndarray) -> np.ndarray:
    """Where a sequence using the corridors ``used`` (bool by index) may go, given each cell's
    cut (``own``), cut stub (``stub``) and corridor (``part``) labels: no cut of a corridor it
    does not use, and no stub of one unless the stub lies in the cells of one it uses."""
    return (used[own] | (own < 0)) & (used[stub] | used[part] | (stub < 0))


def _best_route(
    plan: CorridorPlan,
    pairs: list[tuple[str, int]],
    grid: CostGrid,
    s: tuple[int, int],
    start: Any,
) -> GridPath:
    """The cheaper of the tube route and the route by homotopy class (the tube's on a tie).

    Each rule misreads the optimum where the other does not: the tube where the optimum
    crosses an unused corridor's cut (a short link across an open junction), the class where
    a cut and a small hole beside the median disagree about which sequence the optimum is.
    Both stand for the sequence (its own cuts crossed, or its chain's way round the route
    choices), so the cheaper one is its route — unless the route by homotopy class leaves the
    sequence's tube and lies in another sequence's: two parallel corridors without a ray
    between them have one class, and that route is the other one's."""
    found: list[GridPath | None] = []
    for rule in (_tube_route, _homotopy_route):
        try:
            found.append(rule(plan, pairs, grid, s, start))
        except NoPathError:
            found.append(None)
    tube, by_class = found
    if by_class is not None and (
        tube is None
        or (
            by_class.cost < tube.cost
            and not _goes_another_way(plan, pairs, by_class, own_start=start is None)
        )
    ):
        return by_class
    if tube is None:
        raise NoPathError(f"no route in the corridors of {' '.join(c for c, _ in pairs)}")
    return tube


def _goes_another_way(
    plan: CorridorPlan, pairs: list[tuple[str, int]], route: GridPath, *, own_start: bool
) -> bool:
    """Whether ``route`` leaves the tube of ``pairs`` and lies in the tube of another of the
    plan's ``LOOKAHEAD`` cheapest sequences: then it is that sequence's way by the cuts'
    account. From a start of its own (a rover under way) a route is never another's."""
    if not own_start:
        return False
    shape = (plan.map.height, plan.map.width)
    cells = np.asarray(route.cells, dtype=np.int64).reshape(-1, 2)
    xs, ys = cells[:, 0], cells[:, 1]
    own = labels_decode(plan.cuts, shape)[ys, xs]
    stub = labels_decode(plan.cut_stubs, shape)[ys, xs] if plan.cut_stubs else np.full(len(xs), -1)
    part = labels_decode(plan.corridor_cells, shape)[ys, xs]
    index = {c.id: k for k, c in enumerate(plan.corridors)}
    n = len(plan.corridors)

    def inside(ids: set[int]) -> bool:  # _room's test, on the route's cells only
        used = np.zeros(n + 2, dtype=bool)
        used[list(ids)] = True
        return bool(_open(used, own, stub, part).all())

    mine = {index[cid] for cid, _ in pairs}
    if inside(mine):
        return False
    for q in plan.sequences(limit=LOOKAHEAD):
        ids = {index[c] for c in q.corridors}
        if ids != mine and inside(ids):
            return True
    return False


def _tube_route(
    plan: CorridorPlan,
    pairs: list[tuple[str, int]],
    grid: CostGrid,
    s: tuple[int, int],
    start: Any,
) -> GridPath:
    """The cheapest path from ``s`` to the goal inside the tube of ``pairs``."""
    from filterplan.corridors._kernels import cut_route
    from filterplan.navigation.dijkstra import half_steps

    g = plan.goal
    mask, layer = _room(plan, pairs)
    mask[s[1], s[0]] = True
    mask[g[1], g[0]] = True
    box = _search_box(mask)
    y0, x0, w = box[0].start, box[1].start, box[1].stop - box[1].start
    cost = np.ascontiguousarray(grid.cost[box], dtype=np.float64)
    if not np.isfinite(grid.cost[s[1], s[0]]):
        raise InputError(f"start {s} is inside an obstacle")
    room = mask[box] & np.isfinite(cost)
    lay, seeds = _layers(layer[box], s, box, own_start=start is None)
    half_orth, half_diag = half_steps(grid.resolution)
    flat, total = cut_route(
        cost.reshape(-1),
        np.ascontiguousarray(room).reshape(-1),
        lay.reshape(-1),
        int(w),
        int((s[1] - y0) * w + s[0] - x0),
        seeds,
        int((g[1] - y0) * w + g[0] - x0),
        half_orth,
        half_diag,
    )
    return _grid_path(flat, total, box, s)


def _homotopy_route(
    plan: CorridorPlan,
    pairs: list[tuple[str, int]],
    grid: CostGrid,
    s: tuple[int, int],
    start: Any,
) -> GridPath:
    """The cheapest path from ``s`` to the goal through the region whose word of ray
    crossings is the chain's of ``pairs`` (``start``: the cell given, or None)."""
    from filterplan.corridors._kernels import word_route
    from filterplan.corridors.homotopy import chain_tree
    from filterplan.navigation.dijkstra import half_steps

    g = plan.goal
    if not np.isfinite(grid.cost[s[1], s[0]]):
        raise InputError(f"start {s} is inside an obstacle")
    rays = plan.rays
    parent, letter, last = chain_tree(plan, pairs, rays, start=start)
    mask = plan.region_mask()
    mask[s[1], s[0]] = True
    mask[g[1], g[0]] = True
    box = _search_box(mask)
    y0, x0, w = box[0].start, box[1].start, box[1].stop - box[1].start
    cost = np.ascontiguousarray(grid.cost[box], dtype=np.float64)
    room = mask[box] & np.isfinite(cost)
    half_orth, half_diag = half_steps(grid.resolution)
    flat, total = word_route(
        cost.reshape(-1),
        np.ascontiguousarray(room).reshape(-1),
        np.ascontiguousarray(rays.full[box]).reshape(-1),
        np.ascontiguousarray(rays.half[box]).reshape(-1),
        int(w),
        int((s[1] - y0) * w + s[0] - x0),
        parent,
        letter,
        last,
        int((g[1] - y0) * w + g[0] - x0),
        half_orth,
        half_diag,
    )
    return _grid_path(flat, total, box, s)


def _layers(
    lay: np.ndarray, start: tuple[int, int], box: tuple[slice, slice], *, own_start: bool
) -> tuple[np.ndarray, np.ndarray]:
    """The cut layers of the route's box (``lay``, made contiguous) and the layers its route
    may begin in: before its first cut; from a ``start`` given (a rover under way, which may
    have crossed its corridor's cut already, perhaps twice where a stub lies in a neighbour's
    cells) also past it. Past it costs nothing: from before the cut a route that skipped it
    would have to slip round the cut, and cuts run from border to border."""
    lay = np.ascontiguousarray(lay, dtype=np.int32)
    seeds = np.zeros(int((lay[lay >= 0] % SOFT).max(initial=-1)) + 2, dtype=np.bool_)
    seeds[0] = True
    sy, sx = start[1] - box[0].start, start[0] - box[1].start
    if lay[sy, sx] > 0 and lay[sy, sx] != SOFT:
        lay[sy, sx] = -1  # standing on a later cut: it is not crossed by standing there
    if seeds.size > 1 and (lay[sy, sx] == 0 or not own_start):
        seeds[1] = True
    return lay, seeds


def _search_box(mask: np.ndarray) -> tuple[slice, slice]:
    """The bounding box of ``mask``'s cells and one cell more each way (a diagonal step may
    pass a free corner outside it), where a route is searched."""
    ys, xs = np.nonzero(mask)
    y0, x0 = max(0, int(ys.min()) - 1), max(0, int(xs.min()) - 1)
    y1, x1 = min(mask.shape[0], int(ys.max()) + 2), min(mask.shape[1], int(xs.max()) + 2)
    return slice(y0, y1), slice(x0, x1)


def _grid_path(flat: np.ndarray, total: float, box: tuple[slice, slice], s: Any) -> GridPath:
    """A kernel's answer (flat indices in ``box``, cost) as a GridPath on the map; NoPathError
    when it found none from ``s``."""
    from filterplan.navigation.paths import GridPath

    if not np.isfinite(total):
        raise NoPathError(f"no path from {s} to the goal inside the sequence's corridors")
    w, x0, y0 = box[1].stop - box[1].start, box[1].start, box[0].start
    cells = [(int(i % w + x0), int(i // w + y0)) for i in flat.tolist()]
    return GridPath(cells=cells, cost=float(total))
