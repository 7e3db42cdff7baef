"""Which way round the route choices a path goes: words of ray crossings (h-signatures).

A corridor sequence stands for the paths that go round the plan's route choices — the holes of
its region that stayed choices (:mod:`filterplan.corridors.significance`) — the way its chain of
medians goes; holes that are not choices lie inside corridors and a route may pass them on
either side. To tell the two apart without walls that a route may not cross, each kept hole
sends a *ray* straight up, on the line between two columns, from its top cell to the next kept
hole or the region's outside. A path's *word* lists the rays it crosses in order, with the
side it crosses from; two paths between the same cells go the same way round every kept hole
exactly when their words are equal once a crossing undone at once is struck out (the
h-signature of Bhattacharya, Likhachev and Kumar, 2012: rays from every obstacle to the outside,
pairwise apart, make the region minus the rays simply connected). A sequence's route is the
cheapest path in the region whose word is its chain's (:mod:`filterplan.corridors.routes`).

Cut lines across corridors would do the same only where each runs from the hole on one side
to the hole on the other; near open junctions the nearest border on the far side can be a stone
by the same wall, and a route that is homotopic to its sequence then has to cross a wall.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from filterplan.corridors.model import CorridorPlan

__all__ = [
    "Rays",
    "ray_maps",
    "word_of",
    "reduced",
    "word_tree",
    "chain_letters",
    "chain_word",
    "chain_tree",
]

#: how far (cells) past two cells a joining path may look for a way between them
_JOIN_MARGIN = 48


@dataclass(frozen=True)
class Rays:
    """The rays of a plan's route choices: ``full[y, x]`` is the ray on the line between
    columns x and x + 1 at the height of row y, ``half[y, x]`` the one at row y + 0.5 (where a
    diagonal step crosses), -1 where none runs; ``count`` rays; ``filled`` the region with the
    holes that are not choices filled in (the space the words are about); ``arms`` the drawn
    way from each end region's representative cell to each corridor's end there, keyed
    (corridor id, 0 for the median's first cell or 1 for its last), with ``head`` (start to
    its region's cell) and ``tail`` (the goal region's cell to the goal)."""

    full: np.ndarray
    half: np.ndarray
    count: int
    filled: np.ndarray
    arms: dict[tuple[str, int], np.ndarray] = field(default_factory=dict)
    head: np.ndarray = field(default_factory=lambda: np.empty((0, 2), dtype=np.int64))
    tail: np.ndarray = field(default_factory=lambda: np.empty((0, 2), dtype=np.int64))


def ray_maps(plan: CorridorPlan) -> Rays:
    """The rays of a plan's route choices, and the drawing of its corridor graph they are for.

    The plan's graph is drawn on the map: each corridor's median, joined at each end to its end
    region's representative cell through the region's junction zone. A hole (a component of
    the cells outside the region's filled partition that does not touch the map's edge;
    8-connected: no step passes between two diagonal obstacle cells) lies in one face of that
    drawing. Every bounded face holds a hole at least; where one holds several (ways round a
    hole too short to have stayed corridors of their own were contracted into a junction) the
    plan cannot tell them apart, and the largest stands for the face while the others are
    filled like the holes that are not choices, as are holes of the outer face (no sequence
    goes round them). Each kept hole's ray runs up the line right of its top cell until that
    line touches another cell outside the filled region.

    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> cost = np.ones((40, 60)); cost[12:28, 25:35] = np.inf   # one way north, one south
    >>> rays = ray_maps(plan_corridors(CostGrid(cost), (2, 20), (57, 20), "30%"))
    >>> rays.count, sorted(set(rays.full[:, 25].tolist()))        # up from the block's top
    (1, [-1, 0])
    """
    from scipy import ndimage

    part = plan.corridor_partition()
    filled = part >= 0
    hh, ww = filled.shape
    arms, head, tail = _drawing(plan, filled)
    drawn = np.zeros((hh + 2, ww + 2), dtype=bool)  # padded: the outer face is one
    for cells in [*arms.values(), head, tail, *(np.asarray(c.median) for c in plan.corridors)]:
        xy = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        drawn[xy[:, 1] + 1, xy[:, 0] + 1] = True
    faces, _ = ndimage.label(~drawn)
    lab, _ = ndimage.label(~filled, structure=np.ones((3, 3), dtype=bool))
    edge = set(np.unique(np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]])).tolist())
    sizes = np.bincount(lab.ravel())
    boxes = ndimage.find_objects(lab)
    kept: dict[int, tuple[int, int, int]] = {}  # face -> (hole, top row, column)
    for i in sorted(range(1, len(boxes) + 1), key=lambda i: (-sizes[i], i)):
        box = boxes[i - 1]
        if box is None or i in edge:
            continue
        top = box[0].start
        c = box[1].start + int(np.flatnonzero(lab[top, box[1]] == i)[0])
        face = int(faces[top + 1, c + 1])
        if face == faces[0, 0] or face in kept:
            filled[box] |= lab[box] == i
        else:
            kept[face] = (i, top, c)
    full = np.full((hh, ww), -1, dtype=np.int32)
    half = np.full((hh, ww), -1, dtype=np.int32)
    for count, (_, top, c) in enumerate(sorted(kept.values())):
        # a hole never touches the edge, so column c + 1 is on the map
        blocked = np.flatnonzero(~filled[:top, c] | ~filled[:top, c + 1])
        stop = int(blocked[-1]) if blocked.size else -1
        full[stop + 1 : top, c] = count
        half[max(stop, 0) : top, c] = count
    return Rays(full, half, len(kept), filled, arms, head, tail)


def _drawing(
    plan: CorridorPlan, filled: np.ndarray
) -> tuple[dict[tuple[str, int], np.ndarray], np.ndarray, np.ndarray]:
    """The arms of the plan's drawing (see :class:`Rays`), its head and its tail."""
    zones = plan.zones
    ends: dict[str, list[tuple[int, ...]]] = {}  # per region: the cells its rep is joined to
    keys = []
    for c in plan.corridors:
        for end, region in ((0, c.entry), (1, c.exit)):
            ends.setdefault(region, []).append(tuple(c.median[-end]))
            keys.append((c.id, end, region, len(ends[region]) - 1))
    ends.setdefault(plan.goal_region, []).append(tuple(plan.goal))
    paths = {
        r: joins(tuple(plan.end_region[r].cell), bs, filled, zones[r]) for r, bs in ends.items()
    }
    arms = {(cid, end): paths[r][i] for cid, end, r, i in keys}
    head = join(tuple(plan.start), tuple(plan.end_region[plan.start_region].cell), filled,
                zones[plan.start_region])  # fmt: skip
    return arms, head, paths[plan.goal_region][-1]


