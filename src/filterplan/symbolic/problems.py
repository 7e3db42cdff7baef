"""Corridor plans as unified-planning problems: classical, temporal and hierarchical (HTN).

Every plan of an exported problem is a simple corridor sequence of the corridor plan: a robot
crosses used corridors only (``enter_from(?c, ?from)`` and ``leave_to(?c, ?to)`` with ``?to``
unvisited hold exactly for ``plan.crossings``) and never enters a place it has visited.
Classical costs are integer plan units (``cost_scale`` per second) so that optimal and top-k
planners see exactly the costs filterplan counts with.
"""

from __future__ import annotations

import re
from fractions import Fraction
from typing import Any, Literal

import unified_planning.model.htn as htn
from pydantic import BaseModel, ConfigDict, Field
from unified_planning.model import (
    DurativeAction,
    EndTiming,
    Fluent,
    InstantaneousAction,
    Object,
    Problem,
    StartTiming,
)
from unified_planning.model.metrics import MinimizeActionCosts, MinimizeMakespan
from unified_planning.shortcuts import And, BoolType, Equals, IntType, Not, RealType, UserType

from filterplan.corridors.model import CorridorPlan
from filterplan.errors import InputError
from filterplan.symbolic.profiles import Profile, profile_for, resolve_kind

__all__ = [
    "KINDS",
    "NAME_PATTERN",
    "ExportedProblem",
    "to_problem",
    "pddl_names",
]

Kind = Literal["classical", "hierarchical", "temporal"]
KINDS: tuple[str, ...] = ("classical", "hierarchical", "temporal")

#: PDDL names as written here: PDDL is case-insensitive and planners print lower case, so only
#: lower-case names survive a round trip through a planner's plan file.
NAME_PATTERN = re.compile(r"^[a-z][a-z0-9_-]*$")

#: Names of the encoding itself and PDDL/HDDL keywords; objects must not take them.
_RESERVED = frozenset(
    {
        "robot",
        "corridor",
        "place",
        "waypoint",
        "object",
        "at",
        "robot_at",
        "not_visited",
        "goto_waypoint",
        "corridors",
        "enter_from",
        "leave_to",
        "visited",
        "idle",
        "crossing_cost",
        "crossing_time",
        "cross",
        "reach",
        "m_done",
        "total-cost",
        "total-time",
        "either",
        "and",
        "or",
        "not",
        "imply",
        "exists",
        "forall",
        "when",
        "start",
        "end",
        "over",
        "all",
        "define",
        "domain",
        "problem",
        "number",
        "increase",
        "decrease",
        "assign",
        "scale-up",
        "scale-down",
        "minimize",
        "maximize",
        "preference",
        "is-violated",
        "sometime",
        "always",
        "within",
        "at-most-once",
        "sometime-after",
        "sometime-before",
        "always-within",
        "hold-during",
        "hold-after",
        "task",
        "method",
        "subtasks",
        "ordered-subtasks",
    }
)
_METHOD_PREFIX = re.compile(r"^m_(done|step|seq_)")

# Durations in seconds are rounded to milliseconds: decimal, hence exactly representable in PDDL.
_TIME_RESOLUTION = 1000


