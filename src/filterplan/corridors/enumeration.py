"""Counting and enumerating near-optimal corridor sequences.

The input is a *crossing graph*: places (end regions) joined by directed crossings (a corridor
crossed in one direction), each with an integer cost in plan units (see
:func:`filterplan.corridors.model.choose_cost_scale`). A *sequence* is a path from the start
place to the goal place that visits every place at most once — so it never turns back into the
corridor it just left and crosses no corridor twice — and it is *near-optimal* when its cost is
<= ``bound``.

Exact counting without listing: the graph is made acyclic by expanding every strongly connected
component (only bidirectional corridors create cycles, and those components are small) into
states ``(place, places visited inside the component)``. On that DAG a dynamic programme over the
remaining budget counts paths exactly (Python ints when counts could overflow int64), and a
forward x backward product gives, for every crossing and every connection, the number of
sequences that use it. Lazy enumeration is an A* over partial sequences guided by exact
cost-to-goal lower bounds, so sequences come out in non-decreasing cost.
"""

from __future__ import annotations

import gc
import heapq
import itertools
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field

import networkx as nx
import numpy as np
from numba import njit

from filterplan.errors import InputError

__all__ = [
    "Crossing",
    "SequenceCounts",
    "min_cost_to",
    "count_sequences",
    "iter_sequences",
]

_INT64_SAFE = 2**62

#: Exact counting expands each strongly connected group of end regions into its simple paths;
#: past this many states the region is too cluttered for exact answers and we say so.
MAX_STATES = 500_000


@dataclass(frozen=True)
class Crossing:
    """One directed crossing of a corridor: from place ``src`` to place ``dst``."""

    corridor: str
    direction: int  # +1: entry -> exit (downhill), -1: exit -> entry
    src: str
    dst: str
    cost: int  # plan units, >= 1


@dataclass
class SequenceCounts:
    """Exact counts: all sequences, and how many use each crossing and each connection."""

    total: int
    best_cost: int | None
    crossing_usage: list[int]
    #: (index of the crossing arriving at a place, index of the one leaving it) -> count
    connection_usage: dict[tuple[int, int], int] = field(default_factory=dict)


def min_cost_to(
    crossings: Sequence[Crossing], target: str, *, reverse: bool = False
) -> dict[str, int]:
    """Exact minimum cost from every place to ``target`` (or from ``target`` with ``reverse``)."""
    g = nx.MultiDiGraph()
    for i, c in enumerate(crossings):
        if reverse:
            g.add_edge(c.src, c.dst, key=i, weight=c.cost)
        else:
            g.add_edge(c.dst, c.src, key=i, weight=c.cost)
    if target not in g:
        return {target: 0}
    return dict(nx.single_source_dijkstra_path_length(g, target, weight="weight"))


