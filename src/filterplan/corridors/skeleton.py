"""The region's Voronoi skeleton as a graph: node clusters (crossroads, dead ends, start, goal)
joined by branches (chains of skeleton cells).

scikit-image's thinning gives the medial skeleton; the graph is read off it directly (no skan:
its numba compile would cost more than the whole extraction on typical maps).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from skimage.morphology import skeletonize

__all__ = ["SkeletonGraph", "Branch", "skeleton_graph", "attach_to_skeleton"]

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
    distance: np.ndarray  # distance (cells) from each cell to the region's border


def medial_skeleton(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Skeleton of a mask and the Euclidean distance (cells) to its border, border-safe."""
    padded = np.pad(mask, 1)
    distance = ndimage.distance_transform_edt(padded)[1:-1, 1:-1]
    skel = skeletonize(padded)[1:-1, 1:-1]
    return skel & mask, distance


def attach_to_skeleton(skel: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Join both ends of a path (n, 2 cells) to the skeleton along the path itself.

    Walks from each end until the path touches the skeleton (or an 8-neighbour of it) and adds
    the walked cells, so start and goal become skeleton end points joined to the corridors.
    """
    skel = skel.copy()
    near = ndimage.binary_dilation(skel, structure=_EIGHT) if skel.any() else skel
    if not skel.any():
        skel[path[:, 1], path[:, 0]] = True
        return skel
    for seq in (path, path[::-1]):
        for k, (x, y) in enumerate(seq):
            if near[y, x]:
                sub = seq[: k + 1]
                skel[sub[:, 1], sub[:, 0]] = True
                break
        else:  # pragma: no cover - the optimal path lies in the region, which the skeleton spans
            skel[seq[:, 1], seq[:, 0]] = True
    return skel


def _degree(skel: np.ndarray) -> np.ndarray:
    k = np.ones((3, 3), dtype=np.int32)
    k[1, 1] = 0
    return ndimage.convolve(skel.astype(np.int32), k, mode="constant") * skel


def skeleton_graph(
    skel: np.ndarray, distance: np.ndarray, forced: list[tuple[int, int]]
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
    chain_lab, n_chains = ndimage.label(chain, structure=_EIGHT)
    h, w = skel.shape
    branches: list[Branch] = []
    objects = ndimage.find_objects(chain_lab)
    for k in range(n_chains):
        sl = objects[k]
        sub = chain_lab[sl] == k + 1
        cy, cx = np.nonzero(sub)
        cells = list(zip((cx + sl[1].start).tolist(), (cy + sl[0].start).tolist(), strict=True))
        cellset = set(cells)

        def chain_nbrs(c, cellset=cellset):
            x, y = c
            return [(x + dx, y + dy) for dx, dy in _NEIGHBOURS if (x + dx, y + dy) in cellset]

        ends = [c for c in cells if len(chain_nbrs(c)) < 2]
        if not ends:
            continue  # an isolated ring with no node: joins nothing
        first = min(ends)
        ordered = [first]
        prev = None
        cur = first
        while True:
            nxt = [c for c in chain_nbrs(cur) if c != prev]
            if not nxt or len(ordered) > len(cells):
                break
            prev, cur = cur, nxt[0]
            ordered.append(cur)

        def node_nbr(c, other=None):
            x, y = c
            best = None
            for dx, dy in _NEIGHBOURS:
                nx_, ny_ = x + dx, y + dy
                if 0 <= nx_ < w and 0 <= ny_ < h and node_lab[ny_, nx_]:
                    cand = (abs(dx) + abs(dy), (nx_, ny_))
                    if other is not None and (nx_, ny_) == other:
                        continue
                    if best is None or cand < best:
                        best = cand
            return None if best is None else best[1]

        na = node_nbr(ordered[0])
        nb = node_nbr(ordered[-1], other=na if len(ordered) == 1 else None)
        if na is None or nb is None:
            continue  # a dangling fragment, not attached to the graph
        full = [na, *ordered, nb]
        branches.append(
            Branch(
                a=int(node_lab[na[1], na[0]]) - 1,
                b=int(node_lab[nb[1], nb[0]]) - 1,
                cells=np.asarray(full, dtype=np.int64),
            )
        )
    # adjacent node clusters never touch (they would be one cluster), but two node cells of
    # different clusters may be joined by a diagonal step through no chain cell: impossible
    # under 8-connected labelling, so branches above are all the edges.
    return SkeletonGraph(skeleton=skel, clusters=clusters, branches=branches, distance=distance)
