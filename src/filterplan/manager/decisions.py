"""The decision model: expected mission time of each option, given what the rover knows.

The rover's situation is a Canadian-traveller problem on the corridor plan's crossing graph:
places (end regions) joined by crossings with their costs, some crossings *hit* by uncertain
regions. When a region on a crossing turns out blocked, the rover learns it where it comes into
sight (``share`` of the crossing driven) and either goes round it inside the corridor (the
crossing then costs ``blocked_cost``) or, when the region cuts the corridor, drives back to the
crossing's start. Survey results arrive at known times and may miss a blockage.

Options (a crossing to start, turning back, or waiting for a survey result) are valued by
**rollouts** (policy rollout over the optimistic base policy, as the "optimistic rollout" of
Eyerich, Keller and Helmert, AAAI 2010): in every world (all of them, weighted, when there are
few; otherwise the same seeded sample for every option) the rover takes the option, then drives
the cheapest way to the goal given what it knows — unknown regions presumed clear — learning
and re-planning as it goes. The option's value is the mean time to the goal. With nothing
uncertain every world is the same and the value is the cheapest route's cost.

>>> g = Graph([Edge(("a", 1), "s", "g", 10.0, (Hit("r", 0.5, math.inf),)),
...            Edge(("b", 1), "s", "g", 14.0)], goal="g")
>>> q = evaluate(g, "s", [Option("edge", g.out["s"][0]), Option("edge", g.out["s"][1])],
...              belief={"r": 0.5})
>>> round(q[0], 1), round(q[1], 1)  # a: 10 s, or 5 s there, 5 s back and 14 s by b
(17.0, 14.0)
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "Hit",
    "Edge",
    "Graph",
    "Option",
    "Pending",
    "evaluate",
    "posterior_after_report",
    "MAX_ENUMERATED_WORLDS",
    "SAMPLED_WORLDS",
    "UNREACHABLE_PENALTY",
]

#: worlds enumerated exactly (with their probabilities) up to this many; beyond, sampled
MAX_ENUMERATED_WORLDS = 64
#: worlds sampled (the same for every option) when there are more
SAMPLED_WORLDS = 64
#: time charged, as a multiple of the cheapest nominal cost, in a world with no way left
UNREACHABLE_PENALTY = 3.0
_MAX_STEPS = 400


@dataclass(frozen=True)
class Hit:
    """An uncertain region on a crossing: where it comes into sight (share of the crossing's
    cost driven), what the crossing costs when it is known blocked before the rover sets off
    (inf: the region cuts it), and when the rover finds out only where it sees it (it drove
    straight on until then; ``late_cost`` defaults to ``blocked_cost``)."""

    region: str
    share: float
    blocked_cost: float
    late_cost: float = -1.0

    def cost_if_seen(self) -> float:
        """The crossing's cost when the blockage is found where it comes into sight."""
        return self.blocked_cost if self.late_cost < 0 else max(self.late_cost, self.blocked_cost)


@dataclass(frozen=True)
class Edge:
    """A crossing (or the rest / the start of the one under way): ``key`` names it."""

    key: tuple
    src: str
    dst: str
    cost: float
    hits: tuple[Hit, ...] = ()

    def cost_given(self, blocked: frozenset | set) -> float:
        """The crossing's cost when the regions in ``blocked`` are known blocked."""
        c = self.cost
        for h in self.hits:
            if h.region in blocked:
                c = max(c, h.blocked_cost)
        return c


class Graph:
    """Places and crossings; shortest ways to the goal cached per set of known blockages."""

    def __init__(self, edges: Sequence[Edge], goal: str) -> None:
        self.edges = list(edges)
        self.goal = goal
        self.out: dict[str, list[Edge]] = {}
        self.into: dict[str, list[Edge]] = {}
        for e in self.edges:
            self.out.setdefault(e.src, []).append(e)
            self.into.setdefault(e.dst, []).append(e)
        self.regions = sorted({h.region for e in self.edges for h in e.hits})
        self._cache: dict[frozenset, tuple[dict[str, float], dict[str, Edge]]] = {}

    def shortest(self, blocked: frozenset) -> tuple[dict[str, float], dict[str, Edge]]:
        """Cost to the goal of every place, and the first crossing of that way (Dijkstra from
        the goal over the reversed crossings), with the regions in ``blocked`` known blocked."""
        key = frozenset(r for r in blocked if r in self.regions) if self.regions else frozenset()
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        dist = {self.goal: 0.0}
        nxt: dict[str, Edge] = {}
        heap = [(0.0, self.goal)]
        while heap:
            d, p = heapq.heappop(heap)
            if d > dist.get(p, math.inf):
                continue
            for e in self.into.get(p, ()):
                nd = d + e.cost_given(key)
                if nd < dist.get(e.src, math.inf) - 1e-12:
                    dist[e.src] = nd
                    nxt[e.src] = e
                    heapq.heappush(heap, (nd, e.src))
        self._cache[key] = (dist, nxt)
        return dist, nxt

    def ways(
        self, start: str, blocked: frozenset, came_by: str | None = None, k: int = 3
    ) -> list[list[Edge]]:
        """The ``k`` cheapest ways from ``start`` to the goal (crossing costs, ``blocked``
        known blocked), cheapest first: no place twice, not back into ``came_by`` first.

        The crossing costs add up only approximately to what a way's route costs, so an
        executor measures the routes of the few cheapest ways, not of the cheapest alone.

        >>> g = Graph([Edge(("a", 1), "s", "g", 10.0), Edge(("b", 1), "s", "g", 14.0)], "g")
        >>> [[e.key[0] for e in w] for w in g.ways("s", frozenset())]
        [['a'], ['b']]
        """
        dist, _ = self.shortest(blocked)
        found: list[list[Edge]] = []
        tick = itertools.count()
        heap: list = [(dist.get(start, math.inf), 0.0, next(tick), start, (), came_by)]
        while heap and len(found) < k:
            _, g, _, place, way, last = heapq.heappop(heap)
            if place == self.goal:
                found.append(list(way))
                continue
            seen = {start, *(e.dst for e in way)}
            for e in self.out.get(place, ()):
                c = e.cost_given(blocked)
                h = dist.get(e.dst, math.inf)
                if e.key[0] == last or e.dst in seen or not math.isfinite(c + h):
                    continue
                heapq.heappush(heap, (g + c + h, g + c, next(tick), e.dst, (*way, e), e.key[0]))
        return found