class ExportedProblem(BaseModel):
    """A unified-planning problem built from a corridor plan, with its name maps.

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> cost = np.ones((40, 60))
    >>> cost[12:28, 25:35] = np.inf                  # a block: one way north, one south
    >>> grid = CostGrid(cost)
    >>> plan = plan_corridors(grid, (2, 20), (57, 20), "30%")
    >>> from filterplan.symbolic import to_problem
    >>> ex = to_problem(plan, kind="classical")
    >>> ex.kind, ex.num_sequences, ex.start, ex.goal
    ('classical', 2, 'rstart', 'rgoal')
    """

    model_config = ConfigDict(arbitrary_types_allowed=True, frozen=True)

    problem: Any = Field(description="unified_planning Problem or HierarchicalProblem")
    kind: Kind
    profile: str = Field("ipc", description="export profile: ipc, plansys2 or rosplan")
    robot: str
    start: str = Field(description="PDDL name of the start place")
    goal: str = Field(description="PDDL name of the goal place")
    cost_scale: float = Field(description="plan units per second of the action costs")
    corridor_of: dict[str, str] = Field(description="PDDL name -> corridor id")
    place_of: dict[str, str] = Field(description="PDDL name -> end region id")
    renamed: dict[str, str] = Field(
        default_factory=dict, description="original id -> PDDL name, only the ids that changed"
    )
    cost_units: dict[str, dict[str, int]] = Field(
        description="corridor id -> end region crossed from -> action cost, plan units"
    )
    methods: Literal["sequences", "recursive"] | None = Field(
        None, description="hierarchical only: one method per sequence, or recursive methods"
    )
    num_sequences: int
    sequence_bound_units: int = Field(
        description="plans costing more than this (in cost_scale units) are not plan sequences"
    )
    action: str = Field("cross", description="name of the crossing action")
    corridor_arg: int = Field(1, description="position of the corridor among its arguments")
    from_arg: int = Field(2, description="position of the place crossed from")
    partial_fluents: tuple[str, ...] = Field(
        (), description="numeric fluents defined only where a crossing uses them"
    )

    def _crossing(self, text: str) -> tuple[str, str] | None:
        """(PDDL corridor, PDDL place crossed from) of a crossing action's text, else None."""
        args = _action_args(text)
        if not args or args[0] != self.action:
            return None
        i, j = 1 + self.corridor_arg, 1 + self.from_arg
        if len(args) <= max(i, j) or args[i] not in self.corridor_of:
            return None
        return args[i], args[j]

    def plan_units(self, plan_actions: list[str]) -> int | None:
        """Cost in plan units of plan actions that are all crossings (None otherwise)."""
        total = 0
        for a in plan_actions:
            x = self._crossing(a)
            if x is None or x[1] not in self.place_of:
                return None
            by_place = self.cost_units.get(self.corridor_of[x[0]], {})
            place = self.place_of[x[1]]
            if place not in by_place:
                return None
            total += by_place[place]
        return total

    def corridors(self, plan_actions: list[str]) -> list[str]:
        """Corridor ids of plan actions written ``(cross rover c12 r3 r4)`` or ``cross(...)``."""
        out = []
        for a in plan_actions:
            x = self._crossing(a)
            if x is not None:
                out.append(self.corridor_of[x[0]])
        return out


def _action_args(text: str) -> list[str]:
    """Name and arguments of ``(name a b)``, ``name(a, b)`` or ``t: (name a b) [d]``."""
    t = text.strip()
    if ": (" in t:
        t = t.split(": ", 1)[1]
    t = t.split("[", 1)[0].strip()
    return [x for x in re.split(r"[\s(),]+", t) if x]


def pddl_names(ids: list[str], what: str, prefix: str) -> dict[str, str]:
    """Map ids to PDDL names: unchanged when legal, else lower-cased and sanitised.

    InputError when an id is empty or two ids would get the same name.
    """
    out: dict[str, str] = {}
    owner: dict[str, str] = {}
    for i in ids:
        if not isinstance(i, str) or not i.strip():
            raise InputError(f"{what} id {i!r} cannot be written as a PDDL name")
        name = re.sub(r"[^a-z0-9_-]", "_", i.strip().lower())
        if not name[0].isalpha():
            name = prefix + name
        if name in _RESERVED or _METHOD_PREFIX.match(name):
            name = f"{prefix}_{name}"
        if name in owner and owner[name] != i:
            raise InputError(
                f"{what} ids {owner[name]!r} and {i!r} would both be written as PDDL name {name!r}"
            )
        owner[name] = i
        out[i] = name
    return out


