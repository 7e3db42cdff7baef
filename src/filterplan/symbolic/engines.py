"""Solving exported (or read) problems with the real planners behind unified-planning.

``solve`` runs one planner and reports a :class:`SolveResult`; ``top_k`` asks SymK for the k
cheapest simple plans. A planner that cannot take a problem as it is gets a lighter version when
that is sound (metrics dropped, negative conditions compiled away) and says so in ``notes``.
"""

from __future__ import annotations

import importlib.util
import math
import multiprocessing
import shutil
import time
import warnings
from fractions import Fraction
from pathlib import Path
from typing import Any

from pydantic import BaseModel, Field

from filterplan.errors import FilterplanError, InputError, NoPathError
from filterplan.symbolic.pddl import used_fluents
from filterplan.symbolic.problems import ExportedProblem
from filterplan.symbolic.workdir import private_workdir

__all__ = [
    "PLANNERS",
    "PlannerError",
    "SolveResult",
    "TopKPlan",
    "TopKResult",
    "solve",
    "top_k",
    "read_problem",
    "format_action",
    "validate_htn",
]

#: our planner name -> (unified-planning engine name, module that provides it)
PLANNERS: dict[str, tuple[str, str]] = {
    "tamer": ("tamer", "up_tamer"),
    "fast-downward-opt": ("fast-downward-opt", "up_fast_downward"),
    "fast-downward": ("fast-downward", "up_fast_downward"),
    "symk": ("symk", "up_symk"),
    "symk-opt": ("symk-opt", "up_symk"),
    "aries": ("aries", "up_aries"),
    "enhsp": ("enhsp", "up_enhsp"),
    "pyperplan": ("pyperplan", "up_pyperplan"),
}

# These run inside this process and ignore timeouts, so a timeout runs them in a forked child.
_IN_PROCESS = frozenset({"tamer", "pyperplan"})

_INSTALL = {"up_tamer": "pip install up-tamer"}
_DEFAULT_INSTALL = "pip install 'filterplan[planners]'"


class PlannerError(FilterplanError):
    """The planner gave up: timeout, out of memory or an internal error (CLI exit code 3)."""

    exit_code = 3


class SolveResult(BaseModel):
    """One planner run: status, plan and its validated cost.

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> cost = np.ones((40, 60))
    >>> cost[12:28, 25:35] = np.inf                  # a block: one way north, one south
    >>> grid = CostGrid(cost)
    >>> plan = plan_corridors(grid, (2, 20), (57, 20), "30%")
    >>> from filterplan.symbolic import solve, to_problem
    >>> r = solve(to_problem(plan, kind="classical"), "tamer")
    >>> r.check() is r and r.corridors == r.corridors and r.valid
    True
    """

    engine: str = Field(description="planner name as given to solve()")
    status: str = Field(description="unified-planning status, lower case (solved_optimally, ...)")
    plan: list[str] = Field(default_factory=list, description="actions, PDDL syntax, in order")
    cost: float | None = Field(None, description="metric value: action costs or makespan (s)")
    metric: str | None = Field(None, description="action_costs, makespan or None")
    valid: bool | None = Field(None, description="unified-planning's validator, None: not checked")
    time_s: float = Field(description="wall time of the planner call")
    corridors: list[str] | None = Field(None, description="corridor ids in crossing order")
    notes: list[str] = Field(default_factory=list)

    @property
    def solved(self) -> bool:
        """True when the planner returned a plan (optimal or not)."""
        return self.status.startswith("solved")

    def check(self) -> SolveResult:
        """Raise NoPathError (no plan) or PlannerError (gave up) unless solved; else self."""
        if self.solved:
            return self
        if self.status.startswith("unsolvable"):
            how = "proven" if self.status == "unsolvable_proven" else "not proven"
            raise NoPathError(f"planner '{self.engine}' found no plan: unsolvable ({how})")
        if self.status == "timeout":
            raise PlannerError(f"planner '{self.engine}' timed out after {self.time_s:.3g} s")
        detail = f": {self.notes[-1]}" if self.notes else ""
        raise PlannerError(f"planner '{self.engine}' failed with status {self.status}{detail}")


