"""What the decision model sees from where the rover is, and what each option is worth.

The decision model (:mod:`filterplan.manager.decisions`) values options on the *crossing graph*:
one edge per crossing of the corridor plan, at its crossing cost, with the uncertain regions it
meets (``Hit``). :class:`Situation` builds that graph for the current plan (without the crossings
found cut), the edges from inside a corridor (the rest of the crossing under way and the way
back), the options open now (moves, and waits for a survey result due soon), the rollouts' values
of them, and the view the policy chooses from (each option's route cost and value carried over to
its route). ``survey_values`` is the same model asked what each survey result would be worth.

It belongs to one :class:`~filterplan.manager.executor.Executor` (``executor.situation``) and
reads the rover's state there.

>>> option_name(Edge(("c3", -1), "e1", "e0", 4.0))
'-c3'
>>> option_name(Edge(("fwd", "c3", 1), HERE, "e1", 2.0))  # the rest of the crossing under way
'on(c3)'
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from filterplan.manager.decisions import Edge, Graph, Hit, Option, Pending, evaluate
from filterplan.manager.policies import OptionView
from filterplan.manager.routing import anchors, route_cost
from filterplan.navigation.paths import GridPath

if TYPE_CHECKING:  # the situation is the executor's rover's
    from filterplan.manager.executor import Executor

__all__ = [
    "Situation",
    "HERE",
    "MAX_WAITS_PER_PLACE",
    "MAX_WAIT_SHARE",
    "crossing_name",
    "option_name",
]

Cell = tuple[int, int]
Label = tuple[str, int]
#: the decision model's name for the rover's cell inside a corridor
HERE = "@rover"
#: the rover waits at most this many times in a row at one place
MAX_WAITS_PER_PLACE = 1
#: the rover waits for a survey result only when it is due within this share of the time the
#: cheapest way on still takes: each wait is valued as if the rover then went at once, so a
#: string of waits would add up idle time the rollouts never see (measured on the dev family)
MAX_WAIT_SHARE = 0.1


def crossing_name(x: Label) -> str:
    """A crossing's name in logs: the corridor, ``-`` in front when against its direction."""
    cid, d = x
    return ("" if d > 0 else "-") + cid


def option_name(e: Edge) -> str:
    """An option's name: its crossing, ``on(c)`` for the rest of the crossing under way,
    ``back(c)`` for the way back inside it."""
    if e.key[0] == "fwd":
        return f"on({crossing_name((e.key[1], e.key[2]))})"
    if e.key[0] == "back":
        return f"back({crossing_name((e.key[1], e.key[2]))})"
    return crossing_name(e.key)


