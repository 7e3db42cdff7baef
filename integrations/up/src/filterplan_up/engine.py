"""filterplan's exact corridor enumerator as a unified-planning engine (``filterplan-corridors``).

For classical problems exported from a corridor plan (``filterplan.symbolic.to_problem`` or
its PDDL files read back), the engine reads the corridor facts from the problem itself
(``enter_from``, ``leave_to``, the crossing costs, where the robot is and must go, the places
already visited) and enumerates the simple start-goal paths in non-decreasing cost with
filterplan's exact A* (``corridors.enumeration.iter_sequences``). Through unified-planning's
``AnytimePlanner`` interface it returns the k best plans, like SymK's top-k with
``loopless=True``, with the same parameters (``number_of_plans``, ``plan_cost_bound``,
exclusive); as a ``OneshotPlanner`` it returns an optimal plan.

Example::

    >>> import filterplan_up                                   # registers the engine
    >>> from unified_planning.shortcuts import AnytimePlanner
    >>> with AnytimePlanner(name="filterplan-corridors",
    ...                     params={"number_of_plans": 5}) as p:   # doctest: +SKIP
    ...     plans = [r.plan for r in p.get_solutions(problem)]
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import unified_planning as up
import unified_planning.engines as engines
import unified_planning.engines.mixins as mixins
from unified_planning.engines import PlanGenerationResultStatus as Status
from unified_planning.model import ProblemKind

from filterplan.corridors.enumeration import Crossing, iter_sequences

__all__ = [
    "ENGINE_NAME",
    "CorridorEnumerator",
    "CorridorProblem",
    "NotACorridorProblem",
    "read_corridors",
    "register",
]

ENGINE_NAME = "filterplan-corridors"

_KIND = ProblemKind(
    {
        "ACTION_BASED",
        "FLAT_TYPING",
        "NEGATIVE_CONDITIONS",
        "ACTIONS_COST",
        "STATIC_FLUENTS_IN_ACTIONS_COST",
        "INT_NUMBERS_IN_ACTIONS_COST",
        "REAL_NUMBERS_IN_ACTIONS_COST",
        "UNDEFINED_INITIAL_NUMERIC",
    },
    version=2,
)


class NotACorridorProblem(ValueError):
    """The problem is not the corridor encoding (one line: what is missing)."""


@dataclass
class CorridorProblem:
    """The corridor facts read from a problem."""

    action: Any
    robot: Any
    start: Any
    goal: Any
    crossings: list[Crossing]
    objects: dict[str, Any]
    roles: dict[str, int]  # parameter position of robot, corridor, from, to


def _fluent_exp_args(e: Any) -> list[str]:
    return [str(a) for a in e.args]


def _roles(action: Any) -> dict[str, int]:
    """Which parameter is the robot, the corridor, the place crossed from and the one to."""
    params = [str(p.name) for p in action.parameters]
    roles: dict[str, int] = {}
    conjuncts = []
    for pre in action.preconditions:
        conjuncts += list(pre.args) if pre.is_and() else [pre]
    for e in conjuncts:
        if e.is_fluent_exp() and e.fluent().name in ("enter_from", "leave_to"):
            c, p = (str(a.parameter().name) for a in e.args)
            roles["corridor"] = params.index(c)
            roles["from" if e.fluent().name == "enter_from" else "to"] = params.index(p)
    missing = {"corridor", "from", "to"} - set(roles)
    if missing or len(params) != 4:
        raise NotACorridorProblem(f"action {action.name} is not a corridor crossing")
    (roles["robot"],) = set(range(4)) - set(roles.values())
    return roles


def read_corridors(problem: Any) -> CorridorProblem:
    """The corridor facts of ``problem``; NotACorridorProblem when it is something else."""
    from unified_planning.model.metrics import MinimizeActionCosts

    if len(problem.actions) != 1:
        raise NotACorridorProblem("a corridor problem has exactly one action, the crossing")
    (action,) = problem.actions
    roles = _roles(action)
    init = problem.initial_values
    objects = {o.name: o for o in problem.all_objects}
    enter: dict[str, list[str]] = {}
    leave: dict[str, list[str]] = {}
    at: list[list[str]] = []
    visited: set[str] = set()
    for k, v in init.items():
        name = k.fluent().name
        if v.is_bool_constant() and v.bool_constant_value():
            args = _fluent_exp_args(k)
            if name == "enter_from":
                enter.setdefault(args[0], []).append(args[1])
            elif name == "leave_to":
                leave.setdefault(args[0], []).append(args[1])
            elif name in ("at", "robot_at"):
                at.append(args)
            elif name == "visited":
                visited.add(args[0])
    if len(at) != 1:
        raise NotACorridorProblem("a corridor problem has one robot at one place")
    robot, start = at[0]
    goals = [g for goal in problem.goals for g in (goal.args if goal.is_and() else [goal])]
    if (
        len(goals) != 1
        or not goals[0].is_fluent_exp()
        or goals[0].fluent().name not in ("at", "robot_at")
    ):
        raise NotACorridorProblem("the goal of a corridor problem is the robot at one place")
    goal = _fluent_exp_args(goals[0])[1]
    metric = [m for m in problem.quality_metrics if isinstance(m, MinimizeActionCosts)]
    if not metric:
        raise NotACorridorProblem("a corridor problem minimises action costs")
    cost_expr = metric[0].get_action_cost(action)
    crossings = []
    for c, froms in sorted(enter.items()):
        for a in froms:
            for b in leave.get(c, []):
                if b == a or b in visited:  # the start is visited: never re-entered
                    continue
                crossings.append(
                    Crossing(c, 1, a, b, _cost(problem, action, roles, cost_expr, c, a))
                )
    return CorridorProblem(action, robot, start, goal, crossings, objects, roles)


def _cost(problem, action, roles, expr, corridor: str, src: str) -> int:
    if expr is None:
        return 0
    env = problem.environment
    params = action.parameters
    binding = {
        env.expression_manager.ParameterExp(params[roles["corridor"]]): problem.object(corridor),
        env.expression_manager.ParameterExp(params[roles["from"]]): problem.object(src),
    }
    value = env.simplifier.simplify(env.substituter.substitute(expr, binding))
    if value.is_fluent_exp():
        value = problem.initial_value(value)
    if value is None or not value.is_constant():
        raise NotACorridorProblem(f"crossing {corridor} from {src} has no cost value")
    x = value.constant_value()
    if x != int(x) or x < 0:
        raise NotACorridorProblem(f"crossing {corridor} from {src} costs {x}: not a natural number")
    return int(x)


class CorridorEnumerator(engines.Engine, mixins.OneshotPlannerMixin, mixins.AnytimePlannerMixin):
    """Exact k-best corridor plans (see the module docstring)."""

    def __init__(self, number_of_plans: int | None = None, plan_cost_bound: int | None = None):
        engines.Engine.__init__(self)
        mixins.OneshotPlannerMixin.__init__(self)
        mixins.AnytimePlannerMixin.__init__(self)
        for name, v in (("number_of_plans", number_of_plans), ("plan_cost_bound", plan_cost_bound)):
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 0):
                raise ValueError(f"{name} must be a non-negative integer, got {v!r}")
        self.number_of_plans = number_of_plans
        self.plan_cost_bound = plan_cost_bound

    @property
    def name(self) -> str:
        return ENGINE_NAME

    @staticmethod
    def supported_kind() -> ProblemKind:
        return _KIND

    @staticmethod
    def supports(problem_kind: ProblemKind) -> bool:
        return problem_kind <= _KIND

    @staticmethod
    def satisfies(optimality_guarantee: Any) -> bool:
        return True  # plans come in non-decreasing cost: the first is optimal

    @staticmethod
    def ensures(anytime_guarantee: Any) -> bool:
        return anytime_guarantee == engines.AnytimeGuarantee.OPTIMAL_PLANS

    def _plans(self, problem: Any, timeout: float | None, k: int | None):
        """(status, plan or None) in order: plans as INTERMEDIATE, then a final status."""
        from unified_planning.plans import ActionInstance, SequentialPlan

        t0 = time.perf_counter()
        try:
            cp = read_corridors(problem)
        except NotACorridorProblem as exc:
            yield Status.UNSUPPORTED_PROBLEM, None, str(exc)
            return
        # no simple path costs more than every crossing together
        bound = sum(c.cost for c in cp.crossings)
        if self.plan_cost_bound is not None:
            bound = min(bound, self.plan_cost_bound - 1)  # SymK's bound is exclusive
        found = 0
        for path, _cost in iter_sequences(cp.crossings, cp.start, cp.goal, bound):
            if timeout is not None and time.perf_counter() - t0 > timeout:
                yield Status.TIMEOUT, None, ""
                return
            actions = []
            for i in path:
                x = cp.crossings[i]
                args = [None] * 4
                by_role = {"robot": cp.robot, "corridor": x.corridor, "from": x.src, "to": x.dst}
                for role, pos in cp.roles.items():
                    args[pos] = problem.object(by_role[role])
                actions.append(ActionInstance(cp.action, tuple(args)))
            yield Status.INTERMEDIATE, SequentialPlan(actions), ""
            found += 1
            if k is not None and found >= k:
                return
        if found == 0:
            yield Status.UNSOLVABLE_PROVEN, None, ""

    def _result(self, status: Any, plan: Any, message: str) -> Any:
        from unified_planning.engines.results import LogLevel, LogMessage, PlanGenerationResult

        logs = [LogMessage(LogLevel.ERROR, message)] if message else []
        return PlanGenerationResult(status, plan, self.name, log_messages=logs)

    def _solve(self, problem, heuristic=None, timeout=None, output_stream=None):
        for status, plan, message in self._plans(problem, timeout, 1):
            if status == Status.INTERMEDIATE:
                return self._result(Status.SOLVED_OPTIMALLY, plan, "")
            return self._result(status, plan, message)
        return self._result(Status.UNSOLVABLE_PROVEN, None, "")  # pragma: no cover

    def _get_solutions(self, problem, timeout=None, output_stream=None):
        k = self.number_of_plans if self.number_of_plans is not None else None
        for status, plan, message in self._plans(problem, timeout, k):
            yield self._result(status, plan, message)

    def destroy(self) -> None:
        pass


def register(env: Any = None) -> None:
    """Add the engine to unified-planning's factory (idempotent)."""
    env = env or up.environment.get_environment()
    if ENGINE_NAME not in env.factory.engines:
        env.factory.add_engine(ENGINE_NAME, __name__, "CorridorEnumerator")
