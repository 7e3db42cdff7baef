"""ANML export through unified-planning's ANML writer, with the cost metric kept readable.

unified-planning's ANML writer drops quality metrics: a classical problem would lose its action
costs and a temporal one its makespan objective. Durations survive as they are (``duration``
constraints read ``crossing_time``). Costs are written as an explicit accumulator,
``total_cost := total_cost + crossing_cost(c, from)`` on every crossing, and the metric as a
``// metric:`` comment line; :func:`read_anml` turns both back into the metric (action costs
or makespan), so a read-back problem has the same optimum. HTN problems have no ANML writer
in unified-planning.

Example::

    >>> path = write_anml(to_problem(plan), "out/")          # doctest: +SKIP
    >>> problem = read_anml(path)                            # doctest: +SKIP
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from filterplan.errors import InputError
from filterplan.symbolic.problems import ExportedProblem

__all__ = ["COST_FLUENT", "anml_text", "read_anml", "write_anml"]

#: the accumulator that carries action costs through ANML
COST_FLUENT = "total_cost"
_METRIC = re.compile(r"^//\s*metric:\s*minimize\s+(?P<what>\S+)\s*$", re.MULTILINE)


def _with_cost_fluent(problem: Any) -> Any:
    """A copy whose actions add their cost to ``total_cost`` (metric removed)."""
    from unified_planning.model.metrics import MinimizeActionCosts
    from unified_planning.shortcuts import IntType, RealType

    (metric,) = problem.quality_metrics
    assert isinstance(metric, MinimizeActionCosts)
    if any(f.name == COST_FLUENT for f in problem.fluents):
        raise InputError(f"the problem already has a fluent {COST_FLUENT!r}: cannot write costs")
    q = problem.clone()
    q.clear_quality_metrics()
    integral = all(
        c is None or c.type.is_int_type() for c in [*metric.costs.values(), metric.default]
    )
    from unified_planning.model import Fluent

    total = Fluent(COST_FLUENT, IntType(0) if integral else RealType(0))
    q.add_fluent(total, default_initial_value=0)
    for a in q.actions:
        cost = metric.costs.get(problem.action(a.name), metric.default)
        if cost is not None:
            a.add_increase_effect(total, cost)
    return q


def anml_text(exported: ExportedProblem | Any) -> str:
    """The ANML text, with a ``// metric:`` line and costs as a ``total_cost`` accumulator."""
    from unified_planning.exceptions import UPException
    from unified_planning.io import ANMLWriter
    from unified_planning.model.htn import HierarchicalProblem
    from unified_planning.model.metrics import MinimizeActionCosts, MinimizeMakespan

    problem = exported.problem if isinstance(exported, ExportedProblem) else exported
    if isinstance(problem, HierarchicalProblem):
        raise InputError("unified-planning has no ANML writer for hierarchical problems: use hddl")
    metrics = problem.quality_metrics
    if len(metrics) > 1:
        raise InputError("ANML export keeps one metric at most")
    header = ["// written by filterplan; unified-planning's ANML writer drops metrics:"]
    if metrics and isinstance(metrics[0], MinimizeActionCosts):
        problem = _with_cost_fluent(problem)
        header.append(f"// metric: minimize {COST_FLUENT}")
    elif metrics and isinstance(metrics[0], MinimizeMakespan):
        header.append("// metric: minimize makespan")
    elif metrics:
        raise InputError(f"ANML export cannot keep the metric {metrics[0]}")
    try:
        body = ANMLWriter(problem).get_problem()
    except UPException as exc:
        raise InputError(f"cannot write the problem as ANML: {exc}") from None
    return "\n".join(header) + "\n" + body


