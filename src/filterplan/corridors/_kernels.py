"""Compiled kernels of the corridor planner (numba, cached on disk, GIL released).

Each is called through a small Python function of the stage that needs it: the geodesic
nearest-skeleton sweep by :mod:`filterplan.corridors.partition`, the cuts an optimal path
crosses by :mod:`filterplan.corridors.costs`, a sequence's route through its cuts in order (or
by the rays it crosses) by :mod:`filterplan.corridors.routes`, the joins of a chain of medians
by :mod:`filterplan.corridors.homotopy`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from filterplan.navigation._kernels import (
    _heap_grow,
    _heap_new,
    _heap_pop,
    _heap_push,
    descend,
    dijkstra_heap,
)

__all__ = [
    "geodesic_nearest",
    "local_path",
    "tree_order",
    "tree_bits",
    "cut_route",
    "word_route",
    "unit_path",
    "unit_tree",
    "unit_trace",
]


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
def local_path(cost, usable, px, py, qx, qy, pad, half_orth, half_diag):  # pragma: no cover
    """The cheapest path (x, y) cells from p to q over ``usable`` cells of a window ``pad``
    cells round them (2-D ``cost``, inf = obstacle); empty when there is none.

    The median repairs call it hundreds of times per plan on small windows: one call here
    instead of a window copy, a Dijkstra and a descent from Python each time.
    """
    hh, ww = usable.shape
    x0 = max(0, min(px, qx) - pad)
    x1 = min(ww, max(px, qx) + pad + 1)
    y0 = max(0, min(py, qy) - pad)
    y1 = min(hh, max(py, qy) + pad + 1)
    sw = x1 - x0
    sub = np.empty((y1 - y0, sw))
    for y in range(y0, y1):
        for x in range(x0, x1):
            sub[y - y0, x - x0] = cost[y, x] if usable[y, x] else np.inf
    src = np.array([(py - y0) * sw + px - x0], dtype=np.int64)
    dst = (qy - y0) * sw + qx - x0
    dist = np.full(sub.size, np.inf)
    dijkstra_heap(
        sub.ravel(), sw, src, half_orth, half_diag, np.inf, dst, dist, 1.0, 0.0, np.empty(0)
    )
    if not dist[dst] < np.inf:
        return np.empty((0, 2), dtype=np.int64)
    cells = descend(sub, dist.reshape(sub.shape), qx - x0, qy - y0, half_orth, half_diag)
    for i in range(cells.shape[0]):
        cells[i, 0] += x0
        cells[i, 1] += y0
    return cells


@njit(cache=True, nogil=True)
def _step(cost, w, x, y, xx, yy, half_orth, half_diag):  # pragma: no cover - compiled
    """The cost of the step between neighbours (x, y) and (xx, yy) (flat ``cost``, width w):
    the step's length times the mean of the two cells' costs; +inf for a diagonal step past
    an obstacle corner (no corner cutting, the map's rule)."""
    a, b = y * w + x, yy * w + xx
    if x != xx and y != yy:
        if not (cost[y * w + xx] < np.inf and cost[yy * w + x] < np.inf):
            return np.inf
        return (cost[a] + cost[b]) * half_diag
    return (cost[a] + cost[b]) * half_orth


@njit(cache=True, nogil=True)
def _parent(cost, dist, u, w, h, half_orth, half_diag):  # pragma: no cover - compiled
    """The neighbour that cell u's optimal value comes from (-1 at a source)."""
    y = u // w
    x = u - y * w
    du = dist[u]
    best = np.inf
    parent = -1
    for dy in (-1, 0, 1):
        yy = y + dy
        if yy < 0 or yy >= h:
            continue
        for dx in (-1, 0, 1):
            xx = x + dx
            if (dx == 0 and dy == 0) or xx < 0 or xx >= w:
                continue
            v = yy * w + xx
            if not dist[v] < du:
                continue
            step = _step(cost, w, x, y, xx, yy, half_orth, half_diag)  # inf past a corner
            if dist[v] + step < best:
                best = dist[v] + step
                parent = v
    return parent


@njit(cache=True, nogil=True)
def tree_order(cost, dist, cells, w, half_orth, half_diag):  # pragma: no cover - compiled
    """The shortest-path tree of a navigation function on some cells, parents first.

    ``dist`` is a navigation function (flat), ``cells`` flat indices. Returns ``order`` (the
    cells, each after its parent when the parent is among them) and ``par`` (each one's parent,
    the neighbour its optimal value comes from; -1 at a source): one walk up from each cell
    not yet placed, no sort.
    """
    n = cost.shape[0]
    h = n // w
    m = cells.shape[0]
    member = np.zeros(n, dtype=np.bool_)
    for i in range(m):
        member[cells[i]] = True
    placed = np.zeros(n, dtype=np.bool_)
    order = np.empty(m, dtype=np.int64)
    par = np.empty(m, dtype=np.int64)
    stack = np.empty(m, dtype=np.int64)
    stack_par = np.empty(m, dtype=np.int64)
    k = 0
    for i in range(m):
        if placed[cells[i]]:
            continue
        top = 0
        v = cells[i]
        while True:
            p = _parent(cost, dist, v, w, h, half_orth, half_diag)
            stack[top] = v
            stack_par[top] = p
            top += 1
            placed[v] = True
            if p < 0 or not member[p] or placed[p]:
                break
            v = p
        while top > 0:
            top -= 1
            order[k] = stack[top]
            par[k] = stack_par[top]
            k += 1
    return order, par


@njit(cache=True, nogil=True)
def tree_bits(order, par, labels, lut, n):  # pragma: no cover - compiled
    """For every cell, the OR of the marks of the cells of its optimal path to the source.

    ``order`` and ``par`` from :func:`tree_order`; a cell's mark is ``lut[labels[cell] + 1]``
    (``labels`` flat, -1 on no cut; ``lut`` one int64 bit set per label + 1). Cells not in
    ``order`` get 0, and so do parents outside it.
    """
    bits = np.zeros(n, dtype=np.int64)
    for i in range(order.shape[0]):
        p = par[i]
        u = order[i]
        bits[u] = lut[labels[u] + 1] | (bits[p] if p >= 0 else 0)
    return bits


@njit(cache=True, nogil=True)
def cut_route(
    cost, room, lay, w, start, seed_layers, goal, half_orth, half_diag
):  # pragma: no cover - compiled
    """The cheapest path from ``start`` to ``goal`` that crosses a sequence's cuts in order.

    States are (layer, cell): layer k means the first k cuts are behind. ``room`` (flat bool)
    holds the cells a route may stand on, ``lay`` (flat int32) is k on the cells of the k-th
    cut, -1 elsewhere: stepping onto cut k from layer k enters layer k + 1, whose routes may
    stand on cut k but on no other; ``soft + k`` marks cells of cut k that any layer may also
    stand on without crossing (``soft`` = 2**20); ``cost`` (flat, inf = obstacle) decides
    corners (no corner cutting, the map's rule). ``seed_layers`` are the layers the start
    begins in. Returns the path's cells as flat indices (start first) and its cost; empty and
    inf when there is none.
    """
    n = cost.shape[0]
    h = n // w
    nlay = seed_layers.shape[0]
    dist = np.full(n * nlay, np.inf)
    keys, nodes = _heap_new(64)
    size = 0
    for k in range(nlay):
        if seed_layers[k]:
            dist[k * n + start] = 0.0
            _heap_push(keys, nodes, size, 0.0, k * n + start)
            size += 1
    target = (nlay - 1) * n + goal
    while size > 0:
        d = keys[0]
        s = nodes[0]
        size = _heap_pop(keys, nodes, size)
        if d != dist[s]:
            continue
        if s == target:
            break
        layer = s // n
        u = s - layer * n
        y = u // w
        x = u - y * w
        if size + 8 > keys.shape[0]:
            keys, nodes = _heap_grow(keys, nodes)
        for dy in (-1, 0, 1):
            yy = y + dy
            if yy < 0 or yy >= h:
                continue
            for dx in (-1, 0, 1):
                xx = x + dx
                if (dx == 0 and dy == 0) or xx < 0 or xx >= w:
                    continue
                v = yy * w + xx
                if not room[v]:
                    continue
                nl = layer
                c = lay[v]
                soft = c >= 1048576
                if soft:
                    c -= 1048576
                if c == layer:
                    nl = layer + 1
                    if nl >= nlay:
                        nl = layer  # every cut crossed: standing on a soft one is no crossing
                        if not soft:
                            continue
                elif c >= 0 and c != layer - 1 and not soft:
                    continue
                nd = d + _step(cost, w, x, y, xx, yy, half_orth, half_diag)  # inf past a corner
                t = nl * n + v
                if nd < dist[t]:
                    dist[t] = nd
                    _heap_push(keys, nodes, size, nd, t)
                    size += 1
    if not dist[target] < np.inf:
        return np.empty(0, dtype=np.int64), np.inf
    return _descend_layers(cost, lay, w, dist, target, half_orth, half_diag), dist[target]


@njit(cache=True, nogil=True)
def _descend_layers(cost, lay, w, dist, target, half_orth, half_diag):  # pragma: no cover
    """The cells of the optimal path to ``target`` (a state of ``cut_route``), start first:
    each step back goes to the cheapest predecessor state, ties broken as the navigation
    descent breaks them (straight steps first), so that equal-cost routes look alike."""
    n = cost.shape[0]
    h = n // w
    dxs = (0, -1, 1, 0, -1, 1, -1, 1)
    dys = (-1, 0, 0, 1, -1, -1, 1, 1)
    out = np.empty(64, dtype=np.int64)
    m = 0
    s = target
    while True:
        if m == out.shape[0]:
            out = np.concatenate((out, np.empty(m, dtype=np.int64)))
        layer = s // n
        u = s - layer * n
        out[m] = u
        m += 1
        cur = dist[s]
        if cur == 0.0:
            break
        y = u // w
        x = u - y * w
        c = lay[u]
        if c >= 1048576:
            c -= 1048576
        best = np.inf
        pick = -1
        for k in range(8):
            xx = x + dxs[k]
            yy = y + dys[k]
            if xx < 0 or yy < 0 or xx >= w or yy >= h:
                continue
            v = yy * w + xx
            step = _step(cost, w, x, y, xx, yy, half_orth, half_diag)  # inf past a corner
            for back in (0, 1):
                if back == 1 and not (layer > 0 and c == layer - 1):
                    continue
                t = (layer - back) * n + v
                val = dist[t] + step
                if val < best and dist[t] < cur:
                    best = val
                    pick = t
        if pick < 0:
            break
        s = pick
    res = np.empty(m, dtype=np.int64)
    for i in range(m):
        res[i] = out[m - 1 - i]
    return res


@njit(cache=True, nogil=True)
def _letter(full, half, w, x, y, xx, yy):  # pragma: no cover - compiled
    """The letter a step (x, y) -> (xx, yy) reads: 2 r for crossing ray r rightwards, 2 r + 1
    leftwards, -1 for none (rays run on the lines between columns, see homotopy)."""
    if xx == x:
        return -1
    col = x if xx > x else xx
    r = full[y * w + col] if yy == y else half[(y if yy > y else yy) * w + col]
    if r < 0:
        return -1
    return 2 * r + (1 if xx < x else 0)


@njit(cache=True, nogil=True)
def _read(parent, letter, k, a):  # pragma: no cover - compiled
    """The state after reading letter ``a`` in state ``k`` of a word tree: back to the parent
    when ``a`` undoes the letter that led to k, on to the child that ``a`` leads to, or -1
    (a wall)."""
    if k > 0 and letter[k] == (a ^ 1):
        return parent[k]
    for c in range(1, parent.shape[0]):
        if parent[c] == k and letter[c] == a:
            return c
    return -1


@njit(cache=True, nogil=True)
def word_route(
    cost, room, full, half, w, start, parent, letter, last, goal, half_orth, half_diag
):  # pragma: no cover - compiled
    """The cheapest path from ``start`` to ``goal`` whose crossings of the rays read a word
    that reduces to the word of state ``last`` of a word tree.

    The tree's states are reduced words: state 0 the empty one, state k reached from
    ``parent[k]`` by reading ``letter[k]``. A step that crosses a ray reads its letter and
    moves to the child it leads to, or back to the parent when it undoes the last letter read;
    any other is a wall. A chain of states is a plain word (crossing back undoes a letter); side
    branches let a path make the excursions the sequence's own chain makes (cross a ray and
    come back), where the region leaves no way round them. ``room`` (flat bool) holds the
    cells a path may stand on; ``cost`` (flat, inf = obstacle) decides corners (no corner
    cutting). Returns the path's cells as flat indices (start first) and its cost; empty and
    inf when there is none.
    """
    n = cost.shape[0]
    h = n // w
    nk = parent.shape[0]
    dist = np.full(n * nk, np.inf)
    keys, nodes = _heap_new(64)
    dist[start] = 0.0
    _heap_push(keys, nodes, 0, 0.0, start)
    size = 1
    target = last * n + goal
    while size > 0:
        d = keys[0]
        s = nodes[0]
        size = _heap_pop(keys, nodes, size)
        if d != dist[s]:
            continue
        if s == target:
            break
        k = s // n
        u = s - k * n
        y = u // w
        x = u - y * w
        if size + 8 > keys.shape[0]:
            keys, nodes = _heap_grow(keys, nodes)
        for dy in (-1, 0, 1):
            yy = y + dy
            if yy < 0 or yy >= h:
                continue
            for dx in (-1, 0, 1):
                xx = x + dx
                if (dx == 0 and dy == 0) or xx < 0 or xx >= w:
                    continue
                v = yy * w + xx
                if not room[v]:
                    continue
                a = _letter(full, half, w, x, y, xx, yy)
                kk = k if a < 0 else _read(parent, letter, k, a)
                if kk < 0:
                    continue
                nd = d + _step(cost, w, x, y, xx, yy, half_orth, half_diag)  # inf past a corner
                t = kk * n + v
                if nd < dist[t]:
                    dist[t] = nd
                    _heap_push(keys, nodes, size, nd, t)
                    size += 1
    if not dist[target] < np.inf:
        return np.empty(0, dtype=np.int64), np.inf
    cells = _descend_word(cost, full, half, w, parent, letter, dist, target, half_orth, half_diag)
    return cells, dist[target]


@njit(cache=True, nogil=True)
def _descend_word(
    cost, full, half, w, parent, letter, dist, target, half_orth, half_diag
):  # pragma: no cover
    """The cells of the optimal path to ``target`` (a state of ``word_route``), start first:
    each step back goes to the cheapest predecessor state, ties broken as the navigation
    descent breaks them (straight steps first), so that equal-cost routes look alike."""
    n = cost.shape[0]
    h = n // w
    nk = parent.shape[0]
    dxs = (0, -1, 1, 0, -1, 1, -1, 1)
    dys = (-1, 0, 0, 1, -1, -1, 1, 1)
    out = np.empty(64, dtype=np.int64)
    m = 0
    s = target
    while True:
        if m == out.shape[0]:
            out = np.concatenate((out, np.empty(m, dtype=np.int64)))
        k = s // n
        u = s - k * n
        out[m] = u
        m += 1
        cur = dist[s]
        if cur == 0.0:
            break
        y = u // w
        x = u - y * w
        best = np.inf
        pick = -1
        for j in range(8):
            xx = x + dxs[j]
            yy = y + dys[j]
            if xx < 0 or yy < 0 or xx >= w or yy >= h:
                continue
            v = yy * w + xx
            step = _step(cost, w, x, y, xx, yy, half_orth, half_diag)  # inf past a corner
            a = _letter(full, half, w, xx, yy, x, y)  # the step v -> u
            # the states before: the same k (no ray), or any state that reading a took to k
            lo, hi = (k, k + 1) if a < 0 else (0, nk)
            for kk in range(lo, hi):
                if a >= 0 and _read(parent, letter, kk, a) != k:
                    continue
                t = kk * n + v
                val = dist[t] + step
                if val < best and dist[t] < cur:
                    best = val
                    pick = t
        if pick < 0:
            break
        s = pick
    res = np.empty(m, dtype=np.int64)
    for i in range(m):
        res[i] = out[m - 1 - i]
    return res


@njit(cache=True, nogil=True)
def _unit_search(mask, w, start, targets, corners, wanted):  # pragma: no cover - compiled
    """Breadth-first from ``start`` inside ``mask`` until ``wanted`` cells with ``targets``
    set have come off the queue (or all cells): (predecessors, the last of them or -1).
    Predecessors are -1 at the start, -2 where not reached."""
    n = mask.shape[0]
    h = n // w
    pred = np.full(n, -2, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    head = 0
    tail = 1
    queue[0] = start
    pred[start] = -1
    while head < tail:
        u = queue[head]
        head += 1
        if targets[u]:
            wanted -= 1
            if wanted <= 0:
                return pred, u
        y = u // w
        x = u - y * w
        for dy in (-1, 0, 1):
            yy = y + dy
            if yy < 0 or yy >= h:
                continue
            for dx in (-1, 0, 1):
                xx = x + dx
                if (dx == 0 and dy == 0) or xx < 0 or xx >= w:
                    continue
                v = yy * w + xx
                if pred[v] != -2 or not mask[v]:
                    continue
                if (
                    dx != 0
                    and dy != 0
                    and not corners
                    and not (mask[y * w + xx] and mask[yy * w + x])
                ):
                    continue
                pred[v] = u
                queue[tail] = v
                tail += 1
    return pred, -1


@njit(cache=True, nogil=True)
def unit_trace(pred, found):  # pragma: no cover - compiled
    """The path from the search's start to ``found`` along predecessors (start first); empty
    when ``found`` is -1 or was not reached."""
    if found < 0 or pred[found] == -2:
        return np.empty(0, dtype=np.int64)
    m = 0
    s = found
    while s >= 0:
        m += 1
        s = pred[s]
    out = np.empty(m, dtype=np.int64)
    s = found
    for i in range(m - 1, -1, -1):
        out[i] = s
        s = pred[s]
    return out


@njit(cache=True, nogil=True)
def unit_path(mask, w, start, targets, corners):  # pragma: no cover - compiled
    """The fewest-steps 8-connected path inside ``mask`` (flat bool) from ``start`` to the
    nearest cell with ``targets`` set (diagonal steps past a corner outside ``mask`` only with
    ``corners``: along a line of skeleton cells); flat indices, start first, empty when none
    is reachable."""
    pred, found = _unit_search(mask, w, start, targets, corners, 1)
    return unit_trace(pred, found)


@njit(cache=True, nogil=True)
def unit_tree(mask, w, start, targets, corners):  # pragma: no cover - compiled
    """The predecessors of the fewest-steps paths from ``start`` to the cells with
    ``targets`` set, as :func:`unit_path` finds each of them (:func:`unit_trace` reads one);
    the search stops once all are reached."""
    pred, _ = _unit_search(mask, w, start, targets, corners, int(targets.sum()))
    return pred