class TopKPlan(BaseModel):
    """One plan of a top-k answer."""

    plan: list[str]
    cost: float | None = Field(description="action costs (plan units for corridor problems)")
    corridors: list[str] | None = None


class TopKResult(BaseModel):
    """SymK's top-k answer, plans in non-decreasing cost.

    Examples
    --------
    >>> from filterplan.symbolic import TopKPlan, TopKResult
    >>> TopKResult.model_fields.keys() >= {"plans"}
    True
    """

    engine: str = "symk"
    status: str
    plans: list[TopKPlan]
    time_s: float


def _env() -> Any:
    from unified_planning.environment import get_environment

    env = get_environment()
    env.credits_stream = None
    return env


def _check_planner(planner: str) -> str:
    if planner not in PLANNERS:
        raise InputError(f"unknown planner {planner!r}; choose from {', '.join(PLANNERS)}")
    name, module = PLANNERS[planner]
    if importlib.util.find_spec(module) is None:
        raise InputError(
            f"planner '{planner}' is not installed: {_INSTALL.get(module, _DEFAULT_INSTALL)}"
        )
    if planner == "enhsp" and shutil.which("java") is None:
        raise InputError("planner 'enhsp' needs java on the PATH")
    return name


def _check_timeout(timeout: float | None) -> None:
    if timeout is not None and not (isinstance(timeout, int | float) and 0 < timeout < math.inf):
        raise InputError(f"timeout must be a positive number of seconds, got {timeout!r}")


def _unwrap(problem: Any) -> tuple[Any, ExportedProblem | None]:
    from unified_planning.model import AbstractProblem

    if isinstance(problem, ExportedProblem):
        return problem.problem, problem
    if isinstance(problem, AbstractProblem):
        return problem, None
    raise InputError(f"expected an exported or unified-planning problem, got {type(problem)}")


# -- formatting ------------------------------------------------------------------------------
def _num(x: Any) -> str:
    f = float(x)
    return str(int(f)) if f == int(f) else repr(round(f, 6))


def format_action(ai: Any, start: Any = None, duration: Any = None) -> str:
    """An action instance as PDDL text: ``(cross rover c1 rstart r1)``, timed when given."""
    args = " ".join(str(p) for p in ai.actual_parameters)
    text = f"({ai.action.name}{' ' + args if args else ''})"
    if start is None:
        return text
    return f"{_num(start)}: {text}" + ("" if duration is None else f" [{_num(duration)}]")


def _plan_lines(plan: Any) -> list[str]:
    from unified_planning.plans import HierarchicalPlan, SequentialPlan, TimeTriggeredPlan

    if isinstance(plan, HierarchicalPlan):
        plan = plan.action_plan
    if isinstance(plan, SequentialPlan):
        return [format_action(a) for a in plan.actions]
    if isinstance(plan, TimeTriggeredPlan):
        return [format_action(a, s, d) for s, a, d in plan.timed_actions]
    return [str(plan)]


def _plan_instances(plan: Any) -> list[Any]:
    from unified_planning.plans import HierarchicalPlan, SequentialPlan, TimeTriggeredPlan

    if isinstance(plan, HierarchicalPlan):
        plan = plan.action_plan
    if isinstance(plan, SequentialPlan):
        return list(plan.actions)
    if isinstance(plan, TimeTriggeredPlan):
        return [a for _, a, _ in plan.timed_actions]
    return []


def _corridors(plan: Any, lines: list[str], exported: ExportedProblem | None) -> list[str] | None:
    if exported is not None:
        return exported.corridors(lines)
    # A problem read from files: take every action's corridor-typed argument.
    out = []
    for ai in _plan_instances(plan):
        for p in ai.actual_parameters:
            if (
                p.is_object_exp()
                and p.object().type.is_user_type()
                and p.object().type.name.lower() == "corridor"
            ):
                out.append(p.object().name)
                break
    return out or None


# -- adapting a problem to an engine ---------------------------------------------------------
def _rebuildable(problem: Any) -> bool:
    from unified_planning.model import Problem

    return type(problem) is Problem and not (
        problem.timed_effects or problem.timed_goals or problem.trajectory_constraints
    )


