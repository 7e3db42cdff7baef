"""The plan manager: a plan of events and tasks that keeps the corridor choices open until
execution reaches them, a discrete-event executor with repair, and whole missions.

Names are imported lazily (the executor pulls in the navigation kernels, missions pull in
the task planner).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from filterplan._lazy import lazy_exports

_EXPORTS = {
    "PlanGraph": "filterplan.manager.model",
    "PlanInvariantError": "filterplan.manager.model",
    "build_plan_graph": "filterplan.manager.build",
    "CorridorContext": "filterplan.manager.build",
    "RegionSpec": "filterplan.manager.build",
    "ScheduledSurvey": "filterplan.manager.build",
    "World": "filterplan.manager.executor",
    "Executor": "filterplan.manager.executor",
    "UavSpec": "filterplan.manager.executor",
    "run_moveto": "filterplan.manager.executor",
    "POLICIES": "filterplan.manager.policies",
    "get_policy": "filterplan.manager.policies",
    "to_dot": "filterplan.manager.export",
    "to_behavior_tree_xml": "filterplan.manager.export",
    "run_mission": "filterplan.manager.mission",
    "MissionResult": "filterplan.manager.mission",
}

__all__ = [
    "CorridorContext",
    "Executor",
    "MissionResult",
    "POLICIES",
    "PlanGraph",
    "PlanInvariantError",
    "RegionSpec",
    "ScheduledSurvey",
    "UavSpec",
    "World",
    "build_plan_graph",
    "get_policy",
    "run_mission",
    "run_moveto",
    "to_behavior_tree_xml",
    "to_dot",
]

if TYPE_CHECKING:  # pragma: no cover
    from filterplan.manager.build import (
        CorridorContext,
        RegionSpec,
        ScheduledSurvey,
        build_plan_graph,
    )
    from filterplan.manager.executor import Executor, UavSpec, World, run_moveto
    from filterplan.manager.export import to_behavior_tree_xml, to_dot
    from filterplan.manager.mission import MissionResult, run_mission
    from filterplan.manager.model import PlanGraph, PlanInvariantError
    from filterplan.manager.policies import POLICIES, get_policy


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, __all__)
