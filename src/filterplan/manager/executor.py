"""Discrete-event execution of a plan graph over a simulated world.

The rover always drives **the route of its current best choice**: one grid path
(``CorridorPlan.route``) from where it is through the rest of the corridor sequence it chose, on
the map as it knows it. It decides again at every end region with several ways on and as soon
as information arrives — a region seen from the route, a UAV survey result — even in the middle
of a crossing: the drive under way is cut where the rover is when the result comes, and the
options there include turning back. Options are valued by the decision model
(:mod:`filterplan.manager.decisions`) and picked by the policy (:mod:`filterplan.manager.policies`).

The plan graph follows execution: choices are resolved when the rover takes an outcome, a
crossing task starts and succeeds as the rover drives it, a turn-back fails the crossing and
runs a ``Rover::Return``; whenever the rover leaves the plan graph's continuations they are
regrafted from where it is (:mod:`filterplan.manager.repair`), and when no crossing of the
corridor plan leads on, corridors are planned again. UAV surveys run in the order of the task
plan within each UAV's flight budget; a survey of a region already known is skipped.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from filterplan.corridors.update import renamed
from filterplan.errors import FilterplanError, InputError, NoPathError
from filterplan.manager.build import REACH_GOAL, CorridorContext, attach_influences
from filterplan.manager.decisions import (
    Edge,
    Graph,
    Hit,
    Option,
    Pending,
    evaluate,
    posterior_after_report,
)
from filterplan.manager.model import PlanGraph
from filterplan.manager.policies import ChoiceView, OptionView, Policy, get_policy
from filterplan.manager.repair import Fallback, known_grid, regraft, replan
from filterplan.manager.routing import ROUTES, place_marks, route_cost
from filterplan.manager.simulation import Drive, UavSpec, World, drive, flight_time

__all__ = ["Executor", "Execution", "MAX_WAITS_PER_PLACE", "MAX_WAIT_SHARE", "HERE"]

Cell = tuple[int, int]
Label = tuple[str, int]
#: the rover waits at most this many times in a row at one place
MAX_WAITS_PER_PLACE = 1
#: the rover waits for a survey result only when it is due within this share of the time the
#: cheapest way on still takes: each wait is valued as if the rover then went at once, so a
#: string of waits would add up idle time the rollouts never see (measured on the dev family)
MAX_WAIT_SHARE = 0.1
#: ways on whose routes an option is measured by (the cheapest few by crossing costs)
WAYS_MEASURED = 3
#: the decision model's name for the rover's cell inside a corridor
HERE = "@rover"


@dataclass
class Execution:
    """What happened: outcome, counters, decisions, trajectories and the task timeline."""

    success: bool
    mission_time: float
    distance: float
    replans: int = 0
    choices_made: int = 0
    choices_informed: int = 0
    path_switches: int = 0
    turn_backs: int = 0
    surveys: int = 0
    decisions: list[dict[str, Any]] = field(default_factory=list)
    #: robot -> list of (time, x, y)
    trajectories: dict[str, list[tuple[float, float, float]]] = field(default_factory=dict)
    #: executed tasks: robot, task, label, start, end, status
    timeline: list[dict[str, Any]] = field(default_factory=list)
    contexts: list[CorridorContext] = field(default_factory=list)
    graph: PlanGraph | None = None


@dataclass
class _Leg:
    """The rover's current route and where along it each crossing of its sequence ends."""

    seq: list[Label]
    cells: np.ndarray
    marks: list[int]
    places: list[str]  # place reached at each mark
    back: bool = False  # the first crossing turns back inside the corridor under way
    chosen: tuple = ()  # the sequence as chosen (before junctions the route skips were merged)


