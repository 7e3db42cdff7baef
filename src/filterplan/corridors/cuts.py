"""Cross-cuts: a line across the middle of each corridor, from border to border.

A route that stands for a corridor sequence may use the cells of its corridors and cut corners
through the ends of other corridors near a junction, but it never crosses another corridor.
Every corridor has a *cross-cut*: at the middle of its median the maximal inscribed disc touches
the two border components the corridor runs between (its skeleton is equidistant to them), and
the cut is the 4-connected line from one touching point through the disc's centre to the other,
so no 8-connected step slips past it. Blocking the cuts of every corridor not in a sequence
leaves the routes of that sequence's homotopy class (the region retracts onto its corridor
graph), however wide its junctions are. Corridors on no cycle of the corridor graph (dead
ends, stretches every route takes) get no cut.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from typing import NamedTuple

import numpy as np

from filterplan.corridors.skeleton import BorderDistance

__all__ = ["Cuts", "cut_maps", "bridges", "line_cells"]


def bridges(ends: list[tuple[int, int]]) -> set[int]:
    """Indices of the corridors (given by their end regions) on no cycle of the corridor graph.

    No route can go round such a corridor (a dead end, a stretch every route takes), so it
    needs no cut: only corridors with an alternative are cut.

    >>> sorted(bridges([(0, 1), (1, 2), (1, 2), (2, 3)]))
    [0, 3]
    """
    import networkx as nx

    g = nx.Graph()
    mult: dict[tuple[int, int], int] = {}
    for a, b in ends:
        key = (min(a, b), max(a, b))
        mult[key] = mult.get(key, 0) + 1
        g.add_edge(*key)
    single = {(min(a, b), max(a, b)) for a, b in nx.bridges(g)}
    return {
        k
        for k, (a, b) in enumerate(ends)
        if (key := (min(a, b), max(a, b))) in single and mult[key] == 1
    }


def line_cells(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """A 4-connected chain of cells (x, y) from p to q (a staircase along the segment).

    >>> line_cells(np.array([0, 0]), np.array([2, 1])).tolist()
    [[0, 0], [1, 0], [1, 1], [2, 1]]
    """
    return np.asarray(list(_staircase(p, q)), dtype=np.int64).reshape(-1, 2)


def _staircase(p: np.ndarray, q: np.ndarray) -> Iterator[tuple[int, int]]:
    """The cells of :func:`line_cells`, one at a time (a caller may stop early)."""
    px, py = int(p[0]), int(p[1])
    dx, dy = int(q[0]) - px, int(q[1]) - py
    sx, sy = (dx > 0) - (dx < 0), (dy > 0) - (dy < 0)
    x, y = px, py
    yield x, y
    for _ in range(abs(dx) + abs(dy)):
        # step along the axis whose move keeps the cell nearest to the segment (x first on a
        # tie); plain ints: cuts take thousands of steps per plan
        if sx and sy:
            ex = abs(dx * (y - py) - dy * (x + sx - px))
            ey = abs(dx * (y + sy - py) - dy * (x - px))
            if ex <= ey:
                x += sx
            else:
                y += sy
        else:
            x, y = x + sx, y + sy
        yield x, y


def _sides(mask: np.ndarray) -> np.ndarray:
    """Labels of the mask's complement, padded by one cell: every component that touches the
    map's edge (and the outside of the map) is one label, the exterior; holes keep theirs."""
    from scipy import ndimage

    lab, _ = ndimage.label(np.pad(~mask, 1, constant_values=True))
    return lab  # the padding joins every edge-touching component into one


def _other_side(border: BorderDistance, sides: np.ndarray, mid: np.ndarray) -> np.ndarray:
    """The nearest border cell to ``mid``, and the nearest one on another border component."""
    p1 = border.nearest(mid, 1)
    if len(p1) == 0:
        return np.empty((0, 2), dtype=np.int64)
    side = sides[p1[0, 1] + 1, p1[0, 0] + 1]
    k = 64
    while True:
        cand = border.nearest(mid, k)
        other = sides[cand[:, 1] + 1, cand[:, 0] + 1] != side
        if other.any():
            return np.stack([p1[0], cand[int(np.argmax(other))]])
        if k >= len(cand) * 2 or k > 1 << 16:
            return p1
        k *= 4


