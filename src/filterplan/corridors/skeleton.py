"""The region's Voronoi skeleton as a graph: node clusters (crossroads, dead ends, start, goal)
joined by branches (chains of skeleton cells).

The medial skeleton is scikit-image's Zhang–Suen thinning, bit for bit, by a compiled kernel
that only revisits pixels next to the ones it just deleted (``_thinning``); the graph is read off
it by a small compiled tracer (both cached on disk, like the navigation kernels), not skan, whose
first-call compile would cost more than the whole extraction on typical maps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit
from scipy import ndimage

from filterplan.corridors._thinning import zhang_thinning

__all__ = [
    "SkeletonGraph",
    "Branch",
    "BorderDistance",
    "SkeletonDistance",
    "medial_skeleton",
    "skeleton_graph",
    "attach_to_skeleton",
]

_EIGHT = np.ones((3, 3), dtype=bool)
_NEIGHBOURS = [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)]


@dataclass
class Branch:
    """A chain of skeleton cells (x, y) from node cluster ``a`` to node cluster ``b``."""

    a: int
    b: int
    cells: np.ndarray  # (n, 2) int, x/y, including one cell of each end cluster


@dataclass
class SkeletonGraph:
    """Node clusters (label image and cells) and the branches between them."""

    skeleton: np.ndarray  # bool (H, W)
    clusters: list[np.ndarray]  # per cluster: (k, 2) cells (x, y)
    branches: list[Branch]
    distance: BorderDistance | SkeletonDistance  # distance (cells) to the region's border


class BorderDistance:
    """Euclidean distance (cells) from given cells to the nearest cell outside a mask.

    Only skeleton and median cells need it, so a k-d tree over the cells just outside the
    mask (the nearest outside cell always touches the mask) replaces a whole-map transform.
    Cells beyond the map edge count as outside.
    """

    def __init__(self, mask: np.ndarray) -> None:
        from scipy.spatial import cKDTree

        padded = np.pad(mask, 1)
        outer = ndimage.binary_dilation(padded, structure=_EIGHT) & ~padded
        ys, xs = np.nonzero(outer)
        self._tree = cKDTree(np.stack([xs - 1, ys - 1], axis=1)) if len(xs) else None

    def within(self, cell: np.ndarray, radius: float) -> np.ndarray:
        """(k, 2) cells (x, y) just outside the mask within ``radius`` of ``cell``.

        >>> BorderDistance(np.ones((3, 3), bool)).within(np.array([0, 1]), 1.0).tolist()
        [[-1, 1]]
        """
        if self._tree is None:
            return np.empty((0, 2), dtype=np.int64)
        idx = self._tree.query_ball_point(np.asarray(cell, dtype=np.float64), radius)
        return np.asarray(self._tree.data[sorted(idx)], dtype=np.int64).reshape(-1, 2)

    def nearest(self, cell: np.ndarray, k: int) -> np.ndarray:
        """(<= k, 2) cells (x, y) just outside the mask, the nearest to ``cell`` first.

        >>> BorderDistance(np.ones((3, 3), bool)).nearest(np.array([0, 1]), 1).tolist()
        [[-1, 1]]
        """
        if self._tree is None:
            return np.empty((0, 2), dtype=np.int64)
        k = min(k, self._tree.n)
        _, idx = self._tree.query(np.asarray(cell, dtype=np.float64), k=k)
        idx = np.atleast_1d(idx)
        return np.asarray(self._tree.data[idx], dtype=np.int64).reshape(-1, 2)

    def __call__(self, cells: np.ndarray) -> np.ndarray:
        """Distances for an (n, 2) array of cells (x, y)."""
        cells = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
        if self._tree is None:
            return np.full(len(cells), np.inf)
        d, _ = self._tree.query(cells)
        return np.asarray(d, dtype=np.float64)


class SkeletonDistance:
    """Border distances with those of every skeleton cell computed once, in one query.

    End regions, zones, contraction and widths ask for distances of skeleton cells hundreds of
    times; one k-d tree query for all of them replaces those calls. Other cells (repaired
    medians) go to the tree.
    """

    def __init__(self, dist: BorderDistance, skel: np.ndarray) -> None:
        self._dist = dist
        self._map = np.full(skel.shape, np.nan)
        ys, xs = np.nonzero(skel)
        if ys.size:
            self._map[ys, xs] = dist(np.stack([xs, ys], axis=1))

    def __call__(self, cells: np.ndarray) -> np.ndarray:
        """Distances (cells) for an (n, 2) array of cells (x, y)."""
        cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        out = self._map[cells[:, 1], cells[:, 0]]
        missing = np.isnan(out)
        if missing.any():
            out[missing] = self._dist(cells[missing])
        return out


def medial_skeleton(mask: np.ndarray) -> tuple[np.ndarray, BorderDistance]:
    """Skeleton of a mask and the distance to its border (map edges count as border)."""
    # Same output as skimage.morphology.skeletonize(np.pad(mask, 1)) (beyond the map edge is
    # background either way), but skimage rescans the whole map twice per thinning iteration,
    # and the region's widest part takes about one iteration per cell of half-width: ~10 s on a
    # 4096² map. zhang_thinning only revisits cells next to those it just deleted.
    skel = zhang_thinning(mask)
    return skel & mask, BorderDistance(mask)


def attach_to_skeleton(
    skel: np.ndarray,
    grid: Any,
    usable: np.ndarray,
    cells: list[tuple[int, int]],
    path: np.ndarray,
) -> np.ndarray:
    """Join each of ``cells`` (start, goal) to the skeleton by its cheapest path to it.

    The cheapest connection, not the optimal path's, so that a start on an axis of symmetry
    joins the skeleton on that axis and equal routes stay equal. The connection runs through
    ``usable`` cells; without a skeleton (a region one cell wide) the optimal ``path`` is it.
    """
    from filterplan.errors import FilterplanError
    from filterplan.maps.grid import CostGrid
    from filterplan.navigation import extract_path, navigation_function, path_cost

    skel = skel.copy()
    if not skel.any():
        skel[path[:, 1], path[:, 0]] = True
        return skel
    hh, ww = skel.shape
    finite = grid.cost[usable]
    cmin = float(finite.min()) if finite.size else 1.0

    def near_skeleton(px: int, py: int) -> bool:
        return bool(skel[max(0, py - 1) : py + 2, max(0, px - 1) : px + 2].any())

    for cell in cells:
        x, y = cell
        if skel[y, x]:
            continue
        seq = path if tuple(path[0]) == tuple(cell) else path[::-1]
        touch = next((k for k, (px, py) in enumerate(seq) if near_skeleton(px, py)), len(seq) - 1)
        prefix = seq[: touch + 1]
        link = prefix
        # the optimal path's way to the skeleton bounds the cheapest link: a local sweep, in
        # the window that bound can reach (cheapest step: a cell at the least cost)
        bound = path_cost(grid, prefix) * 1.5 + 1e-9
        r = int(math.ceil(bound / (cmin * grid.resolution))) + 2
        x0, x1 = max(0, x - r), min(ww, x + r + 1)
        y0, y1 = max(0, y - r), min(hh, y + r + 1)
        win = (slice(y0, y1), slice(x0, x1))
        sub = CostGrid(np.where(usable[win], grid.cost[win], np.inf), resolution=grid.resolution)
        try:
            nav = navigation_function(sub, (x - x0, y - y0), bound=bound)
            dist = np.where(skel[win], nav, np.inf)
            k = int(np.argmin(dist))
            if np.isfinite(dist.flat[k]):
                target = (k % dist.shape[1], k // dist.shape[1])
                local = np.asarray(extract_path(sub, nav, target).cells, dtype=np.int64)
                link = local + np.array([x0, y0], dtype=np.int64)
        except FilterplanError:
            pass
        skel[link[:, 1], link[:, 0]] = True
    return skel


def _degree(skel: np.ndarray) -> np.ndarray:
    """Skeleton neighbours of every skeleton cell (0 elsewhere): counted at the skeleton's
    cells only, a few per cent of the map."""
    ys, xs = np.nonzero(skel)
    pad = np.pad(skel, 1)
    count = np.zeros(ys.size, dtype=np.int32)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            if dx or dy:
                count += pad[ys + 1 + dy, xs + 1 + dx]
    deg = np.zeros(skel.shape, dtype=np.int32)
    deg[ys, xs] = count
    return deg


@njit(cache=True, nogil=True)
def _node_nbr(node_lab, x, y, skip_x, skip_y):
    # the node cell next to (x, y): orthogonal before diagonal, then the smallest (x, y)
    h, w = node_lab.shape
    bx = by = -1
    bd = 9
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            nx, ny = x + dx, y + dy
            if (dx == 0 and dy == 0) or nx < 0 or ny < 0 or nx >= w or ny >= h:
                continue
            if node_lab[ny, nx] == 0 or (nx == skip_x and ny == skip_y):
                continue
            d = abs(dx) + abs(dy)
            if d < bd or (d == bd and (nx < bx or (nx == bx and ny < by))):
                bd, bx, by = d, nx, ny
    return bx, by


@njit(cache=True, nogil=True)
def _trace_chains(chain, node_lab):
    """Order the cells of every chain from one node cluster to another (compiled).

    Returns all chains' cells (x, y) end to end with each chain's offsets, and the node
    labels (1-based) at both ends. Rings touching no node are skipped.
    """
    h, w = chain.shape
    deg = np.zeros((h, w), dtype=np.int8)
    total = 0
    for y in range(h):
        for x in range(w):
            if chain[y, x]:
                total += 1
                for dy in (-1, 0, 1):
                    for dx in (-1, 0, 1):
                        nx, ny = x + dx, y + dy
                        if (dx or dy) and 0 <= nx < w and 0 <= ny < h and chain[ny, nx]:
                            deg[y, x] += 1
    seen = np.zeros((h, w), dtype=np.bool_)
    out = np.empty((total + 2 * (total + 1), 2), dtype=np.int64)
    offsets = [0]
    ends_a = []
    ends_b = []
    m = 0
    for y0 in range(h):
        for x0 in range(w):
            if not chain[y0, x0] or seen[y0, x0] or deg[y0, x0] >= 2:
                continue
            start = m
            out[m, 0], out[m, 1] = -1, -1  # room for the first node cell
            m += 1
            x, y = x0, y0
            n = 0
            while True:
                seen[y, x] = True
                out[m, 0], out[m, 1] = x, y
                m += 1
                n += 1
                fx = fy = -1
                for dy in (-1, 0, 1):
                    for dx in (-1, 0, 1):
                        nx, ny = x + dx, y + dy
                        inside = (dx or dy) and 0 <= nx < w and 0 <= ny < h
                        if inside and chain[ny, nx] and not seen[ny, nx] and fx < 0:
                            fx, fy = nx, ny
                if fx < 0:
                    break
                x, y = fx, fy
            ax, ay = _node_nbr(node_lab, out[start + 1, 0], out[start + 1, 1], -1, -1)
            if n == 1:
                bx, by = _node_nbr(node_lab, x, y, ax, ay)
            else:
                bx, by = _node_nbr(node_lab, x, y, -1, -1)
            if ax < 0 or bx < 0:
                m = start  # a dangling fragment, not attached to the graph
                continue
            out[start, 0], out[start, 1] = ax, ay
            out[m, 0], out[m, 1] = bx, by
            m += 1
            offsets.append(m)
            ends_a.append(node_lab[ay, ax])
            ends_b.append(node_lab[by, bx])
    ends = np.empty((len(ends_a), 2), dtype=np.int64)
    for k in range(len(ends_a)):
        ends[k, 0] = ends_a[k]
        ends[k, 1] = ends_b[k]
    return out[:m].copy(), np.array(offsets, dtype=np.int64), ends


@njit(cache=True, nogil=True)
def spread_labels(skel, lab):
    """Give every skeleton cell the label of the nearest labelled cell along the skeleton.

    ``lab`` (int32, 0 = unlabelled) is filled in place by a breadth-first search over the
    8-connected skeleton: a pruned spur's cells take the label of the corridor it hangs off.
    """
    h, w = skel.shape
    qy = np.empty(h * w, dtype=np.int64)
    qx = np.empty(h * w, dtype=np.int64)
    n = 0
    for y in range(h):
        for x in range(w):
            if lab[y, x] != 0 and skel[y, x]:
                qy[n] = y
                qx[n] = x
                n += 1
    i = 0
    while i < n:
        y, x = qy[i], qx[i]
        i += 1
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                ny, nx = y + dy, x + dx
                if 0 <= ny < h and 0 <= nx < w and skel[ny, nx] and lab[ny, nx] == 0:
                    lab[ny, nx] = lab[y, x]
                    qy[n] = ny
                    qx[n] = nx
                    n += 1
    return lab


def skeleton_graph(
    skel: np.ndarray, distance: BorderDistance | SkeletonDistance, forced: list[tuple[int, int]]
) -> SkeletonGraph:
    """Split a skeleton into node clusters and branches; ``forced`` cells are always nodes."""
    deg = _degree(skel)
    nodes = skel & (deg != 2)
    for x, y in forced:
        if skel[y, x]:
            nodes[y, x] = True
    node_lab, n_nodes = ndimage.label(nodes, structure=_EIGHT)
    clusters = [np.empty((0, 2), dtype=np.int64) for _ in range(n_nodes)]
    ys, xs = np.nonzero(node_lab)
    labs = node_lab[ys, xs] - 1
    order = np.argsort(labs, kind="stable")
    ys, xs, labs = ys[order], xs[order], labs[order]
    splits = np.searchsorted(labs, np.arange(1, n_nodes))
    for k, (cy, cx) in enumerate(zip(np.split(ys, splits), np.split(xs, splits), strict=True)):
        clusters[k] = np.stack([cx, cy], axis=1).astype(np.int64)

    chain = skel & ~nodes
    cells, offsets, ends = _trace_chains(chain, node_lab.astype(np.int32))
    branches = [
        Branch(
            a=int(ends[k, 0]) - 1,
            b=int(ends[k, 1]) - 1,
            cells=cells[offsets[k] : offsets[k + 1]].astype(np.int64),
        )
        for k in range(len(ends))
    ]
    # adjacent node clusters never touch (they would be one cluster), but two node cells of
    # different clusters may be joined by a diagonal step through no chain cell: impossible
    # under 8-connected labelling, so branches above are all the edges.
    return SkeletonGraph(skeleton=skel, clusters=clusters, branches=branches, distance=distance)
