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
from pathlib import Path
from typing import Any, Literal

import unified_planning.model.htn as htn
from pydantic import BaseModel, ConfigDict, Field
from unified_planning.exceptions import UPException
from unified_planning.io import PDDLWriter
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

__all__ = [
    "KINDS",
    "NAME_PATTERN",
    "ExportedProblem",
    "to_problem",
    "write_pddl",
    "export_demo",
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
        "object",
        "at",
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


def _cross_params(robot_t: Any, corr_t: Any, place_t: Any) -> dict[str, Any]:
    # "from" is a Python keyword but a fine PDDL variable: ?r ?c ?from ?to, as documented
    return {"r": robot_t, "c": corr_t, "from": place_t, "to": place_t}


class ExportedProblem(BaseModel):
    """A unified-planning problem built from a corridor plan, with its name maps."""

    model_config = ConfigDict(arbitrary_types_allowed=True, frozen=True)

    problem: Any = Field(description="unified_planning Problem or HierarchicalProblem")
    kind: Kind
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

    def plan_units(self, plan_actions: list[str]) -> int | None:
        """Cost in plan units of plan actions that are all crossings (None otherwise)."""
        total = 0
        for a in plan_actions:
            args = _action_args(a)
            if len(args) < 4 or args[2] not in self.corridor_of or args[3] not in self.place_of:
                return None
            by_place = self.cost_units.get(self.corridor_of[args[2]], {})
            place = self.place_of[args[3]]
            if place not in by_place:
                return None
            total += by_place[place]
        return total

    def corridors(self, plan_actions: list[str]) -> list[str]:
        """Corridor ids of plan actions written ``(cross rover c12 r3 r4)`` or ``cross(...)``."""
        out = []
        for a in plan_actions:
            args = _action_args(a)
            # (cross ?r ?c ?from ?to): the corridor is the second argument
            if len(args) >= 3 and args[2] in self.corridor_of:
                out.append(self.corridor_of[args[2]])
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


def to_problem(
    plan: CorridorPlan,
    kind: str = "classical",
    *,
    robot: str = "rover",
    cost_scale: float | None = None,
    methods: str = "auto",
    max_sequence_methods: int = 20,
    durations: str = "seconds",
) -> ExportedProblem:
    """The corridor plan as a unified-planning problem of ``kind`` (see docs/symbolic.md).

    ``methods`` (hierarchical): "sequences", "recursive" or "auto" (sequences when the plan has
    at most ``max_sequence_methods``); ``durations`` (temporal): "seconds" (real) or "units".
    """
    if kind not in KINDS:
        raise InputError(f"unknown problem kind {kind!r}; choose from {', '.join(KINDS)}")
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
    # model_copy(update=...) keeps the cached views (crossings, corridor): drop them.
    plan = type(plan).model_construct(**dict(plan))
    _check_plan(plan)
    scale, units = _units(plan, cost_scale)
    cname = pddl_names([c.id for c in plan.corridors], "corridor", "c")
    pname = pddl_names([r.id for r in plan.end_regions], "place", "p")
    clash = (
        (set(cname.values()) & set(pname.values()))
        | ({robot} & set(cname.values()))
        | ({robot} & set(pname.values()))
    )
    if clash:
        raise InputError(f"PDDL name {sorted(clash)[0]!r} is used by two different objects")

    robot_t, corr_t, place_t = UserType("robot"), UserType("corridor"), UserType("place")
    at = Fluent("at", BoolType(), r=robot_t, p=place_t)
    # Two binary static fluents instead of a ternary link(?c, ?from, ?to): unified-planning's
    # writer and kind checker enumerate every grounding (corridors x places^2 = 68k on the demo,
    # 4 s per write). Both hold for the ends a crossing can start / end at; as a robot stands
    # on a visited place, "not visited(?to)" excludes ?to = ?from, so the crossings allowed are
    # exactly plan.crossings.
    enter_from = Fluent("enter_from", BoolType(), c=corr_t, p=place_t)
    leave_to = Fluent("leave_to", BoolType(), c=corr_t, p=place_t)

    def link(c: Any, f: Any, t: Any) -> Any:
        return And(enter_from(c, f), leave_to(c, t))

    visited = Fluent("visited", BoolType(), p=place_t)

    hierarchical = kind == "hierarchical"
    problem = htn.HierarchicalProblem("corridors") if hierarchical else Problem("corridors")
    for f in (at, enter_from, leave_to, visited):
        problem.add_fluent(f, default_initial_value=False)
    rover = Object(robot, robot_t)
    problem.add_object(rover)
    places = {r.id: Object(pname[r.id], place_t) for r in plan.end_regions}
    corrs = {c.id: Object(cname[c.id], corr_t) for c in plan.corridors}
    problem.add_objects(places.values())
    problem.add_objects(corrs.values())
    for x in plan.crossings:
        problem.set_initial_value(enter_from(corrs[x.corridor], places[x.src]), True)
        problem.set_initial_value(leave_to(corrs[x.corridor], places[x.dst]), True)
    start, goal = places[plan.start_region], places[plan.goal_region]
    problem.set_initial_value(at(rover, start), True)
    problem.set_initial_value(visited(start), True)
    problem.add_goal(at(rover, goal))

    if kind == "temporal":
        idle = Fluent("idle", BoolType(), r=robot_t)
        problem.add_fluent(idle, default_initial_value=False)
        problem.set_initial_value(idle(rover), True)
        time_t = RealType() if durations == "seconds" else IntType()
        # crossing times depend on the direction: keyed by the region crossed from
        ctime = Fluent("crossing_time", time_t, c=corr_t, f=place_t)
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
            problem.set_initial_value(ctime(corrs[x.corridor], places[x.src]), d)
        act = DurativeAction("cross", **_cross_params(robot_t, corr_t, place_t))
        r, c, f, t = act.parameters
        act.set_fixed_duration(ctime(c, f))
        for cond in (at(r, f), enter_from(c, f), leave_to(c, t), Not(visited(t)), idle(r)):
            act.add_condition(StartTiming(), cond)
        # idle makes crossings sequential: one robot is in one corridor at a time.
        act.add_effect(StartTiming(), idle(r), False)
        act.add_effect(EndTiming(), at(r, t), True)
        act.add_effect(EndTiming(), at(r, f), False)
        act.add_effect(EndTiming(), visited(t), True)
        act.add_effect(EndTiming(), idle(r), True)
        problem.add_action(act)
        problem.add_quality_metric(MinimizeMakespan())
    else:
        act = InstantaneousAction("cross", **_cross_params(robot_t, corr_t, place_t))
        r, c, f, t = act.parameters
        act.add_precondition(at(r, f))
        act.add_precondition(enter_from(c, f))
        act.add_precondition(leave_to(c, t))
        act.add_precondition(Not(visited(t)))
        act.add_effect(at(r, t), True)
        act.add_effect(at(r, f), False)
        act.add_effect(visited(t), True)
        problem.add_action(act)
        if not hierarchical:
            # One lifted action with a static cost fluent: Fast Downward, SymK and ENHSP take
            # (increase (total-cost) (crossing_cost ?c)) directly (docs/symbolic.md).
            # (increase (total-cost) (crossing_cost ?c ?from)): costs depend on the direction.
            ccost = Fluent("crossing_cost", IntType(), c=corr_t, f=place_t)
            problem.add_fluent(ccost, default_initial_value=0)
            for cid, by_place in units.items():
                for src, u in by_place.items():
                    problem.set_initial_value(ccost(corrs[cid], places[src]), u)
            problem.add_quality_metric(MinimizeActionCosts({act: ccost(c, f)}))

    used_methods = None
    if hierarchical:
        if max_sequence_methods < 0:
            raise InputError(f"max_sequence_methods must be >= 0, got {max_sequence_methods}")
        used_methods = methods
        if methods == "auto":
            few = plan.num_sequences <= max_sequence_methods
            used_methods = "sequences" if few else "recursive"
        _add_methods(
            problem,
            plan,
            used_methods,
            act,
            (at, link, visited),
            places,
            corrs,
            rover,
            (robot_t, corr_t, place_t),
        )

    return ExportedProblem(
        problem=problem,
        kind=kind,  # type: ignore[arg-type]
        robot=robot,
        start=pname[plan.start_region],
        goal=pname[plan.goal_region],
        cost_scale=scale,
        corridor_of={v: k for k, v in cname.items()},
        place_of={v: k for k, v in pname.items()},
        renamed={k: v for k, v in {**cname, **pname}.items() if k != v},
        cost_units=units,
        methods=used_methods,  # type: ignore[arg-type]
        num_sequences=plan.num_sequences,
        sequence_bound_units=_bound_units(plan, scale),
    )


def _bound_units(plan: CorridorPlan, scale: float) -> int:
    if scale == plan.cost_scale:
        return int(plan.sequence_bound_units)
    return int(round(plan.sequence_bound_units / plan.cost_scale * scale))


# Enumerating more sequences than this into methods would make an HDDL file nobody can read.
_MAX_EXPLICIT_SEQUENCES = 5000


def _add_methods(problem, plan, methods, act, fluents, places, corrs, rover, types) -> None:
    at, link, visited = fluents
    robot_t, corr_t, place_t = types
    reach = htn.Task("reach", r=robot_t, p=place_t)
    problem.add_task(reach)
    start, goal = places[plan.start_region], places[plan.goal_region]
    if methods == "sequences":
        if plan.num_sequences > _MAX_EXPLICIT_SEQUENCES:
            raise InputError(
                f"the plan has {plan.num_sequences} sequences, too many for one method each "
                f"(at most {_MAX_EXPLICIT_SEQUENCES}): use methods='recursive'"
            )
        for k, seq in enumerate(plan.sequences()):
            m = htn.Method(f"m_seq_{k}", r=robot_t, p=place_t)
            m.set_task(reach, m.r, m.p)
            m.add_precondition(at(m.r, start))
            m.add_precondition(Equals(m.p, goal))
            subs = [
                m.add_subtask(act, m.r, corrs[cid], places[a], places[b])
                for cid, a, b in zip(seq.corridors, seq.places, seq.places[1:], strict=False)
            ]
            if len(subs) > 1:
                m.set_ordered(*subs)
            problem.add_method(m)
    else:
        done = htn.Method("m_done", r=robot_t, p=place_t)
        done.set_task(reach, done.r, done.p)
        done.add_precondition(at(done.r, done.p))
        problem.add_method(done)
        # One lifted step over the corridor facts rather than one method per crossing: Aries solves
        # the lifted form about 17x faster (47-sequence staged map: 3.1 s against 54 s).
        m = htn.Method("m_step", **_cross_params(robot_t, corr_t, place_t), p=place_t)
        frm = m.parameter("from")
        m.set_task(reach, m.r, m.p)
        m.add_precondition(Not(at(m.r, m.p)))
        m.add_precondition(at(m.r, frm))
        m.add_precondition(link(m.c, frm, m.to))
        m.add_precondition(Not(visited(m.to)))
        s1 = m.add_subtask(act, m.r, m.c, frm, m.to)
        s2 = m.add_subtask(reach, m.r, m.p)
        m.set_ordered(s1, s2)
        problem.add_method(m)
    problem.task_network.add_subtask(reach, rover, goal)


def write_pddl(exported: ExportedProblem | Any, out_dir: str | Path) -> tuple[Path, Path]:
    """Write domain + problem (``.pddl``, or ``.hddl`` for hierarchical) into ``out_dir``.

    Also writes ``names.json`` (PDDL name -> id) when some id had to be renamed.
    """
    problem = exported.problem if isinstance(exported, ExportedProblem) else exported
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create output directory {out}: {exc.strerror or exc}") from None
    ext = "hddl" if isinstance(problem, htn.HierarchicalProblem) else "pddl"
    dom, prob = out / f"domain.{ext}", out / f"problem.{ext}"
    try:
        writer = PDDLWriter(problem)
        dom_text, prob_text = writer.get_domain(), writer.get_problem()
    except UPException as exc:
        raise InputError(f"cannot write the problem as PDDL: {exc}") from None
    from filterplan.files import Outputs

    other = "pddl" if ext == "hddl" else "hddl"
    if (out / f"domain.{other}").exists() or (out / f"problem.{other}").exists():
        # names.json belongs to the export already there: do not mix two exports in a folder
        raise InputError(f"{out} holds a {other.upper()} export; write this one to another folder")
    names = out / "names.json"
    # all files at the end or none: never a new domain beside an old problem
    with Outputs() as outs:
        outs.write(dom, _stable(dom_text))
        outs.write(prob, _stable(prob_text))
        if isinstance(exported, ExportedProblem) and exported.renamed:
            import json

            data = {"corridors": exported.corridor_of, "places": exported.place_of}
            outs.write(names, json.dumps(data, indent=1, sort_keys=True) + "\n")
    if not (isinstance(exported, ExportedProblem) and exported.renamed) and names.exists():
        try:
            names.unlink()  # the old export's renames do not apply to the new one
        except OSError as exc:
            raise InputError(f"cannot remove {names}: {exc.strerror or exc}") from None
    return dom, prob


def _stable(text: str) -> str:
    """Sort the names of every ``:constants``/``:objects`` line: the writer's order is a set's."""
    lines = text.splitlines()
    out, inside = [], False
    for line in lines:
        s = line.strip()
        if s.startswith("(:constants") or s.startswith("(:objects"):
            inside = True
            out.append(line)
            continue
        if inside and s == ")":
            inside = False
        if inside and " - " in s:
            names, typ = s.rsplit(" - ", 1)
            indent = line[: len(line) - len(line.lstrip())]
            line = f"{indent}{' '.join(sorted(names.split(), key=_natural))} - {typ}"
        out.append(line)
    return "\n".join(out) + "\n"


def _natural(name: str) -> tuple:
    return tuple(int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name))


