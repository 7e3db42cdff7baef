"""Corridor plans: the planner, the plan model, routes, updates and geometry exports."""

from .geojson import plan_to_geojson as plan_to_geojson
from .model import FORMAT_VERSION as FORMAT_VERSION
from .model import CorridorPlan as CorridorPlan
from .model import read_plan as read_plan
from .nav2_route import export_geojson_file as export_geojson_file
from .nav2_route import plan_to_nav2_route as plan_to_nav2_route
from .parts import BACKWARD as BACKWARD
from .parts import FORWARD as FORWARD
from .parts import Connection as Connection
from .parts import Corridor as Corridor
from .parts import EndRegion as EndRegion
from .parts import MapInfo as MapInfo
from .parts import RouteChoiceInfo as RouteChoiceInfo
from .parts import Sequence as Sequence
from .plan import PlanningResult as PlanningResult
from .plan import PlanOptions as PlanOptions
from .plan import plan_corridors as plan_corridors
from .plan import plan_corridors_full as plan_corridors_full
from .plan import warm_up as warm_up
from .region import NavigationRegion as NavigationRegion
from .region import navigation_region as navigation_region
from .region import plan_region as plan_region
from .routes import sequence_route as sequence_route
from .routes import tube_mask as tube_mask
from .update import update_plan as update_plan
