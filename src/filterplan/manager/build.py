"""Building the plan manager's plan from a corridor plan and a task plan (figure 5).

The near-optimal sequences are folded into the smallest acyclic automaton that accepts exactly
them (a trie whose equal sub-tries are merged). Each transition becomes a ``Corr::Exec`` task,
one per (crossing, state it leads to) — so one per used crossing whenever what may follow a
crossing does not depend on how the rover got there, as in figure 5. A state with two or more
continuations becomes a choice event. Every chain of tasks in the result is a near-optimal
sequence and every near-optimal sequence (up to ``max_sequences``) is a chain.

UAV survey tasks from the task plan are added with influence relations to the choices whose
branches cross the surveyed region (see ``docs/plan_manager.md`` for what each kind means).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from filterplan.corridors.model import FORWARD, CorridorPlan
from filterplan.errors import InputError
from filterplan.manager.model import INFLUENCES, PlanGraph
from filterplan.manager.regions import UncertainRegion
from filterplan.manager.routing import median_partition, region_approach, region_blocks

__all__ = [
    "ScheduledSurvey",
    "CorridorContext",
    "build_plan_graph",
    "graft_sequences",
    "attach_influences",
    "crossing_label",
    "MISSION_START",
    "REACH_GOAL",
    "DEFAULT_MAX_SEQUENCES",
]

MISSION_START = "mission.start"
REACH_GOAL = "Rover::ReachGoal"
#: sequences folded into the plan graph (cheapest first); the rest stay in the corridor plan
DEFAULT_MAX_SEQUENCES = 256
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
    """A corridor plan with what execution needs: the cell partition and region effects."""

    plan: CorridorPlan
    corridor_of_cell: np.ndarray
    generation: int = 0
    #: region -> corridors whose crossing is cut when that region alone is blocked
    blocks: dict[str, set[str]] = field(default_factory=dict)
    #: the grid the plan was made on (routes inside corridors are searched on it)
    grid: Any = None
    #: the near-optimal sequences folded into the plan graph, as (corridor, direction) lists
    sequences: list[list[Crossing]] = field(default_factory=list)
    #: (region, corridor, direction) -> share of the crossing driven before reaching the region
    approach: dict[tuple[str, str, int], float] = field(default_factory=dict)

    @classmethod
    def from_result(
        cls,
        result: Any,
        grid: Any,
        regions: Sequence[Any] = (),
        *,
        generation: int = 0,
        max_sequences: int = DEFAULT_MAX_SEQUENCES,
    ) -> CorridorContext:
        """From a ``PlanningResult``: sequences enumerated, region cuts computed."""
        specs = [UncertainRegion.of(r) for r in regions]
        ctx = cls(result.plan, median_partition(result.plan), generation, grid=grid)
        ctx.sequences = _sequence_labels(result.plan, max_sequences)
        ctx.blocks = region_blocks(grid, result.plan, ctx.corridor_of_cell, specs)
        ctx.approach = region_approach(result.plan, specs, ctx.blocks)
        return ctx

    @property
    def index(self) -> dict[str, int]:
        """Corridor id -> its index in ``plan.corridors`` (the partition's labels)."""
        return {c.id: k for k, c in enumerate(self.plan.corridors)}


def crossing_label(cid: str, direction: int, generation: int = 0) -> str:
    """``Corr::Exec(c5)`` forward, ``Corr::Exec(-c5)`` backward (figure 5's notation)."""
    sign = "" if direction == FORWARD else "-"
    gen = "" if generation == 0 else f"@p{generation}"
    return f"Corr::Exec({sign}{cid}{gen})"


# -- the automaton ----------------------------------------------------------------------------
class _Trie:
    def __init__(self) -> None:
        self.children: list[dict[Crossing, int]] = [{}]
        self.end: list[bool] = [False]

    def add(self, seq: Sequence[Crossing]) -> None:
        n = 0
        for lab in seq:
            nxt = self.children[n].get(lab)
            if nxt is None:
                nxt = len(self.children)
                self.children.append({})
                self.end.append(False)
                self.children[n][lab] = nxt
            n = nxt
        self.end[n] = True

    def minimise(self) -> tuple[int, dict[int, dict[Crossing, int]], set[int]]:
        """(root state, transitions, accepting states) of the minimal acyclic automaton."""
        sig_id: dict[tuple, int] = {}
        cls = [0] * len(self.children)
        # children have larger indices than their parent: a reverse sweep is post-order
        for n in range(len(self.children) - 1, -1, -1):
            sig = (self.end[n], tuple(sorted((lab, cls[c]) for lab, c in self.children[n].items())))
            cls[n] = sig_id.setdefault(sig, len(sig_id))
        trans: dict[int, dict[Crossing, int]] = {}
        accept: set[int] = set()
        for n in range(len(self.children)):
            s = cls[n]
            if self.end[n]:
                accept.add(s)
            trans.setdefault(s, {lab: cls[c] for lab, c in self.children[n].items()})
        return cls[0], trans, accept


def _sequence_labels(plan: CorridorPlan, max_sequences: int) -> list[list[Crossing]]:
    seqs = [
        list(zip(s.corridors, s.directions, strict=True))
        for s in plan.sequences(limit=max_sequences)
    ]
    if not seqs:
        raise InputError(
            "corridor plan has no near-optimal sequence from start to goal: nothing to execute"
        )
    return seqs


def graft_sequences(
    pg: PlanGraph,
    ctx: CorridorContext,
    sequences: Sequence[Sequence[Crossing]],
    after: str,
    goal_event: str,
    *,
    robot: str = "rover",
    parent: str | None = REACH_GOAL,
) -> dict[str, Any]:
    """Add the sequences (from the place the rover is at) after event ``after``.

    The last tasks signal ``goal_event``. Returns counts of what was added.
    """
    if not sequences:
        raise InputError("no corridor sequence to add to the plan")
    plan = ctx.plan
    trie = _Trie()
    for seq in sequences:
        trie.add(list(seq))
    root, trans, accept = trie.minimise()
    task_of: dict[tuple[Crossing, int], str] = {}
    entry: dict[int, str] = {}
    n_choices = 0
    order = _topological(root, trans)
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
    return {"tasks": len(task_of), "choices": n_choices, "sequences": len(sequences)}


def _topological(root: int, trans: dict[int, dict[Crossing, int]]) -> list[int]:
    seen: set[int] = set()
    order: list[int] = []

    def visit(s: int) -> None:
        if s in seen:
            return
        seen.add(s)
        for t in trans.get(s, {}).values():
            visit(t)
        order.append(s)

    visit(root)
    return order[::-1]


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
    n = 0
    for choice in pg.choices():
        if pg.node(choice).get("robot") != robot:
            continue
        by_option: dict[str, list[list[str]]] = {}
        for chain in pg.iter_paths(choice, robot=robot):
            if chain:
                by_option.setdefault(pg.event_of(chain[0], "start"), []).append(chain)
        for s in surveys:
            region = pg.node(s)["region"]
            cut = blocks.get(region, set())
            if not cut:
                continue
            presumed_blocked = priors.get(region, 0.5) >= PRESUMED_BLOCKED
            for option, chains in by_option.items():
                uses = [any(pg.node(t).get("corridor") in cut for t in ch) for ch in chains]
                if not any(uses):
                    continue
                if all(uses):
                    kind = "enables" if presumed_blocked else "disables"
                else:
                    kind = "facilitates" if presumed_blocked else "hinders"
                pg.relate(s, choice, kind, option=option, region=region)
                n += 1
    return n


def build_plan_graph(
    ctx: CorridorContext | CorridorPlan,
    *,
    surveys: Sequence[ScheduledSurvey] = (),
    regions: Sequence[Any] = (),
    rover: str = "rover",
    max_sequences: int = DEFAULT_MAX_SEQUENCES,
) -> PlanGraph:
    """The plan manager's plan: the rover's corridor tasks with choices, the UAVs' surveys and
    the influence relations between them (figure 5)."""
    if isinstance(ctx, CorridorPlan):
        ctx = CorridorContext(ctx, np.full((ctx.map.height, ctx.map.width), -1, np.int32))
    if not isinstance(ctx, CorridorContext):
        raise InputError(f"expected a corridor plan, got {type(ctx).__name__}")
    if max_sequences < 1:
        raise InputError(f"max_sequences must be >= 1, got {max_sequences}")
    specs = [UncertainRegion.of(r) for r in regions]
    priors = {r.name: r.p_blocked for r in specs}
    for s in surveys:
        if s.region not in priors:
            raise InputError(f"survey of unknown region {s.region!r}")
    seqs = ctx.sequences or _sequence_labels(ctx.plan, max_sequences)
    ctx.sequences = seqs
    pg = PlanGraph()
    pg.add_event(MISSION_START, root=True, label="mission start")
    pg.add_task(REACH_GOAL, REACH_GOAL, robot=rover, goal=list(ctx.plan.goal))
    pg.relate(MISSION_START, pg.event_of(REACH_GOAL, "start"), "signal")
    if seqs == [[]]:  # start == goal
        pg.relate(pg.event_of(REACH_GOAL, "start"), pg.event_of(REACH_GOAL, "success"), "signal")
    else:
        graft_sequences(
            pg,
            ctx,
            seqs,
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
        prev_event, prev_task = pg.event_of(parent, "start"), None
        for s in items:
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
        pg.relate(prev_event, pg.event_of(parent, "success"), "signal")
    attach_influences(pg, ctx.blocks, priors, robot=rover)
    pg.check()
    return pg
