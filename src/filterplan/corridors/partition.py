"""The region's cells shared among corridors: each cell goes to its nearest skeleton cell.

Nearest *through the region* (a compiled chamfer 5-7 sweep, :mod:`filterplan.corridors._kernels`),
so that a cell never belongs to a branch on the other side of an obstacle.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from filterplan.corridors._kernels import geodesic_nearest
from filterplan.corridors.skeleton import spread_labels

__all__ = ["nearest_skeleton", "voronoi_partition"]


def nearest_skeleton(skel: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
    """Flat index of the nearest skeleton cell for every cell.

    With ``mask``, nearest *through* the mask (a chamfer 5-7 distance, within 8 % of the
    Euclidean one), -1 outside it: a cell never belongs to a skeleton branch on the other
    side of an obstacle, and only the region is visited (faster than a whole-map transform).
    Without, the Euclidean nearest (one feature transform of the whole map).
    """
    if mask is None:
        _, idx = ndimage.distance_transform_edt(~skel, return_indices=True)
        return (idx[0].astype(np.int64) * skel.shape[1] + idx[1]).astype(np.int64)
    mask = np.ascontiguousarray(mask | skel, dtype=np.bool_)
    near = geodesic_nearest(np.ascontiguousarray(skel, dtype=np.bool_), mask)
    lost = mask & (near < 0)
    if lost.any():  # pragma: no cover - every part of a region holds skeleton cells
        euclid = nearest_skeleton(skel)
        near[lost] = euclid[lost]
    return near


def voronoi_partition(
    near: np.ndarray,
    medians: list[np.ndarray],
    mask: np.ndarray,
    skel: np.ndarray | None = None,
) -> np.ndarray:
    """Index of the median owning each cell of ``mask`` (-1 elsewhere).

    A cell belongs to the median that holds its nearest skeleton cell. With ``skel``, skeleton
    cells on no median (pruned spurs) first take the label of the median they hang off, so
    the corridors' cells cover the region; without, such cells belong to no corridor.
    """
    h, w = mask.shape
    lab = np.zeros((h, w), dtype=np.int32)
    for n, cells in enumerate(medians, start=1):
        lab[cells[:, 1], cells[:, 0]] = n
    if skel is not None:
        spread_labels(skel, lab)
    return np.where(mask, lab.ravel()[near] - 1, -1).astype(np.int32)