def write_anml(exported: ExportedProblem | Any, out_dir: str | Path) -> Path:
    """Write ``problem.anml`` into ``out_dir``; returns its path.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> from filterplan.symbolic import to_problem, write_anml
    >>> plan = plan_corridors(CostGrid(np.ones((30, 60))), (2, 15), (57, 15))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     "action cross" in write_anml(to_problem(plan), d).read_text()
    True
    """
    text = anml_text(exported)
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        path = out / "problem.anml"
        path.write_text(text)
    except OSError as exc:
        raise InputError(f"cannot write into {out}: {exc.strerror or exc}") from None
    return path


def read_anml(path: str | Path) -> Any:
    """Read an ANML file; a ``// metric:`` line written by :func:`anml_text` is restored."""
    from unified_planning.io import ANMLReader

    p = Path(path)
    if not p.is_file():
        raise InputError(f"cannot read {p}: no such file")
    try:
        text = p.read_text()
        problem = ANMLReader().parse_problem(str(p))
    except UnicodeDecodeError:
        raise InputError(f"{p.name}: not a text file") from None
    except Exception as exc:  # the grammar's and UP's errors: one line naming the file
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"cannot parse {p.name}: {msg}") from None
    m = _METRIC.search(text)
    if m is None:
        return problem
    if m["what"] == "makespan":
        from unified_planning.model.metrics import MinimizeMakespan

        problem.add_quality_metric(MinimizeMakespan())
        return problem
    if m["what"] != COST_FLUENT:
        raise InputError(f"{p.name}: unknown metric line 'minimize {m['what']}'")
    return _costs_restored(problem, p.name)


def _costs_restored(problem: Any, source: str) -> Any:
    """``total_cost`` increments turned back into action costs, the accumulator removed."""
    from unified_planning.model import Problem
    from unified_planning.model.metrics import MinimizeActionCosts

    names = {f.name: f for f in problem.fluents}
    if COST_FLUENT not in names:
        raise InputError(f"{source}: the metric names {COST_FLUENT!r}, which is not a fluent")
    total = names[COST_FLUENT]
    new = Problem(problem.name, problem.environment)
    for f in problem.fluents:
        if f != total:
            new.add_fluent(f, default_initial_value=problem.fluents_defaults.get(f))
    new.add_objects(problem.all_objects)
    costs = {}
    for a in problem.actions:
        b = _instantaneous(a)
        if b is None:
            raise InputError(f"{source}: {a.name} is not instantaneous: costs need actions")
        for e in _start_effects(a):
            if e.fluent.fluent() == total:
                if not e.is_increase() or e.is_conditional():
                    raise InputError(f"{source}: {a.name} changes {COST_FLUENT} other than by +=")
                costs[b] = e.value
            else:
                b._add_effect_instance(e)
        new.add_action(b)
    for k, v in problem.explicit_initial_values.items():
        if k.fluent() != total:
            new.set_initial_value(k, v)
    for g in problem.goals:
        new.add_goal(g)
    new.add_quality_metric(MinimizeActionCosts(costs, default=0))
    return new


def _start_effects(a: Any) -> list[Any]:
    effs = a.effects
    return [e for es in effs.values() for e in es] if isinstance(effs, dict) else list(effs)


def _instantaneous(a: Any) -> Any | None:
    """An effect-less instantaneous copy of ``a`` (ANML reads every action as durative).

    None when ``a`` really is durative: a duration other than 0, or conditions or effects
    anywhere but at its start.
    """
    from unified_planning.model import DurativeAction, InstantaneousAction

    if not isinstance(a, DurativeAction):
        b = a.clone()
        b.clear_effects()
        return b
    d = a.duration
    zero = d.lower.is_constant() and d.upper.is_constant() and d.upper.constant_value() == 0
    timings = list(a.effects)
    if not zero or any(not t.is_from_start() or t.delay != 0 for t in timings):
        return None
    b = InstantaneousAction(a.name, **{p.name: p.type for p in a.parameters})
    for interval, conds in a.conditions.items():
        if interval.lower != interval.upper or not interval.lower.is_from_start():
            return None
        for c in conds:
            b.add_precondition(c)
    return b
