"""Exact navigation functions (8-connected Dijkstra in numba) and optimal grid paths."""

from __future__ import annotations

from filterplan.navigation.dijkstra import (
    cheapest_to_targets,
    half_steps,
    navigation_function,
)
from filterplan.navigation.paths import (
    GridPath,
    extract_path,
    path_cost,
    shortest_path,
    step_costs,
)
from filterplan.navigation.warm import warm_up

__all__ = [
    "GridPath",
    "cheapest_to_targets",
    "extract_path",
    "half_steps",
    "navigation_function",
    "path_cost",
    "shortest_path",
    "step_costs",
    "warm_up",
]
