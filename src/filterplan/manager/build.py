"""Building the plan manager's plan from a corridor plan and a task plan (figure 5).

The near-optimal sequences are folded into the smallest acyclic automaton that accepts exactly
them (:mod:`filterplan.manager.automaton`, built from the crossing graph without listing the
sequences, so all of them are kept however many there are). Each transition becomes a
``Corr::Exec`` task, one per (crossing, state it leads to) — so one per used crossing whenever
what may follow a crossing does not depend on how the rover got there, as in figure 5. A state
with two or more continuations becomes a choice event. Every chain of tasks is a near-optimal
sequence and every near-optimal sequence is a chain.

UAV survey tasks from the task plan are added with influence relations to the choices whose
branches cross the surveyed region (see ``docs/plan_manager.md`` for what each kind means).
"""

from __future__ import annotations

from collections.abc import Container, Sequence
from dataclasses import dataclass, field
from typing import Any

from filterplan.corridors.model import FORWARD, CorridorPlan
from filterplan.errors import InputError
from filterplan.manager.automaton import Automaton, sequence_automaton
from filterplan.manager.decisions import Edge, Graph, Hit
from filterplan.manager.model import INFLUENCES, PlanGraph
from filterplan.manager.regions import UncertainRegion
from filterplan.manager.routing import crossing_hits, region_cuts

__all__ = [
    "ScheduledSurvey",
    "CorridorContext",
    "build_plan_graph",
    "graft_automaton",
    "attach_influences",
    "chain_surveys",
    "crossing_label",
    "MISSION_START",
    "REACH_GOAL",
]

MISSION_START = "mission.start"
REACH_GOAL = "Rover::ReachGoal"
#: p_blocked at or above which an uncertain region is presumed blocked (enables / facilitates)
PRESUMED_BLOCKED = 0.5

Crossing = tuple[str, int]


@dataclass(frozen=True)
class ScheduledSurvey:
    """A UAV survey of one region from the task plan: scheduled start and end, seconds."""

    region: str
    uav: str
    start: float
    end: float
    flight_time: float = 0.0
    survey_time: float = 0.0


@dataclass
class CorridorContext:
    """A corridor plan with what execution needs: the grid it was made on, its cell partition,
    and what each uncertain region does to its crossings."""

    plan: CorridorPlan
    grid: Any = None
    generation: int = 0
    #: (corridor, direction) -> the uncertain regions on that crossing (see crossing_hits)
    hits: dict[Crossing, tuple[Hit, ...]] = field(default_factory=dict)
    #: region -> corridors whose crossing is cut when that region alone is blocked
    blocks: dict[str, set[str]] = field(default_factory=dict)
    regions: list[UncertainRegion] = field(default_factory=list)
    #: the plan before any update (``plan`` is it re-costed for the regions in ``known``)
    base: CorridorPlan | None = None
    known: frozenset = frozenset()

    @classmethod
    def from_plan(
        cls,
        plan: Any,
        grid: Any,
        regions: Sequence[Any] = (),
        *,
        generation: int = 0,
        sensing_range: float = 2.0,
    ) -> CorridorContext:
        """From a ``CorridorPlan`` (or a ``PlanningResult``) and the grid it was made on."""
        plan = getattr(plan, "plan", plan)
        if not isinstance(plan, CorridorPlan):
            raise InputError(f"expected a corridor plan, got {type(plan).__name__}")
        specs = [UncertainRegion.of(r) for r in regions]
        ctx = cls(plan, grid, generation, regions=specs)
        if specs and grid is not None:
            ctx.hits = crossing_hits(plan, grid, specs, sensing_range=sensing_range)
        ctx.blocks = {r.name: set() for r in specs} | region_cuts(ctx.hits)
        return ctx

    from_result = from_plan

    def decision_graph(self, exclude: Container[Crossing] = ()) -> Graph:
        """The crossing graph the decision model values options on: one edge per crossing of
        the plan (but those in ``exclude``), at its crossing cost, with its hits."""
        plan = self.plan
        edges = [
            Edge(
                (x.corridor, x.direction),
                x.src,
                x.dst,
                float(plan.corridor[x.corridor].cost_of(x.direction)),
                self.hits.get((x.corridor, x.direction), ()),
            )
            for x in plan.crossings
            if (x.corridor, x.direction) not in exclude
        ]
        return Graph(edges, plan.goal_region)

    @property
    def index(self) -> dict[str, int]:
        """Corridor id -> its index in ``plan.corridors`` (the partition's labels)."""
        return {c.id: k for k, c in enumerate(self.plan.corridors)}

    def automaton(self, place: str | None = None, exclude: Sequence[Crossing] = ()) -> Automaton:
        """The near-optimal sequences from ``place`` (default the start) as an automaton.

        From the start: exactly the plan's sequences. From another place: its simple ways to
        the goal within the plan's bound less the cheapest way there from the start (the
        suffixes of the sequences through it), at least the cheapest one.
        """
        plan = self.plan
        xs = plan.crossings
        banned = set(exclude)
        if place is None or place == plan.start_region:
            place, budget = plan.start_region, plan.sequence_bound_units
        else:
            from filterplan.manager.automaton import _min_to_goal

            kept = [x for x in xs if (x.corridor, x.direction) not in banned]
            to_goal = _min_to_goal(kept, plan.goal_region).get(place)
            if to_goal is None:
                raise InputError(f"no corridor sequence from {place} to the goal is left")
            rev = [type(x)(x.corridor, x.direction, x.dst, x.src, x.cost) for x in xs]
            from_start = _min_to_goal(rev, plan.start_region).get(place, 0)
            budget = max(plan.sequence_bound_units - from_start, to_goal)
        return sequence_automaton(xs, place, plan.goal_region, budget, exclude=banned)


