"""Whole missions: scenarios, strategies, UAV information gathering, contingency plans, the task
planner as a filter, and running a mission from a scenario to its result.

Names are listed in ``__init__.pyi`` and load lazily: ``import filterplan.missions`` imports
neither unified-planning nor the map readers; see ``docs/missions.md``.

Examples
--------
>>> import filterplan.missions as missions
>>> "run_mission" in missions.__all__
True
>>> missions.UncertainRegion is __import__("filterplan.manager").manager.UncertainRegion
True
"""

from __future__ import annotations

from filterplan._lazy import attach_stub

__getattr__, __dir__, __all__ = attach_stub(__name__, __file__)