def _cut_line(
    border: BorderDistance, sides: np.ndarray, own: np.ndarray, mid: np.ndarray
) -> np.ndarray:
    """The chain from the nearest border cell through ``mid`` to the nearest cell of the other
    border component (the two the corridor runs between). A corridor with one border
    component on both sides (no hole beside it) is cut straight on, through ``mid``, until the
    line leaves its own cells (``own``)."""
    ends = _other_side(border, sides, mid)
    if len(ends) == 0:
        return mid.reshape(1, 2)
    if len(ends) == 2:
        return np.concatenate([line_cells(ends[0], mid), line_cells(mid, ends[1])[1:]])
    p1 = ends[0]
    v = (mid - p1).astype(np.float64)
    r = max(float(np.linalg.norm(v)), 1.0)
    far = np.rint(mid + v / r * (4.0 * r + 10.0)).astype(np.int64)
    hh, ww = own.shape
    beyond = []
    for x, y in itertools.islice(_staircase(mid, far), 1, None):
        if not (0 <= x < ww and 0 <= y < hh and own[y, x]):
            break  # the line has left the corridor's own cells
        beyond.append((x, y))
    rest = np.asarray(beyond, dtype=np.int64).reshape(-1, 2)
    return np.concatenate([line_cells(p1, mid), rest])


class Cuts(NamedTuple):
    """A plan's cross-cuts: ``own`` (int32 (H, W), the corridor whose cut runs through each of
    its own cells, -1 elsewhere) and ``stubs`` (the same for the cells of a cut's line that lie
    in other corridors' cells, between its own cells and the border it runs to)."""

    own: np.ndarray
    stubs: np.ndarray