def crossing_label(cid: str, direction: int, generation: int = 0) -> str:
    """``Corr::Exec(c5)`` forward, ``Corr::Exec(-c5)`` backward (figure 5's notation)."""
    sign = "" if direction == FORWARD else "-"
    gen = "" if generation == 0 else f"@p{generation}"
    return f"Corr::Exec({sign}{cid}{gen})"


def graft_automaton(
    pg: PlanGraph,
    ctx: CorridorContext,
    auto: Automaton,
    after: str,
    goal_event: str,
    *,
    robot: str = "rover",
    parent: str | None = REACH_GOAL,
) -> dict[str, Any]:
    """Add the automaton's sequences (from the place the rover is at) after event ``after``.

    The last tasks signal ``goal_event``. Returns counts of what was added.
    """
    plan = ctx.plan
    root, trans, accept = auto.root, auto.transitions, auto.accept
    counts: dict[int, int] = {}
    for s in auto.order()[::-1]:
        counts[s] = int(s in accept) + sum(counts[t] for t in trans[s].values())
    task_of: dict[tuple[Crossing, int], str] = {}
    entry: dict[int, str] = {}
    n_choices = 0
    order = auto.order()
    for s in order:
        out = trans.get(s, {})
        if not out:
            entry[s] = goal_event
            continue
        if s in accept:  # pragma: no cover - sequences never pass through the goal
            raise InputError("a corridor sequence passes through the goal")
        for lab, t in sorted(out.items(), key=lambda kv: (-kv[0][1], kv[0][0])):
            if (lab, t) in task_of:
                continue
            cid, d = lab
            c = plan.corridor[cid]
            src, dst = c.ends(d)
            tid = pg.unique_id(crossing_label(cid, d, ctx.generation))
            pg.add_task(
                tid,
                "Corr::Exec",
                robot=robot,
                corridor=cid,
                direction=int(d),
                generation=ctx.generation,
                place_from=src,
                place_to=dst,
                cost=float(c.cost_of(d)),
                length=float(c.length),
                min_width=float(c.min_width),
                sequences=counts[t],
                label=crossing_label(cid, d),
            )
            task_of[(lab, t)] = tid
            if parent is not None and parent in pg.g:
                pg.relate(parent, tid, "hierarchy")
        if len(out) >= 2:
            place = plan.corridor[next(iter(out))[0]].ends(next(iter(out))[1])[0]
            gen = f"@p{ctx.generation}" if ctx.generation else ""
            cid = pg.unique_id(f"choice@{place}{gen}")
            pg.add_event(cid, choice=True, place=place, robot=robot, label=f"choice at {place}")
            entry[s] = cid
            n_choices += 1
            for lab, t in sorted(out.items(), key=lambda kv: (-kv[0][1], kv[0][0])):
                pg.relate(cid, pg.event_of(task_of[(lab, t)], "start"), "precedence")
        else:
            ((lab, t),) = out.items()
            entry[s] = pg.event_of(task_of[(lab, t)], "start")

    def link(u: str, v: str) -> None:
        pg.relate(u, v, "precedence" if pg.is_choice(v) else "signal")

    link(after, entry[root])
    for (_, t), tid in task_of.items():
        link(pg.event_of(tid, "success"), entry[t])
    return {"tasks": len(task_of), "choices": n_choices}