def export_demo(
    out_dir: str | Path = "domains/demo", *, margin: str = "10%", save_plan: bool = False
) -> dict[str, Any]:
    """Plan the default outdoor map (default start and goal) and write its three exports.

    Writes classical/ and temporal/ (PDDL), hierarchical/ (HDDL) and README.md, plus plan.json
    with ``save_plan``; returns a summary holding the plan itself under "plan".
    """
    from filterplan.corridors.plan import plan_corridors
    from filterplan.maps.generate import DEFAULT_GOAL, DEFAULT_START, load_default_map

    out = Path(out_dir)
    plan = plan_corridors(load_default_map(), DEFAULT_START, DEFAULT_GOAL, margin)
    out.mkdir(parents=True, exist_ok=True)
    if save_plan:
        plan.save(out / "plan.json")
    files = {k: [str(p) for p in write_pddl(to_problem(plan, k), out / k)] for k in KINDS}
    best = plan.best()
    summary = {
        "plan": plan,
        "files": files,
        "num_sequences": plan.num_sequences,
        "corridors": len(plan.corridors),
        "end_regions": len(plan.end_regions),
        "best": best.corridors if best else [],
        "best_cost_units": plan.best_cost_units,
        "sequence_bound_units": plan.sequence_bound_units,
        "cost_scale": plan.cost_scale,
    }
    from filterplan.files import atomic_write

    atomic_write(out / "README.md", _demo_readme(summary, margin))
    return summary


