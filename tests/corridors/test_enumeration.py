"""Exact counting and lazy enumeration on crossing graphs, checked against brute force."""

from __future__ import annotations

import itertools

from hypothesis import given, settings
from hypothesis import strategies as st

from filterplan.corridors.enumeration import Crossing, count_sequences, iter_sequences


def brute_force(crossings, start, goal, bound):
    """Every simple start->goal place path with cost <= bound, by exhaustive DFS."""
    out = []

    def dfs(place, visited, path, cost):
        if cost > bound:
            return
        if place == goal:
            out.append((tuple(path), cost))
            return
        for i, c in enumerate(crossings):
            if c.src == place and c.dst not in visited:
                dfs(c.dst, visited | {c.dst}, path + [i], cost + c.cost)

    dfs(start, {start}, [], 0)
    return out


def both_ways(edges):
    """Undirected corridors (a, b, cost) as two crossings each."""
    cs = []
    for k, (a, b, w) in enumerate(edges):
        cs.append(Crossing(f"c{k}", 1, a, b, w))
        cs.append(Crossing(f"c{k}", -1, b, a, w))
    return cs


def test_parallel_tunnels_product():
    # three stages of two parallel corridors each: 2**3 = 8 sequences if the bound admits all
    edges = []
    for s in range(3):
        edges += [(f"p{s}", f"p{s + 1}", 10), (f"p{s}", f"p{s + 1}", 12)]
    cs = both_ways(edges)
    assert count_sequences(cs, "p0", "p3", 36).total == 8
    assert count_sequences(cs, "p0", "p3", 30).total == 1
    # 30 + one detour (2) allowed, not two
    assert count_sequences(cs, "p0", "p3", 33).total == 4
    seqs = list(iter_sequences(cs, "p0", "p3", 33))
    assert [c for _, c in seqs] == [30, 32, 32, 32]


def test_huge_count_uses_python_ints():
    # 70 stages of two equal tunnels: 2**70 sequences, far beyond int64
    edges = []
    for s in range(70):
        edges += [(f"p{s}", f"p{s + 1}", 5), (f"p{s}", f"p{s + 1}", 5)]
    cs = [c for c in both_ways(edges) if c.direction == 1]
    counts = count_sequences(cs, "p0", "p70", 350)
    assert counts.total == 2**70
    assert all(u == 2**69 for u in counts.crossing_usage)


def test_ladder_bidirectional_rung():
    # figure-4 like ladder: a rung r between two rails can be crossed either way
    edges = [("s", "a", 10), ("s", "b", 10), ("a", "b", 1), ("a", "g", 10), ("b", "g", 10)]
    cs = both_ways(edges)
    counts = count_sequences(cs, "s", "g", 21)
    expected = brute_force(cs, "s", "g", 21)
    assert counts.total == len(expected) == 4
    rung = [i for i, c in enumerate(cs) if c.corridor == "c2"]
    assert all(counts.crossing_usage[i] == 1 for i in rung)


@st.composite
def random_graph(draw):
    n = draw(st.integers(3, 7))
    places = [f"p{i}" for i in range(n)]
    m = draw(st.integers(2, 12))
    edges = []
    for _ in range(m):
        a, b = draw(st.sampled_from(list(itertools.permutations(places, 2))))
        edges.append((a, b, draw(st.integers(1, 9))))
    directed = draw(st.booleans())
    cs = both_ways(edges)
    if directed:
        cs = [c for c in cs if draw(st.booleans())]
    bound = draw(st.integers(0, 40))
    return cs, places[0], places[-1], bound


@settings(max_examples=300, deadline=None)
@given(random_graph())
def test_counts_and_enumeration_match_brute_force(g):
    cs, start, goal, bound = g
    expected = brute_force(cs, start, goal, bound)
    counts = count_sequences(cs, start, goal, bound)
    assert counts.total == len(expected)
    if expected:
        assert counts.best_cost == min(c for _, c in expected)
    usage = [0] * len(cs)
    conn = {}
    for path, _ in expected:
        for i in path:
            usage[i] += 1
        for i1, i2 in zip(path, path[1:], strict=False):
            conn[(i1, i2)] = conn.get((i1, i2), 0) + 1
    assert counts.crossing_usage == usage
    assert counts.connection_usage == conn
    got = list(iter_sequences(cs, start, goal, bound))
    assert sorted(got) == sorted((list(p), c) for p, c in expected)
    costs = [c for _, c in got]
    assert costs == sorted(costs)
    # the per-state Python counter (big counts, huge state spaces) gives the same answer
    import filterplan.corridors.enumeration as enumeration

    dense = enumeration._MAX_DENSE
    try:
        enumeration._MAX_DENSE = -1
        assert count_sequences(cs, start, goal, bound) == counts
    finally:
        enumeration._MAX_DENSE = dense