def _crossing_reach(pg: PlanGraph, robot: str, cut: set[str]) -> dict[str, tuple[bool, bool]]:
    """Task -> (every chain from it crosses a corridor in ``cut``, some chain does), by a pass
    over the flow from the goal back (no chain is listed)."""
    memo: dict[str, tuple[bool, bool]] = {}

    def after(task: str) -> list[str]:
        out, todo = [], list(pg.next_events(pg.event_of(task, "success")))
        while todo:
            e = todo.pop()
            t = pg.task_of(e)
            if t is None:  # a choice: its outcomes follow
                todo.extend(pg.next_events(e))
            elif pg.node(e)["role"] == "start" and pg.node(t).get("robot") == robot:
                out.append(t)
        return out

    tasks = [t for t in pg.tasks() if pg.node(t).get("robot") == robot]
    stack = [t for t in tasks if pg.node(t)["action"] in ("Corr::Exec", "Rover::Return")]
    while stack:
        t = stack[-1]
        if t in memo:
            stack.pop()
            continue
        nxt = after(t)
        todo = [n for n in nxt if n not in memo]
        if todo:
            stack.extend(todo)
            continue
        stack.pop()
        here = pg.node(t).get("corridor") in cut
        if not nxt:
            memo[t] = (here, here)
        else:
            memo[t] = (
                here or all(memo[n][0] for n in nxt),
                here or any(memo[n][1] for n in nxt),
            )
    return memo


def attach_influences(
    pg: PlanGraph,
    blocks: dict[str, set[str]],
    priors: dict[str, float],
    *,
    robot: str = "rover",
) -> int:
    """(Re)build the influence relations from the survey tasks to the open choices.

    For a survey of region R and an outcome o of a choice: if every chain of o crosses a
    corridor R cuts, the relation is ``enables`` (R presumed blocked, p >= 0.5) or ``disables``;
    if only some do, ``facilitates`` (presumed blocked) or ``hinders``. Returns the count.
    """
    for u, v, k, d in list(pg.g.edges(keys=True, data=True)):
        if d["relation"] in INFLUENCES:
            pg.g.remove_edge(u, v, key=k)
    # finished surveys too: their results still bear on the choices not reached yet
    surveys = pg.tasks(action="UAV::Survey")
    choices = [c for c in pg.choices() if pg.node(c).get("robot") == robot]
    n = 0
    reach: dict[str, dict[str, tuple[bool, bool]]] = {}
    for s in surveys:
        region = pg.node(s)["region"]
        cut = blocks.get(region, set())
        if not cut:
            continue
        if region not in reach:
            reach[region] = _crossing_reach(pg, robot, cut)
        memo = reach[region]
        presumed_blocked = priors.get(region, 0.5) >= PRESUMED_BLOCKED
        for choice in choices:
            for option in pg.options(choice):
                t = pg.task_of(option)
                every, some = memo.get(t, (False, False)) if t is not None else (False, False)
                if not some:
                    continue
                if every:
                    kind = "enables" if presumed_blocked else "disables"
                else:
                    kind = "facilitates" if presumed_blocked else "hinders"
                pg.relate(s, choice, kind, option=option, region=region)
                n += 1
    return n


