"""Compiled kernels: exact 8-connected Dijkstra on flat cell indices and descent along its result.

Cells are flat indices ``y * w + x`` of the unpadded grid, so the distance array *is* the result
(no copy). Instead of padding, every cell carries flag bits in ``state`` saying which of its four
sides are the map edge, plus BLOCKED (obstacle) and DONE (distance final).

Two exact priority queues share the relaxation code:

* ``dijkstra_buckets``: Dinitz's bucket queue. Buckets are ``width`` = the smallest possible
  step cost wide, so no cell can improve another cell of the same bucket and a bucket can be
  settled in any order. O(1) per operation; used while max step / min step is moderate.
* ``dijkstra_heap``: indexed 4-ary heap with decrease-key, for any cost range.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "DONE",
    "prepare",
    "dijkstra_buckets",
    "dijkstra_heap",
    "descend",
]

DONE = np.uint8(1)
EDGE = np.uint8(2)
NO_N = np.uint8(4)
NO_W = np.uint8(8)
NO_E = np.uint8(16)
NO_S = np.uint8(32)


@njit(cache=True)
def prepare(cost: np.ndarray, w: int, state: np.ndarray) -> tuple[float, float]:
    """Fill ``state`` with the map-edge flags of each flat cell; return (min, max) finite cost."""
    n = cost.shape[0]
    h = n // w
    cmin = np.inf
    cmax = 0.0
    for y in range(h):
        fy = np.uint8(0)
        if y == 0:
            fy |= NO_N | EDGE
        if y == h - 1:
            fy |= NO_S | EDGE
        row = y * w
        for x in range(w):
            f = fy
            if x == 0:
                f |= NO_W | EDGE
            if x == w - 1:
                f |= NO_E | EDGE
            c = cost[row + x]
            if c < np.inf:
                cmin = min(cmin, c)
                cmax = max(cmax, c)
            state[row + x] = f
    return cmin, cmax


@njit(cache=True, inline="always")
def _offer(v, nd, dist, out_v, out_d, m):
    # Branch-free on purpose: with random obstacles the comparison is unpredictable and a
    # branch here costs several times the whole relaxation. Blocked cells have nd = +inf and
    # settled cells a dist below nd, so neither is ever lowered.
    dv = dist[v]
    better = nd < dv
    dist[v] = min(nd, dv)
    out_v[m] = v
    out_d[m] = nd
    return m + better


@njit(cache=True, inline="always")
def _relax_all(u, d, cost, state, w, half_orth, half_diag, dist, out_v, out_d):
    # Lower dist of every neighbour reachable from u through d; the improved ones go to out_*.
    f = state[u]
    cu = cost[u]
    if not f & EDGE:
        vn = u - w
        vs = u + w
        cn = cost[vn]
        cw = cost[u - 1]
        ce = cost[u + 1]
        cs = cost[vs]
        pn = cn < np.inf
        pw = cw < np.inf
        pe = ce < np.inf
        ps = cs < np.inf
        m = _offer(vn, d + (cu + cn) * half_orth, dist, out_v, out_d, 0)
        m = _offer(u - 1, d + (cu + cw) * half_orth, dist, out_v, out_d, m)
        m = _offer(u + 1, d + (cu + ce) * half_orth, dist, out_v, out_d, m)
        m = _offer(vs, d + (cu + cs) * half_orth, dist, out_v, out_d, m)
        # Diagonals only between two passable orthogonal neighbours (no corner cutting).
        v = vn - 1
        nd = d + (cu + cost[v]) * half_diag
        m = _offer(v, nd if pn & pw else np.inf, dist, out_v, out_d, m)
        v = vn + 1
        nd = d + (cu + cost[v]) * half_diag
        m = _offer(v, nd if pn & pe else np.inf, dist, out_v, out_d, m)
        v = vs - 1
        nd = d + (cu + cost[v]) * half_diag
        m = _offer(v, nd if ps & pw else np.inf, dist, out_v, out_d, m)
        v = vs + 1
        nd = d + (cu + cost[v]) * half_diag
        m = _offer(v, nd if ps & pe else np.inf, dist, out_v, out_d, m)
        return m
    # Map edge: the same with explicit checks; a missing side counts as blocked.
    m = 0
    pn = False
    pw = False
    pe = False
    ps = False
    if not f & NO_N:
        v = u - w
        pn = cost[v] < np.inf
        m = _offer(v, d + (cu + cost[v]) * half_orth, dist, out_v, out_d, m)
    if not f & NO_W:
        v = u - 1
        pw = cost[v] < np.inf
        m = _offer(v, d + (cu + cost[v]) * half_orth, dist, out_v, out_d, m)
    if not f & NO_E:
        v = u + 1
        pe = cost[v] < np.inf
        m = _offer(v, d + (cu + cost[v]) * half_orth, dist, out_v, out_d, m)
    if not f & NO_S:
        v = u + w
        ps = cost[v] < np.inf
        m = _offer(v, d + (cu + cost[v]) * half_orth, dist, out_v, out_d, m)
    if pn and pw:
        v = u - w - 1
        m = _offer(v, d + (cu + cost[v]) * half_diag, dist, out_v, out_d, m)
    if pn and pe:
        v = u - w + 1
        m = _offer(v, d + (cu + cost[v]) * half_diag, dist, out_v, out_d, m)
    if ps and pw:
        v = u + w - 1
        m = _offer(v, d + (cu + cost[v]) * half_diag, dist, out_v, out_d, m)
    if ps and pe:
        v = u + w + 1
        m = _offer(v, d + (cu + cost[v]) * half_diag, dist, out_v, out_d, m)
    return m


@njit(cache=True)
def _bucket_pass(cost, state, w, half_orth, half_diag, target, width, dist, buf, cnt, reg, fb):
    # The hot loop of dijkstra_buckets. `buf` is never reallocated in here (that would slow
    # every access down); when a bucket might overflow it saves its position in `reg`
    # (bucket, index in bucket, live entries, fullest-bucket bound) and returns False.
    # fb[0] is the bound, lowered to the target's cost once the target is settled.
    bound = fb[0]
    inv = 1.0 / width
    mask = cnt.shape[0] - 1
    cap = buf.shape[1] - 8
    out_v = np.empty(8, dtype=np.int64)
    out_d = np.empty(8, dtype=np.float64)
    b = reg[0]
    i = reg[1]
    live = reg[2]
    hi = reg[3]
    while live > 0:
        if (b - 1) * width > bound:
            break
        slot = b & mask
        while i < cnt[slot]:
            if hi > cap:
                hi = cnt.max()
                if hi > cap:
                    reg[0] = b
                    reg[1] = i
                    reg[2] = live
                    reg[3] = hi
                    fb[0] = bound
                    return False
            u = buf[slot, i]
            i += 1
            if state[u] & DONE:
                continue
            d = dist[u]
            if d > bound:
                # Dropped unless a cell within the bound lowers it again.
                dist[u] = np.inf
                continue
            state[u] |= DONE
            if u == target:
                bound = d
            m = _relax_all(u, d, cost, state, w, half_orth, half_diag, dist, out_v, out_d)
            for j in range(m):
                # Rounding may put a neighbour in the current bucket; it is then taken later
                # in this same pass.
                t = max(np.int64(out_d[j] * inv), b) & mask
                c = cnt[t]
                buf[t, c] = out_v[j]
                cnt[t] = c + 1
                hi = max(hi, c + 1)
            live += m
        live -= cnt[slot]
        cnt[slot] = 0
        i = 0
        b += 1
    return True


@njit(cache=True)
def dijkstra_buckets(
    cost: np.ndarray,
    state: np.ndarray,
    w: int,
    sources: np.ndarray,
    half_orth: float,
    half_diag: float,
    bound: float,
    target: int,
    width: float,
    nbuckets: int,
    dist: np.ndarray,
) -> None:
    """Fill ``dist`` (all +inf on entry) with costs from the sources; > bound stays +inf.

    With ``target`` >= 0 the search stops once that cell is settled (the bound becomes its
    cost), which is all a single path needs.

    ``width`` must not exceed the cheapest step; ``nbuckets`` is a power of two and
    ``nbuckets * width`` exceeds the dearest step plus two widths. Buckets form a ring of
    arrays filled and emptied in FIFO order (good locality along the wavefront); a cell that
    improves again leaves a stale entry behind, skipped once the cell is DONE.
    """
    cap = 4096
    while cap < sources.shape[0] + 8:
        cap *= 2
    buf = np.empty((nbuckets, cap), dtype=np.int32)
    cnt = np.zeros(nbuckets, dtype=np.int64)
    for k in range(sources.shape[0]):
        s = sources[k]
        if dist[s] != 0.0:
            dist[s] = 0.0
            buf[0, cnt[0]] = s
            cnt[0] += 1
    reg = np.array([0, 0, cnt[0], cnt[0]], dtype=np.int64)
    fb = np.array([bound])
    while not _bucket_pass(
        cost, state, w, half_orth, half_diag, target, width, dist, buf, cnt, reg, fb
    ):
        grown = np.empty((nbuckets, 2 * buf.shape[1]), dtype=np.int32)
        grown[:, : buf.shape[1]] = buf
        buf = grown
    # Early stop: cells still waiting have tentative costs above the bound.
    for t in range(nbuckets):
        for i in range(cnt[t]):
            u = buf[t, i]
            if not state[u] & DONE:
                dist[u] = np.inf


@njit(cache=True, inline="always")
def _sift_up(keys, nodes, pos, i, key, node):
    # Move the hole at i up until `key` fits, then store (key, node) there.
    while i > 0:
        parent = (i - 1) >> 2
        pk = keys[parent]
        if pk <= key:
            break
        pn = nodes[parent]
        keys[i] = pk
        nodes[i] = pn
        pos[pn] = i
        i = parent
    keys[i] = key
    nodes[i] = node
    pos[node] = i


@njit(cache=True)
def dijkstra_heap(
    cost: np.ndarray,
    state: np.ndarray,
    w: int,
    sources: np.ndarray,
    half_orth: float,
    half_diag: float,
    bound: float,
    target: int,
    dist: np.ndarray,
) -> None:
    """Same contract as ``dijkstra_buckets`` with an indexed 4-ary heap (any cost range)."""
    n = cost.shape[0]
    pos = np.full(n, -1, dtype=np.int64)
    cap = 1024
    keys = np.empty(cap, dtype=np.float64)
    nodes = np.empty(cap, dtype=np.int64)
    size = 0
    out_v = np.empty(8, dtype=np.int64)
    out_d = np.empty(8, dtype=np.float64)
    for k in range(sources.shape[0]):
        s = sources[k]
        if dist[s] == 0.0:
            continue
        dist[s] = 0.0
        if size == cap:
            keys = np.concatenate((keys, np.empty(cap, dtype=np.float64)))
            nodes = np.concatenate((nodes, np.empty(cap, dtype=np.int64)))
            cap *= 2
        _sift_up(keys, nodes, pos, size, 0.0, s)
        size += 1
    while size > 0:
        d = keys[0]
        if d > bound:
            break
        u = nodes[0]
        pos[u] = -1
        state[u] |= DONE
        if u == target:
            bound = d
        size -= 1
        if size > 0:
            # Sift the last entry down from the root through the hole.
            key = keys[size]
            node = nodes[size]
            i = 0
            while True:
                c = 4 * i + 1
                if c >= size:
                    break
                best = c
                bk = keys[c]
                last = c + 4 if c + 4 <= size else size
                for j in range(c + 1, last):
                    kj = keys[j]
                    if kj < bk:
                        bk = kj
                        best = j
                if bk >= key:
                    break
                bn = nodes[best]
                keys[i] = bk
                nodes[i] = bn
                pos[bn] = i
                i = best
            keys[i] = key
            nodes[i] = node
            pos[node] = i
        if size + 8 > cap:
            keys = np.concatenate((keys, np.empty(cap, dtype=np.float64)))
            nodes = np.concatenate((nodes, np.empty(cap, dtype=np.int64)))
            cap *= 2
        m = _relax_all(u, d, cost, state, w, half_orth, half_diag, dist, out_v, out_d)
        for j in range(m):
            v = out_v[j]
            p = pos[v]
            if p < 0:
                _sift_up(keys, nodes, pos, size, out_d[j], v)
                size += 1
            else:
                _sift_up(keys, nodes, pos, p, out_d[j], v)
    for i in range(size):
        dist[nodes[i]] = np.inf


@njit(cache=True)
def descend(
    cost: np.ndarray, nav: np.ndarray, tx: int, ty: int, half_orth: float, half_diag: float
) -> np.ndarray:
    """Cells (x, y) from a zero cell of ``nav`` up to (tx, ty), found by descending from (tx, ty).

    Each step goes to the neighbour n minimising nav[n] + step(n, current) among those with a
    lower nav value (same corner rule as Dijkstra). Returns an empty array if the descent gets
    stuck, which only happens when ``nav`` is not a navigation function of ``cost``.
    """
    h, w = cost.shape
    xs = np.empty(64, dtype=np.int64)
    ys = np.empty(64, dtype=np.int64)
    xs[0] = tx
    ys[0] = ty
    m = 1
    x = tx
    y = ty
    dxs = (0, -1, 1, 0, -1, 1, -1, 1)
    dys = (-1, 0, 0, 1, -1, -1, 1, 1)
    while nav[y, x] > 0.0:
        cur = nav[y, x]
        cc = cost[y, x]
        best = np.inf
        bx = -1
        by = -1
        for k in range(8):
            nx = x + dxs[k]
            ny = y + dys[k]
            if nx < 0 or ny < 0 or nx >= w or ny >= h:
                continue
            cn = cost[ny, nx]
            if not cn < np.inf:
                continue
            if k >= 4:
                if not (cost[y, nx] < np.inf and cost[ny, x] < np.inf):
                    continue
                val = nav[ny, nx] + (cn + cc) * half_diag
            else:
                val = nav[ny, nx] + (cn + cc) * half_orth
            if val < best and nav[ny, nx] < cur:
                best = val
                bx = nx
                by = ny
        if bx < 0:
            return np.empty((0, 2), dtype=np.int64)
        x = bx
        y = by
        if m == xs.shape[0]:
            xs = np.concatenate((xs, np.empty(m, dtype=np.int64)))
            ys = np.concatenate((ys, np.empty(m, dtype=np.int64)))
        xs[m] = x
        ys[m] = y
        m += 1
    out = np.empty((m, 2), dtype=np.int64)
    for i in range(m):
        out[i, 0] = xs[m - 1 - i]
        out[i, 1] = ys[m - 1 - i]
    return out