def _rebuild(q: Any, drop: set[Any], retype: dict[Any, Any], defaults=None) -> Any:
    """A copy of plain Problem ``q`` without fluents ``drop``, fluents ``retype`` replaced.

    ``defaults`` (fluent -> value) adds default values to fluents that had none.
    """
    from unified_planning.model import Problem

    new = Problem(q.name, q.environment)
    defaults = {**(defaults or {}), **q.fluents_defaults}
    for f in q.fluents:
        if f in drop:
            continue
        g = retype.get(f, f)
        d = defaults.get(f)
        new.add_fluent(g, default_initial_value=None if d is None else _retyped(d, f, retype))
    new.add_objects(q.all_objects)
    new.add_actions(q.actions)
    for k, v in q.explicit_initial_values.items():
        f = k.fluent()
        if f in drop:
            continue
        if f in retype:
            k = retype[f](*k.args)
        new.set_initial_value(k, _retyped(v, f, retype))
    for g in q.goals:
        new.add_goal(g)
    return new


def _retyped(value: Any, f: Any, retype: dict[Any, Any]) -> Any:
    if f not in retype:
        return value
    return int(value.constant_value()) if hasattr(value, "constant_value") else int(value)


def _without_metrics(problem: Any) -> Any:
    """A copy without quality metrics nor numeric fluents that only the metrics used."""
    q = problem.clone()
    q.clear_quality_metrics()
    if not _rebuildable(q):
        return q
    used = used_fluents(q)
    drop = {f for f in q.fluents if not f.type.is_bool_type() and f not in used}
    return _rebuild(q, drop, {}) if drop else q


def _integer_costs(problem: Any) -> Any | None:
    """Real cost fluents with integer values only (as PDDLReader reads them) made integer.

    PDDL numbers are read as reals, which the optimal classical planners refuse as costs.
    """
    from unified_planning.model import Fluent
    from unified_planning.model.metrics import MinimizeActionCosts
    from unified_planning.shortcuts import IntType

    if not _rebuildable(problem):
        return None
    metrics = problem.quality_metrics
    if len(metrics) != 1 or not isinstance(metrics[0], MinimizeActionCosts):
        return None
    m = metrics[0]
    used = used_fluents(problem)
    fluents = set()
    for c in list(m.costs.values()) + [m.default]:
        if c is None or c.is_constant():
            continue
        if not c.is_fluent_exp() or not c.fluent().type.is_real_type() or c.fluent() in used:
            return None
        fluents.add(c.fluent())
    if not fluents:
        return None
    for k, v in problem.explicit_initial_values.items():
        if k.fluent() in fluents and v.constant_value() != int(v.constant_value()):
            return None
    retype = {f: Fluent(f.name, IntType(), f.signature, f.environment) for f in fluents}
    # same names as the old fluents: only the fresh problem holds them
    new = _rebuild(problem, set(), retype)

    def conv(c: Any) -> Any:
        if c is None or c.is_constant():
            return c
        return retype[c.fluent()](*c.args)

    costs = {a: conv(c) for a, c in m.costs.items()}
    new.add_quality_metric(MinimizeActionCosts(costs, default=conv(m.default)))
    return new


def _metric_name(problem: Any) -> str | None:
    from unified_planning.model.metrics import MinimizeActionCosts, MinimizeMakespan

    for m in getattr(problem, "quality_metrics", []):
        if isinstance(m, MinimizeActionCosts):
            return "action_costs"
        if isinstance(m, MinimizeMakespan):
            return "makespan"
    return None


def _static_costs(problem: Any) -> bool:
    from unified_planning.model.metrics import MinimizeActionCosts

    for m in problem.quality_metrics:
        if isinstance(m, MinimizeActionCosts):
            return any(not c.is_constant() for c in m.costs.values() if c is not None)
    return False


def _undefined_filled(problem: Any) -> Any | None:
    """Static numeric fluents with undefined values given a default of 0 (None: not sound).

    PDDL files define a cost or a duration function only where an action may use it (IPC
    style); unified-planning's engines and validators want every grounding defined. The default
    never changes the answer silently: a plan that reads an undefined value is reported invalid
    (:func:`_reads_undefined`).
    """
    if not _rebuildable(problem):
        return None
    written = set()
    for a in problem.actions:
        effs = a.effects
        if isinstance(effs, dict):
            effs = [e for es in effs.values() for e in es]
        written |= {e.fluent.fluent() for e in effs}
    missing = {
        f
        for f in problem.fluents
        if not f.type.is_bool_type() and f not in problem.fluents_defaults
    }
    if not missing or missing & written:
        return None
    out = _rebuild(problem, set(), {}, {f: 0 for f in missing})
    for m in problem.quality_metrics:
        out.add_quality_metric(m)
    return out