def chain_surveys(
    pg: PlanGraph, uav: str, surveys: Sequence[ScheduledSurvey], after: str | None = None
) -> list[str]:
    """Add ``uav``'s survey tasks for ``surveys`` to its list ``UAV::Surveys(uav)`` (which
    must exist), flown in order after task ``after`` (or from the list's start); the list
    succeeds after the last. Returns the new tasks' ids.

    >>> pg = PlanGraph()
    >>> _ = pg.add_task("UAV::Surveys(u)", "UAV::Surveys", robot="u")
    >>> todo = [ScheduledSurvey("a", "u", 0.0, 9.0), ScheduledSurvey("b", "u", 9.0, 20.0)]
    >>> chain_surveys(pg, "u", todo)
    ['UAV::Survey(a)', 'UAV::Survey(b)']
    >>> pg.node("UAV::Survey(b)")["scheduled_start"]
    9.0
    """
    parent = f"UAV::Surveys({uav})"
    prev_event = pg.event_of(after, "success") if after else pg.event_of(parent, "start")
    prev_task = after
    tasks = []
    for s in surveys:
        tid = pg.unique_id(f"UAV::Survey({s.region})")
        pg.add_task(
            tid,
            "UAV::Survey",
            robot=uav,
            region=s.region,
            scheduled_start=float(s.start),
            scheduled_end=float(s.end),
            flight_time=float(s.flight_time),
            survey_time=float(s.survey_time),
            label=f"Survey({s.region})",
        )
        pg.relate(parent, tid, "hierarchy")
        pg.relate(prev_event, pg.event_of(tid, "start"), "signal")
        if prev_task is not None:
            # the UAV flies to this region from the previous one
            pg.relate(tid, prev_task, "depends_on")
        prev_event, prev_task = pg.event_of(tid, "success"), tid
        tasks.append(tid)
    pg.relate(prev_event, pg.event_of(parent, "success"), "signal")
    return tasks


def build_plan_graph(
    ctx: CorridorContext | CorridorPlan,
    *,
    surveys: Sequence[ScheduledSurvey] = (),
    regions: Sequence[Any] = (),
    rover: str = "rover",
) -> PlanGraph:
    """The plan manager's plan: the rover's corridor tasks with choices, the UAVs' surveys and
    the influence relations between them (figure 5)."""
    if isinstance(ctx, CorridorPlan):
        ctx = CorridorContext.from_plan(ctx, None)
    if not isinstance(ctx, CorridorContext):
        raise InputError(f"expected a corridor plan, got {type(ctx).__name__}")
    specs = [UncertainRegion.of(r) for r in regions]
    priors = {r.name: r.p_blocked for r in specs}
    for s in surveys:
        if s.region not in priors:
            raise InputError(f"survey of unknown region {s.region!r}")
    auto = ctx.automaton()
    pg = PlanGraph()
    pg.add_event(MISSION_START, root=True, label="mission start")
    pg.add_task(REACH_GOAL, REACH_GOAL, robot=rover, goal=list(ctx.plan.goal))
    pg.relate(MISSION_START, pg.event_of(REACH_GOAL, "start"), "signal")
    if not auto.transitions[auto.root]:  # start == goal
        pg.relate(pg.event_of(REACH_GOAL, "start"), pg.event_of(REACH_GOAL, "success"), "signal")
    else:
        graft_automaton(
            pg,
            ctx,
            auto,
            pg.event_of(REACH_GOAL, "start"),
            pg.event_of(REACH_GOAL, "success"),
            robot=rover,
        )
    by_uav: dict[str, list[ScheduledSurvey]] = {}
    for s in sorted(surveys, key=lambda s: (s.start, s.region)):
        by_uav.setdefault(s.uav, []).append(s)
    for uav, items in by_uav.items():
        parent = f"UAV::Surveys({uav})"
        pg.add_task(parent, "UAV::Surveys", robot=uav)
        pg.relate(MISSION_START, pg.event_of(parent, "start"), "signal")
        chain_surveys(pg, uav, items)
    attach_influences(pg, ctx.blocks, priors, robot=rover)
    pg.check()
    return pg