@dataclass(frozen=True)
class Option:
    """What the rover may do now: take ``edge``, or ``wait`` until ``until`` (seconds)."""

    kind: str  # "edge" or "wait"
    edge: Edge | None = None
    until: float = 0.0
    label: str = ""


@dataclass(frozen=True)
class Pending:
    """A survey result still to come: region, when, and the UAV's miss rate."""

    region: str
    ready_at: float
    miss_rate: float = 0.0


def posterior_after_report(prior: float, reported_blocked: bool, miss_rate: float) -> float:
    """P(blocked) after a survey report (a survey never reports a clear region blocked)."""
    if reported_blocked:
        return 1.0
    num = prior * miss_rate
    den = num + (1.0 - prior)
    return num / den if den > 0 else 0.0


@dataclass
class _World:
    weight: float
    blocked: dict[str, bool]
    #: pending region -> (ready time, reported blocked)
    reports: list[tuple[float, str, bool]] = field(default_factory=list)


def _worlds(
    regions: Sequence[str],
    belief: Mapping[str, float],
    pending: Sequence[Pending],
    rng: np.random.Generator | None,
) -> list[_World]:
    """The worlds to average over: every combination when few, else a seeded sample."""
    pend = {p.region: p for p in pending}
    outcomes = []
    for r in regions:
        p = float(belief.get(r, 0.0))
        m = pend[r].miss_rate if r in pend else 0.0
        opts = [(False, False, 1.0 - p), (True, False, p * (1.0 - m)), (True, True, p * m)]
        outcomes.append([o for o in opts if o[2] > 0])
    size = math.prod(len(o) for o in outcomes)
    states = math.prod(min(len(o), 2) for o in outcomes)  # blocked or not, reports aside
    # the choice between enumerating and sampling rests on the states alone, so that valuing a
    # survey (one more pending report) never swaps exact values for a sample's noise
    if states <= MAX_ENUMERATED_WORLDS and size <= MAX_ENUMERATED_WORLDS * 16:
        combos = [(math.prod(o[2] for o in c), c) for c in itertools.product(*outcomes)]
    else:
        # common random numbers: a region's state and its report each come from their own
        # uniform, so every call with the same seed sees the same blocked states
        rng = rng if rng is not None else np.random.default_rng(0)
        u = rng.random((SAMPLED_WORLDS, len(regions)))
        v = rng.random((SAMPLED_WORLDS, len(regions)))
        combos = []
        for s in range(SAMPLED_WORLDS):
            pick = []
            for j, r in enumerate(regions):
                p = float(belief.get(r, 0.0))
                m = pend[r].miss_rate if r in pend else 0.0
                shut = bool(u[s, j] < p)
                pick.append((shut, shut and bool(v[s, j] < m), 1.0))
            combos.append((1.0 / SAMPLED_WORLDS, tuple(pick)))
    out = []
    for weight, c in combos:
        blocked = {r: o[0] for r, o in zip(regions, c, strict=True)}
        reports = sorted(
            (pend[r].ready_at, r, o[0] and not o[1])
            for r, o in zip(regions, c, strict=True)
            if r in pend
        )
        out.append(_World(weight, blocked, reports))
    return out