def _reads_undefined(problem: Any, plan: Any) -> str | None:
    """The first undefined numeric value an action of ``plan`` reads in ``problem``, if any."""
    from unified_planning.model.metrics import MinimizeActionCosts

    if "UNDEFINED_INITIAL_NUMERIC" not in problem.kind.features:
        return None
    env = problem.environment
    fx, sub = env.free_vars_extractor, env.substituter
    costs = {}
    for m in problem.quality_metrics:
        if isinstance(m, MinimizeActionCosts):
            costs = m.costs
    defined = problem.explicit_initial_values
    defaults = problem.fluents_defaults
    for ai in _plan_instances(plan):
        a = ai.action
        exprs = [costs.get(a)] if costs.get(a) is not None else []
        if hasattr(a, "duration"):
            exprs += [a.duration.lower, a.duration.upper]
        exprs += list(getattr(a, "preconditions", []))
        for cs in getattr(a, "conditions", {}).values():
            exprs += cs
        binding = dict(zip(a.parameters, ai.actual_parameters, strict=True))
        binding = {env.expression_manager.ParameterExp(p): v for p, v in binding.items()}
        for x in exprs:
            for fe in fx.get(sub.substitute(x, binding)):
                f = fe.fluent()
                if not f.type.is_bool_type() and fe not in defined and f not in defaults:
                    return f"{format_action(ai)} reads the undefined value {fe}"
    return None


def _adapt(problem: Any, planner: str, engine_cls: Any) -> tuple[Any, Any, list[str]]:
    """(problem the engine can take, map-back function or None, notes)."""
    notes: list[str] = []
    undefined = "UNDEFINED_INITIAL_NUMERIC"
    if undefined in problem.kind.features and undefined not in engine_cls.supported_kind().features:
        problem = _undefined_filled(problem) or problem
    if "REAL_NUMBERS_IN_ACTIONS_COST" in problem.kind.features:
        problem = _integer_costs(problem) or problem
    # aries claims static-fluent action costs but rejects them ("kind(cost) == Constant").
    aries_costs = planner == "aries" and _static_costs(problem)
    if engine_cls.supports(problem.kind) and not aries_costs:
        return problem, None, notes
    p = problem
    metric = _metric_name(p)
    if p.quality_metrics:
        p = _without_metrics(p)
        what = {"action_costs": "action costs", "makespan": "makespan"}.get(metric or "", "metric")
        notes.append(f"{planner} ignores the {what}: the plan is not necessarily the best one")
        if engine_cls.supports(p.kind):
            return p, None, notes
    if "NEGATIVE_CONDITIONS" in p.kind.features and not p.kind.has_hierarchical():
        from unified_planning.engines import CompilationKind
        from unified_planning.exceptions import UPException
        from unified_planning.shortcuts import Compiler

        ck = CompilationKind.NEGATIVE_CONDITIONS_REMOVING
        try:
            with Compiler(problem_kind=p.kind, compilation_kind=ck) as comp:
                res = comp.compile(p, ck)
        except UPException:
            res = None
        if res is not None and engine_cls.supports(res.problem.kind):
            notes.append(f"{planner}: negative conditions compiled away")
            return res.problem, res.map_back_action_instance, notes
    missing = sorted(set(problem.kind.features) - set(engine_cls.supported_kind().features))
    if "HIERARCHICAL" in missing:
        raise InputError(f"planner '{planner}' cannot solve hierarchical (HTN) problems: use aries")
    hint = ""
    if "REAL_TYPE_DURATIONS" in missing:
        hint = " (export with durations='units' for integer durations)"
    raise InputError(
        f"planner '{planner}' cannot solve this problem: it lacks "
        f"{', '.join(missing).lower()}{hint}"
    )