def word_of(cells: np.ndarray, rays: Rays) -> list[int]:
    """The letters a chain of cells (x, y), each an 8-neighbour of the last, reads: ``2 r``
    for crossing ray r rightwards, ``2 r + 1`` leftwards (not reduced).

    >>> full = np.full((7, 7), -1); full[:3, 2] = 0                 # one ray, x = 2.5, y < 3
    >>> rays = Rays(full, full.copy(), 1, np.ones((7, 7), bool))
    >>> word_of(np.array([[1, 1], [2, 1], [3, 1], [3, 2], [2, 2]]), rays)
    [0, 1]
    """
    c = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    if len(c) < 2:
        return []
    p, q = c[:-1], c[1:]
    moving = q[:, 0] != p[:, 0]
    col = np.minimum(p[:, 0], q[:, 0])
    row = np.minimum(p[:, 1], q[:, 1])
    straight = q[:, 1] == p[:, 1]
    ray = np.where(straight, rays.full[p[:, 1], col], rays.half[row, col])
    hit = moving & (ray >= 0)
    letters = 2 * ray[hit] + (q[hit, 0] < p[hit, 0])
    return [int(a) for a in letters]


def reduced(word: list[int]) -> list[int]:
    """``word`` with every crossing undone at once struck out (free reduction).

    >>> reduced([0, 2, 3, 1, 4])
    [4]
    """
    out: list[int] = []
    for a in word:
        if out and out[-1] == a ^ 1:
            out.pop()
        else:
            out.append(a)
    return out


def join(
    a: tuple[int, ...], b: tuple[int, ...], filled: np.ndarray, zone: np.ndarray | None = None
) -> np.ndarray:
    """The fewest-steps path (x, y) from ``a`` to ``b`` through the cells of ``zone`` (an end
    region's junction zone: where routes change corridor there) when they connect the two,
    else through ``filled`` (the region), searched in their bounding box with a margin (wider
    when that finds none).

    >>> join((0, 0), (3, 2), np.ones((7, 7), bool)).tolist()
    [[0, 0], [1, 0], [2, 1], [3, 2]]
    """
    b_ = np.asarray([b], dtype=np.int64)
    if zone is not None and len(zone):
        cells = np.concatenate([np.asarray(zone, dtype=np.int64).reshape(-1, 2), b_])
        path = _nearest(a, b_, filled, cells)
        if path.size and tuple(path[-1]) == tuple(b):
            return path
    return _nearest(a, b_, filled)