def evaluate(
    graph: Graph,
    here: str,
    options: Sequence[Option],
    *,
    belief: Mapping[str, float],
    pending: Sequence[Pending] = (),
    now: float = 0.0,
    here_edges: Sequence[Edge] = (),
    fallback: Callable[[str, frozenset], float] | None = None,
    rng: np.random.Generator | None = None,
    reachable: Callable[[str, frozenset], bool] | None = None,
) -> list[float]:
    """Expected seconds to the goal of each option (see the module's docstring).

    ``here``: the rover's node (a place, or a name of its own with ``here_edges`` leaving it
    when it is inside a corridor); ``belief``: region -> P(blocked) now (1 known blocked, 0
    known clear); ``fallback(node, blocked)``: seconds to the goal from a node when the graph
    has no way left (a replan), inf or None for none; ``reachable(node, blocked)``: whether the
    goal can be reached at all from a node with those regions blocked. Given it, the
    expectation is over the worlds where the goal can be reached (a mission time exists only
    there): a world where no strategy can finish says nothing about which option is faster,
    and learning early that it is such a world saved no mission time.
    """
    relevant = set(graph.regions) | {h.region for e in here_edges for h in e.hits}
    relevant |= {p.region for p in pending}
    unknown = sorted(r for r in relevant if 0.0 < float(belief.get(r, 0.0)) < 1.0)
    known = frozenset(r for r, p in belief.items() if float(p) >= 1.0)
    worlds = _worlds(unknown, belief, [p for p in pending if p.region in unknown], rng)
    if reachable is not None:
        worlds = _possible(graph, here, here_edges, worlds, known, reachable) or worlds
    base, _ = graph.shortest(known)
    nominal = min(
        [base.get(here, math.inf)]
        + [e.cost_given(known) + base.get(e.dst, math.inf) for e in here_edges]
    )
    penalty = UNREACHABLE_PENALTY * (nominal if math.isfinite(nominal) else 1.0)
    out = []
    for opt in options:
        total = 0.0
        for w in worlds:
            total += w.weight * _rollout(
                graph, here, here_edges, opt, w, known, now, fallback, penalty
            )
        out.append(total / sum(w.weight for w in worlds))
    return out


def _possible(graph, here, here_edges, worlds, known, reachable) -> list[_World]:
    """The worlds in which the goal can be reached from ``here``: by the graph when it keeps a
    way with every blocked region of the world known, else by ``reachable`` on the map."""
    out = []
    for w in worlds:
        full = frozenset(known | {r for r, b in w.blocked.items() if b})
        dist, _ = graph.shortest(full)
        way = dist.get(here, math.inf)
        for e in here_edges:
            way = min(way, e.cost_given(full) + dist.get(e.dst, math.inf))
        if math.isfinite(way) or reachable(here, full):
            out.append(w)
    return out


def _rollout(graph, here, here_edges, opt, world, known, now, fallback, penalty) -> float:
    blocked = set(known)
    t, node, cost = now, here, 0.0
    reports = list(world.reports)

    def learn(until: float) -> None:
        while reports and reports[0][0] <= until:
            _, r, rep = reports.pop(0)
            if rep:
                blocked.add(r)

    def traverse(e: Edge) -> tuple[float, str]:
        # a blockage is learnt where it comes into sight, or earlier when a survey reports it
        # while the rover is on the way there (it then turns back at once)
        c = e.cost_given(blocked)
        for h in sorted(e.hits, key=lambda h: h.share):
            if h.region in blocked:
                continue
            if world.blocked.get(h.region, False):
                blocked.add(h.region)
                seen = h.share * e.cost
                told = [tr - t for tr, r, rep in reports if r == h.region and rep]
                early = bool(told) and 0.0 <= told[0] < seen
                if not math.isfinite(h.blocked_cost):
                    return 2.0 * (told[0] if early else seen), e.src  # there and back
                # found out in time to take the best way round, or only where it shows
                c = max(c, h.blocked_cost if early else h.cost_if_seen())
        return turn_on_news(e, c)

    def turn_on_news(e: Edge, c: float) -> tuple[float, str]:
        # a survey reports a blockage elsewhere while the rover is under way: it decides again
        # there, carrying on or driving back, whichever is cheaper given the news
        for tr, r, rep in reports:
            if tr >= t + c:
                break
            if not rep or r in blocked or tr <= t or e.src == here and here not in graph.out:
                continue
            after = frozenset(blocked | {r})
            dist, _ = graph.shortest(after)
            on = c + dist.get(e.dst, math.inf)
            back = 2.0 * (tr - t) + dist.get(e.src, math.inf)
            if back < on:
                return 2.0 * (tr - t), e.src
            break
        return c, e.dst

    if opt.kind == "wait":
        dt = max(0.0, opt.until - now)
        t, cost = t + dt, cost + dt
    else:
        dt, node = traverse(opt.edge)
        t, cost = t + dt, cost + dt
    for _ in range(_MAX_STEPS):
        learn(t)
        if node == graph.goal:
            return cost
        frozen = frozenset(blocked)
        dist, nxt = graph.shortest(frozen)
        if node == here and here not in graph.out:
            best, edge = math.inf, None
            for e in here_edges:
                v = e.cost_given(frozen) + dist.get(e.dst, math.inf)
                if v < best:
                    best, edge = v, e
        else:
            edge = nxt.get(node)
            best = dist.get(node, math.inf)
        if edge is None or not math.isfinite(best):
            rest = fallback(node, frozen) if fallback is not None else math.inf
            return cost + (rest if math.isfinite(rest) else penalty)
        dt, node = traverse(edge)
        t, cost = t + dt, cost + dt
    return cost + penalty  # pragma: no cover - a rollout never loops this long
