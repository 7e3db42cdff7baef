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

The executor is the event loop and the rover's driving; its parts have modules of their own:

- :mod:`~filterplan.manager.knowledge` — what the rover knows of the uncertain regions;
- :mod:`~filterplan.manager.situation` — the decision model at the rover's situation: the
  crossing graph, the options open now, their values and what the policy sees of them;
- :mod:`~filterplan.manager.ways` — the sequence and route each option stands for;
- :mod:`~filterplan.manager.fleet` — the UAVs: survey queues, flights, budgets, results;
- :mod:`~filterplan.manager.progress` — the rover's tasks in the plan graph;
- :mod:`~filterplan.manager.repair` and :mod:`~filterplan.manager.simulation` — regrafting and
  replanning, and the simulated world the rover drives in.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from filterplan.corridors.update import renamed
from filterplan.errors import FilterplanError, InputError, NoPathError
from filterplan.manager.build import CorridorContext
from filterplan.manager.decisions import Edge
from filterplan.manager.fleet import Fleet
from filterplan.manager.knowledge import Knowledge
from filterplan.manager.model import PlanGraph
from filterplan.manager.policies import ChoiceView, Policy, get_policy
from filterplan.manager.progress import Progress
from filterplan.manager.repair import Fallback, regraft, replan
from filterplan.manager.routing import place_marks
from filterplan.manager.simulation import Drive, UavSpec, World, drive
from filterplan.manager.situation import (
    HERE,
    MAX_WAIT_SHARE,
    MAX_WAITS_PER_PLACE,
    Situation,
    crossing_name,
)
from filterplan.manager.ways import Leg, OptionRoutes, is_stale
from filterplan.navigation.paths import GridPath

__all__ = ["Executor", "Execution", "MAX_WAITS_PER_PLACE", "MAX_WAIT_SHARE", "HERE"]