def _demo_readme(s: dict[str, Any], margin: str) -> str:
    methods = "one method per sequence" if s["num_sequences"] <= 20 else "recursive methods"
    return f"""# Demo plan as planning problems

Generated by `filterplan.symbolic.problems.export_demo("domains/demo")`
(`python -m filterplan.symbolic.problems domains/demo`): the corridor plan of the default
outdoor map (`domains/outdoor`, default start and goal, margin {margin}). Do not edit by hand.

- `classical/`: PDDL with action costs (`:action-costs`), one lifted action
  `cross(?r ?c ?from ?to)`; costs `crossing_cost(?c ?from)` in plan units (they depend on
  the direction), {s["cost_scale"]:g} units per second.
- `temporal/`: PDDL 2.1, durative `cross` lasting `crossing_time(?c ?from)`, the crossing's
  cost in seconds (the writer renames the predicate `at` to `at_`, a PDDL 2.1 keyword).
- `hierarchical/`: HDDL, task `reach(?r ?p)`, {methods}.

The plan has {s["corridors"]} corridors, {s["end_regions"]} end regions and \
{s["num_sequences"]} near-optimal sequences; the best costs {s["best_cost_units"]} units and \
plans costing more than {s["sequence_bound_units"]} units are outside the margin.
Best sequence: {" ".join(s["best"])}.

Solve with `filterplan solve domains/demo/classical --planner fast-downward-opt`
(see docs/symbolic.md for the engines and their times).
"""


if __name__ == "__main__":  # pragma: no cover
    import json
    import sys

    info = export_demo(*sys.argv[1:2])
    info.pop("plan")
    print(json.dumps(info, indent=1))