class Executor:
    """Runs a plan graph over a world: ``run()`` to the end, or ``step()`` one event at a time.

    The plan's invariants are checked after every event (PlanInvariantError on a violation)
    unless ``check=False``.
    """

    def __init__(
        self,
        pg: PlanGraph,
        ctx: CorridorContext,
        world: World,
        *,
        policy: str | Policy = "informed",
        rover: str = "rover",
        goal: Cell | None = None,
        margin: str | float = "10%",
        sensing_range: float = 2.0,
        uavs: Mapping[str, UavSpec] | None = None,
        check: bool = True,
        max_events: int = 200_000,
        max_replans: int = 25,
        seed: int = 0,
        survey_planner: Any = None,
    ) -> None:
        if not (math.isfinite(sensing_range) and sensing_range >= 0):
            raise InputError(f"sensing_range must be >= 0 metres, got {sensing_range!r}")
        self.pg, self.ctx, self.world = pg, ctx, world
        self.contexts = [ctx]
        self.policy = get_policy(policy)
        self.rover = rover
        g = goal if goal is not None else ctx.plan.goal
        self.goal: Cell = (g[0], g[1])
        self.margin = margin
        self.sensing_range = float(sensing_range)
        self.uavs = dict(uavs or {})
        self.checking = check
        self.max_events, self.max_replans = max_events, max_replans
        self.priors = {r.name: r.p_blocked for r in world.regions}
        self.belief = dict(self.priors)
        self.sensed: dict[str, bool] = {}  # what the rover saw itself
        self.reported: dict[str, bool] = {}  # what the surveys reported (True = blocked)
        self.cut: set[tuple[int, Label]] = set()  # (generation, crossing) found impassable
        self.fallback = Fallback(world.grid, world.regions, self.goal)
        self.t = 0.0
        self.cell: Cell = (ctx.plan.start[0], ctx.plan.start[1])
        self.place: str | None = ctx.plan.start_region
        self.leg: _Leg | None = None
        self.driven: list[Cell] = [self.cell]  # since the crossing under way began
        self.anchor = pg.event_of(REACH_GOAL, "start")
        self.task: str | None = None  # the plan-graph task of the crossing under way
        self.waits = 0
        self._heap: list[tuple[float, int, int, str, tuple]] = []
        self._seq = 0
        self._token = 0
        self._moving: tuple[int, Drive] | None = None
        self._graph: tuple[tuple[int, int], Graph] | None = None
        self._grid_cache: tuple[frozenset, Any] | None = None
        self._routes: dict[tuple, Any] = {}
        self._carrying: Any = None  # the rest of the route under way, when an option's route
        self._checked: frozenset = frozenset()
        self._anchors: tuple[int, dict[str, Cell]] | None = None
        self.arrived_by: str | None = None  # the corridor the rover reached its place by
        self._passed: set[tuple[str, float]] = {(ctx.plan.start_region, 0.0)}
        self.seed = seed
        #: called as ``survey_planner(executor, uav)`` whenever a UAV finishes a survey: the
        #: regions it surveys next, in order (the task planner, made again with what is known)
        self.survey_planner = survey_planner
        self.out = Execution(success=False, mission_time=math.nan, distance=0.0)
        self.out.trajectories = {rover: [(0.0, float(self.cell[0]), float(self.cell[1]))]}
        self._uav_init()
        self.done = False
        self._events = 0
        self._started = False

    # -- the event loop -------------------------------------------------------------------
    def _at(self, time: float, kind: str, *args: Any) -> None:
        self._seq += 1
        # at equal times the UAVs go first: a result due now is known before the rover decides
        rank = 0 if kind.startswith("uav") else 1
        heapq.heappush(self._heap, (float(time), rank, self._seq, kind, args))

    def log(self, kind: str, reason: str, *, at: float | None = None, **extra: Any) -> None:
        """Record a decision (every choice, wait, switch, replan, sensing, survey result)."""
        t = self.t if at is None else at
        self.out.decisions.append({"time": round(t, 3), "kind": kind, "reason": reason, **extra})

    def start(self) -> None:
        """Emit the mission's start: the UAVs take off, the rover makes its first decision."""
        if self._started:
            return
        self._started = True
        pg = self.pg
        pg.emit("mission.start", 0.0)
        pg.emit(self.anchor, 0.0)
        for uav in self.uavs:
            parent = f"UAV::Surveys({uav})"
            if parent in pg.g:
                pg.emit(pg.event_of(parent, "start"), 0.0)
            self._at(0.0, "uav_next", uav)
        self.log("start", f"mission starts with policy {self.policy.name}", policy=self.policy.name)
        self._at(0.0, "rover_decide", "mission start")
        self._check()

    def step(self) -> bool:
        """Process the next event; False once the mission is over."""
        if not self._started:
            self.start()
            return True
        if self.done or not self._heap:
            if not self.done:
                self._finish(False, "nothing left to do before the goal was reached")
            return False
        self._events += 1
        if self._events > self.max_events:
            raise FilterplanError(f"execution did not end within {self.max_events} events")
        t, _, _, kind, args = heapq.heappop(self._heap)
        self.t = max(self.t, t)
        getattr(self, f"_on_{kind}")(*args)
        self._check()
        return not self.done

    def run(self) -> Execution:
        """Run to the end of the mission."""
        while self.step():
            pass
        return self.result()

    def result(self) -> Execution:
        """What happened so far (the whole mission once ``run`` returned)."""
        self.out.contexts = self.contexts
        self.out.graph = self.pg
        self.out.timeline = self._timeline()
        return self.out

    def _check(self) -> None:
        if self.checking:
            self.pg.check()

    def _finish(self, success: bool, reason: str) -> None:
        self.done = True
        for uav, st in self._uav.items():
            if st["current"] is None:
                self._close_uav(uav)
        self._heap.clear()
        self.out.success = success
        self.out.mission_time = self.t if success else math.nan
        pg = self.pg
        goal_event = pg.event_of(REACH_GOAL, "success" if success else "failed")
        if pg.node(goal_event)["status"] != "emitted":
            if success:
                pg.relate(self.anchor, goal_event, "signal")
            else:
                for ch in pg.choices():
                    if pg.node(ch).get("robot") == self.rover:
                        pg.g.remove_node(ch)
                pg.remove_pending(self.rover)
            pg.emit(goal_event, self.t)
        self.log("goal" if success else "failed", reason, cell=list(self.cell))

    # -- knowledge ------------------------------------------------------------------------
    def known_blocked(self) -> set[str]:
        """Regions the rover knows to be blocked (it saw them, or a survey reported them)."""
        return {r for r, p in self.belief.items() if p >= 1.0}

    def _known_grid(self):
        key = frozenset(self.known_blocked())
        if self._grid_cache is None or self._grid_cache[0] != key:
            self._grid_cache = (key, known_grid(self.world.grid, self.world.regions, key))
        return self._grid_cache[1]

    def _learn(self, region: str, blocked: bool, how: str, **extra: Any) -> None:
        if how == "sensed":
            self.sensed[region] = blocked
            self.belief[region] = 1.0 if blocked else 0.0
        elif region not in self.sensed:
            miss = float(extra.get("miss_rate", 0.0))
            self.belief[region] = posterior_after_report(self.belief[region], blocked, miss)
            self.reported[region] = blocked

    def _model(self) -> Graph:
        """The decision graph of the current corridor plan, without crossings found cut."""
        gen = self.ctx.generation
        n_cut = len(self.cut)
        if self._graph is None or self._graph[0] != (gen, n_cut):
            plan = self.ctx.plan
            edges = [
                Edge(
                    (x.corridor, x.direction),
                    x.src,
                    x.dst,
                    float(plan.corridor[x.corridor].cost_of(x.direction)),
                    self.ctx.hits.get((x.corridor, x.direction), ()),
                )
                for x in plan.crossings
                if (gen, (x.corridor, x.direction)) not in self.cut
            ]
            self._graph = ((gen, n_cut), Graph(edges, plan.goal_region))
        return self._graph[1]

    def _cell_of(self, node: str) -> Cell:
        """The cell the decision model measures a node from (the rover's for HERE)."""
        from filterplan.manager.routing import anchors

        if node == HERE:
            return self.cell
        if self._anchors is None or self._anchors[0] != self.ctx.generation:
            self._anchors = (
                self.ctx.generation,
                anchors(self.ctx.plan, self.world.grid, self.world.regions),
            )
        return self._anchors[1][node]

    def _fallback_cost(self, node: str, blocked: frozenset) -> float:
        return self.fallback.cost(self._cell_of(node), blocked)

    def _reachable(self, node: str, blocked: frozenset) -> bool:
        return self.fallback.reachable(self._cell_of(node), blocked)

    # -- the rover: deciding --------------------------------------------------------------
    def _on_rover_decide(self, reason: str) -> None:
        # a decision already made at this time (after the news) started a drive: nothing to do
        if not self.done and self._moving is None:
            self._decide(reason)
        self._uavs_after_decision()

    def _uavs_after_decision(self) -> None:
        """UAVs whose survey result just came ask the task planner once the rover has reacted
        to it (its new route and situation are what the next surveys are valued against)."""
        for uav, st in self._uav.items():
            task = st.pop("after_decision", None)
            if task is None or self.done:
                continue
            self._replan_surveys(uav, task)
            self._at(self.t, "uav_next", uav)

    def _here_edges(self) -> list[Edge]:
        """Inside a corridor: the rest of the crossing under way, and the way back (not when
        the rover is already turning back)."""
        leg = self.leg
        assert leg is not None and self.place is None
        grid = self.world.grid
        (cid, d), dst = leg.seq[0], leg.places[0]
        fwd = leg.cells[: leg.marks[0] + 1]
        # on the map's costs: the rest of the route may enter a region just reported blocked
        cum = route_cost(grid, fwd)
        cost = float(cum[-1])
        reach = max(self.sensing_range, 1.5 * grid.resolution) / grid.resolution
        hits = []
        crossing_cost = float(self.ctx.plan.corridor[cid].cost_of(d))
        for h in self.ctx.hits.get((cid, d), ()):
            r = self.world.region(h.region)
            if self.belief.get(h.region, 0.0) <= 0.0 or not r.contains(fwd).any():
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
        back_cells = np.asarray(self.driven[::-1], dtype=np.int64).reshape(-1, 2)
        if not leg.back and len(back_cells) >= 2:
            back_cost = float(route_cost(grid, back_cells)[-1])
            src = self.ctx.plan.corridor[cid].ends(d)[0]
            out.append(Edge(("back", cid, d), HERE, src, back_cost))
        return out

    def _pending(self) -> list[Pending]:
        """Survey results still to come, with when they are expected."""
        out = []
        for uav, st in self._uav.items():
            spec = self.uavs[uav]
            t, pos = st["free_at"], st["pos"]
            if st["current"] is not None:
                task = st["current"]
                out.append(Pending(self.pg.node(task)["region"], st["free_at"], spec.miss_rate))
            budget = st["budget"]
            for task in st["queue"]:
                region = self.pg.node(task)["region"]
                if region in self.sensed or region in self.reported:
                    continue
                c = self.world.region(region).centre
                dt = flight_time(pos, c, self.world.grid.resolution, spec.speed) + spec.survey_time
                if dt > budget:
                    continue
                budget -= dt
                t, pos = max(t, self.pg.node(task).get("scheduled_start", 0.0)) + dt, c
                out.append(Pending(region, t, spec.miss_rate))
        return [p for p in out if p.region not in self.sensed]

    def _options(self, graph: Graph, here: str, here_edges: list[Edge]) -> list[Option]:
        """The moves open now, and the waits for survey results still to come. At an end
        region, not back into the corridor just crossed nor to a place passed at this very
        instant (zero-length crossings), unless nothing else is left."""
        blocked = frozenset(self.known_blocked())
        edges = here_edges if here == HERE else graph.out.get(here, [])
        edges = [e for e in edges if math.isfinite(e.cost_given(blocked))]
        if here != HERE:
            fresh = [
                e
                for e in edges
                if e.key[0] != self.arrived_by and (e.dst, self.t) not in self._passed
            ]
            edges = fresh or edges
        opts = [Option("edge", e, label=_edge_name(e)) for e in edges]
        waiting = self.policy.name == "informed" and here != HERE
        if waiting and self.waits < MAX_WAITS_PER_PLACE:
            dist, _ = graph.shortest(blocked)
            left = dist.get(here, math.inf)
            for p in self._pending():
                soon = p.ready_at - self.t <= MAX_WAIT_SHARE * left
                if p.ready_at > self.t + 1e-6 and soon and 0.0 < self.belief.get(p.region, 0) < 1:
                    opts.append(Option("wait", until=p.ready_at, label=f"wait({p.region})"))
        return opts

    def _decide(self, reason: str) -> None:
        """Value every option and take the policy's pick (:meth:`_choose`); then the UAVs
        waiting for it plan their next surveys."""
        self._choose(reason)
        self._uavs_after_decision()

    def _choose(self, reason: str) -> None:
        """Value every option and take the policy's pick.

        The rollouts run on the crossing graph, whose costs are the plan's; each option's value
        is then carried over to its real route (``CorridorPlan.route`` from the rover's cell on
        the map as known): value = route cost + what the rollouts expect the unknown regions to
        add. So known blockages count exactly, and nothing uncertain means the route's cost.
        """
        blocked = frozenset(self.known_blocked())
        if self.place is not None and blocked != self.ctx.known and self._update_plan(blocked):
            return  # no sequence of the plan is left within its bound: replanned instead
        graph = self._model()
        here = self.place if self.place is not None else HERE
        here_edges = self._here_edges() if here == HERE else []
        options = self._options(graph, here, here_edges)
        routes = {id(o): self._route_of(o.edge, graph, blocked) for o in options if o.edge}
        graph = self._model()  # without the crossings found cut on the way
        options = [o for o in options if o.kind == "wait" or routes[id(o)][1] is not None]
        if not any(o.kind == "edge" for o in options):
            self._replan(f"{reason}: no crossing of the corridor plan leads on")
            return
        best_route = min(routes[id(o)][1].cost for o in options if o.kind == "edge")
        if self._off_optimal(best_route, blocked):
            self._replan(
                f"{reason}: the plan's best way on ({best_route:.1f} s) is no longer "
                "near-optimal on the map as known"
            )
            return
        pending = self._pending() if self.policy.name == "informed" else []
        values = evaluate(
            graph,
            here,
            options,
            belief=self.belief,
            pending=pending,
            now=self.t,
            here_edges=here_edges,
            fallback=self._fallback_cost,
            # the same sampled worlds at every decision: values do not jitter between them
            rng=np.random.default_rng(self.seed),
            reachable=self._reachable,
        )
        views = self._views(options, values, routes, graph, blocked, best_route)
        used = sorted(f"survey({r})" for r in self.reported)
        view = ChoiceView(here, self.t, views, informed_by=used)
        dec = self.policy.choose(view)
        chosen = next(o for o in options if o.label == dec.option)
        if len(views) > 1:
            self.out.choices_made += 1
            self.out.choices_informed += int(dec.informed)
            self.log(
                "choice",
                f"{reason}; {dec.reason}",
                place=here,
                option=dec.option,
                options=[o.name for o in views],
                informed=dec.informed,
            )
        if chosen.kind == "wait":
            self.waits += 1
            self._token += 1
            self.log("wait", dec.reason, until=round(chosen.until, 3))
            self._at(chosen.until, "rover_wake", self._token)
            return
        self.waits = 0
        seq, route = routes[id(chosen)]
        assert chosen.edge is not None  # not a wait: an "edge" option
        self._take(chosen.edge, seq, route)

    def _views(
        self,
        options: list[Option],
        values: list[float],
        routes: dict[int, Any],
        graph: Graph,
        blocked: frozenset,
        best_route: float,
    ) -> list[OptionView]:
        """What the policy sees of each option: its route's cost and its value carried over to
        that route (the rollouts' value plus the route's cost above the model's), in the
        options' order; waits are shifted as the best route is."""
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
                width, count = self._option_facts(e)
                # among equals: fewer crossings, and carrying on before turning back
                tie = 1e-6 * len(routes[id(o)][0]) + (1e-4 if e.key[0] == "back" else 0.0)
                views.append(
                    OptionView(o.label, "edge", route.cost + tie, v + corr + tie, width, count)
                )
        for o, v in zip(options, values, strict=True):
            if o.kind == "wait":
                corr = 0.0 if not math.isfinite(shift) else shift
                nominal = max(0.0, o.until - self.t) + best_route
                views.append(OptionView(o.label, "wait", nominal, v + corr, wait_until=o.until))
        order = {o.label: k for k, o in enumerate(options)}
        views.sort(key=lambda ov: order[ov.name])
        return views

    def _update_plan(self, blocked: frozenset) -> bool:
        """The corridor update operator, at an end region, once blockages are known: the plan
        re-costed for them (corridors kept while a way round remains inside them, dropped when
        cut), the regions still unknown measured on it again. True when it left no sequence
        within the bound and corridors were planned again instead."""
        base = self.ctx.base or self.ctx.plan
        mask = self.world.mask(sorted(blocked))
        try:
            plan = base.update(mask, self.world.grid)
        except (NoPathError, InputError) as exc:
            self._replan(
                f"no sequence of the plan is left once {', '.join(sorted(blocked))} "
                f"are blocked ({exc})"
            )
            return True
        unknown = [
            r for r in self.world.regions if r.name not in blocked and r.name not in self.sensed
        ]
        ctx = CorridorContext.from_plan(
            plan,
            self._known_grid(),  # measured round what is known blocked, not through it
            unknown,
            generation=len(self.contexts),
            sensing_range=self.sensing_range,
        )
        ctx.base, ctx.known = base, blocked
        self._relabel(renamed(self.ctx.plan, plan))
        self.ctx = ctx
        self.contexts.append(ctx)
        # the plan graph's pending crossings carry the old numbering: graft them anew
        regraft(
            self.pg,
            ctx,
            self.place or plan.start_region,
            self.anchor,
            robot=self.rover,
            exclude=self._excluded(),
            priors=self.priors,
        )
        self.log(
            "update",
            f"corridor plan updated for {', '.join(sorted(blocked))} blocked: "
            f"{plan.num_sequences} sequences, best {plan.best_cost:.1f} s",
            generation=ctx.generation,
        )
        return False

    def _relabel(self, rename: dict[str, str]) -> None:
        """Carry the rover's own labels over to an updated plan, which numbers its corridors
        afresh: the corridor it came by and the sequence it drives. Without this, "not back
        into the corridor just crossed" would bar whichever corridor took the old name."""
        if self.arrived_by is not None:
            self.arrived_by = rename.get(self.arrived_by)
        leg = self.leg
        if leg is not None:
            kept = [(rename[c], d) for c, d in leg.seq if c in rename]
            if len(kept) == len(leg.seq):
                leg.seq = kept
                chosen = [(rename[c], d) for c, d in leg.chosen if c in rename]
                # a dropped corridor behind the rover: the old names would name others
                leg.chosen = tuple(chosen) if len(chosen) == len(leg.chosen) else tuple(kept)
            else:  # a corridor of it was dropped: the next decision takes a new route
                self.leg = None

    def _off_optimal(self, best_route: float, blocked: frozenset) -> bool:
        """Whether the known blockages left the plan without a near-optimal way on: its best
        route costs more than the margin above the map's optimum from here (once per set of
        known blockages; a new plan is near-optimal again by construction)."""
        if not blocked or blocked == self._checked:
            return False
        self._checked = blocked
        plan = self.ctx.plan
        share = plan.margin_s / plan.optimal_cost if plan.optimal_cost > 0 else 0.0
        optimum = self.fallback.cost(self.cell, blocked)
        return math.isfinite(optimum) and best_route > optimum * (1.0 + share) + 1e-6

    def _route_of(self, e: Edge, graph: Graph, blocked: frozenset):
        """The sequence an option stands for (its crossing, then the cheapest way on) and its
        route from the rover's cell on the map as known (None when there is none)."""
        back = e.key[0] == "back"
        if e.key[0] in ("fwd", "back"):
            _, cid, d = e.key
            first: Label = (cid, -d if back else d)
        else:
            first = e.key
        from filterplan.manager.routing import crossing_passable

        grid = self._known_grid()
        for _ in range(len(self.ctx.plan.crossings) + 1):
            seq = [first, *self._continuation(self._model(), e.dst, blocked, first[0])]
            found = self._cached_route(seq, grid, blocked, back)
            if found is not None:
                seq, route = self._cheaper_way(first, e, seq, found, blocked, back)
                return seq, self._carry_on(seq, route, grid, back)
            # blockages together cut a crossing each alone leaves open: find it, leave it out
            cut = next(
                (
                    n
                    for n, x in enumerate(seq)
                    if not crossing_passable(self.ctx.plan, grid, x, start=None if n else self.cell)
                ),
                None,
            )
            if cut is None or cut == 0:
                return seq, None
            self.cut.add((self.ctx.generation, seq[cut]))
            self.log(
                "cut", f"no way through {_label(seq[cut])} any more", crossing=_label(seq[cut])
            )
        return seq, None  # pragma: no cover - each round leaves a crossing out

    def _cheaper_way(
        self, first: Label, e: Edge, seq: list[Label], route: Any, blocked: frozenset, back: bool
    ) -> tuple[list[Label], Any]:
        """The option's sequence and route: of its few cheapest ways on by crossing costs, the
        one whose route is cheapest, among those that meet no uncertain region the cheapest
        way does not (the rollouts valued that one's risks)."""
        graph = self._model()
        ways = graph.ways(e.dst, blocked, first[0], WAYS_MEASURED)
        if len(ways) < 2:
            return seq, route
        risky = {h.region for w in ways[:1] for x in w for h in x.hits}
        grid = self._known_grid()
        for way in ways[1:]:
            if not {h.region for x in way for h in x.hits} <= risky:
                continue
            alt = [first, *(x.key for x in way)]
            r = self._cached_route(alt, grid, blocked, back)
            if r is not None and r.cost < route.cost - 1e-9:
                seq, route = alt, r
        return seq, route

    def _cached_route(self, seq: list[Label], grid: Any, blocked: frozenset, back: bool) -> Any:
        """``_route`` of ``seq`` from the rover's cell, kept for the situation (the last 256):
        options are valued again at every decision, mostly from where the rover was."""
        key = (tuple(seq), self.cell, blocked, self.ctx.generation)
        if key not in self._routes:
            try:
                self._routes[key] = self._route(seq, grid, back)
            except NoPathError:
                self._routes[key] = None
            while len(self._routes) > 256:
                self._routes.pop(next(iter(self._routes)))
        return self._routes.get(key)

    def _carry_on(self, seq: list[Label], route: Any, grid: Any, back: bool) -> Any:
        """The rest of the route under way instead of ``route`` when ``seq`` is what is left of
        the sequence being driven and the rest is cheaper: a route from here through the
        remaining corridors alone may not use the cells of those already crossed (or of a
        junction the route skipped) that the route under way runs through."""
        from filterplan.navigation.paths import GridPath

        leg = self.leg
        if back or leg is None or not len(leg.cells) or self._stale(leg):
            return route
        chosen = tuple(leg.chosen)
        if not any(tuple(seq) == chosen[i:] for i in range(len(chosen))):
            return route
        cost = float(route_cost(grid, leg.cells)[-1])
        if cost >= route.cost - 1e-9:
            return route
        cells = [(int(x), int(y)) for x, y in leg.cells.tolist()]
        self._carrying = GridPath(cells=cells, cost=cost)
        return self._carrying

    def _route(self, seq: list[Label], grid: Any, back: bool) -> Any:
        """The route of ``seq`` from the rover's cell. Turning back means driving back the way
        it came to where the crossing began, then the route of the rest from there (a route
        through the whole sequence's corridors could simply carry on)."""
        from filterplan.navigation.paths import GridPath

        plan = self.ctx.plan
        cid, d = seq[-1]
        if plan.corridor[cid].ends(d)[1] != plan.goal_region:
            raise NoPathError("the sequence does not reach the goal")  # no way on from there
        if not back:
            try:
                return plan.route(seq, grid, start=self.cell, by=ROUTES)
            except NoPathError:
                came = self.arrived_by
                if came is None or came not in plan.corridor or any(c == came for c, _ in seq):
                    raise
                # the rover may still stand in the corridor it came by (a short one whose
                # cross-cut runs between it and the rest of the junction): its cells are room too
                return plan.route([(came, 1), *seq], grid, start=self.cell, by=ROUTES)
        cells = np.asarray(self.driven[::-1], dtype=np.int64).reshape(-1, 2)
        # back to where the rover left the zone of the end region it came from
        cid, d = seq[0]
        zone = plan.zones[plan.corridor[cid].ends(d)[1]]
        w = plan.map.width
        inside = np.flatnonzero(np.isin(cells[:, 1] * w + cells[:, 0], zone[:, 1] * w + zone[:, 0]))
        cells = cells[: int(inside[0]) + 1] if inside.size else cells
        cost = float(route_cost(grid, cells)[-1])
        rest = plan.route(seq[1:], grid, start=tuple(cells[-1]), by=ROUTES) if seq[1:] else None
        tail = [] if rest is None else [tuple(c) for c in rest.cells[1:]]
        extra = 0.0 if rest is None else rest.cost
        return GridPath(cells=[tuple(c) for c in cells.tolist()] + tail, cost=cost + extra)

    def _option_facts(self, e: Edge) -> tuple[float, int]:
        """Bottleneck width of the option's corridor, and the near-optimal sequences the plan
        graph keeps open through it (0 when the option leaves the plan graph)."""
        cid = e.key[1] if e.key[0] in ("fwd", "back") else e.key[0]
        width = float(self.ctx.plan.corridor[cid].min_width)
        label = (e.key[1], e.key[2]) if e.key[0] == "fwd" else e.key
        if e.key[0] == "fwd":
            return width, int(self.pg.node(self.task).get("sequences", 0)) if self.task else 0
        pg = self.pg
        nxt = pg.next_events(self.anchor)
        starts = pg.options(nxt[0]) if len(nxt) == 1 and pg.is_choice(nxt[0]) else nxt
        for o in starts:
            t = pg.task_of(o)
            if t is not None and (pg.node(t).get("corridor"), pg.node(t).get("direction")) == label:
                return width, int(pg.node(t).get("sequences", 0))
        return width, 0

    def _on_rover_wake(self, token: int) -> None:
        if token == self._token and not self.done and self._moving is None:
            self._decide("waited for a survey result")

    # -- the rover: taking an option ------------------------------------------------------
    def _continuation(
        self, graph: Graph, start: str, blocked: frozenset, came_by: str | None = None
    ) -> list[Label]:
        """The cheapest way on from ``start``, not back into the corridor just crossed (a
        well-formed sequence), visiting no place twice."""
        dist, nxt = graph.shortest(blocked)
        seq, place, seen = [], start, set()
        while place != graph.goal and place not in seen:
            seen.add(place)
            ways = [
                e
                for e in graph.out.get(place, [])
                if e.key[0] != came_by
                and e.dst not in seen
                and math.isfinite(e.cost_given(blocked) + dist.get(e.dst, math.inf))
            ]
            if not ways:
                break
            e = min(ways, key=lambda e: (e.cost_given(blocked) + dist[e.dst], e.key))
            seq.append(e.key)
            came_by, place = e.key[0], e.dst
        return seq

    def _take(self, e: Edge, seq: list[Label], route: Any) -> None:
        back = e.key[0] == "back"
        first, chosen = seq[0], list(seq)
        old = self.leg.seq if self.leg is not None else None
        same = (
            old is not None
            and self.leg is not None
            and (tuple(seq) in (tuple(old), self.leg.chosen) or route is self._carrying)
        )
        if same and self.leg is not None and not self._stale(self.leg):
            first = self.leg.seq[0]
            if self.place is not None:
                self._start_crossing(first)
            self._drive_on()
            return
        cells = np.asarray(route.cells, dtype=np.int64).reshape(-1, 2)
        plan = self.ctx.plan
        places = [plan.corridor[c].ends(d)[1] for c, d in seq]
        marks = place_marks(plan, cells, places)
        if -1 in marks:
            # the route skips a junction of the sequence: the crossings it joins are driven as
            # the next one (the rover is never at that junction)
            keep = [k for k, m in enumerate(marks) if m >= 0]
            skipped = [_label(seq[k]) for k, m in enumerate(marks) if m < 0]
            self.log("skip junction", f"the route passes no zone of {', '.join(skipped)}'s end")
            seq = [seq[k] for k in keep]
            places, marks = [places[k] for k in keep], [marks[k] for k in keep]
            first = seq[0]
        if old is not None and seq != old:
            self.out.path_switches += 1
            self.log("switch", f"new route {' '.join(_label(x) for x in seq)}", cost=route.cost)
        returning = self.leg is not None and self.leg.back and self.place is None
        self.leg = _Leg(seq, cells, marks, places, back=back or returning, chosen=tuple(chosen))
        self._idle_uavs_think()  # a new route: an idle UAV may have something on it to look at
        if back:
            self._turn_back(first)
        elif self.place is not None:
            self._start_crossing(first)
        self._drive_on()

    def _stale(self, leg: _Leg) -> bool:
        cells = leg.cells
        if not len(cells) or tuple(cells[0]) != self.cell:
            return True
        from filterplan.navigation import step_costs

        try:  # into a cell known blocked, or diagonally past one
            step_costs(self._known_grid(), cells)
        except InputError:
            return True
        return False

    def _drive_on(self) -> None:
        leg = self.leg
        assert leg is not None
        end = leg.marks[0]
        dr = drive(self.world, leg.cells[: end + 1], self.t, self.sensing_range, self.sensed)
        self._token += 1
        self._moving = (self._token, dr)
        self._at(dr.end_time, "rover_moved", self._token, False)

    def interrupt(self, why: str) -> None:
        """Information arrived: cut the drive under way where the rover is now and decide."""
        if self._moving is None:
            if not self.done:
                self._token += 1  # a wait ends
                self._at(self.t, "rover_decide", why)
            return
        token, dr = self._moving
        i = int(np.searchsorted(dr.times, self.t - 1e-9, side="left"))
        if i >= len(dr.cells) - 1:
            return  # it arrives now anyway and decides there
        cut = Drive(
            dr.cells[: i + 1],
            dr.times[: i + 1],
            float(self.world.step_lengths(dr.cells[: i + 1]).sum()),
            [],
            None,
        )
        self._token += 1
        self._moving = (self._token, cut)
        self.log("interrupt", f"{why}: the rover decides again at {cut.cells[-1].tolist()}")
        self._at(cut.end_time, "rover_moved", self._token, True)

    def _on_rover_moved(self, token: int, interrupted: bool) -> None:
        if self._moving is None or self._moving[0] != token:
            return
        _, dr = self._moving
        self._moving = None
        self._record(dr)
        leg = self.leg
        assert leg is not None
        n = len(dr.cells) - 1
        leg.cells = leg.cells[n:]
        leg.marks = [m - n for m in leg.marks]
        if n > 0:
            self.place = None
        arrived = leg.marks[0] == 0
        news = [f"{name} {'blocked' if b else 'clear'}" for _, name, b in dr.sensed]
        if arrived:
            self._arrive()
            if self.done:
                return
        if news or interrupted:
            why = f"saw {', '.join(news)}" if news else "survey result"
            self._decide(why)
        elif arrived:
            self._at_place()
        elif dr.obstructed_by is not None:
            # stopped short of a blockage it knew of (its route was made before): decide again
            self._decide(f"{dr.obstructed_by} blocks the way ahead")
        else:  # pragma: no cover - a drive ends at a mark, a sighting or an interruption
            self._drive_on()

    def _record(self, dr: Drive) -> None:
        self._record_drive(dr)
        if dr.sensed:
            self._idle_uavs_think()

    def _record_drive(self, dr: Drive) -> None:
        traj = self.out.trajectories[self.rover]
        for (x, y), t in zip(dr.cells[1:].tolist(), dr.times[1:].tolist(), strict=True):
            traj.append((float(t), float(x), float(y)))
        self.out.distance += dr.distance
        self.driven.extend(tuple(c) for c in dr.cells[1:].tolist())
        self.cell = (int(dr.cells[-1, 0]), int(dr.cells[-1, 1]))
        for i, name, blocked in dr.sensed:
            if name in self.sensed:
                continue
            self._learn(name, blocked, "sensed")
            self.log(
                "sensed",
                f"region {name} {'blocked' if blocked else 'clear'}, seen from "
                f"{dr.cells[i].tolist()}",
                at=float(dr.times[i]),
                region=name,
                blocked=blocked,
                cell=dr.cells[i].tolist(),
            )

    def _idle_uavs_think(self) -> None:
        """News from the rover (its sensing, a new route): idle UAVs ask the task planner again."""
        if self.survey_planner is None or self.done:
            return
        for uav, st in self._uav.items():
            idle = st["current"] is None and not st["queue"] and "after_decision" not in st
            if idle and st["budget"] > 0:
                parent = f"UAV::Surveys({uav})"
                done = self.pg.event_of(parent, "success")
                if parent in self.pg.g and self.pg.node(done)["status"] == "emitted":
                    continue  # its list is closed in the plan graph
                self._replan_surveys(uav, st["last"])
                if st["queue"]:
                    self._at(self.t, "uav_next", uav)

    def _arrive(self) -> None:
        """The crossing under way is done: the rover is in the zone of the place it led to."""
        leg = self.leg
        assert leg is not None
        pg = self.pg
        if self.task is not None:
            pg.emit(pg.event_of(self.task, "success"), self.t)
            self.anchor = pg.event_of(self.task, "success")
            self.task = None
        self.place = leg.places[0]
        self.arrived_by = leg.seq[0][0]
        self._passed = {(q, t) for q, t in self._passed if t >= self.t} | {(self.place, self.t)}
        self.driven = [self.cell]
        leg.seq, leg.marks, leg.places = leg.seq[1:], leg.marks[1:], leg.places[1:]
        leg.back = False
        if self.place == self.ctx.plan.goal_region:
            self._finish(True, f"goal {list(self.goal)} reached")

    def _at_place(self) -> None:
        """At an end region: decide when there is a choice to make, else drive on."""
        graph = self._model()
        assert self.place is not None  # called on arrival, when the rover is at a place
        ways = [o.edge for o in self._options(graph, self.place, []) if o.edge is not None]
        leg = self.leg
        assert leg is not None
        pending = self.policy.name == "informed" and bool(self._pending())
        if (
            not leg.seq
            or len(ways) != 1
            or pending
            or ways[0].key != leg.seq[0]
            or self._stale(leg)
        ):
            self._decide(f"at {self.place}")
            return
        self._start_crossing(leg.seq[0])
        self._drive_on()

    # -- the plan graph -------------------------------------------------------------------
    def _start_crossing(self, label: Label) -> None:
        """The rover sets off on crossing ``label``: take it in the plan graph (resolving the
        choice it is an outcome of), regrafting the continuations from here when the plan
        graph did not offer it."""
        pg = self.pg
        task = self._offered(label)
        if task is None:
            regraft(
                pg,
                self.ctx,
                self.place or self.ctx.plan.start_region,
                self.anchor,
                robot=self.rover,
                exclude=self._excluded(),
                first=label,
                priors=self.priors,
            )
            task = self._offered(label)
            if task is None:  # pragma: no cover - regraft always offers the crossing
                raise FilterplanError(f"no plan graph task for {_label(label)}")
        pg.emit(pg.event_of(task, "start"), self.t)
        self.task = task
        self.driven = [self.cell]

    def _offered(self, label: Label) -> str | None:
        """The pending task for ``label`` right after the rover's last event (a choice's
        outcome is taken: the choice is resolved), or None."""
        pg = self.pg
        for e in pg.next_events(self.anchor):
            if pg.is_choice(e):
                for o in pg.options(e):
                    t = pg.task_of(o)
                    if t is not None and self._is(t, label):
                        pg.resolve_choice(e, o, self.t, "the rover took it")
                        return t
            else:
                t = pg.task_of(e)
                if t is not None and pg.node(e)["role"] == "start" and self._is(t, label):
                    return t
        return None

    def _is(self, task: str, label: Label) -> bool:
        d = self.pg.node(task)
        return d["status"] == "pending" and (d.get("corridor"), d.get("direction")) == label

    def _excluded(self) -> list[Label]:
        blocked = frozenset(self.known_blocked())
        gen = self.ctx.generation
        out = [x for g, x in self.cut if g == gen]
        for (cid, d), hits in self.ctx.hits.items():
            if any(h.region in blocked and not math.isfinite(h.blocked_cost) for h in hits):
                out.append((cid, d))
        return out

    def _turn_back(self, label: Label) -> None:
        pg = self.pg
        self.out.turn_backs += 1
        if self.task is not None:
            pg.emit(pg.event_of(self.task, "failed"), self.t)
            failed = pg.event_of(self.task, "failed")
            self.task = None
        else:
            failed = self.anchor
        for ch in pg.choices():
            if pg.node(ch).get("robot") == self.rover:
                pg.g.remove_node(ch)
        pg.remove_pending(self.rover)
        cid, d = label
        place = self.ctx.plan.corridor[cid].ends(d)[1]
        ret = pg.unique_id(f"Rover::Return({place})")
        pg.add_task(
            ret,
            "Rover::Return",
            robot=self.rover,
            place_to=place,
            corridor=cid,
            direction=d,
            label=f"Return({place})",
        )
        pg.relate(REACH_GOAL, ret, "hierarchy")
        pg.relate(failed, pg.event_of(ret, "start"), "signal")
        pg.emit(pg.event_of(ret, "start"), self.t)
        self.anchor = pg.event_of(ret, "start")
        self.task = ret
        self.log("turn back", f"turning back inside {cid} to {place}", place=place)

    # -- replanning -----------------------------------------------------------------------
    def _replan(self, reason: str) -> None:
        if self.out.replans >= self.max_replans:
            self._finish(False, f"{reason}; gave up after {self.out.replans} replans")
            return
        unknown = [r for r in self.world.regions if r.name not in self.known_blocked()]
        try:
            ctx = replan(
                self._known_grid(),
                self.cell,
                self.goal,
                self.margin,
                [r for r in unknown if r.name not in self.sensed],
                generation=len(self.contexts),
                sensing_range=self.sensing_range,
            )
        except (NoPathError, InputError) as exc:
            self.log("replan", f"{reason}; no corridor plan from {list(self.cell)}: {exc}")
            self._finish(False, f"goal unreachable from {list(self.cell)}")
            return
        ctx.known = frozenset(self.known_blocked())  # planned with them as obstacles
        self.ctx = ctx
        self.contexts.append(ctx)
        self.out.replans += 1
        if self.task is not None:
            pg = self.pg
            pg.emit(pg.event_of(self.task, "failed"), self.t)
            self.anchor = pg.event_of(self.task, "failed")
            self.task = None
        self.place = ctx.plan.start_region
        self.arrived_by = None
        self._passed = {(self.place, self.t)}
        self.leg = None
        self.driven = [self.cell]
        self.log(
            "replan",
            f"{reason}: corridors replanned from {list(self.cell)} "
            f"({ctx.plan.num_sequences} sequences, best {ctx.plan.best_cost:.1f} s)",
            generation=ctx.generation,
        )
        regraft(
            self.pg, ctx, ctx.plan.start_region, self.anchor, robot=self.rover, priors=self.priors
        )
        self._decide("after replanning")

    # -- the UAVs -------------------------------------------------------------------------
    def _uav_init(self) -> None:
        pg = self.pg
        self._uav: dict[str, dict[str, Any]] = {}
        for uav, spec in self.uavs.items():
            queue = sorted(
                (t for t in pg.tasks(action="UAV::Survey") if pg.node(t)["robot"] == uav),
                key=lambda t: (pg.node(t)["scheduled_start"], t),
            )
            self._uav[uav] = {
                "pos": (float(spec.start[0]), float(spec.start[1])),
                "free_at": 0.0,
                "budget": float(spec.flight_budget),
                "queue": queue,
                "current": None,
                "last": None,  # the UAV's last survey task done (its chain goes on from there)
            }
            self.out.trajectories[uav] = [(0.0, float(spec.start[0]), float(spec.start[1]))]
        for t in pg.tasks(action="UAV::Survey"):
            if pg.node(t)["robot"] not in self.uavs:
                raise InputError(f"survey {t} is for {pg.node(t)['robot']!r}, not a UAV here")

    def _on_uav_next(self, uav: str) -> None:
        pg, st, spec = self.pg, self._uav[uav], self.uavs[uav]
        while st["queue"]:
            task = st["queue"].pop(0)
            region = pg.node(task)["region"]
            c = self.world.region(region).centre
            dt = flight_time(st["pos"], c, self.world.grid.resolution, spec.speed)
            why = None
            if region in self.sensed or region in self.reported:
                why = "already known"
            elif dt + spec.survey_time > st["budget"] + 1e-9:
                why = f"needs {dt + spec.survey_time:.1f} s of flight, {st['budget']:.1f} s left"
            if why is not None:
                pg.emit(pg.event_of(task, "start"), self.t)
                pg.emit(pg.event_of(task, "failed"), self.t)
                for nxt in pg.successors(pg.event_of(task, "success")):
                    pg.relate(pg.event_of(task, "failed"), nxt, "signal")
                self.log("skip", f"{uav} skips the survey of {region}: {why}", region=region)
                continue
            begin = max(self.t, float(pg.node(task).get("scheduled_start", 0.0)))
            if begin > self.t + 1e-9:
                st["queue"].insert(0, task)
                self._at(begin, "uav_next", uav)
                return
            pg.emit(pg.event_of(task, "start"), self.t)
            st["budget"] -= dt + spec.survey_time
            end = self.t + dt + spec.survey_time
            traj = self.out.trajectories[uav]
            traj.append((self.t + dt, *c))
            traj.append((end, *c))
            st["pos"], st["free_at"], st["current"] = c, end, task
            pg.node(task)["expected_end"] = end
            self._at(end, "uav_end", uav, task)
            return
        if self.survey_planner is not None and st["budget"] > 0 and not self.done:
            return  # idle, not done: the task planner may send it out again
        self._close_uav(uav)

    def _close_uav(self, uav: str) -> None:
        pg = self.pg
        parent = f"UAV::Surveys({uav})"
        if parent in pg.g and pg.node(pg.event_of(parent, "success"))["status"] != "emitted":
            pg.emit(pg.event_of(parent, "success"), self.t)

    def _on_uav_end(self, uav: str, task: str) -> None:
        pg, st, spec = self.pg, self._uav[uav], self.uavs[uav]
        region = pg.node(task)["region"]
        st["current"] = None
        reported = self.world.survey_report(region, spec.miss_rate)
        pg.node(task)["result"] = "blocked" if reported else "clear"
        pg.emit(pg.event_of(task, "success"), self.t)
        st["last"] = task
        self.out.surveys += 1
        known_before = region in self.sensed
        self._learn(region, reported, "survey", miss_rate=spec.miss_rate)
        self.log(
            "survey",
            f"{uav} surveyed {region}: reported {'blocked' if reported else 'clear'}",
            region=region,
            blocked=reported,
            task=task,
        )
        if self.survey_planner is not None and not self.done:
            if known_before:
                self._replan_surveys(uav, task)
            else:  # news: the rover decides first, then the task planner is asked again
                st["after_decision"] = task
        if "after_decision" not in st:
            self._on_uav_next(uav)
        if not known_before:
            self.interrupt(f"survey of {region} reported {'blocked' if reported else 'clear'}")

    def _replan_surveys(self, uav: str, after: str | None) -> None:
        """Ask the task planner again what this UAV looks at next, given what is known now; its
        pending surveys are replaced in the plan graph, chained after the one just done."""
        pg, st = self.pg, self._uav[uav]
        regions = list(self.survey_planner(self, uav))
        parent = f"UAV::Surveys({uav})"
        if parent not in pg.g:  # no survey at first: the UAV's list starts now
            pg.add_task(parent, "UAV::Surveys", robot=uav)
            pg.relate("mission.start", pg.event_of(parent, "start"), "signal")
            pg.emit(pg.event_of(parent, "start"), self.t)
        elif pg.node(pg.event_of(parent, "success"))["status"] == "emitted":
            return  # the UAV's list was closed: it stays down
        if not regions and not st["queue"]:
            return
        old = [pg.node(t)["region"] for t in st["queue"]]
        if regions == old:
            return
        for t in st["queue"]:
            pg._remove_task(t)
        prev = pg.event_of(after, "success") if after else pg.event_of(parent, "start")
        st["queue"] = []
        for r in regions:
            tid = pg.unique_id(f"UAV::Survey({r})")
            pg.add_task(
                tid,
                "UAV::Survey",
                robot=uav,
                region=r,
                scheduled_start=self.t,
                scheduled_end=self.t,
                flight_time=0.0,
                survey_time=0.0,
                label=f"Survey({r})",
            )
            pg.relate(parent, tid, "hierarchy")
            pg.relate(prev, pg.event_of(tid, "start"), "signal")
            prev_task = pg.task_of(prev)
            assert prev_task is not None  # prev is the start or the success of a task
            if prev_task != parent:
                pg.relate(tid, prev_task, "depends_on")
            prev = pg.event_of(tid, "success")
            st["queue"].append(tid)
        pg.relate(prev, pg.event_of(parent, "success"), "signal")
        attach_influences(pg, self.ctx.blocks, self.priors, robot=self.rover)
        self.log(
            "surveys",
            f"{uav} next: {', '.join(regions) or 'nothing'} (task plan made again)",
            uav=uav,
            regions=regions,
        )

    def survey_values(
        self, uav: str, times: dict[str, list[float]]
    ) -> tuple[float, dict[str, list[tuple[float, float]]]]:
        """The rover's expected time to the goal from now with the surveys already under way,
        and for each region what its result arriving at each of ``times`` would save (the
        decision model at the rover's present situation)."""
        graph = self._model()
        here = self.place if self.place is not None else HERE
        here_edges = self._here_edges() if here == HERE else []
        blocked = frozenset(self.known_blocked())
        moves = [
            Option("edge", e)
            for e in (here_edges or graph.out.get(here, []))
            if math.isfinite(e.cost_given(blocked))
        ]
        if not moves:
            return math.inf, {r: [(t, 0.0) for t in ts] for r, ts in times.items()}
        others = [p for p in self._pending() if p.region not in times]
        miss = self.uavs[uav].miss_rate

        def best(pending: list[Pending]) -> float:
            opts = moves + [
                Option("wait", until=p.ready_at) for p in pending if p.ready_at > self.t
            ]
            vals = evaluate(
                graph,
                here,
                opts,
                belief=self.belief,
                pending=pending,
                now=self.t,
                here_edges=here_edges,
                fallback=self._fallback_cost,
                rng=np.random.default_rng(self.seed),
                reachable=self._reachable,
            )
            return min(vals)

        base = best(others)
        out = {
            r: [(t, max(0.0, base - best([*others, Pending(r, t, miss)]))) for t in ts]
            for r, ts in times.items()
        }
        return base, out

    # -- the timeline ---------------------------------------------------------------------
    def _timeline(self) -> list[dict[str, Any]]:
        pg = self.pg
        rows = []
        for t in pg.tasks():
            d = pg.node(t)
            if "started" not in d or d["action"] in (REACH_GOAL, "UAV::Surveys"):
                continue
            rows.append(
                {
                    "robot": d["robot"],
                    "task": t,
                    "label": d.get("label", t),
                    "start": d["started"],
                    "end": d.get("ended", self.t),
                    "status": d["status"],
                }
            )
        rows.sort(key=lambda r: (r["start"], r["task"]))
        return rows


def _label(x: Label) -> str:
    cid, d = x
    return ("" if d > 0 else "-") + cid


def _edge_name(e: Edge) -> str:
    if e.key[0] == "fwd":
        return f"on({_label((e.key[1], e.key[2]))})"
    if e.key[0] == "back":
        return f"back({_label((e.key[1], e.key[2]))})"
    return _label(e.key)
