"""Add a corridor plan's navigation to a unified-planning problem you already have.

:func:`add_navigation` puts the corridor types, objects, fluents and the crossing action of a
corridor plan into *your* problem, so that your own actions (take a photo at a place, charge,
hand over) and the crossings are planned together by any unified-planning engine. The encoding
is filterplan's (docs/symbolic.md): a robot crosses the plan's used crossings only, never
enters a place twice, and the cheapest plans are exactly the plan's cheapest sequences.

Example::

    >>> from unified_planning.shortcuts import *
    >>> problem = Problem("survey")
    >>> rover = Object("rover", UserType("robot"))
    >>> problem.add_object(rover)
    >>> nav = add_navigation(problem, plan, rover)            # doctest: +SKIP
    >>> photo = InstantaneousAction("photo", r=rover.type, p=nav.place_type)   # doctest: +SKIP
    >>> photo.add_precondition(nav.at(photo.r, photo.p))       # doctest: +SKIP
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

from filterplan.corridors.model import CorridorPlan
from filterplan.errors import InputError
from filterplan.symbolic.problems import pddl_names

__all__ = ["Navigation", "add_navigation"]

_PREFIX = re.compile(r"^([a-z][a-z0-9_]*)?$")


@dataclass
class Navigation:
    """What :func:`add_navigation` added, to build your own actions and read plans with."""

    plan: CorridorPlan
    robot: Any
    place_type: Any
    corridor_type: Any
    at: Any
    visited: Any
    enter_from: Any
    leave_to: Any
    cross: Any
    cost: Any = field(repr=False)
    idle: Any = None
    places: dict[str, Any] = field(default_factory=dict, repr=False)
    corridors: dict[str, Any] = field(default_factory=dict, repr=False)
    temporal: bool = False

    def place(self, region: str) -> Any:
        """The place object of end region ``region`` (e.g. ``plan.goal_region``)."""
        if region not in self.places:
            raise InputError(f"end region {region!r} is not in the corridor plan")
        return self.places[region]

    @property
    def start(self) -> Any:
        return self.places[self.plan.start_region]

    @property
    def goal(self) -> Any:
        return self.places[self.plan.goal_region]

    def corridors_of(self, plan: Any) -> list[str]:
        """Corridor ids crossed by a unified-planning plan (sequential, timed or HTN)."""
        from unified_planning.plans import HierarchicalPlan, TimeTriggeredPlan

        if isinstance(plan, HierarchicalPlan):
            plan = plan.action_plan
        actions = (
            [a for _, a, _ in plan.timed_actions]
            if isinstance(plan, TimeTriggeredPlan)
            else list(plan.actions)
        )
        ids = {o.name: cid for cid, o in self.corridors.items()}
        out = []
        for ai in actions:
            if ai.action.name == self.cross.name:
                out.append(ids[ai.actual_parameters[1].object().name])
        return out


def _robot(problem: Any, robot: Any) -> Any:
    from unified_planning.model import Object

    if isinstance(robot, Object):
        if not problem.has_object(robot.name) or problem.object(robot.name) != robot:
            raise InputError(f"robot {robot.name!r} is not an object of the problem")
        return robot
    raise InputError(f"robot must be an Object of the problem, got {type(robot).__name__}")


def _check_names(problem: Any, names: list[str]) -> None:
    taken = [n for n in names if problem.has_name(n)]
    if taken:
        raise InputError(
            f"the problem already uses the name{'s' if len(taken) > 1 else ''} "
            f"{', '.join(repr(n) for n in taken[:5])}: pass a prefix= (e.g. prefix='nav_')"
        )
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})[0]
        raise InputError(f"name {dup!r} would be given to two things (corridor and place ids?)")


def add_navigation(
    problem: Any,
    plan: CorridorPlan,
    robot: Any,
    *,
    temporal: bool | None = None,
    goal: bool = True,
    costs: bool = True,
    prefix: str = "",
) -> Navigation:
    """Add ``plan``'s navigation for ``robot`` (an Object of ``problem``) to ``problem``.

    Adds the types ``place`` and ``corridor``, one object per end region and corridor, the
    fluents ``at(robot, place)``, ``visited(place)``, ``enter_from``/``leave_to`` (static) and the
    action ``cross(?r ?c ?from ?to)``; the robot starts at the start region and, with ``goal``,
    must end at the goal region. Classical (``temporal=False``): crossings cost their plan units
    (``crossing_cost``), added to the problem's action-cost metric (or a new one, where your
    actions cost 0 unless you say otherwise). Temporal (default when the problem already has
    durative actions): a durative ``cross`` lasting ``crossing_time`` (seconds) and a fluent
    ``idle(robot)`` that is false while crossing. Every name gets ``prefix``; a name the
    problem already uses is refused (InputError).
    """
    from unified_planning.model import DurativeAction, Problem
    from unified_planning.model.metrics import MinimizeActionCosts
    from unified_planning.shortcuts import UserType

    if not isinstance(problem, Problem):
        raise InputError(f"expected a unified-planning Problem, got {type(problem).__name__}")
    if not isinstance(plan, CorridorPlan):
        raise InputError(f"expected a CorridorPlan, got {type(plan).__name__}")
    if not isinstance(prefix, str) or not _PREFIX.match(prefix):
        raise InputError(f"prefix must be lower-case letters, digits and '_', got {prefix!r}")
    if not plan.crossings:
        raise InputError("the plan has no corridor sequence from start to goal: nothing to add")
    rover = _robot(problem, robot)
    if temporal is None:
        temporal = any(isinstance(a, DurativeAction) for a in problem.actions)
    metrics = problem.quality_metrics
    extend = [m for m in metrics if isinstance(m, MinimizeActionCosts)]
    if costs and not temporal and metrics and not extend:
        raise InputError(f"the problem's metric {metrics[0]} cannot take crossing costs")

    cname = pddl_names([c.id for c in plan.corridors], "corridor", "c")
    pname = pddl_names([r.id for r in plan.end_regions], "place", "p")
    names = [prefix + n for n in ("place", "corridor", "at", "visited", "enter_from", "leave_to")]
    names += [prefix + n for n in ("cross", "crossing_time" if temporal else "crossing_cost")]
    names += [prefix + "idle"] if temporal else []
    names += [prefix + n for n in [*cname.values(), *pname.values()]]
    _check_names(problem, names)

    place_t, corr_t = UserType(prefix + "place"), UserType(prefix + "corridor")
    nav = _fluents(problem, plan, rover, place_t, corr_t, prefix, temporal)
    nav.places = {r.id: _obj(problem, prefix + pname[r.id], place_t) for r in plan.end_regions}
    nav.corridors = {c.id: _obj(problem, prefix + cname[c.id], corr_t) for c in plan.corridors}
    _facts(problem, nav)
    if temporal:
        nav.cross = _durative_cross(problem, nav, prefix)
    else:
        nav.cross = _instant_cross(problem, nav, prefix)
    if goal:
        problem.add_goal(nav.at(rover, nav.goal))
    if costs and not temporal:
        old = extend[0] if extend else None
        table = dict(old.costs) if old else {}
        r, c, f, _ = nav.cross.parameters
        table[nav.cross] = nav.cost(c, f)
        default = old.default if old else 0
        problem.clear_quality_metrics()
        for m in metrics:
            if m is not old:
                problem.add_quality_metric(m)
        problem.add_quality_metric(MinimizeActionCosts(table, default=default))
    return nav


def _obj(problem: Any, name: str, typ: Any) -> Any:
    from unified_planning.model import Object

    o = Object(name, typ)
    problem.add_object(o)
    return o


def _fluents(problem, plan, rover, place_t, corr_t, prefix, temporal) -> Navigation:
    from unified_planning.model import Fluent
    from unified_planning.shortcuts import BoolType, IntType, RealType

    def fluent(name: str, typ: Any, default: Any, **sig: Any) -> Any:
        f = Fluent(prefix + name, typ, **sig)
        problem.add_fluent(f, default_initial_value=default)
        return f

    at = fluent("at", BoolType(), False, r=rover.type, p=place_t)
    visited = fluent("visited", BoolType(), False, p=place_t)
    enter = fluent("enter_from", BoolType(), False, c=corr_t, p=place_t)
    leave = fluent("leave_to", BoolType(), False, c=corr_t, p=place_t)
    if temporal:
        cost = fluent("crossing_time", RealType(0), 0, c=corr_t, f=place_t)
        idle = fluent("idle", BoolType(), False, r=rover.type)
    else:
        cost = fluent("crossing_cost", IntType(0), 0, c=corr_t, f=place_t)
        idle = None
    return Navigation(
        plan=plan,
        robot=rover,
        place_type=place_t,
        corridor_type=corr_t,
        at=at,
        visited=visited,
        enter_from=enter,
        leave_to=leave,
        cross=None,
        cost=cost,
        idle=idle,
        temporal=temporal,
    )


def _facts(problem: Any, nav: Navigation) -> None:
    plan = nav.plan
    for x in plan.crossings:
        c, a, b = nav.corridors[x.corridor], nav.places[x.src], nav.places[x.dst]
        problem.set_initial_value(nav.enter_from(c, a), True)
        problem.set_initial_value(nav.leave_to(c, b), True)
        corridor = plan.corridor[x.corridor]
        if nav.temporal:
            # milliseconds, at least one: PDDL 2.1 planners may reject zero-length actions
            ms = max(1, round(corridor.cost_of(x.direction) * 1000))
            problem.set_initial_value(nav.cost(c, a), Fraction(ms, 1000))
        else:
            problem.set_initial_value(nav.cost(c, a), int(corridor.units_of(x.direction)))
    problem.set_initial_value(nav.at(nav.robot, nav.start), True)
    problem.set_initial_value(nav.visited(nav.start), True)
    if nav.idle is not None:
        problem.set_initial_value(nav.idle(nav.robot), True)


def _params(nav: Navigation) -> dict[str, Any]:
    # "from" is a Python keyword but a fine PDDL variable: ?r ?c ?from ?to, as in filterplan
    return {
        "r": nav.robot.type,
        "c": nav.corridor_type,
        "from": nav.place_type,
        "to": nav.place_type,
    }


def _instant_cross(problem: Any, nav: Navigation, prefix: str) -> Any:
    from unified_planning.model import InstantaneousAction
    from unified_planning.shortcuts import Not

    act = InstantaneousAction(prefix + "cross", **_params(nav))
    r, c, f, t = act.parameters
    for cond in (nav.at(r, f), nav.enter_from(c, f), nav.leave_to(c, t), Not(nav.visited(t))):
        act.add_precondition(cond)
    act.add_effect(nav.at(r, t), True)
    act.add_effect(nav.at(r, f), False)
    act.add_effect(nav.visited(t), True)
    problem.add_action(act)
    return act


def _durative_cross(problem: Any, nav: Navigation, prefix: str) -> Any:
    from unified_planning.model import DurativeAction, EndTiming, StartTiming
    from unified_planning.shortcuts import Not

    act = DurativeAction(prefix + "cross", **_params(nav))
    r, c, f, t = act.parameters
    act.set_fixed_duration(nav.cost(c, f))
    conds = (nav.at(r, f), nav.enter_from(c, f), nav.leave_to(c, t), Not(nav.visited(t)))
    for cond in (*conds, nav.idle(r)):
        act.add_condition(StartTiming(), cond)
    act.add_effect(StartTiming(), nav.idle(r), False)
    act.add_effect(StartTiming(), nav.at(r, f), False)
    act.add_effect(EndTiming(), nav.at(r, t), True)
    act.add_effect(EndTiming(), nav.visited(t), True)
    act.add_effect(EndTiming(), nav.idle(r), True)
    problem.add_action(act)
    return act