# -- validation ------------------------------------------------------------------------------
def _evaluate(problem: Any, plan: Any, exported: ExportedProblem | None, corridors) -> tuple:
    """(valid, cost) by unified-planning's validators (aries-val for HTN plans).

    An HTN plan's cost is the sum of its corridors' plan units (HDDL has no metric here).
    """
    from unified_planning.model.htn import HierarchicalProblem
    from unified_planning.plans import HierarchicalPlan, SequentialPlan, TimeTriggeredPlan

    if isinstance(problem, HierarchicalProblem):
        units = exported.plan_units(_plan_lines(plan)) if exported is not None else None
        valid = validate_htn(problem, plan) if isinstance(plan, HierarchicalPlan) else None
        return valid, (None if units is None else float(units))
    if isinstance(plan, HierarchicalPlan):
        plan = plan.action_plan
    if not isinstance(plan, SequentialPlan | TimeTriggeredPlan):
        return None, None
    reason = _reads_undefined(problem, plan)
    checked = (
        _undefined_filled(problem) if "UNDEFINED_INITIAL_NUMERIC" in problem.kind.features else None
    )
    vr = _validate_up(checked or problem, plan)
    if vr is None:  # no validator for this kind: report the plan unchecked
        return None, None
    valid = vr.status.name == "VALID" and reason is None
    cost = None
    if vr.metric_evaluations:
        cost = float(Fraction(str(next(iter(vr.metric_evaluations.values())))))
    return valid, cost


def _validate_up(problem: Any, plan: Any, name: str | None = None) -> Any:
    from unified_planning.shortcuts import PlanValidator

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if name is None:
                v = PlanValidator(problem_kind=problem.kind, plan_kind=plan.kind)
            else:
                v = PlanValidator(name=name)
            with v:
                return v.validate(problem, plan)
    except Exception:  # UP raises several kinds when no validator fits
        return None


def validate_htn(problem: Any, plan: Any) -> bool | None:
    """aries-val's verdict on a hierarchical plan (its decomposition included).

    True or False; None only when aries-val is not installed (InputError would be too strict
    for a check that runs after a successful solve).
    """
    if importlib.util.find_spec("up_aries") is None:
        return None
    _env()
    vr = _validate_up(problem, plan, "aries-val")
    if vr is None:
        raise PlannerError("aries-val could not check the hierarchical plan")
    return vr.status.name == "VALID"


# -- solving ---------------------------------------------------------------------------------
def solve(problem: Any, planner: str = "tamer", *, timeout: float | None = None) -> SolveResult:
    """Solve with one planner; the plan is validated against the original problem.

    Parameters
    ----------
    problem : ExportedProblem or unified_planning Problem
    planner : str
        A name of :data:`PLANNERS` (``"tamer"``, ``"fast-downward-opt"``, ``"symk"``, ...).
    timeout : float, optional
        Seconds.

    Returns
    -------
    SolveResult
        Status, plan lines, cost, validity and, for a corridor export, the corridors crossed.
        No plan, a timeout or an engine failure come back as the status (``result.check()``
        raises).

    Raises
    ------
    InputError
        A planner that is not installed or cannot take the problem.

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> from filterplan.symbolic import solve, to_problem
    >>> plan = plan_corridors(CostGrid(np.ones((30, 60))), (2, 15), (57, 15))
    >>> result = solve(to_problem(plan, kind="classical"), "tamer")
    >>> result.status, result.corridors, result.valid
    ('solved_satisficing', ['c1'], True)
    """
    up_problem, exported = _unwrap(problem)
    _check_timeout(timeout)
    engine = _check_planner(planner)
    env = _env()
    engine_cls = env.factory.engine(engine)
    adapted, map_back, notes = _adapt(up_problem, planner, engine_cls)
    if timeout is not None and planner in _IN_PROCESS:
        return _solve_in_child(up_problem, adapted, map_back, notes, exported, planner, timeout)
    return _solve_here(up_problem, adapted, map_back, notes, exported, planner, timeout)


