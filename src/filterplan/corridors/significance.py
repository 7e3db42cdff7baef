"""Which holes of the navigation region are route choices.

A hole of the region (obstacles, or terrain no near-optimal path crosses, enclosed by the
region) splits it into two ways round. Those are *different routes* only when the hole is large
compared with the room the margin leaves: the region's mean width W = area / optimal length is
how far apart near-optimal paths can be. A rock whose way round is short against W sits inside
one route (the local planner drives round it); a wall, a lake or a line of bars long against W
separates lanes. The measure of a hole is the length of a way round it — half the perimeter of
its convex hull — and the hole is a route choice when that length is at least
``significance × W`` (default 1/3). Holes that are not route choices are filled: they stay
inside one corridor, which then contains an obstacle that its route goes round.

The rule is scale-free (a ratio of lengths) and monotonic in the margin: a larger margin widens
the region and shrinks its holes, so every route choice of a larger margin is one of a smaller
margin too, and routes stay inside the corridors of one sequence across margins.
``significance=0`` keeps every hole (the fine plan of earlier releases); ``min_hole_area``
(cells) fills holes too small to be anything but map noise, whatever the rule says.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from filterplan.errors import InputError

__all__ = ["DEFAULT_SIGNIFICANCE", "RouteChoices", "route_choices", "path_length"]

#: A hole is a route choice when a way round it is at least this share of the region's mean width.
DEFAULT_SIGNIFICANCE = 1.0 / 3.0


@dataclass(frozen=True)
class RouteChoices:
    """The region with the holes that are not route choices filled, and what was measured.

    ``mask``: region | filled holes; ``kept``: how many holes stay choices; ``holes``: how many
    the region has (noise included); ``mean_width``: W in cells; ``threshold``: the way-round
    length (cells) a hole needs.
    """

    mask: np.ndarray
    holes: int
    kept: int
    mean_width: float
    threshold: float


def path_length(cells: np.ndarray) -> float:
    """Length in cells of an 8-connected chain of cells (diagonal steps count sqrt 2).

    >>> path_length(np.array([[0, 0], [1, 1], [2, 1]]))
    2.414213562373095
    """
    c = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    if len(c) < 2:
        return 0.0
    d = np.abs(np.diff(c, axis=0)).sum(axis=1)
    return float(np.where(d == 2, np.sqrt(2.0), 1.0).sum())


def _half_hull_perimeter(hole: np.ndarray, y0: int, x0: int) -> float:
    """Half the perimeter of the convex hull of a hole's cells (as unit squares)."""
    from scipy.spatial import ConvexHull, QhullError

    edge = hole & ~ndimage.binary_erosion(hole)
    ys, xs = np.nonzero(edge)
    pts = np.stack([xs + x0, ys + y0], axis=1).astype(np.float64)
    corners = np.concatenate([pts + d for d in ((0, 0), (1, 0), (0, 1), (1, 1))])
    try:
        return float(ConvexHull(corners).area) / 2.0  # in 2-D, "area" is the perimeter
    except QhullError:  # pragma: no cover - four corners per cell are never degenerate
        return float(np.ptp(corners[:, 0]) + np.ptp(corners[:, 1]))


def route_choices(
    region: np.ndarray,
    optimal_length: float,
    *,
    significance: float = DEFAULT_SIGNIFICANCE,
    min_hole_area: int = 13,
) -> RouteChoices:
    """The region with every hole that is not a route choice filled (see the module doc).

    ``optimal_length``: the optimal path's length in cells.

    >>> m = np.ones((30, 60), bool); m[14:16, 29:31] = False; m[5:25, 10:20] = False
    >>> r = route_choices(m, 58.0)
    >>> r.kept, bool(r.mask[15, 30]), bool(r.mask[15, 15])
    (1, True, False)
    """
    if not (significance >= 0 and np.isfinite(significance)):
        raise InputError(f"significance must be a number >= 0, got {significance!r}")
    if min_hole_area < 0:
        raise InputError(f"min_hole_area must be >= 0, got {min_hole_area}")
    region = np.asarray(region, dtype=bool)
    labels, n = ndimage.label(~region)
    if n == 0:
        return RouteChoices(region, 0, 0, 0.0, 0.0)
    border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    hole = np.ones(n + 1, dtype=bool)
    hole[0] = False
    hole[border] = False
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    filled_area = int(region.sum() + sizes[hole].sum())
    width = filled_area / max(optimal_length, 1.0)
    threshold = significance * width
    keep = hole & (sizes >= max(min_hole_area, 1))
    # boxes of the candidates only: clutter makes tens of thousands of one-cell holes
    candidates = np.flatnonzero(keep)
    if candidates.size:
        boxes = ndimage.find_objects(np.where(keep[labels], labels, 0), int(candidates[-1]))
    for i in candidates:
        sl = boxes[i - 1]
        h, w = sl[0].stop - sl[0].start, sl[1].stop - sl[1].start
        # a way round is at least the box's longer side and at most its half-perimeter
        if h + w < threshold:
            keep[i] = False
        elif max(h, w) < threshold:
            keep[i] = _half_hull_perimeter(labels[sl] == i, sl[0].start, sl[1].start) >= threshold
    fill = hole & ~keep
    return RouteChoices(
        mask=region | fill[labels],
        holes=int(hole.sum()),
        kept=int(keep.sum()),
        mean_width=float(width),
        threshold=float(threshold),
    )
