"""Symbolic export of corridor plans (unified-planning) and solving them with real planners.

Names load lazily: ``import filterplan.symbolic`` does not import unified-planning; the first use
of :func:`to_problem`, :func:`solve` and the like does.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from filterplan._lazy import lazy_exports

_EXPORTS = {
    "ExportedProblem": "filterplan.symbolic.problems",
    "to_problem": "filterplan.symbolic.problems",
    "write_pddl": "filterplan.symbolic.pddl",
    "pddl_texts": "filterplan.symbolic.pddl",
    "PROFILES": "filterplan.symbolic.profiles",
    "export_demo": "filterplan.symbolic.demo",
    "PLANNERS": "filterplan.symbolic.engines",
    "SolveResult": "filterplan.symbolic.engines",
    "TopKPlan": "filterplan.symbolic.engines",
    "TopKResult": "filterplan.symbolic.engines",
    "PlannerError": "filterplan.symbolic.engines",
    "solve": "filterplan.symbolic.engines",
    "top_k": "filterplan.symbolic.engines",
    "read_problem": "filterplan.symbolic.engines",
    "register": "filterplan.symbolic.commands",
}

__all__ = [
    "PLANNERS",
    "ExportedProblem",
    "PlannerError",
    "SolveResult",
    "TopKPlan",
    "TopKResult",
    "export_demo",
    "read_problem",
    "register",
    "solve",
    "to_problem",
    "top_k",
    "write_pddl",
]

if TYPE_CHECKING:  # pragma: no cover
    from filterplan.symbolic.commands import register
    from filterplan.symbolic.demo import export_demo
    from filterplan.symbolic.engines import (
        PLANNERS,
        PlannerError,
        SolveResult,
        TopKPlan,
        TopKResult,
        read_problem,
        solve,
        top_k,
    )
    from filterplan.symbolic.pddl import write_pddl
    from filterplan.symbolic.problems import ExportedProblem, to_problem


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, __all__)
