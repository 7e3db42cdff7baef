"""The public API of filterplan: every name a user calls, listed once (lazy at run time).

Read by type checkers for the types and by ``filterplan._lazy.attach_stub`` for the lazy
table; ``tests/package/test_public_api.py`` checks that every name resolves.
"""

# ruff: noqa: I001  (grouped by stage, not sorted)

# maps
from .maps.generate import generate_terrain as generate_terrain
from .maps.generate import load_default_map as load_default_map
from .maps.grid import ClassTable as ClassTable
from .maps.grid import CostGrid as CostGrid
from .maps.grid import TerrainClass as TerrainClass
from .maps.io import load_map as load_map
from .maps.io import save_map as save_map

# navigation
from .navigation.dijkstra import navigation_function as navigation_function
from .navigation.paths import GridPath as GridPath
from .navigation.paths import extract_path as extract_path
from .navigation.paths import shortest_path as shortest_path

# corridor plans, their by-products, routes and updates
from .corridors.model import CorridorPlan as CorridorPlan
from .corridors.model import read_plan as read_plan
from .corridors.parts import Connection as Connection
from .corridors.parts import Corridor as Corridor
from .corridors.parts import EndRegion as EndRegion
from .corridors.parts import Sequence as Sequence
from .corridors.plan import PlanningResult as PlanningResult
from .corridors.plan import PlanOptions as PlanOptions
from .corridors.plan import plan_corridors as plan_corridors
from .corridors.plan import plan_corridors_full as plan_corridors_full
from .corridors.plan import warm_up as warm_up
from .corridors.routes import sequence_route as sequence_route
from .corridors.update import update_plan as update_plan
from .margins import Margin as Margin
from .margins import parse_margin as parse_margin

# export: GeoJSON, Nav2 route graphs, planning problems
from .corridors.geojson import plan_to_geojson as plan_to_geojson
from .corridors.nav2_route import plan_to_nav2_route as plan_to_nav2_route
from .symbolic.anml import write_anml as write_anml
from .symbolic.pddl import pddl_texts as pddl_texts
from .symbolic.pddl import write_pddl as write_pddl
from .symbolic.problems import ExportedProblem as ExportedProblem
from .symbolic.problems import to_problem as to_problem
from .symbolic.profiles import PROFILES as PROFILES

# solve
from .symbolic.engines import PLANNERS as PLANNERS
from .symbolic.engines import SolveResult as SolveResult
from .symbolic.engines import TopKResult as TopKResult
from .symbolic.engines import read_problem as read_problem
from .symbolic.engines import solve as solve
from .symbolic.engines import top_k as top_k

# missions (through their packages: the modules inside are being reorganised)
from .missions import MissionResult as MissionResult
from .missions import run_mission as run_mission
from .missions import Scenario as Scenario
from .missions import load_scenario as load_scenario

# data, errors
from .errors import FilterplanError as FilterplanError
from .errors import InputError as InputError
from .errors import NoPathError as NoPathError
from .resources import data_dir as data_dir
from .resources import domain_path as domain_path

__version__: str
