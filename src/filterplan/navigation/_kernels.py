"""Compiled kernels: exact 8-connected Dijkstra on flat cell indices and descent along its result.

Cells are flat indices ``y * w + x`` of the unpadded grid, so the distance array *is* the result
(no copy, no padding). The kernels keep no per-cell state besides ``dist``: a queue entry carries
the key it was pushed with and is stale once ``dist`` of its cell differs from that key, and
blocked cells (cost +inf) and settled cells (dist below any new offer) reject offers by plain
comparison. The only per-call O(map) work is allocating ``dist``.

Two exact priority queues share the relaxation code:

* ``dijkstra_buckets``: Dinitz's bucket queue. Buckets are ``width`` = the cheapest possible step
  wide, so no cell can improve another cell of the same bucket and a bucket can be settled in
  any order. O(1) per operation; used while dearest step / cheapest step is moderate.
* ``dijkstra_heap``: a lazy 4-ary heap (stale entries skipped), for any cost range.
* ``astar_to_targets``: the same heap keyed by cost + a consistent heuristic, stopping at the
  first target settled: the cheapest (cost + heuristic) over a set of target cells.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["cost_range", "dijkstra_buckets", "dijkstra_heap", "astar_to_targets", "descend"]


@njit(cache=True, nogil=True)
def cost_range(cost: np.ndarray) -> tuple[float, float]:
    """(min, max) of the finite costs; (inf, 0) when every cell is blocked."""
    cmin = np.inf
    cmax = 0.0
    for i in range(cost.shape[0]):
        c = cost[i]
        if c < np.inf:
            cmin = min(cmin, c)
            cmax = max(cmax, c)
    return cmin, cmax


@njit(cache=True, inline="always")
def _offer(v, nd, dist, out_v, out_d, m):
    # Branch-free on purpose: with random obstacles the comparison is unpredictable and a
    # branch here costs several times the whole relaxation. Blocked cells get nd = +inf and
    # settled cells have a dist below nd, so neither is ever lowered.
    dv = dist[v]
    better = nd < dv
    dist[v] = min(nd, dv)
    out_v[m] = v
    out_d[m] = nd
    return m + better


@njit(cache=True, inline="always")
def _relax_all(u, d, cost, w, h, inv_w, half_orth, half_diag, dist, out_v, out_d):
    # Lower dist of every neighbour reachable from u through d; the improved ones go to out_*.
    # Row by multiplication, not division: exact for (u + 0.5) / w while h * w < 2**51.
    y = np.int64((u + 0.5) * inv_w)
    x = u - y * w
    cu = cost[u]
    if 0 < x < w - 1 and 0 < y < h - 1:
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
    if y > 0:
        v = u - w
        pn = cost[v] < np.inf
        m = _offer(v, d + (cu + cost[v]) * half_orth, dist, out_v, out_d, m)
    if x > 0:
        v = u - 1
        pw = cost[v] < np.inf
        m = _offer(v, d + (cu + cost[v]) * half_orth, dist, out_v, out_d, m)
    if x < w - 1:
        v = u + 1
        pe = cost[v] < np.inf
        m = _offer(v, d + (cu + cost[v]) * half_orth, dist, out_v, out_d, m)
    if y < h - 1:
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


@njit(cache=True, nogil=True)
def _bucket_pass(cost, w, half_orth, half_diag, target, width, dist, buf_u, buf_k, cnt, reg, fb):
    # The hot loop of dijkstra_buckets. The buffers are never reallocated in here (that slows
    # every access down); when a bucket might overflow this saves its position in `reg`
    # (bucket, index in bucket, live entries, fullest-bucket bound) and returns False.
    # fb[0] is the bound, lowered to fb[1] * d + fb[2] once the target is settled at cost d.
    h = cost.shape[0] // w
    inv_w = 1.0 / w
    bound = fb[0]
    inv = 1.0 / width
    mask = cnt.shape[0] - 1
    cap = buf_u.shape[1] - 8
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
            u = buf_u[slot, i]
            key = buf_k[slot, i]
            i += 1
            d = dist[u]
            if key != d:
                continue  # stale: the cell improved after this entry was queued
            if d > bound:
                # Dropped unless a cell within the bound lowers it again.
                dist[u] = np.inf
                continue
            if u == target:
                bound = min(bound, fb[1] * d + fb[2])
            m = _relax_all(u, d, cost, w, h, inv_w, half_orth, half_diag, dist, out_v, out_d)
            for j in range(m):
                # Rounding may put a neighbour in the current bucket; it is then taken later
                # in this same pass.
                t = max(np.int64(out_d[j] * inv), b) & mask
                c = cnt[t]
                buf_u[t, c] = out_v[j]
                buf_k[t, c] = out_d[j]
                cnt[t] = c + 1
                hi = max(hi, c + 1)
            live += m
        live -= cnt[slot]
        cnt[slot] = 0
        i = 0
        b += 1
    fb[0] = bound
    return True


@njit(cache=True, nogil=True)
def dijkstra_buckets(
    cost: np.ndarray,
    w: int,
    sources: np.ndarray,
    half_orth: float,
    half_diag: float,
    bound: float,
    target: int,
    width: float,
    nbuckets: int,
    dist: np.ndarray,
    then_ratio: float = 1.0,
    then_add: float = 0.0,
) -> None:
    """Fill ``dist`` (all +inf on entry) with costs from the sources; > bound stays +inf.

    A step a->b costs (c_a + c_b) * half_step (half_step = step length / 2). ``width`` must not
    exceed the cheapest step; ``nbuckets`` is a power of two with ``nbuckets * width`` above
    the dearest step plus two widths. With ``target`` >= 0 the bound drops to
    ``then_ratio * d + then_add`` once that cell is settled at cost d (by default the search
    stops there, which is all one path needs); every finite value left is exact.
    Buckets are a ring of arrays filled and emptied in FIFO order, which keeps the work local
    along the wavefront.
    """
    # Small rows when there are many buckets; rows grow on demand.
    cap = max(16, min(1024, (1 << 18) // nbuckets), sources.shape[0] + 9)
    buf_u = np.empty((nbuckets, cap), dtype=np.int32)
    buf_k = np.empty((nbuckets, cap), dtype=np.float64)
    cnt = np.zeros(nbuckets, dtype=np.int64)
    for k in range(sources.shape[0]):
        s = sources[k]
        if dist[s] != 0.0:
            dist[s] = 0.0
            buf_u[0, cnt[0]] = s
            buf_k[0, cnt[0]] = 0.0
            cnt[0] += 1
    reg = np.array([0, 0, cnt[0], cnt[0]], dtype=np.int64)
    fb = np.array([bound, then_ratio, then_add])
    while not _bucket_pass(
        cost, w, half_orth, half_diag, target, width, dist, buf_u, buf_k, cnt, reg, fb
    ):
        c2 = 2 * buf_u.shape[1]
        grown_u = np.empty((nbuckets, c2), dtype=np.int32)
        grown_k = np.empty((nbuckets, c2), dtype=np.float64)
        grown_u[:, : buf_u.shape[1]] = buf_u
        grown_k[:, : buf_k.shape[1]] = buf_k
        buf_u = grown_u
        buf_k = grown_k
    # Early stop: cells still queued above the bound were never settled.
    bound = fb[0]
    for t in range(nbuckets):
        for i in range(cnt[t]):
            u = buf_u[t, i]
            if dist[u] > bound:
                dist[u] = np.inf


@njit(cache=True, inline="always")
def _heap_push(keys, nodes, size, key, node):
    i = size
    while i > 0:
        parent = (i - 1) >> 2
        pk = keys[parent]
        if pk <= key:
            break
        keys[i] = pk
        nodes[i] = nodes[parent]
        i = parent
    keys[i] = key
    nodes[i] = node


@njit(cache=True, inline="always")
def _heap_new(n):
    cap = 1024
    while cap < n:
        cap *= 2
    return np.empty(cap, dtype=np.float64), np.empty(cap, dtype=np.int64)


@njit(cache=True, inline="always")
def _heap_grow(keys, nodes):
    cap = keys.shape[0]
    return (
        np.concatenate((keys, np.empty(cap, dtype=np.float64))),
        np.concatenate((nodes, np.empty(cap, dtype=np.int64))),
    )


@njit(cache=True, inline="always")
def _heap_pop(keys, nodes, size):
    # Remove the root: sift the last entry down from the root through the hole; new size.
    size -= 1
    if size > 0:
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
            keys[i] = bk
            nodes[i] = nodes[best]
            i = best
        keys[i] = key
        nodes[i] = node
    return size


@njit(cache=True, nogil=True)
def dijkstra_heap(
    cost: np.ndarray,
    w: int,
    sources: np.ndarray,
    half_orth: float,
    half_diag: float,
    bound: float,
    target: int,
    dist: np.ndarray,
    then_ratio: float,
    then_add: float,
    seeds: np.ndarray,
) -> None:
    """Same contract as ``dijkstra_buckets`` with a lazy 4-ary heap (any cost range).

    ``seeds`` (empty, or one value per source) are the sources' initial costs: a ring of
    buckets cannot hold start values spread wider than the dearest step, a heap can.
    """
    h = cost.shape[0] // w
    inv_w = 1.0 / w
    # room for every source at once: seeding never grows the heap
    keys, nodes = _heap_new(sources.shape[0] + 8)
    size = 0
    out_v = np.empty(8, dtype=np.int64)
    out_d = np.empty(8, dtype=np.float64)
    seeded = seeds.shape[0] > 0
    for k in range(sources.shape[0]):
        s = sources[k]
        v = seeds[k] if seeded else 0.0
        if v < dist[s]:
            dist[s] = v
            _heap_push(keys, nodes, size, v, s)
            size += 1
    while size > 0:
        d = keys[0]
        if d > bound:
            break
        u = nodes[0]
        size = _heap_pop(keys, nodes, size)
        if d != dist[u]:
            continue  # stale entry
        if u == target:
            bound = min(bound, then_ratio * d + then_add)
        if size + 8 > keys.shape[0]:
            keys, nodes = _heap_grow(keys, nodes)
        m = _relax_all(u, d, cost, w, h, inv_w, half_orth, half_diag, dist, out_v, out_d)
        for j in range(m):
            _heap_push(keys, nodes, size, out_d[j], out_v[j])
            size += 1
    for i in range(size):
        u = nodes[i]
        if dist[u] > bound:
            dist[u] = np.inf


@njit(cache=True, nogil=True)
def astar_to_targets(
    cost: np.ndarray,
    w: int,
    sources: np.ndarray,
    seeds: np.ndarray,
    half_orth: float,
    half_diag: float,
    pot: np.ndarray,
    is_target: np.ndarray,
    bound: float,
    dist: np.ndarray,
) -> float:
    """min over target cells t of (cost from the seeded sources to t + pot[t]); +inf past bound.

    A* with ``pot`` as heuristic: ``pot`` must be consistent (pot[u] <= step(u, v) + pot[v]),
    as an exact cost to goal of this grid or of a grid it is a restriction of is. Keys pop in
    non-decreasing order, so the first target popped is the answer; cells whose key exceeds
    ``bound`` are never expanded. ``dist`` (all +inf on entry) holds the costs found.
    """
    h = cost.shape[0] // w
    inv_w = 1.0 / w
    # room for every source at once: seeding never grows the heap
    keys, nodes = _heap_new(sources.shape[0] + 8)
    size = 0
    out_v = np.empty(8, dtype=np.int64)
    out_d = np.empty(8, dtype=np.float64)
    for k in range(sources.shape[0]):
        s = sources[k]
        v = seeds[k]
        key = v + pot[s]
        if v < dist[s] and key <= bound:
            dist[s] = v
            _heap_push(keys, nodes, size, key, s)
            size += 1
    while size > 0:
        key0 = keys[0]
        if key0 > bound:
            return np.inf
        u = nodes[0]
        size = _heap_pop(keys, nodes, size)
        d = dist[u]
        if key0 != d + pot[u]:
            continue  # stale entry
        if is_target[u]:
            return key0
        if size + 8 > keys.shape[0]:
            keys, nodes = _heap_grow(keys, nodes)
        m = _relax_all(u, d, cost, w, h, inv_w, half_orth, half_diag, dist, out_v, out_d)
        for j in range(m):
            v = out_v[j]
            kv = out_d[j] + pot[v]
            if kv <= bound:
                _heap_push(keys, nodes, size, kv, v)
                size += 1
    return np.inf


@njit(cache=True, nogil=True)
def astar_across(
    cost: np.ndarray,
    w: int,
    sources: np.ndarray,
    seeds: np.ndarray,
    half_orth: float,
    half_diag: float,
    pot: np.ndarray,
    is_cut: np.ndarray,
    is_target: np.ndarray,
    bound: float,
) -> float:
    """:func:`astar_to_targets` for paths that must step on a ``is_cut`` cell on the way.

    The search runs on two layers, before and after the cut (a path enters the second layer
    by stepping on a cut cell), and only second-layer targets count. With no cut cell at all,
    every path starts on the second layer.
    """
    n = cost.shape[0]
    h = n // w
    inv_w = 1.0 / w
    has_cut = False
    for i in range(n):
        if is_cut[i]:
            has_cut = True
            break
    dist0 = np.full(n, np.inf)
    dist1 = np.full(n, np.inf)
    keys, nodes = _heap_new(sources.shape[0] + 8)
    size = 0
    out_v = np.empty(8, dtype=np.int64)
    out_d = np.empty(8, dtype=np.float64)
    for k in range(sources.shape[0]):
        s = sources[k]
        v = seeds[k]
        key = v + pot[s]
        if key > bound:
            continue
        if is_cut[s] or not has_cut:
            if v < dist1[s]:
                dist1[s] = v
                _heap_push(keys, nodes, size, key, s + n)
                size += 1
        elif v < dist0[s]:
            dist0[s] = v
            _heap_push(keys, nodes, size, key, s)
            size += 1
    while size > 0:
        key0 = keys[0]
        if key0 > bound:
            return np.inf
        node = nodes[0]
        size = _heap_pop(keys, nodes, size)
        after = node >= n
        u = node - n if after else node
        d = dist1[u] if after else dist0[u]
        if key0 != d + pot[u]:
            continue  # stale entry
        if after and is_target[u]:
            return key0
        if size + 8 > keys.shape[0]:
            keys, nodes = _heap_grow(keys, nodes)
        if after:
            m = _relax_all(u, d, cost, w, h, inv_w, half_orth, half_diag, dist1, out_v, out_d)
            for j in range(m):
                v = out_v[j]
                kv = out_d[j] + pot[v]
                if kv <= bound:
                    _heap_push(keys, nodes, size, kv, v + n)
                    size += 1
            continue
        m = _relax_all(u, d, cost, w, h, inv_w, half_orth, half_diag, dist0, out_v, out_d)
        for j in range(m):
            v = out_v[j]
            nd = out_d[j]
            kv = nd + pot[v]
            if kv > bound:
                continue
            if is_cut[v]:  # stepping on the cut: on to the second layer
                if nd < dist1[v]:
                    dist1[v] = nd
                    _heap_push(keys, nodes, size, kv, v + n)
                    size += 1
            else:
                _heap_push(keys, nodes, size, kv, v)
                size += 1
    return np.inf


@njit(cache=True, nogil=True)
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