def _check_plan(plan: CorridorPlan) -> None:
    regions = set(plan.end_region)
    for r in (plan.start_region, plan.goal_region):
        if r not in regions:
            raise InputError(f"plan's start/goal region {r!r} is not one of its end regions")
    for c in plan.corridors:
        for r in (c.entry, c.exit):
            if r not in regions:
                raise InputError(f"corridor {c.id!r} ends in unknown end region {r!r}")
    if plan.num_sequences < 1 or (plan.start_region != plan.goal_region and not plan.crossings):
        raise InputError("the plan has no corridor sequence from start to goal: nothing to export")


def _units(plan: CorridorPlan, cost_scale: float | None) -> tuple[float, dict[str, dict[str, int]]]:
    """Action cost of every used crossing: corridor id -> region crossed from -> plan units."""
    if cost_scale is None:
        scale = plan.cost_scale
    elif not cost_scale > 0 or cost_scale != cost_scale:  # also rejects NaN
        raise InputError(f"cost_scale must be > 0 (units per second), got {cost_scale}")
    else:
        scale = float(cost_scale)
    out: dict[str, dict[str, int]] = {}
    for x in plan.crossings:
        c = plan.corridor[x.corridor]
        u = c.units_of(x.direction)
        if scale != plan.cost_scale:  # rescaled: sums may differ from the plan's by rounding
            u = max(0, round(c.cost_of(x.direction) * scale))
        out.setdefault(x.corridor, {})[x.src] = int(u)
    return scale, out


def _check_options(kind, profile, methods, durations, robot, plan) -> tuple[Profile, str]:
    prof = profile_for(profile)
    kind = resolve_kind(prof, kind)
    if methods not in ("auto", "sequences", "recursive"):
        raise InputError(f"methods must be auto, sequences or recursive, got {methods!r}")
    if durations not in ("seconds", "units"):
        raise InputError(f"durations must be seconds or units, got {durations!r}")
    if not isinstance(robot, str) or not NAME_PATTERN.match(robot) or robot in _RESERVED:
        raise InputError(
            f"robot name {robot!r} is not a usable PDDL name (lower-case letters, digits, '_' "
            "and '-', starting with a letter, not a keyword of the encoding)"
        )
    if not isinstance(plan, CorridorPlan):
        raise InputError(f"expected a CorridorPlan, got {type(plan).__name__}")
    return prof, kind


