"""The decision model's worlds: exact while the blocked states are few, a sample with common
random numbers beyond; and the few cheapest ways on that options are measured by."""

from __future__ import annotations

import numpy as np
import pytest

from filterplan.manager.decisions import (
    MAX_ENUMERATED_WORLDS,
    Edge,
    Graph,
    Hit,
    Pending,
    _worlds,
)


def test_a_pending_report_does_not_turn_exact_worlds_into_a_sample():
    """Five uncertain regions (32 states) with two reports pending at a miss rate: 72 worlds
    with the reports, still enumerated, so that a survey's value is not a sample's noise (it
    used to be sampled: two surveys of regions no choice depends on were 'worth' 2 s)."""
    regions = [f"r{k}" for k in range(5)]
    belief = dict.fromkeys(regions, 0.5)
    pend = [Pending("r0", 10.0, 0.2), Pending("r1", 10.0, 0.2)]
    worlds = _worlds(regions, belief, pend, np.random.default_rng(1))
    assert len(worlds) == 2**3 * 3**2 > MAX_ENUMERATED_WORLDS
    assert sum(w.weight for w in worlds) == pytest.approx(1.0)


def test_sampled_worlds_share_their_blocked_states_whatever_is_pending():
    regions = [f"r{k}" for k in range(8)]  # 256 states: sampled
    belief = dict.fromkeys(regions, 0.3)
    bare = _worlds(regions, belief, [], np.random.default_rng(5))
    told = _worlds(regions, belief, [Pending("r2", 3.0, 0.5)], np.random.default_rng(5))
    assert [w.blocked for w in bare] == [w.blocked for w in told]
    assert all(not blocked or w.blocked["r2"] for w in told for _, _, blocked in w.reports)


def test_ways_are_the_cheapest_first_without_going_back():
    g = Graph(
        [
            Edge(("a", 1), "s", "m", 5.0),
            Edge(("b", 1), "s", "m", 6.0, (Hit("r", 0.5, np.inf),)),
            Edge(("a", -1), "m", "s", 5.0),
            Edge(("c", 1), "m", "g", 4.0),
            Edge(("d", 1), "m", "g", 9.0),
        ],
        "g",
    )
    ways = g.ways("s", frozenset(), k=5)
    assert [[e.key[0] for e in w] for w in ways] == [["a", "c"], ["b", "c"], ["a", "d"], ["b", "d"]]
    assert [[e.key[0] for e in w] for w in g.ways("s", frozenset({"r"}), k=5)] == [
        ["a", "c"],
        ["a", "d"],
    ]
    assert [[e.key for e in w] for w in g.ways("m", frozenset(), came_by="c")] == [[("d", 1)]]
