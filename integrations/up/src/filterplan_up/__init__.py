"""unified-planning integration of filterplan.

- :func:`add_navigation`: a corridor plan's types, objects, fluents and crossing action added
  to your own unified-planning problem, so that any engine plans your actions and the
  crossings together.
- the ``filterplan-corridors`` engine: filterplan's exact corridor enumerator behind
  unified-planning's ``OneshotPlanner`` and ``AnytimePlanner`` (k best plans), registered with
  unified-planning's factory when this package is imported.

Example::

    >>> import filterplan_up
    >>> from unified_planning.shortcuts import get_environment
    >>> "filterplan-corridors" in get_environment().factory.engines
    True
"""

from __future__ import annotations

from filterplan_up.engine import ENGINE_NAME, CorridorEnumerator, read_corridors, register
from filterplan_up.navigation import Navigation, add_navigation

__all__ = [
    "ENGINE_NAME",
    "CorridorEnumerator",
    "Navigation",
    "add_navigation",
    "read_corridors",
    "register",
]

__version__ = "0.1.0"

register()
