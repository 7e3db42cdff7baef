"""The minimal automaton of a corridor plan's near-optimal sequences, built without listing them.

A sequence (``docs/corridors.md``) is a path of crossings from one place to the goal that visits
every place at most once, with a cost in plan units at most a budget. Whether a continuation is
allowed depends only on the place reached, the places of its strongly connected group already
visited (a simple path never comes back to a group it left) and the budget left; so the states
``(place, visited places of its group, budget left)`` accept exactly the near-optimal suffixes.
Merging the states that accept the same suffixes (hash-consing, children first) gives the
smallest acyclic automaton accepting exactly the sequences: every near-optimal sequence is one
of its paths, and every path is one, however many there are (no cap).

The number of states is bounded by the places x the plan's margin in units (a few thousand), not
by the number of sequences, which may exceed 10^18.

>>> from filterplan.corridors.enumeration import Crossing
>>> xs = [Crossing("a", 1, "s", "m", 2), Crossing("b", 1, "s", "m", 3),
...       Crossing("c", 1, "m", "g", 1)]
>>> auto = sequence_automaton(xs, "s", "g", budget=5)
>>> auto.count(), len(auto.transitions[auto.root])
(2, 2)
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from filterplan.errors import InputError

__all__ = ["Automaton", "sequence_automaton", "MAX_STATES"]

#: explored states (place, visited, budget) past which the plan graph is refused as too large
MAX_STATES = 400_000

Label = tuple[str, int]  # (corridor, direction)
#: a search state: (place, visited places of its group, budget left in plan units)
_State = tuple[str, frozenset[str], int]


@dataclass
class Automaton:
    """States are ints; ``transitions[s]`` maps a (corridor, direction) label to the next state
    and to the place it leads to; ``accept`` holds the states where a sequence ends (the goal)."""

    root: int
    transitions: dict[int, dict[Label, int]] = field(default_factory=dict)
    accept: set[int] = field(default_factory=set)
    #: state -> the place the rover is at in it
    place: dict[int, str] = field(default_factory=dict)

    def count(self, state: int | None = None) -> int:
        """Number of accepted label sequences from ``state`` (default the root): exact ints."""
        memo: dict[int, int] = {}
        for s in self.order()[::-1]:
            memo[s] = int(s in self.accept) + sum(memo[t] for t in self.transitions[s].values())
        return memo[self.root if state is None else state]

    def order(self) -> list[int]:
        """States reachable from the root, parents before children."""
        seen: set[int] = set()
        post: list[int] = []
        stack: list[tuple[int, Any]] = [(self.root, iter(self.transitions[self.root].values()))]
        seen.add(self.root)
        while stack:
            s, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                stack.pop()
                post.append(s)
            elif nxt not in seen:
                seen.add(nxt)
                stack.append((nxt, iter(self.transitions[nxt].values())))
        return post[::-1]

    def paths(self, limit: int | None = None) -> list[list[Label]]:
        """Accepted label sequences (depth first; ``limit`` caps how many), for tests and small
        plans."""
        out: list[list[Label]] = []
        stack: list[tuple[int, list[Label]]] = [(self.root, [])]
        while stack and (limit is None or len(out) < limit):
            s, pre = stack.pop()
            if s in self.accept:
                out.append(pre)
            for lab, t in sorted(self.transitions[s].items(), reverse=True):
                stack.append((t, [*pre, lab]))
        return out


def _groups(crossings: Sequence[Any]) -> dict[str, int]:
    """Place -> id of its strongly connected group; places alone in theirs map to -1."""
    import networkx as nx

    g = nx.DiGraph()
    for x in crossings:
        g.add_edge(x.src, x.dst)
    out: dict[str, int] = {}
    for k, comp in enumerate(nx.strongly_connected_components(g)):
        for p in comp:
            out[p] = k if len(comp) > 1 else -1
    return out


def _min_to_goal(crossings: Sequence[Any], goal: str) -> dict[str, int]:
    import heapq

    into: dict[str, list[Any]] = defaultdict(list)
    for x in crossings:
        into[x.dst].append(x)
    dist = {goal: 0}
    heap = [(0, goal)]
    while heap:
        d, p = heapq.heappop(heap)
        if d > dist.get(p, math.inf):
            continue
        for x in into[p]:
            nd = d + x.cost
            if nd < dist.get(x.src, math.inf):
                dist[x.src] = nd
                heapq.heappush(heap, (nd, x.src))
    return dist


def sequence_automaton(
    crossings: Sequence[Any],
    start: str,
    goal: str,
    budget: int,
    *,
    exclude: Iterable[Label] = (),
    max_states: int = MAX_STATES,
) -> Automaton:
    """The minimal automaton of the simple paths ``start`` -> ``goal`` costing at most ``budget``.

    ``crossings``: objects with ``corridor``, ``direction``, ``src``, ``dst`` and an integer
    ``cost`` (a plan's ``crossings``); ``exclude``: (corridor, direction) labels left out (cut
    crossings). InputError when no such path exists or past ``max_states`` explored states.
    """
    banned = set(exclude)
    xs = [x for x in crossings if (x.corridor, x.direction) not in banned and x.src != goal]
    out_of: dict[str, list[Any]] = defaultdict(list)
    for x in xs:
        out_of[x.src].append(x)
    for p in out_of:
        out_of[p].sort(key=lambda x: (x.corridor, -x.direction))
    h = _min_to_goal(xs, goal)
    group = _groups(xs)
    if start == goal:
        return Automaton(0, {0: {}}, {0}, {0: goal})

    def visited_after(place: str, before: frozenset[str], prev: str) -> frozenset[str]:
        g = group.get(place, -1)
        if g < 0:
            return frozenset()
        if group.get(prev, -1) == g:
            return before | {place}
        return frozenset({place})

    GOAL: _State = ("", frozenset(), -1)
    root_state: _State = (start, visited_after(start, frozenset(), ""), int(budget))

    def children(state: _State) -> list[tuple[Label, _State]]:
        p, vis, r = state
        kids = []
        for x in out_of.get(p, ()):
            r2 = r - int(x.cost)
            if h.get(x.dst, math.inf) > r2 or x.dst in vis or x.dst == start:
                continue
            nxt = GOAL if x.dst == goal else (x.dst, visited_after(x.dst, vis, p), r2)
            kids.append(((x.corridor, int(x.direction)), nxt))
        return kids

    cls: dict[_State, int | None] = {GOAL: 0}
    sig_id: dict[tuple[bool, tuple[tuple[Label, int], ...]], int] = {(True, ()): 0}
    auto = Automaton(root=-1, transitions={0: {}}, accept={0}, place={0: goal})
    stack = [(root_state, children(root_state), 0)]
    explored = 1
    while stack:
        state, kids, i = stack[-1]
        if i < len(kids):
            stack[-1] = (state, kids, i + 1)
            nxt = kids[i][1]
            if nxt not in cls:
                explored += 1
                if explored > max_states:
                    raise InputError(
                        f"the plan graph needs more than {max_states} automaton states: plan "
                        "with a smaller margin"
                    )
                cls[nxt] = None  # on the stack: a cycle is impossible (budgets decrease)
                stack.append((nxt, children(nxt), 0))
            continue
        stack.pop()
        trans = tuple(sorted((lab, k) for lab, t in kids if (k := cls[t]) is not None))
        if not trans:
            cls[state] = None  # no completion: a dead state
            continue
        sig = (False, trans)
        c = sig_id.get(sig)
        if c is None:
            c = len(sig_id)
            sig_id[sig] = c
            auto.transitions[c] = dict(trans)
            auto.place[c] = state[0]
        cls[state] = c
    root = cls.get(root_state)
    if root is None:
        raise InputError(
            f"no near-optimal corridor sequence from {start} to the goal within the budget"
        )
    auto.root = root
    return auto