def joins(
    a: tuple[int, ...], bs: list[tuple[int, ...]], filled: np.ndarray, zone: np.ndarray | None
) -> list[np.ndarray]:
    """``[join(a, b, filled, zone) for b in bs]``, with one search of the zone from ``a`` for
    all the b that lie in it (an end region's corridor ends, mostly): the same paths.

    >>> zone = np.array([[x, y] for x in range(5) for y in range(3)])
    >>> [p.tolist() for p in joins((0, 0), [(2, 2), (4, 0)], np.ones((7, 7), bool), zone)]
    [[[0, 0], [1, 1], [2, 2]], [[0, 0], [1, 0], [2, 0], [3, 0], [4, 0]]]
    """
    from filterplan.corridors._kernels import unit_trace, unit_tree

    if zone is None or not len(zone):
        return [join(a, b, filled, zone) for b in bs]
    cells = np.asarray(zone, dtype=np.int64).reshape(-1, 2)
    hh, ww = filled.shape
    # the box and the cells a single join searches when b is a zone cell (then b adds none)
    pts = np.concatenate([np.asarray([a], dtype=np.int64), cells])
    x0, y0 = max(0, int(pts[:, 0].min()) - 1), max(0, int(pts[:, 1].min()) - 1)
    x1, y1 = min(ww, int(pts[:, 0].max()) + 2), min(hh, int(pts[:, 1].max()) + 2)
    w = x1 - x0
    sub = np.zeros((y1 - y0, w), dtype=bool)
    sub[cells[:, 1] - y0, cells[:, 0] - x0] = True
    sub[a[1] - y0, a[0] - x0] = True
    inside = [
        b != a and 0 <= b[0] - x0 < w and 0 <= b[1] - y0 < y1 - y0 and sub[b[1] - y0, b[0] - x0]
        for b in bs
    ]
    goal = np.zeros(sub.size, dtype=bool)
    for b in (b for b, ok in zip(bs, inside, strict=True) if ok):  # others may be off the box
        goal[(b[1] - y0) * w + b[0] - x0] = True
    pred = unit_tree(sub.reshape(-1), w, (a[1] - y0) * w + a[0] - x0, goal, False)
    out = []
    for b, ok in zip(bs, inside, strict=True):
        if not ok:
            out.append(join(a, b, filled, zone))
            continue
        flat = unit_trace(pred, (b[1] - y0) * w + b[0] - x0)
        if flat.size:
            out.append(np.stack([flat % w + x0, flat // w + y0], axis=1))
        else:
            out.append(_nearest(a, np.asarray([b], dtype=np.int64), filled))
    return out


def _nearest(
    a: tuple[int, ...], targets: np.ndarray, filled: np.ndarray, cells: np.ndarray | None = None
) -> np.ndarray:
    """The fewest-steps path from ``a`` to the nearest of ``targets`` (cells (x, y)), 8-connected
    without corner cutting: through ``cells`` only when given, else through ``filled``; ``a``
    alone when none is reachable."""
    from filterplan.corridors._kernels import unit_path

    hh, ww = filled.shape
    pts = np.concatenate([np.asarray([a], dtype=np.int64), targets.reshape(-1, 2)])
    if cells is not None:
        pts = np.concatenate([pts, cells])
    margin = 1 if cells is not None else _JOIN_MARGIN
    while True:
        x0, y0 = max(0, int(pts[:, 0].min()) - margin), max(0, int(pts[:, 1].min()) - margin)
        x1 = min(ww, int(pts[:, 0].max()) + margin + 1)
        y1 = min(hh, int(pts[:, 1].max()) + margin + 1)
        w = x1 - x0
        if cells is None:
            sub = filled[y0:y1, x0:x1].copy()
        else:
            sub = np.zeros((y1 - y0, w), dtype=bool)
            sub[cells[:, 1] - y0, cells[:, 0] - x0] = True
        sub[a[1] - y0, a[0] - x0] = True
        goal = np.zeros(sub.shape, dtype=bool)
        goal[targets[:, 1] - y0, targets[:, 0] - x0] = True
        sub |= goal
        start = (a[1] - y0) * w + a[0] - x0
        flat = unit_path(sub.reshape(-1), w, start, goal.reshape(-1), False)
        if flat.size or cells is not None or (x0 == 0 and y0 == 0 and x1 == ww and y1 == hh):
            break
        margin *= 4
    if not flat.size:
        return np.asarray([a], dtype=np.int64)
    return np.stack([flat % w + x0, flat // w + y0], axis=1)


def chain_word(
    plan: CorridorPlan,
    pairs: list[tuple[str, int]],
    rays: Rays,
    start: tuple[int, int] | None = None,
) -> list[int]:
    """The reduced word of a sequence's chain (:func:`chain_letters`, reduced).

    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> cost = np.ones((40, 60)); cost[12:28, 25:35] = np.inf   # one way north, one south
    >>> plan = plan_corridors(CostGrid(cost), (2, 20), (57, 20), "30%")
    >>> sorted(chain_word(plan, list(zip(s.corridors, s.directions, strict=True)), plan.rays)
    ...        for s in plan.sequences())                       # the south one crosses the ray
    [[], [0]]
    """
    return reduced(chain_letters(plan, pairs, rays, start))


def chain_tree(
    plan: CorridorPlan,
    pairs: list[tuple[str, int]],
    rays: Rays,
    start: tuple[int, int] | None = None,
) -> tuple[np.ndarray, np.ndarray, int]:
    """The word tree of a sequence's chain, for ``_kernels.word_route``: ``(parent, letter,
    last)``, one state per reduced word the chain passes through as it reads its letters
    (state 0 the empty word; state k reached from ``parent[k]`` by ``letter[k]``), ``last``
    the state of its whole reduced word. A chain that crosses a ray and comes back leaves a
    side branch: its route may make that excursion too where the region leaves no way round.

    A chain that reads 2 0 4 8 9 (ray 4 crossed and crossed back): states [], [2], [2 0],
    [2 0 4] and the side branch [2 0 4 8]; its word is state 3.

    >>> word_tree([2, 0, 4, 8, 9])
    (array([-1,  0,  1,  2,  3]), array([-1,  2,  0,  4,  8]), 3)
    """
    return word_tree(chain_letters(plan, pairs, rays, start))


def word_tree(letters: list[int]) -> tuple[np.ndarray, np.ndarray, int]:
    """The word tree of a sequence of letters (see :func:`chain_tree`).

    >>> word_tree([0, 2, 3, 4])
    (array([-1,  0,  1,  1]), array([-1,  0,  2,  4]), 3)
    """
    parent, letter = [-1], [-1]
    index: dict[tuple[int, ...], int] = {(): 0}
    stack: list[int] = []
    k = 0
    for a in letters:
        if stack and stack[-1] == a ^ 1:
            stack.pop()
            k = parent[k]
            continue
        stack.append(a)
        key = tuple(stack)
        if key not in index:
            index[key] = len(parent)
            parent.append(k)
            letter.append(a)
        k = index[key]
    return np.asarray(parent, dtype=np.int64), np.asarray(letter, dtype=np.int64), k


def chain_letters(
    plan: CorridorPlan,
    pairs: list[tuple[str, int]],
    rays: Rays,
    start: tuple[int, int] | None = None,
) -> list[int]:
    """The letters (not reduced) a sequence's chain reads: from ``start`` (default the plan's
    start) along its corridors' medians in order, joined inside the end regions, to the goal.
    From a ``start`` of its own (a rover under way) the chain begins where the fewest steps
    from there meet it: on the median of the corridor the rover stands in (a cell belongs to
    the corridor whose median is nearest) when the sequence has it, else the nearest of its own.

    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> cost = np.ones((40, 60)); cost[12:28, 25:35] = np.inf   # one way north, one south
    >>> plan = plan_corridors(CostGrid(cost), (2, 20), (57, 20), "30%")
    >>> sorted(chain_letters(plan, list(zip(s.corridors, s.directions, strict=True)), plan.rays)
    ...        for s in plan.sequences())
    [[], [0]]
    """
    pieces = []
    for cid, d in pairs:
        med = np.asarray(plan.corridor[cid].median, dtype=np.int64).reshape(-1, 2)
        first, last = (0, 1) if d == 1 else (1, 0)
        pieces += [
            rays.arms[(cid, first)],
            med if d == 1 else med[::-1],
            rays.arms[(cid, last)][::-1],
        ]
    pieces.append(rays.tail)
    chain = np.concatenate(pieces)
    if start is None or tuple(start) == tuple(plan.start):
        head = rays.head
    else:
        head = _nearest(tuple(start), chain, rays.filled)
        if not (chain == head[-1]).all(axis=1).any():
            # a cell the region does not reach (a rover beside it): the fewest steps anywhere
            head = _nearest(tuple(start), chain, np.ones_like(rays.filled))
        hit = np.flatnonzero((chain == head[-1]).all(axis=1))
        chain = chain[int(hit[0]) :]
    return word_of(np.concatenate([head, chain]), rays)