class _Encoding:
    """Types, fluents and objects of one export, shared by the actions and methods built on it."""

    def __init__(self, plan: CorridorPlan, prof: Profile, kind: str, robot: str) -> None:
        self.plan, self.prof, self.kind = plan, prof, kind
        self.robot_t = UserType("robot")
        self.corr_t = UserType("corridor")
        self.place_t = UserType(prof.place_type)
        p = self.place_t
        self.at = Fluent(prof.at_name(kind), BoolType(), r=self.robot_t, p=p)
        # Two binary static fluents instead of a ternary link(?c, ?from, ?to): unified-planning's
        # writer and kind checker enumerate every grounding (corridors x places^2 = 68k on the
        # demo, 4 s per write). Both hold for the ends a crossing can start / end at; as a robot
        # stands on a visited place, "not visited(?to)" excludes ?to = ?from, so the crossings
        # allowed are exactly plan.crossings.
        self.enter_from = Fluent("enter_from", BoolType(), c=self.corr_t, p=p)
        self.leave_to = Fluent("leave_to", BoolType(), c=self.corr_t, p=p)
        self.visited = Fluent("visited", BoolType(), p=p)
        cname = pddl_names([c.id for c in plan.corridors], "corridor", "c")
        pname = pddl_names([r.id for r in plan.end_regions], "place", "p")
        clash = (
            (set(cname.values()) & set(pname.values()))
            | ({robot} & set(cname.values()))
            | ({robot} & set(pname.values()))
        )
        if clash:
            raise InputError(f"PDDL name {sorted(clash)[0]!r} is used by two different objects")
        self.cname, self.pname = cname, pname
        self.rover = Object(robot, self.robot_t)
        self.places = {r.id: Object(pname[r.id], p) for r in plan.end_regions}
        self.corrs = {c.id: Object(cname[c.id], self.corr_t) for c in plan.corridors}

    def params(self) -> dict[str, Any]:
        # "from" is a Python keyword but a fine PDDL variable: ?r ?c ?from ?to, as documented
        types = {"robot": self.robot_t, "corridor": self.corr_t}
        return {name: types.get(role, self.place_t) for role, name in self.prof.params}

    def roles(self, action: Any) -> tuple[Any, Any, Any, Any]:
        """(robot, corridor, from, to) parameters of ``action``, whatever their order."""
        by_role = dict(zip([r for r, _ in self.prof.params], action.parameters, strict=True))
        return by_role["robot"], by_role["corridor"], by_role["from"], by_role["to"]

    def link(self, c: Any, f: Any, t: Any) -> Any:
        return And(self.enter_from(c, f), self.leave_to(c, t))

    def fill(self, problem: Any) -> None:
        """Fluents, objects, the corridor facts, the initial place and the goal."""
        for f in (self.at, self.enter_from, self.leave_to, self.visited):
            problem.add_fluent(f, default_initial_value=False)
        problem.add_object(self.rover)
        problem.add_objects(self.places.values())
        problem.add_objects(self.corrs.values())
        for x in self.plan.crossings:
            problem.set_initial_value(
                self.enter_from(self.corrs[x.corridor], self.places[x.src]), True
            )
            problem.set_initial_value(
                self.leave_to(self.corrs[x.corridor], self.places[x.dst]), True
            )
        start = self.places[self.plan.start_region]
        problem.set_initial_value(self.at(self.rover, start), True)
        problem.set_initial_value(self.visited(start), True)
        problem.add_goal(self.at(self.rover, self.places[self.plan.goal_region]))


def _temporal_action(enc: _Encoding, problem: Any, units, durations: str) -> Any:
    plan = enc.plan
    idle = Fluent("idle", BoolType(), r=enc.robot_t)
    problem.add_fluent(idle, default_initial_value=False)
    problem.set_initial_value(idle(enc.rover), True)
    time_t = RealType() if durations == "seconds" else IntType()
    # crossing times depend on the direction: keyed by the region crossed from
    ctime = Fluent("crossing_time", time_t, c=enc.corr_t, f=enc.place_t)
    problem.add_fluent(ctime, default_initial_value=0)
    for x in plan.crossings:
        secs = plan.corridor[x.corridor].cost_of(x.direction)
        # a crossing takes some time: PDDL 2.1 planners may reject zero-length actions,
        # and a plan's cost can put 0 on a step between overlapping junction discs
        d = (
            Fraction(max(1, round(secs * _TIME_RESOLUTION)), _TIME_RESOLUTION)
            if durations == "seconds"
            else max(1, units[x.corridor][x.src])
        )
        problem.set_initial_value(ctime(enc.corrs[x.corridor], enc.places[x.src]), d)
    act = DurativeAction(enc.prof.action, **enc.params())
    r, c, f, t = enc.roles(act)
    act.set_fixed_duration(ctime(c, f))
    at, visited = enc.at, enc.visited
    for cond in (at(r, f), enc.enter_from(c, f), enc.leave_to(c, t), Not(visited(t)), idle(r)):
        act.add_condition(StartTiming(), cond)
    # idle makes crossings sequential: one robot is in one corridor at a time.
    act.add_effect(StartTiming(), idle(r), False)
    act.add_effect(EndTiming(), at(r, t), True)
    act.add_effect(EndTiming(), at(r, f), False)
    act.add_effect(EndTiming(), visited(t), True)
    act.add_effect(EndTiming(), idle(r), True)
    problem.add_action(act)
    problem.add_quality_metric(MinimizeMakespan())
    return act


