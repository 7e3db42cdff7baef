"""Whole missions: scenarios, strategies, UAV information gathering, contingency plans, the task
planner as a filter, and running a mission from a scenario to its result.

Names load lazily: ``import filterplan.missions`` imports neither unified-planning nor the map
readers; see ``docs/missions.md``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from filterplan._lazy import lazy_exports

_EXPORTS = {
    "Robot": "filterplan.missions.scenario",
    "Goal": "filterplan.missions.scenario",
    "UncertainRegion": "filterplan.manager.regions",
    "Mission": "filterplan.missions.run",
    "MissionResult": "filterplan.missions.run",
    "MissionPlan": "filterplan.missions.run",
    "prepare_mission": "filterplan.missions.run",
    "run_mission": "filterplan.missions.run",
    "plot_mission": "filterplan.missions.plot",
    "run_moveto": "filterplan.missions.strategies",
    "Scenario": "filterplan.missions.scenario",
    "load_scenario": "filterplan.missions.scenario",
    "corridor_cells": "filterplan.missions.scenario",
    "uncertain_corridors": "filterplan.missions.scenario",
    "crossroads_raster": "filterplan.missions.scenario",
    "CrossingSpec": "filterplan.missions.survey",
    "SurveySpec": "filterplan.missions.survey",
    "SurveyProblem": "filterplan.missions.survey",
    "TaskAction": "filterplan.missions.survey",
    "TaskPlan": "filterplan.missions.survey",
    "build_survey_problem": "filterplan.missions.survey",
    "solve_survey": "filterplan.missions.survey",
    "Branch": "filterplan.missions.contingency",
    "ContingencyPlan": "filterplan.missions.contingency",
    "contingency_plan": "filterplan.missions.contingency",
    "ChoiceNode": "filterplan.missions.task_filter",
    "TreePlan": "filterplan.missions.task_filter",
    "ChoiceTree": "filterplan.missions.task_filter",
    "build_choice_tree": "filterplan.missions.task_filter",
    "task_alternatives": "filterplan.missions.task_filter",
}

__all__ = [
    "Mission",
    "MissionPlan",
    "MissionResult",
    "plot_mission",
    "prepare_mission",
    "run_mission",
    "run_moveto",
    "Branch",
    "ChoiceNode",
    "ChoiceTree",
    "ContingencyPlan",
    "CrossingSpec",
    "Goal",
    "Robot",
    "Scenario",
    "SurveyProblem",
    "SurveySpec",
    "TaskAction",
    "TaskPlan",
    "TreePlan",
    "UncertainRegion",
    "build_choice_tree",
    "build_survey_problem",
    "contingency_plan",
    "corridor_cells",
    "crossroads_raster",
    "load_scenario",
    "solve_survey",
    "task_alternatives",
    "uncertain_corridors",
]

if TYPE_CHECKING:  # pragma: no cover
    from filterplan.manager.regions import UncertainRegion
    from filterplan.missions.contingency import Branch, ContingencyPlan, contingency_plan
    from filterplan.missions.plot import plot_mission
    from filterplan.missions.run import (
        Mission,
        MissionPlan,
        MissionResult,
        prepare_mission,
        run_mission,
    )
    from filterplan.missions.scenario import (
        Goal,
        Robot,
        Scenario,
        corridor_cells,
        crossroads_raster,
        load_scenario,
        uncertain_corridors,
    )
    from filterplan.missions.strategies import run_moveto
    from filterplan.missions.survey import (
        CrossingSpec,
        SurveyProblem,
        SurveySpec,
        TaskAction,
        TaskPlan,
        build_survey_problem,
        solve_survey,
    )
    from filterplan.missions.task_filter import (
        ChoiceNode,
        ChoiceTree,
        TreePlan,
        build_choice_tree,
        task_alternatives,
    )


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, __all__)