def _solve_here(up_problem, adapted, map_back, notes, exported, planner, timeout) -> SolveResult:
    from unified_planning.shortcuts import OneshotPlanner

    engine = PLANNERS[planner][0]
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        # "cannot establish whether X can solve" (checked above) and "no timeout support"
        warnings.simplefilter("ignore", UserWarning)
        with private_workdir(), OneshotPlanner(name=engine) as pl:
            res = pl.solve(adapted, timeout=timeout)
    elapsed = time.perf_counter() - t0
    status = res.status.name.lower()
    notes = list(notes)
    for m in res.log_messages or []:
        if m.level.name == "ERROR" and m.message.strip():
            notes.append(m.message.strip().splitlines()[0])
    if status == "intermediate":
        status = "solved_satisficing"
    plan = res.plan
    if plan is None or not status.startswith("solved"):
        return SolveResult(
            engine=planner,
            status=status,
            time_s=elapsed,
            notes=notes,
            metric=_metric_name(up_problem),
        )
    if map_back is not None:
        plan = plan.replace_action_instances(map_back)
    lines = _plan_lines(plan)
    corridors = _corridors(plan, lines, exported)
    valid, cost = _evaluate(up_problem, plan, exported, corridors)
    if valid is False:
        why = _reads_undefined(up_problem, _flat(plan))
        notes.append(f"the plan is not valid{': ' + why if why else ''}")
    metric = _metric_name(up_problem)
    if metric is None and cost is not None:
        metric = "action_costs"
    return SolveResult(
        engine=planner,
        status=status,
        plan=lines,
        cost=cost,
        metric=metric,
        valid=valid,
        time_s=elapsed,
        corridors=corridors,
        notes=notes,
    )


def _flat(plan: Any) -> Any:
    from unified_planning.plans import HierarchicalPlan

    return plan.action_plan if isinstance(plan, HierarchicalPlan) else plan


def _child(conn, args) -> None:  # pragma: no cover - runs in the forked child
    try:
        conn.send(("ok", _solve_here(*args)))
    except FilterplanError as exc:
        conn.send(("input", str(exc)))
    except BaseException as exc:
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


def _solve_in_child(up_problem, adapted, map_back, notes, exported, planner, timeout):
    # fork: the child inherits the problem objects, nothing but the result is pickled.
    ctx = multiprocessing.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    args = (up_problem, adapted, map_back, notes, exported, planner, None)
    proc = ctx.Process(target=_child, args=(send, args), daemon=True)
    t0 = time.perf_counter()
    proc.start()
    send.close()
    try:
        if recv.poll(timeout):
            try:
                kind, value = recv.recv()
            except EOFError:
                kind, value = "error", f"the {planner} process died (exit code {proc.exitcode})"
        else:
            kind, value = "timeout", None
    finally:
        if proc.is_alive():
            proc.kill()
        proc.join()
        recv.close()
    elapsed = time.perf_counter() - t0
    if kind == "ok":
        return value
    if kind == "input":
        raise InputError(value)
    status = "timeout" if kind == "timeout" else "internal_error"
    return SolveResult(
        engine=planner,
        status=status,
        time_s=elapsed,
        notes=list(notes) + ([value] if value else []),
        metric=_metric_name(up_problem),
    )


