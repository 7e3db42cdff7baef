"""Exact navigation functions (8-connected Dijkstra in numba) and optimal grid paths."""

from .check import check_scenarios as check_scenarios
from .dijkstra import cheapest_to_targets as cheapest_to_targets
from .dijkstra import half_steps as half_steps
from .dijkstra import navigation_function as navigation_function
from .paths import GridPath as GridPath
from .paths import extract_path as extract_path
from .paths import path_cost as path_cost
from .paths import shortest_path as shortest_path
from .paths import step_costs as step_costs
from .warm import warm_up as warm_up
