"""The plan manager: a plan of events and tasks that keeps the corridor choices open until
execution reaches them, a discrete-event executor with repair, and the simulated world it runs in.

Whole missions (scenario in, result out) live in :mod:`filterplan.missions`. Names are imported
lazily (the executor pulls in the navigation kernels).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from filterplan._lazy import lazy_exports

_EXPORTS = {
    "PlanGraph": "filterplan.manager.model",
    "PlanInvariantError": "filterplan.manager.model",
    "UncertainRegion": "filterplan.manager.regions",
    "build_plan_graph": "filterplan.manager.build",
    "CorridorContext": "filterplan.manager.build",
    "ScheduledSurvey": "filterplan.manager.build",
    "World": "filterplan.manager.simulation",
    "UavSpec": "filterplan.manager.simulation",
    "Executor": "filterplan.manager.executor",
    "Execution": "filterplan.manager.executor",
    "POLICIES": "filterplan.manager.policies",
    "get_policy": "filterplan.manager.policies",
    "to_dot": "filterplan.manager.export",
    "to_behavior_tree_xml": "filterplan.manager.export",
}

__all__ = [
    "CorridorContext",
    "Execution",
    "Executor",
    "POLICIES",
    "PlanGraph",
    "PlanInvariantError",
    "ScheduledSurvey",
    "UavSpec",
    "UncertainRegion",
    "World",
    "build_plan_graph",
    "get_policy",
    "to_behavior_tree_xml",
    "to_dot",
]

if TYPE_CHECKING:  # pragma: no cover
    from filterplan.manager.build import CorridorContext, ScheduledSurvey, build_plan_graph
    from filterplan.manager.executor import Execution, Executor
    from filterplan.manager.export import to_behavior_tree_xml, to_dot
    from filterplan.manager.model import PlanGraph, PlanInvariantError
    from filterplan.manager.policies import POLICIES, get_policy
    from filterplan.manager.regions import UncertainRegion
    from filterplan.manager.simulation import UavSpec, World


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, __all__)