def _instantaneous_action(enc: _Encoding, problem: Any, units, costs: bool) -> Any:
    act = InstantaneousAction(enc.prof.action, **enc.params())
    r, c, f, t = enc.roles(act)
    act.add_precondition(enc.at(r, f))
    act.add_precondition(enc.enter_from(c, f))
    act.add_precondition(enc.leave_to(c, t))
    act.add_precondition(Not(enc.visited(t)))
    act.add_effect(enc.at(r, t), True)
    act.add_effect(enc.at(r, f), False)
    act.add_effect(enc.visited(t), True)
    problem.add_action(act)
    if costs:
        # One lifted action with a static cost fluent, as IPC's optimal track writes costs:
        # (increase (total-cost) (crossing_cost ?c ?from)), direction-dependent costs.
        ccost = Fluent("crossing_cost", IntType(), c=enc.corr_t, f=enc.place_t)
        problem.add_fluent(ccost, default_initial_value=0)
        for cid, by_place in units.items():
            for src, u in by_place.items():
                problem.set_initial_value(ccost(enc.corrs[cid], enc.places[src]), u)
        problem.add_quality_metric(MinimizeActionCosts({act: ccost(c, f)}))
    return act


def _positive_only(problem: Any) -> Any:
    """The problem with negative conditions compiled away by unified-planning's compiler."""
    from unified_planning.engines import CompilationKind
    from unified_planning.shortcuts import Compiler

    ck = CompilationKind.NEGATIVE_CONDITIONS_REMOVING
    with Compiler(problem_kind=problem.kind, compilation_kind=ck) as comp:
        res = comp.compile(problem, ck)
    out = res.problem
    out.name = problem.name  # the compiler prefixes its own name
    return out


def to_problem(
    plan: CorridorPlan,
    kind: str | None = None,
    *,
    profile: str = "ipc",
    robot: str = "rover",
    cost_scale: float | None = None,
    methods: str = "auto",
    max_sequence_methods: int = 20,
    durations: str = "seconds",
) -> ExportedProblem:
    """The corridor plan as a unified-planning problem of ``kind`` (see docs/symbolic.md).

    ``kind``: classical, temporal or hierarchical (default: the profile's, classical for
    ``ipc``); ``profile``: ipc, plansys2 or rosplan (:mod:`filterplan.symbolic.profiles`).
    ``methods`` (hierarchical): "sequences", "recursive" or "auto" (sequences when the plan has
    at most ``max_sequence_methods``); ``durations`` (temporal): "seconds" (real) or "units".

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> cost = np.ones((40, 60))
    >>> cost[12:28, 25:35] = np.inf                  # a block: one way north, one south
    >>> grid = CostGrid(cost)
    >>> plan = plan_corridors(grid, (2, 20), (57, 20), "30%")
    >>> from filterplan.symbolic import to_problem
    >>> ex = to_problem(plan, kind="temporal")
    >>> ex.problem.action("cross").name, ex.cost_scale == plan.cost_scale
    ('cross', True)
    """
    prof, kind = _check_options(kind, profile, methods, durations, robot, plan)
    # model_copy(update=...) keeps the cached views (crossings, corridor): drop them.
    plan = type(plan).model_construct(**dict(plan))
    _check_plan(plan)
    scale, units = _units(plan, cost_scale)
    enc = _Encoding(plan, prof, kind, robot)
    hierarchical = kind == "hierarchical"
    problem = htn.HierarchicalProblem("corridors") if hierarchical else Problem("corridors")
    enc.fill(problem)
    if kind == "temporal":
        act = _temporal_action(enc, problem, units, durations)
        partial: tuple[str, ...] = ("crossing_time",)
    else:
        # no metric in HDDL: Aries cannot take the static-fluent costs
        act = _instantaneous_action(enc, problem, units, costs=not hierarchical)
        partial = () if hierarchical else ("crossing_cost",)

    used_methods = None
    if hierarchical:
        if max_sequence_methods < 0:
            raise InputError(f"max_sequence_methods must be >= 0, got {max_sequence_methods}")
        used_methods = methods
        if methods == "auto":
            few = plan.num_sequences <= max_sequence_methods
            used_methods = "sequences" if few else "recursive"
        _add_methods(problem, enc, used_methods, act)
    if prof.positive_only:
        problem = _positive_only(problem)

    return ExportedProblem(
        problem=problem,
        kind=kind,
        profile=prof.name,
        robot=robot,
        start=enc.pname[plan.start_region],
        goal=enc.pname[plan.goal_region],
        cost_scale=scale,
        corridor_of={v: k for k, v in enc.cname.items()},
        place_of={v: k for k, v in enc.pname.items()},
        renamed={k: v for k, v in {**enc.cname, **enc.pname}.items() if k != v},
        cost_units=units,
        methods=used_methods,
        num_sequences=plan.num_sequences,
        sequence_bound_units=_bound_units(plan, scale),
        action=prof.action,
        corridor_arg=prof.param_index("corridor"),
        from_arg=prof.param_index("from"),
        partial_fluents=partial,
    )


