"""Zhang–Suen thinning, bit-identical to scikit-image's 2-D ``skeletonize``, in time proportional
to the pixels it touches.

scikit-image's ``skeletonize`` (default 2-D method) alternates two sub-iterations until a full
iteration deletes nothing, and each sub-iteration rescans the whole image: a region whose widest
part is 2r cells across costs about 2r full scans. Here the image is cropped to the mask's
bounding box (plus a background ring: scikit-image treats everything beyond the array as
background) and each sub-iteration only examines *candidates*:

* sub-iteration 0: every set pixel with a background 8-neighbour (a pixel whose eight
  neighbours are all set is never deleted);
* sub-iteration 1: those still set, plus the set 8-neighbours of the pixels 0 deleted;
* sub-iteration k >= 2: the set 8-neighbours of the pixels deleted by k - 1 and k - 2.

Why this is exact. Sub-iteration k decides every pixel on the image as it was when k started,
with table ``k % 2``, then deletes them together. Claim: every pixel that k deletes is one of
its candidates. k = 0: it has a background neighbour. k = 1: it has a background neighbour,
which it already had at 0 or which 0 deleted. k >= 2: if a pixel p that k deletes were no
candidate, no neighbour of p changed during k - 2 and k - 1, so p had the same neighbourhood at
k - 2, under the same table, and k - 2 deleted it (by the claim for k - 2, p was one of its
candidates) -- yet p is still set at k. So the deletions, hence the images, are those of the
full rescans, sub-iteration by sub-iteration. A sub-iteration without candidates deletes
nothing, and the next one has none either (the pixels k - 1 deleted have no set neighbours,
or those would be candidates of k): the image is a fixed point of both sub-iterations, the
image where scikit-image stops.

The lookup table is scikit-image's, not the paper's: at 25 of the 256 neighbourhoods its
verdict differs from Zhang and Suen's conditions (it is hand-made; scikit-image issue #6175
asks how it was generated). The table here is built from the paper's conditions plus those 25
exceptions, written as patterns of our own (scikit-image is BSD-3-Clause licensed; its code is
not copied). ``tests/corridors/test_thinning.py`` compares against scikit-image directly.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["zhang_thinning"]

# Neighbourhood code: bit i set when neighbour i is set, neighbours in this order (row, col
# offsets) -- the order scikit-image indexes its table with.
_OFFSETS = ((-1, -1), (-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1))

#: Where scikit-image's table departs from the paper: neighbourhood (rows top to bottom, the
#: centre is the pixel decided) -> the sub-iterations deleting it (bit 0: first, bit 1: second).
_SKIMAGE_DEPARTURES = {
    "##. .#. ...": 1,  # paper: 3
    ".## .#. ...": 1,  # paper: 3
    ".#. .## ...": 3,  # paper: 0
    "##. .## ...": 1,  # paper: 0
    "..# .## ...": 1,  # paper: 3
    ".## .## ...": 1,  # paper: 3
    "... .## ..#": 2,  # paper: 3
    ".#. .## ..#": 2,  # paper: 0
    "... .## .#.": 3,  # paper: 0
    "... .#. .##": 0,  # paper: 3
    "... .## .##": 2,  # paper: 3
    "... .#. ##.": 2,  # paper: 3
    "... .## ##.": 2,  # paper: 0
    "..# .## ##.": 2,  # paper: 0
    "#.. ##. ...": 0,  # paper: 3
    ".#. ##. ...": 3,  # paper: 0
    "##. ##. ...": 1,  # paper: 3
    ".## ##. ...": 1,  # paper: 0
    "... ##. .#.": 3,  # paper: 0
    "#.. ##. .#.": 1,  # paper: 0
    "... ##. .##": 2,  # paper: 0
    "... ##. #..": 2,  # paper: 3
    ".#. ##. #..": 1,  # paper: 0
    ".## ##. #..": 1,  # paper: 0
    "... ##. ##.": 2,  # paper: 3
}


def _code_of(pattern: str) -> int:
    rows = pattern.split()
    return sum(1 << i for i, (dr, dc) in enumerate(_OFFSETS) if rows[1 + dr][1 + dc] == "#")


def _paper_verdict(code: int) -> int:
    # Zhang & Suen (1984): P2..P9 clockwise from north; 2 <= B <= 6 set neighbours, A == 1
    # background-to-set transitions around the ring, then each sub-iteration's own condition.
    at = {off: (code >> i) & 1 for i, off in enumerate(_OFFSETS)}
    ring = [at[o] for o in ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))]
    n, e, s, w = ring[0], ring[2], ring[4], ring[6]
    b = sum(ring)
    a = sum(1 for i in range(8) if not ring[i] and ring[(i + 1) % 8])
    if not (2 <= b <= 6 and a == 1):
        return 0
    first = n * e * s == 0 and e * s * w == 0
    second = n * e * w == 0 and n * s * w == 0
    return int(first) | (int(second) << 1)


def _table() -> np.ndarray:
    lut = np.array([_paper_verdict(c) for c in range(256)], dtype=np.uint8)
    for pattern, verdict in _SKIMAGE_DEPARTURES.items():
        lut[_code_of(pattern)] = verdict
    assert lut[255] == 0  # a pixel with all neighbours set is never deleted (candidate rule)
    return lut


_LUT = _table()


# Cell states in the working image: background 0, set 1, set and queued (a candidate of the
# coming sub-iteration) 3 -- one byte per cell, so the dedupe flag shares the cache lines.
_QUEUED = 3


@njit(cache=True, inline="always")
def _code(img, p, w):
    return (
        np.int64(1 & img[p - w - 1])
        | (np.int64(1 & img[p - w]) << 1)
        | (np.int64(1 & img[p - w + 1]) << 2)
        | (np.int64(1 & img[p + 1]) << 3)
        | (np.int64(1 & img[p + w + 1]) << 4)
        | (np.int64(1 & img[p + w]) << 5)
        | (np.int64(1 & img[p + w - 1]) << 6)
        | (np.int64(1 & img[p - 1]) << 7)
    )


@njit(cache=True, inline="always")
def _room(buf, n):
    # buf itself if it holds n entries, else a larger empty buffer
    if buf.shape[0] >= n:
        return buf
    return np.empty(max(n, 2 * buf.shape[0]), dtype=buf.dtype)


@njit(cache=True, inline="always")
def _queue_neighbours(img, w, cells, n, out, m):
    # the set, not yet queued 8-neighbours of cells[:n], appended to out[m:]
    for i in range(n):
        d = cells[i]
        for q in (d - w - 1, d - w, d - w + 1, d - 1, d + 1, d + w - 1, d + w, d + w + 1):
            if img[q] == 1:
                img[q] = _QUEUED
                out[m] = q
                m += 1
    return m


@njit(cache=True, nogil=True)
def _thin(img, w, lut):
    """Thin ``img`` (flat uint8 0/1, rows of ``w``, background first/last row and column) in
    place; returns the number of sub-iterations run."""
    size = img.shape[0]
    cand = np.empty(4 * w, dtype=np.int64)
    nc = 0
    for row in range(w, size - w, w):
        if cand.shape[0] < nc + w:
            grown = np.empty(2 * cand.shape[0] + w, dtype=np.int64)
            grown[:nc] = cand[:nc]
            cand = grown
        for p in range(row + 1, row + w - 1):
            if img[p] and _code(img, p, w) != 255:
                img[p] = _QUEUED
                cand[nc] = p
                nc += 1
    nxt = np.empty(0, dtype=np.int64)
    dels = np.empty(0, dtype=np.int64)  # deleted by this sub-iteration
    old = np.empty(0, dtype=np.int64)  # deleted by the one before
    n_old = 0
    k = 0
    while nc > 0:
        bit = 1 + (k & 1)
        dels = _room(dels, nc)
        nd = 0
        # decide all on the image as it is, then delete together (a parallel step)
        for i in range(nc):
            p = cand[i]
            img[p] = 1
            if lut[_code(img, p, w)] & bit:
                dels[nd] = p
                nd += 1
        for i in range(nd):
            img[dels[i]] = 0
        nn = 0
        nxt = _room(nxt, (nc if k == 0 else 0) + 8 * (nd + n_old))
        if k == 0:
            # the second table has not seen these pixels yet
            for i in range(nc):
                p = cand[i]
                if img[p]:
                    img[p] = _QUEUED
                    nxt[nn] = p
                    nn += 1
        nn = _queue_neighbours(img, w, dels, nd, nxt, nn)
        nn = _queue_neighbours(img, w, old, n_old, nxt, nn)
        cand, nxt = nxt, cand
        nc = nn
        dels, old = old, dels
        n_old = nd
        k += 1
    return k


def zhang_thinning(mask: np.ndarray) -> np.ndarray:
    """``skimage.morphology.skeletonize(mask)`` (2-D, Zhang–Suen), bit for bit, but faster.

    Cells beyond the array count as background, as in scikit-image. Nonzero is foreground.
    """
    image = np.asarray(mask)
    if image.ndim != 2:
        raise ValueError(f"zhang_thinning needs a 2-D mask, got {image.ndim}-D")
    image = image.astype(bool, copy=False)
    out = np.zeros(image.shape, dtype=bool)
    rows = np.flatnonzero(image.any(axis=1))
    if rows.size == 0:
        return out
    cols = np.flatnonzero(image.any(axis=0))
    r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
    work = np.zeros((r1 - r0 + 2, c1 - c0 + 2), dtype=np.uint8)
    work[1:-1, 1:-1] = image[r0:r1, c0:c1].view(np.uint8)
    _thin(work.reshape(-1), work.shape[1], _LUT)
    out[r0:r1, c0:c1] = work[1:-1, 1:-1].view(bool)  # all 0/1 again: no cell is left queued
    return out