def cut_maps(
    medians: list[np.ndarray],
    skel: np.ndarray,
    border: BorderDistance,
    part: np.ndarray,
    skip: set[int] | None = None,
    anchors: dict[int, list[tuple[tuple[int, int], bool]]] | None = None,
) -> Cuts:
    """Each corridor's cross-cut: its own cells (``own``) and its *stubs* (``stubs``).

    ``medians``: (n, 2) cells (x, y) per corridor; ``border``: distances to the border of
    the region the skeleton was drawn in; ``part``: the corridor each cell belongs to (-1
    outside); corridors in ``skip`` get no cut. The line runs from border to border; the part in
    the corridor's own cells is its cut, the rest its stubs: where a neighbour's cells come
    between the corridor and the border, a route that slipped round the cut's end through them
    would stand for this corridor without crossing it, so a route of a sequence that uses
    neither must not pass a stub (:mod:`filterplan.corridors.routes`).
    ``anchors``: per corridor, cells (x, y) that must stay on one end's side of its cut, with
    whether that end is the median's first (the start and the goal: their end region's spur can
    run far into the corridor's cells, and a cut across it would leave the cell beyond its own
    end, so that no path could cross the corridor to reach it). The cut is then moved along the
    median, away from the middle as little as needed.

    A corridor between a hole (rows 1-2) and the map's lower edge:

    >>> m = np.ones((9, 11), bool); m[1:3, 2:9] = False
    >>> skel = np.zeros_like(m); skel[5, :] = True
    >>> med = [np.array([[x, 5] for x in range(11)])]
    >>> cuts = cut_maps(med, skel, BorderDistance(m), np.where(m, 0, -1))
    >>> np.nonzero(cuts.own[:, 5] == 0)[0].tolist()
    [3, 4, 5, 6, 7, 8]

    With the goal at (4, 5), on the median's first end: the cut moves past it.

    >>> cuts = cut_maps(med, skel, BorderDistance(m), np.where(m, 0, -1), None,
    ...                 {0: [((4, 5), True)]})
    >>> int(np.nonzero(cuts.own[5] == 0)[0][0]) > 4
    True
    """
    hh, ww = part.shape
    sides = _sides(part >= 0)
    cut = np.full((hh, ww), -1, dtype=np.int32)
    lines: list[tuple[int, np.ndarray]] = []
    for k, cells in enumerate(medians):
        if skip and k in skip:
            continue
        on = cells[skel[cells[:, 1], cells[:, 0]]]
        on = on if len(on) else cells
        own = part == k
        full = _on_map(_cut_line(border, sides, own, on[len(on) // 2]), part.shape)
        if anchors and anchors.get(k):
            full = _anchored(full, border, sides, part, own, k, on, anchors[k])
        line = _clipped(full, part, k)
        free = cut[line[:, 1], line[:, 0]] < 0
        cut[line[free, 1], line[free, 0]] = k
        lines.append((k, full))
    stubs = np.full((hh, ww), -1, dtype=np.int32)
    for k, full in lines:  # after every own cut: a cell of one never goes to another's stub
        lab = part[full[:, 1], full[:, 0]]
        rest = full[(lab >= 0) & (lab != k)]
        free = (cut[rest[:, 1], rest[:, 0]] < 0) & (stubs[rest[:, 1], rest[:, 0]] < 0)
        stubs[rest[free, 1], rest[free, 0]] = k
    return Cuts(cut, stubs)


def _on_map(line: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """The cells of ``line`` inside a map of ``shape`` (rows, columns)."""
    hh, ww = shape
    ok = (line[:, 0] >= 0) & (line[:, 1] >= 0) & (line[:, 0] < ww) & (line[:, 1] < hh)
    return line[ok]


def _clipped(line: np.ndarray, part: np.ndarray, k: int) -> np.ndarray:
    """The cells of ``line`` on the map and in corridor k's own cells (never across another)."""
    line = _on_map(line, part.shape)
    return line[part[line[:, 1], line[:, 0]] == k]


def _anchored(
    line: np.ndarray,
    border: BorderDistance,
    sides: np.ndarray,
    part: np.ndarray,
    own: np.ndarray,
    k: int,
    on: np.ndarray,
    anchors: list[tuple[tuple[int, int], bool]],
) -> np.ndarray:
    """The cut line of corridor k nearest the middle of its median whose own cells keep every
    anchor on its end's side (at most 64 positions tried); the middle one if none does (the
    crossing is then not measured)."""
    from scipy import ndimage

    found = ndimage.find_objects(own.astype(np.int8))
    if not found or found[0] is None:
        return line
    box = found[0]
    y0, x0 = box[0].start, box[1].start
    mid, step = len(on) // 2, max(1, len(on) // 64)
    for j in sorted(range(len(on) % step // 2, len(on), step), key=lambda j: (abs(j - mid), j)):
        cand = line if j == mid else _on_map(_cut_line(border, sides, own, on[j]), part.shape)
        mine = _clipped(cand, part, k)
        if _keeps(own[box], mine - (x0, y0), on - (x0, y0), anchors, (x0, y0)):
            return cand
    return line


def _keeps(
    own: np.ndarray,
    line: np.ndarray,
    med: np.ndarray,
    anchors: list[tuple[tuple[int, int], bool]],
    origin: tuple[int, int],
) -> bool:
    """Whether ``line`` splits ``own`` with the median's first cells on one side, its last on
    the other, and each anchor on the side of its end (cells relative to ``own``'s box)."""
    from scipy import ndimage

    free = own.copy()
    free[line[:, 1], line[:, 0]] = False
    lab, _ = ndimage.label(free)
    inside = (med[:, 0] >= 0) & (med[:, 1] >= 0) & (med[:, 0] < own.shape[1])
    med = med[inside & (med[:, 1] < own.shape[0])]
    on_med = lab[med[:, 1], med[:, 0]]
    first = next((v for v in on_med if v), 0)
    last = next((v for v in on_med[::-1] if v), 0)
    if not first or not last or first == last:
        return False
    for (x, y), at_first in anchors:
        ax, ay = x - origin[0], y - origin[1]
        if not (0 <= ay < lab.shape[0] and 0 <= ax < lab.shape[1]) or not own[ay, ax]:
            continue  # not in this corridor's cells: its end region keeps it
        if lab[ay, ax] != (first if at_first else last):
            return False
    return True