class _Expansion:
    """The crossing graph expanded into a DAG of states (place, visited-in-component)."""

    def __init__(self, crossings: Sequence[Crossing], start: str, goal: str, bound: int) -> None:
        self.crossings = list(crossings)
        self.start, self.goal, self.bound = start, goal, bound
        self.h = min_cost_to(self.crossings, goal)
        self.d = min_cost_to(self.crossings, start, reverse=True)
        self.ok = start in self.h and self.h[start] <= bound
        if not self.ok:
            return
        self.slack = bound - self.h[start]
        inf = bound + 1
        # A crossing can be on a near-optimal sequence only if a lower bound through it fits.
        keep = [
            i
            for i, c in enumerate(self.crossings)
            if c.src != goal and self.d.get(c.src, inf) + c.cost + self.h.get(c.dst, inf) <= bound
        ]
        places = nx.DiGraph()
        places.add_nodes_from([start, goal])
        for i in keep:
            places.add_edge(self.crossings[i].src, self.crossings[i].dst)
        comp_of: dict[str, int] = {}
        comps = list(nx.strongly_connected_components(places))
        condensed = nx.condensation(places, scc=comps)
        order = {n: k for k, n in enumerate(nx.topological_sort(condensed))}
        for k, comp in enumerate(comps):
            for p in comp:
                comp_of[p] = order[k]
        self.cyclic = {p for comp in comps if len(comp) > 1 for p in comp}
        self.comp_of = comp_of
        self.out: dict[str, list[int]] = {}
        for i in keep:
            self.out.setdefault(self.crossings[i].src, []).append(i)
        self._build()

    def _build(self) -> None:
        # States are settled best-first by the least reduced cost that reaches them (reduced
        # costs r >= 0, against the exact cost to goal h): a state whose cheapest approach
        # already exceeds the slack is never created, nor are its descendants. On open maps
        # most (place, visited) combinations are like that. A state is (place, bits): bits
        # are the places visited inside the place's strongly connected component (-1 outside
        # any cycle), one bit per place of the component.
        start, goal, slack = self.start, self.goal, self.slack
        bit: dict[str, int] = {}
        members: dict[int, list[str]] = {}
        for p in sorted(self.cyclic):
            members.setdefault(self.comp_of[p], []).append(p)
        for ps in members.values():
            for n, p in enumerate(ps):
                bit[p] = 1 << n
        # per place: (dst, crossing, reduced cost, same component, dst bit)
        moves: dict[str, list[tuple[str, int, int, bool, int]]] = {}
        for place, idx in self.out.items():
            row = []
            for i in idx:
                c = self.crossings[i]
                r = c.cost + self.h[c.dst] - self.h[place]
                if r <= slack:
                    same = self.comp_of[c.dst] == self.comp_of[place] and c.dst in bit
                    row.append((c.dst, i, r, same, bit.get(c.dst, -1)))
            moves[place] = row
        s0 = (start, bit.get(start, -1))
        self.s0 = s0
        rho = {s0: 0}
        done: set = set()
        tie = itertools.count()
        heap: list = [(0, next(tie), s0)]
        trans: list[tuple[tuple, tuple, int, int]] = []  # (src state, dst state, crossing, r)
        while heap:
            rs, _, st = heapq.heappop(heap)
            if st in done:
                continue
            done.add(st)
            place, seen = st
            if place == goal:
                continue
            for q, i, r, same, b in moves.get(place, ()):
                cost = rs + r
                if cost > slack:
                    continue
                if same:
                    if seen & b:
                        continue
                    t = (q, seen | b)
                else:
                    t = (q, b)
                trans.append((st, t, i, r))
                if cost < rho.get(t, slack + 1):
                    if t not in rho and len(rho) >= MAX_STATES:
                        self._too_many()
                    rho[t] = cost
                    heapq.heappush(heap, (cost, next(tie), t))
        # a topological order: components in order, then more places visited
        order = sorted(rho, key=lambda st: (self.comp_of[st[0]], st[1].bit_count(), st))
        out: dict = {}
        for a, b_, _i, r in trans:
            out.setdefault(a, []).append((b_, r))
        rem: dict = {}
        for st in reversed(order):  # least reduced cost on to a goal state
            if st[0] == goal:
                rem[st] = 0
                continue
            best = None
            for b_, r in out.get(st, ()):
                v = rem.get(b_)
                if v is not None and (best is None or r + v < best):
                    best = r + v
            if best is not None:
                rem[st] = best
        # keep only transitions on some within-slack path to a goal state
        trans = [
            (a, b_, i, r) for a, b_, i, r in trans if b_ in rem and rho[a] + r + rem[b_] <= slack
        ]
        live = {s0} | {b_ for _, b_, _, _ in trans}
        self.states = [st for st in order if st in live]
        self.index = {st: k for k, st in enumerate(self.states)}
        self.trans = [(self.index[a], self.index[b_], i, r) for a, b_, i, r in trans]
        self.trans.sort()

    def _too_many(self) -> None:
        biggest = max(
            (
                sum(1 for p in self.cyclic if self.comp_of[p] == k)
                for k in {self.comp_of[p] for p in self.cyclic}
            ),
            default=0,
        )
        raise InputError(
            f"the near-optimal region is too cluttered to count its sequences "
            f"exactly ({biggest} end regions reachable from each other in both "
            f"directions); use a smaller margin or a larger min_hole_area"
        )


def _path_count_unbudgeted(n: int, trans: list[tuple[int, int, int, int]], s0: int) -> int:
    counts = [0] * n
    counts[s0] = 1
    for a, b, _, _ in trans:  # sorted by source state, which is a topological order
        counts[b] += counts[a]
    return max(counts) if counts else 0