def _bound_units(plan: CorridorPlan, scale: float) -> int:
    if scale == plan.cost_scale:
        return int(plan.sequence_bound_units)
    return int(round(plan.sequence_bound_units / plan.cost_scale * scale))


# Enumerating more sequences than this into methods would make an HDDL file nobody can read.
_MAX_EXPLICIT_SEQUENCES = 5000


def _add_methods(problem: Any, enc: _Encoding, methods: str, act: Any) -> None:
    at, visited, plan = enc.at, enc.visited, enc.plan
    places, corrs = enc.places, enc.corrs
    reach = htn.Task("reach", r=enc.robot_t, p=enc.place_t)
    problem.add_task(reach)
    start, goal = places[plan.start_region], places[plan.goal_region]
    if methods == "sequences":
        if plan.num_sequences > _MAX_EXPLICIT_SEQUENCES:
            raise InputError(
                f"the plan has {plan.num_sequences} sequences, too many for one method each "
                f"(at most {_MAX_EXPLICIT_SEQUENCES}): use methods='recursive'"
            )
        for k, seq in enumerate(plan.sequences()):
            m = htn.Method(f"m_seq_{k}", r=enc.robot_t, p=enc.place_t)
            m.set_task(reach, m.r, m.p)
            m.add_precondition(at(m.r, start))
            m.add_precondition(Equals(m.p, goal))
            # subtask names given here: unified-planning's default (_t<n>) counts every
            # subtask made in the process, so the same plan would not export the same file twice
            subs = [
                m.add_subtask(act, m.r, corrs[cid], places[a], places[b], ident=f"s{i}")
                for i, (cid, a, b) in enumerate(
                    zip(seq.corridors, seq.places, seq.places[1:], strict=False), 1
                )
            ]
            if len(subs) > 1:
                m.set_ordered(*subs)
            problem.add_method(m)
    else:
        done = htn.Method("m_done", r=enc.robot_t, p=enc.place_t)
        done.set_task(reach, done.r, done.p)
        done.add_precondition(at(done.r, done.p))
        problem.add_method(done)
        # One lifted step over the corridor facts rather than one method per crossing: Aries solves
        # the lifted form about 17x faster (47-sequence staged map: 3.1 s against 54 s).
        m = htn.Method("m_step", **enc.params(), p=enc.place_t)
        frm = m.parameter("from")
        m.set_task(reach, m.r, m.p)
        m.add_precondition(Not(at(m.r, m.p)))
        m.add_precondition(at(m.r, frm))
        m.add_precondition(enc.link(m.c, frm, m.to))
        m.add_precondition(Not(visited(m.to)))
        s1 = m.add_subtask(act, m.r, m.c, frm, m.to, ident="s1")
        s2 = m.add_subtask(reach, m.r, m.p, ident="s2")
        m.set_ordered(s1, s2)
        problem.add_method(m)
    problem.task_network.add_subtask(reach, enc.rover, goal, ident="s0")
