"""filterplan: planners as filters.

A path planner that returns the set of near-optimal corridor sequences instead of one path, a
symbolic export that lets a task planner choose among them, and a plan manager that keeps the
choices open until execution reaches them.

Public names are imported lazily so that ``import filterplan`` (and the CLI's start-up) stays
light; heavy dependencies load where they are used.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from filterplan._lazy import lazy_exports
from filterplan._numba_cache import configure as _configure_numba_cache

# before any kernel module imports numba: a read-only installed copy must still compile
_configure_numba_cache()

__version__ = "0.1.0"

_EXPORTS = {
    "CostGrid": "filterplan.maps.grid",
    "load_map": "filterplan.maps.io",
    "navigation_function": "filterplan.navigation.dijkstra",
    "shortest_path": "filterplan.navigation.paths",
    "plan_corridors": "filterplan.corridors.plan",
    "CorridorPlan": "filterplan.corridors.model",
    "FilterplanError": "filterplan.errors",
    "InputError": "filterplan.errors",
    "NoPathError": "filterplan.errors",
}

__all__ = [
    "CorridorPlan",
    "CostGrid",
    "FilterplanError",
    "InputError",
    "NoPathError",
    "__version__",
    "load_map",
    "navigation_function",
    "plan_corridors",
    "shortest_path",
]

if TYPE_CHECKING:  # pragma: no cover
    from filterplan.corridors.model import CorridorPlan
    from filterplan.corridors.plan import plan_corridors
    from filterplan.errors import FilterplanError, InputError, NoPathError
    from filterplan.maps.grid import CostGrid
    from filterplan.maps.io import load_map
    from filterplan.navigation.dijkstra import navigation_function
    from filterplan.navigation.paths import shortest_path


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, __all__)