@contextmanager
def paused_gc() -> Iterator[None]:
    """Pause Python's cyclic garbage collector: work that makes hundreds of thousands of small
    objects and no reference cycles pays only for its passes (spikes of 0.1 s measured)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


#: Above this many (state, budget) cells the dense compiled counter would need too much
#: memory (two int64 arrays of this size); the per-state Python counter takes over.
_MAX_DENSE = 20_000_000


@njit(cache=True, nogil=True)
def _dense_counts(n, m, s0, is_goal, ta, tb, tr):  # pragma: no cover - compiled
    """Forward and cumulated backward budget counts, usage of every transition and of every
    pair of consecutive transitions (the same DP as the Python counter, on int64)."""
    fwd = np.zeros((n, m), dtype=np.int64)
    bwd = np.zeros((n, m), dtype=np.int64)
    fwd[s0, 0] = 1
    nt = ta.shape[0]
    for t in range(nt):  # sorted by source state: a topological order
        a, b, r = ta[t], tb[t], tr[t]
        for x in range(m - r):
            fwd[b, x + r] += fwd[a, x]
    for k in range(n):
        if is_goal[k]:
            bwd[k, 0] = 1
    for t in range(nt - 1, -1, -1):
        a, b, r = ta[t], tb[t], tr[t]
        for x in range(m - r):
            bwd[a, x + r] += bwd[b, x]
    cum = np.empty((n, m), dtype=np.int64)
    for k in range(n):
        acc = 0
        for x in range(m):
            acc += bwd[k, x]
            cum[k, x] = acc
    use = np.zeros(nt, dtype=np.int64)
    for t in range(nt):
        a, b, r = ta[t], tb[t], tr[t]
        lim = m - r
        u = 0
        for x in range(lim):
            u += fwd[a, x] * cum[b, lim - 1 - x]
        use[t] = u
    # pairs (arriving transition, leaving transition) at every state
    first_out = np.full(n + 1, nt, dtype=np.int64)
    for t in range(nt - 1, -1, -1):
        first_out[ta[t]] = t
    for k in range(n - 1, -1, -1):
        if first_out[k] > first_out[k + 1]:
            first_out[k] = first_out[k + 1]
    pairs_in = []
    pairs_out = []
    pairs_u = []
    for t1 in range(nt):
        a, s, r1 = ta[t1], tb[t1], tr[t1]
        for t2 in range(first_out[s], first_out[s + 1]):
            b, r2 = tb[t2], tr[t2]
            lim = m - r1 - r2
            u = 0
            for x in range(lim):
                u += fwd[a, x] * cum[b, lim - 1 - x]
            if u:
                pairs_in.append(t1)
                pairs_out.append(t2)
                pairs_u.append(u)
    return bwd[s0].copy(), use, pairs_in, pairs_out, pairs_u


def _count_dense(ex, crossings, n, m, s0) -> SequenceCounts:
    trans = ex.trans
    ta = np.array([t[0] for t in trans], dtype=np.int64)
    tb = np.array([t[1] for t in trans], dtype=np.int64)
    ti = [t[2] for t in trans]
    tr = np.array([t[3] for t in trans], dtype=np.int64)
    is_goal = np.array([st[0] == ex.goal for st in ex.states], dtype=np.bool_)
    root, use, p_in, p_out, p_u = _dense_counts(n, m, s0, is_goal, ta, tb, tr)
    usage = [0] * len(crossings)
    total = int(root.sum())
    if total == 0:
        return SequenceCounts(total=0, best_cost=None, crossing_usage=usage)
    best = ex.h[ex.start] + int(np.flatnonzero(root)[0])
    for t, u in enumerate(use.tolist()):
        if u:
            usage[ti[t]] += u
    conn: dict[tuple[int, int], int] = {}
    for t1, t2, u in zip(p_in, p_out, p_u, strict=True):
        key = (ti[t1], ti[t2])
        conn[key] = conn.get(key, 0) + int(u)
    return SequenceCounts(total=total, best_cost=best, crossing_usage=usage, connection_usage=conn)


def count_sequences(
    crossings: Sequence[Crossing], start: str, goal: str, bound: int
) -> SequenceCounts:
    """Exact number of near-optimal sequences and the usage of every crossing and connection."""
    if start == goal:
        return SequenceCounts(total=1, best_cost=0, crossing_usage=[0] * len(crossings))
    with paused_gc():  # tens of thousands of small tuples, no cycles
        ex = _Expansion(crossings, start, goal, bound)
    usage = [0] * len(crossings)
    if not ex.ok:
        return SequenceCounts(total=0, best_cost=None, crossing_usage=usage)
    n = len(ex.states)
    m = ex.slack + 1
    s0 = ex.index[ex.s0]
    trans = ex.trans
    big = _path_count_unbudgeted(n, trans, s0) ** 2 >= _INT64_SAFE
    if not big and n * m <= _MAX_DENSE:
        return _count_dense(ex, crossings, n, m, s0)
    dtype = object if big else np.int64

    def zeros() -> np.ndarray:
        return np.zeros(m, dtype=dtype) if dtype is np.int64 else np.array([0] * m, dtype=object)

    # per state, counts by reduced cost spent (None: no within-slack path to / from it yet)
    fwd: list[np.ndarray | None] = [None] * n
    f0 = zeros()
    f0[0] = 1
    fwd[s0] = f0
    for a, b, _, r in trans:
        fa = fwd[a]
        if fa is None:
            continue
        fb = fwd[b]
        if fb is None:
            fb = fwd[b] = zeros()
        fb[r:] += fa[: m - r]
    bwd: list[np.ndarray | None] = [None] * n
    for k, st in enumerate(ex.states):
        if st[0] == goal:
            bk = bwd[k] = zeros()
            bk[0] = 1
    for a, b, _, r in reversed(trans):
        bb = bwd[b]
        if bb is None:
            continue
        ba = bwd[a]
        if ba is None:
            ba = bwd[a] = zeros()
        ba[r:] += bb[: m - r]
    root = bwd[s0]
    if root is None:
        return SequenceCounts(total=0, best_cost=None, crossing_usage=usage)
    total = int(root.sum())
    nz = np.nonzero(root)[0]
    best = ex.h[start] + int(nz[0]) if nz.size else None
    cum = [None if x is None else np.cumsum(x) for x in bwd]
    conn: dict[tuple[int, int], int] = {}
    for a, b, i, r in trans:
        fa, cb = fwd[a], cum[b]
        if fa is None or cb is None:
            continue
        # sequences through this transition: sum_{x + r + y <= slack} fwd[a][x] * bwd[b][y]
        lim = m - r
        u = int(np.dot(fa[:lim], cb[lim - 1 :: -1])) if lim > 0 else 0
        if u:
            usage[i] += u
    # connections: consecutive crossings (arriving at state s, leaving from state s)
    by_src: dict[int, list[tuple[int, int, int]]] = {}
    for a, b, i, r in trans:
        by_src.setdefault(a, []).append((b, i, r))
    incoming: dict[int, list[tuple[int, int, int]]] = {}
    for a, b, i, r in trans:
        incoming.setdefault(b, []).append((a, i, r))
    for s, ins in incoming.items():
        outs = by_src.get(s)
        if not outs:
            continue
        for a, i1, r1 in ins:
            fa = fwd[a]
            if fa is None:
                continue
            for b, i2, r2 in outs:
                cb = cum[b]
                if cb is None:
                    continue
                lim = m - r1 - r2
                if lim <= 0:
                    continue
                u = int(np.dot(fa[:lim], cb[lim - 1 :: -1]))
                if u:
                    conn[(i1, i2)] = conn.get((i1, i2), 0) + u
    return SequenceCounts(total=total, best_cost=best, crossing_usage=usage, connection_usage=conn)


def iter_sequences(
    crossings: Sequence[Crossing], start: str, goal: str, bound: int
) -> Iterator[tuple[list[int], int]]:
    """Yield (crossing indices, cost) of near-optimal sequences in non-decreasing cost.

    Ties are broken by the crossing indices, so the order is deterministic.
    """
    if start == goal:
        yield [], 0
        return
    h = min_cost_to(crossings, goal)
    if start not in h or h[start] > bound:
        return
    out: dict[str, list[int]] = {}
    for i, c in enumerate(crossings):
        if c.dst in h and c.src != goal:
            out.setdefault(c.src, []).append(i)
    tie = itertools.count()
    heap: list[tuple[int, tuple[int, ...], int, int, str, frozenset[str]]] = [
        (h[start], (), next(tie), 0, start, frozenset([start]))
    ]
    while heap:
        f, path, _, g, place, visited = heapq.heappop(heap)
        if place == goal:
            yield list(path), g
            continue
        for i in out.get(place, ()):
            c = crossings[i]
            if c.dst in visited:
                continue
            g2 = g + c.cost
            f2 = g2 + h[c.dst]
            if f2 > bound:
                continue
            heapq.heappush(heap, (f2, path + (i,), next(tie), g2, c.dst, visited | {c.dst}))