class Situation:
    """The decision model at the rover's present situation, for one execution."""

    def __init__(self, ex: Executor) -> None:
        self.ex = ex
        self._graph: tuple[tuple[int, int], Graph] | None = None
        self._anchors: tuple[int, dict[str, Cell]] | None = None

    def model(self) -> Graph:
        """The decision graph of the current corridor plan, without crossings found cut."""
        ex = self.ex
        gen = ex.ctx.generation
        n_cut = len(ex.cut)
        if self._graph is None or self._graph[0] != (gen, n_cut):
            cut = {x for g, x in ex.cut if g == gen}
            self._graph = ((gen, n_cut), ex.ctx.decision_graph(exclude=cut))
        return self._graph[1]

    def cell_of(self, node: str) -> Cell:
        """The cell the decision model measures a node from (the rover's for HERE)."""
        ex = self.ex
        if node == HERE:
            return ex.cell
        if self._anchors is None or self._anchors[0] != ex.ctx.generation:
            self._anchors = (
                ex.ctx.generation,
                anchors(ex.ctx.plan, ex.world.grid, ex.world.regions),
            )
        return self._anchors[1][node]

    def fallback_cost(self, node: str, blocked: frozenset) -> float:
        """What planning corridors again from ``node`` would cost with ``blocked`` blocked."""
        return self.ex.fallback.cost(self.cell_of(node), blocked)

    def reachable(self, node: str, blocked: frozenset) -> bool:
        """Whether the goal can be reached from ``node`` at all with ``blocked`` blocked."""
        return self.ex.fallback.reachable(self.cell_of(node), blocked)

    def value(
        self,
        graph: Graph,
        here: str,
        options: list[Option],
        here_edges: list[Edge],
        pending: list[Pending],
    ) -> list[float]:
        """The rollouts' expected time to the goal of each option from ``here``, with the
        survey results ``pending`` still to come (:func:`.decisions.evaluate`)."""
        ex = self.ex
        return evaluate(
            graph,
            here,
            options,
            belief=ex.knowledge.belief,
            pending=pending,
            now=ex.t,
            here_edges=here_edges,
            fallback=self.fallback_cost,
            # the same sampled worlds at every decision: values do not jitter between them
            rng=np.random.default_rng(ex.seed),
            reachable=self.reachable,
        )

    def here_edges(self) -> list[Edge]:
        """Inside a corridor: the rest of the crossing under way, and the way back (not when
        the rover is already turning back)."""
        ex = self.ex
        leg = ex.leg
        assert leg is not None and ex.place is None
        grid = ex.world.grid
        (cid, d), dst = leg.seq[0], leg.places[0]
        fwd = leg.cells[: leg.marks[0] + 1]
        # on the map's costs: the rest of the route may enter a region just reported blocked
        cum = route_cost(grid, fwd)
        cost = float(cum[-1])
        reach = max(ex.sensing_range, 1.5 * grid.resolution) / grid.resolution
        hits = []
        crossing_cost = float(ex.ctx.plan.corridor[cid].cost_of(d))
        for h in ex.ctx.hits.get((cid, d), ()):
            r = ex.world.region(h.region)
            if ex.knowledge.belief.get(h.region, 0.0) <= 0.0 or not r.contains(fwd).any():
                continue
            close = np.flatnonzero(r.distance(fwd) <= reach)
            share = float(cum[close[0]] / cost) if close.size and cost > 0 else 0.0
            extra = h.blocked_cost - crossing_cost
            if not math.isfinite(extra):
                hits.append(Hit(h.region, share, math.inf))
                continue
            late = h.cost_if_seen() - crossing_cost
            hits.append(Hit(h.region, share, cost + extra, cost + late))
        out = [Edge(("fwd", cid, d), HERE, dst, cost, tuple(hits))]
        back_cells = np.asarray(ex.driven[::-1], dtype=np.int64).reshape(-1, 2)
        if not leg.back and len(back_cells) >= 2:
            back_cost = float(route_cost(grid, back_cells)[-1])
            src = ex.ctx.plan.corridor[cid].ends(d)[0]
            out.append(Edge(("back", cid, d), HERE, src, back_cost))
        return out

    def options(self, graph: Graph, here: str, here_edges: list[Edge]) -> list[Option]:
        """The moves open now, and the waits for survey results still to come. At an end
        region, not back into the corridor just crossed nor to a place passed at this very
        instant (zero-length crossings), unless nothing else is left."""
        ex = self.ex
        blocked = ex.knowledge.blocked()
        edges = here_edges if here == HERE else graph.out.get(here, [])
        edges = [e for e in edges if math.isfinite(e.cost_given(blocked))]
        if here != HERE:
            fresh = [
                e for e in edges if e.key[0] != ex.arrived_by and (e.dst, ex.t) not in ex.passed
            ]
            edges = fresh or edges
        opts = [Option("edge", e, label=option_name(e)) for e in edges]
        waiting = ex.policy.name == "informed" and here != HERE
        if waiting and ex.waits < MAX_WAITS_PER_PLACE:
            dist, _ = graph.shortest(blocked)
            left = dist.get(here, math.inf)
            for p in ex.fleet.pending():
                soon = p.ready_at - ex.t <= MAX_WAIT_SHARE * left
                if (
                    p.ready_at > ex.t + 1e-6
                    and soon
                    and 0.0 < ex.knowledge.belief.get(p.region, 0) < 1
                ):
                    opts.append(Option("wait", until=p.ready_at, label=f"wait({p.region})"))
        return opts

    def views(
        self,
        options: list[Option],
        values: list[float],
        routes: dict[int, tuple[list[Label], GridPath]],
        graph: Graph,
        blocked: frozenset,
        best_route: float,
    ) -> list[OptionView]:
        """What the policy sees of each option: its route's cost and its value carried over to
        that route (the rollouts' value plus the route's cost above the model's), in the
        options' order; waits are shifted as the best route is."""
        ex = self.ex
        dist, _ = graph.shortest(blocked)
        views, shift = [], math.inf
        for o, v in zip(options, values, strict=True):
            if o.kind == "edge":
                e, route = o.edge, routes[id(o)][1]
                assert e is not None  # an "edge" option has its edge
                model = e.cost_given(blocked) + dist.get(e.dst, math.inf)
                corr = route.cost - model if math.isfinite(model) else 0.0
                if route.cost <= best_route + 1e-9:
                    shift = corr
                width, count = self.option_facts(e)
                # among equals: fewer crossings, and carrying on before turning back
                tie = 1e-6 * len(routes[id(o)][0]) + (1e-4 if e.key[0] == "back" else 0.0)
                views.append(
                    OptionView(o.label, "edge", route.cost + tie, v + corr + tie, width, count)
                )
        for o, v in zip(options, values, strict=True):
            if o.kind == "wait":
                corr = 0.0 if not math.isfinite(shift) else shift
                nominal = max(0.0, o.until - ex.t) + best_route
                views.append(OptionView(o.label, "wait", nominal, v + corr, wait_until=o.until))
        order = {o.label: k for k, o in enumerate(options)}
        views.sort(key=lambda ov: order[ov.name])
        return views

    def option_facts(self, e: Edge) -> tuple[float, int]:
        """Bottleneck width of the option's corridor, and the near-optimal sequences the plan
        graph keeps open through it (0 when the option leaves the plan graph)."""
        ex = self.ex
        cid = e.key[1] if e.key[0] in ("fwd", "back") else e.key[0]
        width = float(ex.ctx.plan.corridor[cid].min_width)
        label = (e.key[1], e.key[2]) if e.key[0] == "fwd" else e.key
        return width, ex.progress.sequences_through(label, ahead=e.key[0] == "fwd")

    def survey_values(
        self, uav: str, times: dict[str, list[float]]
    ) -> tuple[float, dict[str, list[tuple[float, float]]]]:
        """The rover's expected time to the goal from now with the surveys already under way,
        and for each region what its result arriving at each of ``times`` would save (the
        decision model at the rover's present situation)."""
        ex = self.ex
        graph = self.model()
        here = ex.place if ex.place is not None else HERE
        here_edges = self.here_edges() if here == HERE else []
        blocked = ex.knowledge.blocked()
        moves = [
            Option("edge", e)
            for e in (here_edges or graph.out.get(here, []))
            if math.isfinite(e.cost_given(blocked))
        ]
        if not moves:
            return math.inf, {r: [(t, 0.0) for t in ts] for r, ts in times.items()}
        others = [p for p in ex.fleet.pending() if p.region not in times]
        miss = ex.uavs[uav].miss_rate

        def best(pending: list[Pending]) -> float:
            opts = moves + [Option("wait", until=p.ready_at) for p in pending if p.ready_at > ex.t]
            return min(self.value(graph, here, opts, here_edges, pending))

        base = best(others)
        out = {
            r: [(t, max(0.0, base - best([*others, Pending(r, t, miss)]))) for t in ts]
            for r, ts in times.items()
        }
        return base, out