def top_k(
    problem: Any,
    k: int,
    *,
    loopless: bool = True,
    cost_bound: int | None = None,
    timeout: float | None = None,
) -> TopKResult:
    """The ``k`` cheapest plans by SymK (simple plans with ``loopless``), cheapest first.

    ``cost_bound`` (inclusive, in action-cost units) keeps only plans costing at most that.

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> from filterplan.symbolic import to_problem, top_k
    >>> cost = np.ones((40, 60))
    >>> cost[12:28, 25:35] = np.inf
    >>> plan = plan_corridors(CostGrid(cost), (2, 20), (57, 20), "30%")
    >>> res = top_k(to_problem(plan, kind="classical"), 5)       # doctest: +SKIP
    >>> len(res.plans) == plan.num_sequences                      # doctest: +SKIP
    True
    """
    from unified_planning.model import Problem
    from unified_planning.shortcuts import AnytimePlanner

    up_problem, exported = _unwrap(problem)
    if type(up_problem) is not Problem or up_problem.kind.has_continuous_time():
        raise InputError("top-k planning needs a classical problem (SymK)")
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise InputError(f"k must be a positive integer, got {k!r}")
    if cost_bound is not None and (
        isinstance(cost_bound, bool) or not isinstance(cost_bound, int) or cost_bound < 0
    ):
        raise InputError(f"cost_bound must be a non-negative integer, got {cost_bound!r}")
    _check_timeout(timeout)
    engine = _check_planner("symk")
    engine_cls = _env().factory.engine(engine)
    if "REAL_NUMBERS_IN_ACTIONS_COST" in up_problem.kind.features:
        up_problem = _integer_costs(up_problem) or up_problem
    if not engine_cls.supports(up_problem.kind):
        missing = sorted(set(up_problem.kind.features) - set(engine_cls.supported_kind().features))
        raise InputError(f"planner 'symk' cannot solve this problem: it lacks {', '.join(missing)}")
    # SymK's bound is exclusive: plans cost strictly less than it.
    params = {
        "number_of_plans": k,
        "loopless": bool(loopless),
        "plan_cost_bound": None if cost_bound is None else cost_bound + 1,
    }
    plans: list[Any] = []
    status = "solved_satisficing"
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        with private_workdir(), AnytimePlanner(name=engine, params=params) as pl:
            for res in pl.get_solutions(up_problem, timeout=timeout):
                if res.status.name == "INTERMEDIATE":
                    plans.append(res.plan)
                else:
                    status = res.status.name.lower()
                    if not plans and res.plan is not None:
                        plans.append(res.plan)
    elapsed = time.perf_counter() - t0
    if plans and status.startswith("unsolvable"):
        status = "solved_satisficing"  # SymK ends with "no more plans" once the k are out
    out = []
    for p in plans[:k]:
        lines = _plan_lines(p)
        cors = _corridors(p, lines, exported)
        units = exported.plan_units(lines) if exported is not None else None
        if units is not None:
            cost: float | None = float(units)
        else:
            cost = _evaluate(up_problem, p, exported, cors)[1]
        # SymK reconstructs plans layer by layer and may print some beyond its bound.
        if cost_bound is not None and cost is not None and cost > cost_bound:
            continue
        out.append(TopKPlan(plan=lines, cost=cost, corridors=cors))
    return TopKResult(status=status, plans=out, time_s=elapsed)


# -- reading ---------------------------------------------------------------------------------
def read_problem(path: str | Path, problem_file: str | Path | None = None) -> Any:
    """Read PDDL/HDDL/ANML into a unified-planning problem.

    Parameters
    ----------
    path : str or Path
        A directory (domain + problem ``.pddl`` or ``.hddl``, or ``problem.anml``), a domain
        file (with ``problem_file``) or one ``.anml`` file.
    problem_file : str or Path, optional

    Examples
    --------
    >>> from filterplan.symbolic import read_problem
    >>> from filterplan.resources import source_checkout
    >>> root = source_checkout()
    >>> if root is not None:                                      # the committed demo domains
    ...     print(read_problem(root / "domains" / "demo" / "classical").action("cross").name)
    ... else:
    ...     print("cross")
    cross
    """
    from unified_planning.io import PDDLReader

    p = Path(path)
    if problem_file is None and p.suffix.lower() == ".anml":
        from filterplan.symbolic.anml import read_anml

        return read_anml(p)
    if problem_file is None:
        if not p.is_dir():
            raise InputError(f"{p} is not a directory with domain and problem files")
        pairs = [(p / f"domain.{e}", p / f"problem.{e}") for e in ("pddl", "hddl")]
        found = [(d, q) for d, q in pairs if d.is_file() and q.is_file()]
        if not found and (p / "problem.anml").is_file():
            from filterplan.symbolic.anml import read_anml

            return read_anml(p / "problem.anml")
        if not found:
            raise InputError(
                f"{p} holds neither domain.pddl+problem.pddl, domain.hddl+problem.hddl "
                "nor problem.anml"
            )
        dom, prob = found[0]
    else:
        dom, prob = p, Path(problem_file)
    for f in (dom, prob):
        if not f.is_file():
            raise InputError(f"cannot read {f}: no such file")
    _env()
    try:
        return PDDLReader().parse_problem(str(dom), str(prob))
    except Exception as exc:  # pyparsing and UP errors: one line naming the file pair
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"cannot parse {dom.name} + {prob.name}: {msg}") from None
