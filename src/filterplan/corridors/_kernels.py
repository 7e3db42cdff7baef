"""Compiled kernels of the corridor planner (numba, cached on disk, GIL released).

Each is called through a small Python function of the stage that needs it: the geodesic
nearest-skeleton sweep by :mod:`filterplan.corridors.partition`, the crossing search window by
:mod:`filterplan.corridors.costs`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["geodesic_nearest", "crossing_window"]


@njit(cache=True, nogil=True)
def geodesic_nearest(skel, mask):  # pragma: no cover - compiled
    hh, ww = skel.shape
    # a padded grid (one blocked cell round the map) needs no bounds checks
    pw = ww + 2
    n = (hh + 2) * pw
    inside = np.zeros(n, dtype=np.bool_)
    for y in range(hh):
        for x in range(ww):
            inside[(y + 1) * pw + x + 1] = mask[y, x]
    src = np.full(n, -1, dtype=np.int32)  # padded index of the nearest skeleton cell
    dist = np.full(n, np.iinfo(np.int32).max, dtype=np.int32)
    offs = np.array([-pw - 1, -pw, -pw + 1, -1, 1, pw - 1, pw, pw + 1], dtype=np.int64)
    wts = np.array([7, 5, 7, 5, 5, 7, 5, 7], dtype=np.int32)
    # a ring of 8 FIFO buckets: with weights 5 and 7 every live key is within 7 of the least
    cap = 4096
    buf = np.empty((8, cap), dtype=np.int32)
    head = np.zeros(8, dtype=np.int64)
    tail = np.zeros(8, dtype=np.int64)
    live = 0
    for y in range(hh):
        for x in range(ww):
            if skel[y, x]:
                f = (y + 1) * pw + x + 1
                dist[f] = 0
                src[f] = f
                if tail[0] == buf.shape[1]:
                    grown = np.empty((8, 2 * buf.shape[1]), dtype=np.int32)
                    grown[:, : buf.shape[1]] = buf
                    buf = grown
                buf[0, tail[0]] = f
                tail[0] += 1
                live += 1
    d = 0
    while live > 0:
        b = d & 7
        k = head[b]
        while k < tail[b]:
            f = buf[b, k]
            k += 1
            live -= 1
            if dist[f] != d:
                continue
            s0 = src[f]
            for j in range(8):
                g = f + offs[j]
                nd = d + wts[j]
                if inside[g] and nd < dist[g]:
                    dist[g] = nd
                    src[g] = s0
                    nb = nd & 7
                    if tail[nb] == buf.shape[1]:
                        if nb == b:
                            head[b] = k  # keep the entries still to be read
                        used = tail[nb] - head[nb]
                        if head[nb] > 0:  # compact before growing
                            buf[nb, :used] = buf[nb, head[nb] : tail[nb]].copy()
                            if nb == b:
                                k -= head[nb]
                            head[nb] = 0
                            tail[nb] = used
                        if tail[nb] == buf.shape[1]:
                            grown = np.empty((8, 2 * buf.shape[1]), dtype=np.int32)
                            grown[:, : buf.shape[1]] = buf
                            buf = grown
                    buf[nb, tail[nb]] = g
                    tail[nb] += 1
                    live += 1
        head[b] = 0
        tail[b] = 0
        d += 1
    near = np.full((hh, ww), -1, dtype=np.int64)
    for y in range(hh):
        for x in range(ww):
            q = src[(y + 1) * pw + x + 1]
            if q >= 0:
                qy = q // pw - 1
                near[y, x] = qy * ww + (q - (qy + 1) * pw - 1)
    return near


@njit(cache=True, nogil=True)
def crossing_window(
    part, lab, usable, cost, g, h, labels, a1, b1, za, zay, zax, zb, zby, zbx, med_y, med_x
):  # pragma: no cover - compiled
    """One corridor's search window, flattened: step costs (+inf off the allowed cells), the
    cost to goal as A* heuristic, and for each direction the seeds (cells of the start disc,
    at their cost from the start) and the target cells (of the end disc)."""
    hh, ww = part.shape
    n = hh * ww
    own = np.zeros((hh, ww), dtype=np.bool_)
    for y in range(hh):
        for x in range(ww):
            p = part[y, x]
            hit = lab[y, x] == a1 or lab[y, x] == b1
            if not hit and p >= 0:
                for q in labels:
                    if p == q:
                        hit = True
                        break
            own[y, x] = hit
    # dilation by 2 steps of 4-connectivity (what scipy's binary_dilation(iterations=2) does),
    # painted from the own cells (a fraction of the window)
    allowed = np.zeros(n, dtype=np.bool_)
    for y in range(hh):
        for x in range(ww):
            if not own[y, x]:
                continue
            for dy in range(-2, 3):
                yy = y + dy
                if yy < 0 or yy >= hh:
                    continue
                r = 2 - abs(dy)
                for dx in range(-r, r + 1):
                    xx = x + dx
                    if 0 <= xx < ww and usable[yy, xx]:
                        allowed[yy * ww + xx] = True
    for k in range(med_y.shape[0]):
        if usable[med_y[k], med_x[k]]:
            allowed[med_y[k] * ww + med_x[k]] = True
    sub_cost = np.full(n, np.inf)
    pot = np.full(n, np.inf)
    in_a = np.zeros(n, dtype=np.bool_)
    in_b = np.zeros(n, dtype=np.bool_)
    na = 0
    nb = 0
    for y in range(hh):
        for x in range(ww):
            f = y * ww + x
            if not allowed[f]:
                continue
            sub_cost[f] = cost[y, x]
            pot[f] = h[y, x]
            ya, xa = y - zay, x - zax
            if 0 <= ya < za.shape[0] and 0 <= xa < za.shape[1] and za[ya, xa]:
                in_a[f] = True
                na += 1
            yb, xb = y - zby, x - zbx
            if 0 <= yb < zb.shape[0] and 0 <= xb < zb.shape[1] and zb[yb, xb]:
                in_b[f] = True
                nb += 1
    seeds_a = np.empty(na, dtype=np.int64)
    init_a = np.empty(na)
    seeds_b = np.empty(nb, dtype=np.int64)
    init_b = np.empty(nb)
    ka = 0
    kb = 0
    for f in range(n):
        y = f // ww
        x = f - y * ww
        t = g[y, x] + h[y, x]
        if in_a[f] and t < np.inf:
            seeds_a[ka] = f
            init_a[ka] = g[y, x]
            ka += 1
        if in_b[f] and t < np.inf:
            seeds_b[kb] = f
            init_b[kb] = g[y, x]
            kb += 1
    return sub_cost, pot, seeds_a[:ka], init_a[:ka], in_b, seeds_b[:kb], init_b[:kb], in_a