Cell = tuple[int, int]
Label = tuple[str, int]
#: the task planner of the UAVs' surveys, asked again during the mission: called as
#: ``survey_planner(executor, uav)``, it returns the regions ``uav`` surveys next, in order
SurveyPlanner = Callable[["Executor", str], Sequence[str]]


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
        survey_planner: SurveyPlanner | None = None,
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
        self.knowledge = Knowledge(world)
        self.cut: set[tuple[int, Label]] = set()  # (generation, crossing) found impassable
        self.fallback = Fallback(world.grid, world.regions, self.goal)
        self.t = 0.0
        # the rover: where it is, the route it drives, what it drove of the crossing under way
        self.cell: Cell = (ctx.plan.start[0], ctx.plan.start[1])
        self.place: str | None = ctx.plan.start_region
        self.leg: Leg | None = None
        self.driven: list[Cell] = [self.cell]  # since the crossing under way began
        self.arrived_by: str | None = None  # the corridor the rover reached its place by
        self.passed: set[tuple[str, float]] = {(ctx.plan.start_region, 0.0)}
        self.waits = 0
        self.progress = Progress(pg, rover)
        self.routes = OptionRoutes(self)
        self.situation = Situation(self)
        self._heap: list[tuple[float, int, int, str, tuple]] = []
        self._seq = 0
        self._token = 0
        self._moving: tuple[int, Drive] | None = None
        self._checked: frozenset = frozenset()
        self.seed = seed
        #: called as ``survey_planner(executor, uav)`` whenever a UAV finishes a survey: the
        #: regions it surveys next, in order (the task planner, made again with what is known)
        self.survey_planner = survey_planner
        self.out = Execution(success=False, mission_time=math.nan, distance=0.0)
        self.out.trajectories = {rover: [(0.0, float(self.cell[0]), float(self.cell[1]))]}
        self.fleet = Fleet(self)
        self.done = False
        self._events = 0
        self._started = False

    def schedule(self, time: float, kind: str, *args: Any) -> None:
        """Put event ``kind`` (handled by ``_on_<kind>(*args)``) on the queue at ``time``."""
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
        self.progress.start()
        self.fleet.take_off()
        self.log("start", f"mission starts with policy {self.policy.name}", policy=self.policy.name)
        self.schedule(0.0, "rover_decide", "mission start")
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
        self.out.timeline = self.progress.timeline(self.t)
        return self.out

    def _check(self) -> None:
        if self.checking:
            self.pg.check()

    def _finish(self, success: bool, reason: str) -> None:
        self.done = True
        self.fleet.land_idle()
        self._heap.clear()
        self.out.success = success
        self.out.mission_time = self.t if success else math.nan
        self.progress.finish(success, self.t)
        self.log("goal" if success else "failed", reason, cell=list(self.cell))

    def known_blocked(self) -> set[str]:
        """Regions the rover knows to be blocked (it saw them, or a survey reported them)."""
        return set(self.knowledge.blocked())

    def _on_rover_decide(self, reason: str) -> None:
        # a decision already made at this time (after the news) started a drive: nothing to do
        if not self.done and self._moving is None:
            self._decide(reason)
        self.fleet.after_decision()

    def _decide(self, reason: str) -> None:
        """Value every option and take the policy's pick (:meth:`_choose`); then the UAVs
        waiting for it plan their next surveys."""
        self._choose(reason)
        self.fleet.after_decision()

    def _choose(self, reason: str) -> None:
        """Value every option and take the policy's pick.

        The rollouts run on the crossing graph, whose costs are the plan's; each option's value
        is then carried over to its real route (``CorridorPlan.route`` from the rover's cell on
        the map as known): value = route cost + what the rollouts expect the unknown regions to
        add. So known blockages count exactly, and nothing uncertain means the route's cost.
        """
        blocked = self.knowledge.blocked()
        if self.place is not None and blocked != self.ctx.known and self._update_plan(blocked):
            return  # no sequence of the plan is left within its bound: replanned instead
        graph = self.situation.model()
        here = self.place if self.place is not None else HERE
        here_edges = self.situation.here_edges() if here == HERE else []
        options = self.situation.options(graph, here, here_edges)
        found = {id(o): self.routes.of(o.edge, blocked) for o in options if o.edge}
        routes = {k: (seq, r) for k, (seq, r) in found.items() if r is not None}
        graph = self.situation.model()  # without the crossings found cut on the way
        options = [o for o in options if o.kind == "wait" or id(o) in routes]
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
        pending = self.fleet.pending() if self.policy.name == "informed" else []
        values = self.situation.value(graph, here, options, here_edges, pending)
        views = self.situation.views(options, values, routes, graph, blocked, best_route)
        used = sorted(f"survey({r})" for r in self.knowledge.reported)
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
            self.schedule(chosen.until, "rover_wake", self._token)
            return
        self.waits = 0
        seq, route = routes[id(chosen)]
        assert chosen.edge is not None  # not a wait: an "edge" option
        self._take(chosen.edge, seq, route)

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
        ctx = CorridorContext.from_plan(
            plan,
            self.knowledge.grid(),  # measured round what is known blocked, not through it
            self.knowledge.unsettled(),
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
            self.progress.anchor,
            robot=self.rover,
            exclude=self._excluded(),
            priors=self.knowledge.priors,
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

    def cut_crossing(self, label: Label) -> None:
        """Known blockages together cut crossing ``label`` (each alone leaves it open): the
        decision model leaves it out from now on, in this generation of the plan."""
        self.cut.add((self.ctx.generation, label))
        self.log(
            "cut", f"no way through {crossing_name(label)} any more", crossing=crossing_name(label)
        )

    def _on_rover_wake(self, token: int) -> None:
        if token == self._token and not self.done and self._moving is None:
            self._decide("waited for a survey result")

    def _take(self, e: Edge, seq: list[Label], route: GridPath) -> None:
        back = e.key[0] == "back"
        first, chosen = seq[0], list(seq)
        old = self.leg.seq if self.leg is not None else None
        same = (
            old is not None
            and self.leg is not None
            and (tuple(seq) in (tuple(old), self.leg.chosen) or route is self.routes.carrying)
        )
        if (
            same
            and self.leg is not None
            and not is_stale(self.leg, self.cell, self.knowledge.grid())
        ):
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
            skipped = [crossing_name(seq[k]) for k, m in enumerate(marks) if m < 0]
            self.log("skip junction", f"the route passes no zone of {', '.join(skipped)}'s end")
            seq = [seq[k] for k in keep]
            places, marks = [places[k] for k in keep], [marks[k] for k in keep]
            first = seq[0]
        if old is not None and seq != old:
            self.out.path_switches += 1
            self.log(
                "switch", f"new route {' '.join(crossing_name(x) for x in seq)}", cost=route.cost
            )
        returning = self.leg is not None and self.leg.back and self.place is None
        self.leg = Leg(seq, cells, marks, places, back=back or returning, chosen=tuple(chosen))
        self.fleet.idle_think()  # a new route: an idle UAV may have something on it to look at
        if back:
            self._turn_back(first)
        elif self.place is not None:
            self._start_crossing(first)
        self._drive_on()

    def _drive_on(self) -> None:
        leg = self.leg
        assert leg is not None
        end = leg.marks[0]
        dr = drive(
            self.world, leg.cells[: end + 1], self.t, self.sensing_range, self.knowledge.sensed
        )
        self._token += 1
        self._moving = (self._token, dr)
        self.schedule(dr.end_time, "rover_moved", self._token, False)

    def interrupt(self, why: str) -> None:
        """Information arrived: cut the drive under way where the rover is now and decide."""
        if self._moving is None:
            if not self.done:
                self._token += 1  # a wait ends
                self.schedule(self.t, "rover_decide", why)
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
        self.schedule(cut.end_time, "rover_moved", self._token, True)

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
            self.fleet.idle_think()

    def _record_drive(self, dr: Drive) -> None:
        traj = self.out.trajectories[self.rover]
        for (x, y), t in zip(dr.cells[1:].tolist(), dr.times[1:].tolist(), strict=True):
            traj.append((float(t), float(x), float(y)))
        self.out.distance += dr.distance
        self.driven.extend(tuple(c) for c in dr.cells[1:].tolist())
        self.cell = (int(dr.cells[-1, 0]), int(dr.cells[-1, 1]))
        for i, name, blocked in dr.sensed:
            if name in self.knowledge.sensed:
                continue
            self.knowledge.learn(name, blocked, "sensed")
            self.log(
                "sensed",
                f"region {name} {'blocked' if blocked else 'clear'}, seen from "
                f"{dr.cells[i].tolist()}",
                at=float(dr.times[i]),
                region=name,
                blocked=blocked,
                cell=dr.cells[i].tolist(),
            )

    def _arrive(self) -> None:
        """The crossing under way is done: the rover is in the zone of the place it led to."""
        leg = self.leg
        assert leg is not None
        self.progress.arrive(self.t)
        self.place = leg.places[0]
        self.arrived_by = leg.seq[0][0]
        self.passed = {(q, t) for q, t in self.passed if t >= self.t} | {(self.place, self.t)}
        self.driven = [self.cell]
        leg.seq, leg.marks, leg.places = leg.seq[1:], leg.marks[1:], leg.places[1:]
        leg.back = False
        if self.place == self.ctx.plan.goal_region:
            self._finish(True, f"goal {list(self.goal)} reached")

    def _at_place(self) -> None:
        """At an end region: decide when there is a choice to make, else drive on."""
        graph = self.situation.model()
        assert self.place is not None  # called on arrival, when the rover is at a place
        ways = [o.edge for o in self.situation.options(graph, self.place, []) if o.edge is not None]
        leg = self.leg
        assert leg is not None
        pending = self.policy.name == "informed" and bool(self.fleet.pending())
        if (
            not leg.seq
            or len(ways) != 1
            or pending
            or ways[0].key != leg.seq[0]
            or is_stale(leg, self.cell, self.knowledge.grid())
        ):
            self._decide(f"at {self.place}")
            return
        self._start_crossing(leg.seq[0])
        self._drive_on()

    def _start_crossing(self, label: Label) -> None:
        """The rover sets off on crossing ``label``: the plan graph takes it."""
        place = self.place or self.ctx.plan.start_region
        priors = self.knowledge.priors
        self.progress.start_crossing(label, self.t, self.ctx, place, self._excluded(), priors)
        self.driven = [self.cell]

    def _excluded(self) -> list[Label]:
        blocked = self.knowledge.blocked()
        gen = self.ctx.generation
        out = [x for g, x in self.cut if g == gen]
        for (cid, d), hits in self.ctx.hits.items():
            if any(h.region in blocked and not math.isfinite(h.blocked_cost) for h in hits):
                out.append((cid, d))
        return out

    def _turn_back(self, label: Label) -> None:
        self.out.turn_backs += 1
        cid, d = label
        place = self.ctx.plan.corridor[cid].ends(d)[1]
        self.progress.turn_back(label, place, self.t)
        self.log("turn back", f"turning back inside {cid} to {place}", place=place)

    def _replan(self, reason: str) -> None:
        if self.out.replans >= self.max_replans:
            self._finish(False, f"{reason}; gave up after {self.out.replans} replans")
            return
        try:
            ctx = replan(
                self.knowledge.grid(),
                self.cell,
                self.goal,
                self.margin,
                self.knowledge.unsettled(),
                generation=len(self.contexts),
                sensing_range=self.sensing_range,
            )
        except (NoPathError, InputError) as exc:
            self.log("replan", f"{reason}; no corridor plan from {list(self.cell)}: {exc}")
            self._finish(False, f"goal unreachable from {list(self.cell)}")
            return
        ctx.known = self.knowledge.blocked()  # planned with them as obstacles
        self.ctx = ctx
        self.contexts.append(ctx)
        self.out.replans += 1
        self.progress.fail(self.t)
        self.place = ctx.plan.start_region
        self.arrived_by = None
        self.passed = {(self.place, self.t)}
        self.leg = None
        self.driven = [self.cell]
        self.log(
            "replan",
            f"{reason}: corridors replanned from {list(self.cell)} "
            f"({ctx.plan.num_sequences} sequences, best {ctx.plan.best_cost:.1f} s)",
            generation=ctx.generation,
        )
        start, anchor = ctx.plan.start_region, self.progress.anchor
        regraft(self.pg, ctx, start, anchor, robot=self.rover, priors=self.knowledge.priors)
        self._decide("after replanning")

    # -- the UAVs (manager/fleet.py) ------------------------------------------------------
    def _on_uav_next(self, uav: str) -> None:
        self.fleet.next(uav)

    def _on_uav_end(self, uav: str, task: str) -> None:
        self.fleet.end(uav, task)
