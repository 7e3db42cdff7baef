"""Mission scenarios: a map, robots, the rover's goal and regions of unknown traversability.

A scenario is a YAML file (see ``docs/missions.md``); paths in it are relative to the file.
Cells are (x, y) = (column, row), origin top-left; rects are half-open ``[x0, y0, x1, y1)``.
"""

from __future__ import annotations

import math
import os
import re
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    field_validator,
    model_validator,
)

from filterplan.errors import InputError
from filterplan.manager.regions import NAME_PATTERN, UncertainRegion, int_list

if TYPE_CHECKING:  # pragma: no cover
    from filterplan.corridors.model import CorridorPlan
    from filterplan.corridors.plan import PlanningResult
    from filterplan.maps.grid import CostGrid

__all__ = [
    "Robot",
    "Goal",
    "UncertainRegion",
    "Scenario",
    "load_scenario",
    "corridor_cells",
    "uncertain_corridors",
    "pydantic_error_line",
    "crossroads_raster",
    "CROSSROADS_CLASSES",
    "DEFAULT_SENSING_RANGE",
    "DEFAULT_SURVEY_TIME",
]

#: Metres within which a rover sees whether the terrain ahead is traversable.
DEFAULT_SENSING_RANGE = 2.0
#: Seconds a UAV spends over a region to survey it, flight excluded.
DEFAULT_SURVEY_TIME = 5.0

_NAME = NAME_PATTERN
Cell = tuple[int, int]


def pydantic_error_line(exc: ValidationError, source: str) -> str:
    """One line naming the first invalid field, e.g. ``s.yaml: robots.uav.speed: must be > 0``."""
    err = exc.errors()[0]
    loc = ".".join(str(p) for p in err["loc"])
    kind = err["type"]
    ctx = err.get("ctx") or {}
    value = err.get("input")
    if kind == "missing":
        msg = "is required"
    elif kind == "extra_forbidden":
        msg = "is not a known field"
    elif kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op, key = {
            "greater_than": (">", "gt"),
            "greater_than_equal": (">=", "ge"),
            "less_than": ("<", "lt"),
            "less_than_equal": ("<=", "le"),
        }[kind]
        limit = ctx.get(key)
        shown = f"{limit:g}" if isinstance(limit, int | float) else str(limit)
        msg = f"must be {op} {shown}, got {value!r}"
    elif kind == "literal_error":
        msg = f"must be {ctx.get('expected')}, got {value!r}"
    elif kind == "value_error":
        msg = str(ctx.get("error", err["msg"]))
    else:
        text = err["msg"]
        msg = f"{text[:1].lower()}{text[1:]}, got {value!r}"
    return f"{source}: {loc}: {msg}" if loc else f"{source}: {msg}"


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Robot(_Model):
    """A robot of the mission: a ``rover`` drives on the terrain, a ``uav`` flies straight."""

    kind: Literal["rover", "uav"]
    start: Cell = Field(description="start cell (x, y)")
    speed: float | None = Field(
        default=None, gt=0, description="uav only, required: flight speed, m/s"
    )
    survey_time: float = Field(
        default=DEFAULT_SURVEY_TIME, ge=0, description="uav only: seconds over a region"
    )
    sensing_range: float = Field(
        default=DEFAULT_SENSING_RANGE, ge=0, description="rover only: metres it sees ahead"
    )
    flight_budget: float | None = Field(
        default=None,
        gt=0,
        description="uav only: seconds of flight and survey in all (default unlimited)",
    )
    miss_rate: float = Field(
        default=0.0,
        ge=0,
        le=1,
        description="uav only: chance that a survey of a blocked region reports it free",
    )

    @field_validator("start", mode="before")
    @classmethod
    def _cell(cls, value: Any) -> Any:
        return int_list(value, 2, "[x, y] (two integers, a cell)")

    @model_validator(mode="after")
    def _fields_of_kind(self) -> Robot:
        given = self.model_fields_set
        if self.kind == "uav":
            if self.speed is None:
                raise ValueError("a uav needs speed (m/s)")
            if "sensing_range" in given:
                raise ValueError("sensing_range applies to rovers only")
            if self.flight_budget is not None and not math.isfinite(self.flight_budget):
                raise ValueError(
                    "flight_budget must be a finite number of seconds (leave it "
                    "out for an unlimited budget)"
                )
        else:
            if "speed" in given:
                raise ValueError("speed applies to uavs only (a rover's speed is the terrain's)")
            for name in ("survey_time", "flight_budget", "miss_rate"):
                if name in given:
                    raise ValueError(f"{name} applies to uavs only")
        return self


class Goal(_Model):
    """Where a rover has to go."""

    robot: str = Field(description="name of a rover in robots")
    at: Cell = Field(description="goal cell (x, y)")

    @field_validator("at", mode="before")
    @classmethod
    def _cell(cls, value: Any) -> Any:
        return int_list(value, 2, "[x, y] (two integers, a cell)")


class Scenario(_Model):
    """A mission: map, robots, the rover's goal and the uncertain regions.

    Build with :func:`load_scenario` (which also checks every cell against the map) or
    :meth:`from_dict`; paths are resolved against :attr:`base_dir`. A frozen pydantic model
    (unknown fields are refused); the file format is in ``docs/missions.md``.

    Attributes
    ----------
    name, description : str
        What the mission is called, and a line about it.
    map, classes, resolution
        The map file, its class table (class rasters) and metres per cell, as in the file.
    margin : str or float
        The corridor margin: seconds or ``"N%"`` of the optimum.
    robots : dict of str to Robot
        The robots by name: one rover (the one in ``goal``) and UAVs.
    goal : Goal
        Which rover goes where.
    uncertain : list of UncertainRegion
        The regions of unknown traversability, with their chance of being blocked.

    Examples
    --------
    A scenario from parsed YAML, checked against its map (:meth:`check`); a bad field is one
    line naming it:

    >>> from filterplan import Scenario
    >>> from filterplan.files import load_yaml
    >>> from filterplan.resources import domain_path
    >>> path = domain_path("scenarios", "crossroads.yaml")
    >>> data = load_yaml(path, "scenario")
    >>> data["uncertain"][0]["p_blocked"] = 0.9
    >>> sc = Scenario.from_dict(data, base_dir=path.parent).check()
    >>> sc.rover_name, sc.rover.start, list(sc.uavs), sc.uncertain[0].p_blocked
    ('rover', (8, 50), ['uav'], 0.9)
    >>> Scenario.from_dict({**data, "margin": "lots"}, source="crossroads.yaml")
    Traceback (most recent call last):
    ...
    filterplan.errors.InputError: crossroads.yaml: margin: margin 'lots' does not parse: ...
    """

    name: str = Field(min_length=1)
    description: str = ""
    map: str = Field(
        description="map file, relative to the scenario file, or data:<path> in the external "
        "data folder ($FILTERPLAN_DATA, else ../shared/data)"
    )
    classes: str | None = Field(default=None, description="class table for class rasters")
    resolution: float | None = Field(default=None, gt=0, description="metres per cell")
    margin: str | float = Field(default="10%", description="corridor margin: seconds or 'N%'")
    robots: dict[str, Robot] = Field(min_length=1)
    goal: Goal
    uncertain: list[UncertainRegion] = Field(default_factory=list)

    _base_dir: Path = PrivateAttr(default_factory=Path.cwd)
    _source: str = PrivateAttr(default="scenario")
    _grid: Any = PrivateAttr(default=None)

    @field_validator("margin")
    @classmethod
    def _margin(cls, value: str | float) -> str | float:
        from filterplan.corridors.region import parse_margin

        try:
            parse_margin(value)
        except InputError as exc:
            raise ValueError(str(exc)) from None
        return value

    @field_validator("robots")
    @classmethod
    def _robot_names(cls, robots: dict[str, Robot]) -> dict[str, Robot]:
        for name in robots:
            if not re.match(_NAME, name):
                raise ValueError(f"robot name {name!r} must be a letter then letters, digits, _ -")
        return robots

    @model_validator(mode="after")
    def _consistent(self) -> Scenario:
        robot = self.robots.get(self.goal.robot)
        if robot is None:
            raise ValueError(
                f"goal.robot {self.goal.robot!r} is not one of the robots "
                f"({', '.join(sorted(self.robots))})"
            )
        if robot.kind != "rover":
            raise ValueError(f"goal.robot {self.goal.robot!r} is a {robot.kind}, not a rover")
        # planners see '-' as '_' (and PDDL ignores case): such names must stay distinct
        seen: dict[str, str] = {}
        for region in self.uncertain:
            key = region.name.replace("-", "_").lower()
            if key in seen:
                if seen[key] == region.name:
                    raise ValueError(f"uncertain region name {region.name!r} is used twice")
                raise ValueError(
                    f"uncertain region names {seen[key]!r} and {region.name!r} are too alike "
                    "(they differ only in case or '-' / '_')"
                )
            seen[key] = region.name
        robots: dict[str, str] = {}
        for name in self.robots:
            key = name.replace("-", "_").lower()
            if key in robots:
                raise ValueError(
                    f"robot names {robots[key]!r} and {name!r} are too alike "
                    "(they differ only in case or '-' / '_')"
                )
            robots[key] = name
        return self

    # -- construction -----------------------------------------------------------------------
    @classmethod
    def from_dict(
        cls, data: Any, *, base_dir: str | os.PathLike[str] = ".", source: str = "scenario"
    ) -> Scenario:
        """Validate a parsed scenario (no map checks); InputError with one line if bad."""
        if not isinstance(data, dict):
            raise InputError(f"{source}: a scenario must be a mapping of fields")
        try:
            sc = cls.model_validate(data)
        except ValidationError as exc:
            raise InputError(pydantic_error_line(exc, source)) from None
        sc._base_dir = Path(base_dir).resolve()
        sc._source = source
        return sc

    def to_dict(self) -> dict[str, Any]:
        """The fields as given (defaults left out), ready for YAML or :meth:`from_dict`."""
        return self.model_dump(mode="json", exclude_unset=True)

    def derive(self, **changes: Any) -> Scenario:
        """A validated copy with some top-level fields replaced (same base directory and map).

        ``robots`` entries may be partial: ``derive(robots={"uav": {"speed": 1.0}})`` changes
        only that UAV's speed.
        """
        data = self.to_dict()
        robots = changes.pop("robots", None)
        if robots is not None:
            merged = dict(data["robots"])
            for name, fields in robots.items():
                merged[name] = {**merged.get(name, {}), **fields}
            data["robots"] = merged
        data.update(changes)
        sc = Scenario.from_dict(data, base_dir=self._base_dir, source=self._source)
        if data.get("map") == self.map and data.get("resolution") == self.resolution:
            sc._grid = self._grid
        return sc.check()

    # -- files ------------------------------------------------------------------------------
    @property
    def base_dir(self) -> Path:
        """The directory relative paths are resolved against (the scenario file's)."""
        return self._base_dir

    @property
    def map_path(self) -> Path:
        from filterplan.files import locate_data_path

        # relative to the scenario file, or data:<path> in the external data folder
        return locate_data_path(self.map, self._base_dir / self._source, "map").resolve()

    @property
    def classes_path(self) -> Path | None:
        from filterplan.files import locate_data_path

        if self.classes is None:
            return None
        return locate_data_path(self.classes, self._base_dir / self._source, "classes").resolve()

    def _map_grid(self) -> CostGrid:
        if self._grid is None:
            from filterplan.files import referenced, resolve_data_path
            from filterplan.maps.io import MAP_SUFFIXES, load_map

            src = self._source
            # relative to the scenario, a map or table suffix, a regular file; what they hold
            # is never quoted in an error (a scenario must not be a way to read other files)
            here = self._base_dir / src
            map_path = resolve_data_path(self.map, here, "map", MAP_SUFFIXES, "map")
            classes = None
            if self.classes is not None:
                classes = resolve_data_path(self.classes, here, "classes", (".txt",), "class table")
            try:
                with referenced(f"{src}: map"):
                    grid = load_map(map_path, classes=classes, resolution=self.resolution)
            except InputError as exc:
                raise InputError(f"{src}: map: {exc}") from None
            self._grid = grid
        return self._grid

    def load_grid(self) -> CostGrid:
        """The map with every uncertain rect added to the unknown mask (costs kept)."""
        grid = self._map_grid()
        unknown = grid.unknown_mask.copy()
        for region in self.uncertain:
            unknown |= region.mask(grid.shape)
        return grid.copy(unknown=unknown)

    def check(self) -> Scenario:
        """Check starts, goal and rects against the map; InputError naming the field if bad."""
        grid = self._map_grid()
        src = self._source
        for name, robot in self.robots.items():
            x, y = robot.start
            if not grid.in_bounds((x, y)):
                raise InputError(
                    f"{src}: robots.{name}.start: ({x}, {y}) is outside the map "
                    f"(width {grid.width}, height {grid.height})"
                )
            # a uav flies over obstacles, so only a rover may not start in one
            if robot.kind == "rover" and not grid.is_passable((x, y)):
                raise InputError(f"{src}: robots.{name}.start: ({x}, {y}) is inside an obstacle")
        x, y = self.goal.at
        if not grid.in_bounds((x, y)):
            raise InputError(
                f"{src}: goal.at: ({x}, {y}) is outside the map "
                f"(width {grid.width}, height {grid.height})"
            )
        if not grid.is_passable((x, y)):
            raise InputError(f"{src}: goal.at: ({x}, {y}) is inside an obstacle")
        for k, region in enumerate(self.uncertain):
            x0, y0, x1, y1 = region.rect
            if x0 < 0 or y0 < 0 or x1 > grid.width or y1 > grid.height:
                raise InputError(
                    f"{src}: uncertain.{k}.rect: {list(region.rect)} is outside the map "
                    f"(width {grid.width}, height {grid.height})"
                )
        return self

    # -- views ------------------------------------------------------------------------------
    @property
    def rover_name(self) -> str:
        """The robot that has to reach the goal."""
        return self.goal.robot

    @property
    def rover(self) -> Robot:
        return self.robots[self.goal.robot]

    @property
    def uavs(self) -> dict[str, Robot]:
        """The UAVs by name, in file order."""
        return {n: r for n, r in self.robots.items() if r.kind == "uav"}

    def uav_specs(self) -> dict[str, Any]:
        """The UAVs as the simulator and the planners see them (``UavSpec`` by name)."""
        from filterplan.manager.simulation import UavSpec

        out = {}
        for n, r in self.uavs.items():
            assert r.speed is not None  # validated for uavs
            budget = math.inf if r.flight_budget is None else float(r.flight_budget)
            out[n] = UavSpec(
                r.start, float(r.speed), float(r.survey_time), budget, float(r.miss_rate)
            )
        return out

    @cached_property
    def region(self) -> dict[str, UncertainRegion]:
        """Uncertain regions by name."""
        return {r.name: r for r in self.uncertain}

    def region_world_centre(self, name: str) -> tuple[float, float]:
        """World position (metres) of an uncertain region's centre."""
        grid = self._map_grid()
        wx, wy = grid.cell_to_world(self.region[name].centre).tolist()
        return float(wx), float(wy)

    def start_world(self, robot: str) -> tuple[float, float]:
        """World position (metres) of a robot's start cell."""
        wx, wy = self._map_grid().cell_to_world(self.robots[robot].start).tolist()
        return float(wx), float(wy)

    def flight_time(self, uav: str, region: str) -> float:
        """Seconds a UAV needs to fly straight from its start to a region's centre."""
        sx, sy = self.start_world(uav)
        cx, cy = self.region_world_centre(region)
        speed = self.robots[uav].speed
        assert speed is not None  # validated for uavs
        return math.hypot(cx - sx, cy - sy) / speed

    def plan(self, margin: str | float | None = None, **options: Any) -> PlanningResult:
        """The rover's corridor plan from its start to the goal (``plan_corridors_full``)."""
        from filterplan.corridors.plan import plan_corridors_full

        return plan_corridors_full(
            self.load_grid(),
            self.rover.start,
            self.goal.at,
            self.margin if margin is None else margin,
            **options,
        )


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read and check a scenario YAML file (map loaded, every cell checked against it).

    Parameters
    ----------
    path : str or os.PathLike
        The scenario file (format in ``docs/missions.md``); the paths in it are relative to it.

    Returns
    -------
    Scenario
        The scenario, its map and every cell and rect checked.

    Raises
    ------
    InputError
        One line naming the file and the field: a missing or hostile file (size, nesting and
        YAML aliases are bounded), an invalid field, a cell off the map or in an obstacle.

    Examples
    --------
    >>> from filterplan import load_scenario
    >>> from filterplan.resources import domain_path
    >>> sc = load_scenario(domain_path("scenarios", "crossroads.yaml"))
    >>> sc.name, sc.goal.at, [(r.name, r.p_blocked) for r in sc.uncertain]
    ('crossroads', (151, 50), [('north-channel', 0.3)])
    >>> sc.load_grid().shape
    (100, 160)
    """
    from filterplan.files import load_yaml

    p = Path(path)
    # size, nesting and alias expansion bounded: a 700-byte "billion laughs" once ran for minutes
    data = load_yaml(p, "scenario")
    return Scenario.from_dict(data, base_dir=p.parent, source=p.name).check()


def corridor_cells(plan: CorridorPlan) -> np.ndarray:
    """(H, W) int: index into ``plan.corridors`` of the nearest median cell, -1 outside the region.

    For a plan read from JSON; the planner's own ``PlanningResult.corridor_of_cell`` (built from
    the skeleton, which the plan does not store) may differ near end regions: prefer it.
    """
    return plan.corridor_partition()


def uncertain_corridors(
    scenario: Scenario, plan: CorridorPlan | PlanningResult
) -> dict[str, list[str]]:
    """Uncertain region name -> ids of the corridors whose cells intersect its rect.

    Regions no corridor touches map to an empty list.
    """
    from filterplan.corridors.plan import PlanningResult

    if isinstance(plan, PlanningResult):
        cplan, of_cell = plan.plan, plan.corridor_of_cell
    else:
        cplan, of_cell = plan, corridor_cells(plan)
    out: dict[str, list[str]] = {}
    for region in scenario.uncertain:
        x0, y0, x1, y1 = region.rect
        hit = np.unique(of_cell[y0:y1, x0:x1])
        out[region.name] = [cplan.corridors[int(k)].id for k in hit if k >= 0]
    return out


# -- the crossroads map ---------------------------------------------------------------------
#: Class table of the crossroads map (``greyscale class max_speed name``).
CROSSROADS_CLASSES = (
    "# greyscale class max_speed name\n170 1 1.0 grass\n140 2 0.8 rough\n35 3 0 rock\n"
)


def crossroads_raster() -> np.ndarray:
    """The crossroads class raster (uint8, 160 x 100 cells, meant for 0.5 m/cell).

    A rock block lies between start (8, 50) and goal (151, 50); two channels go round it, the
    northern one on grass, the southern one on rough ground, so the south is about 15 % slower
    (a 20 % margin keeps both routes).
    """
    img = np.full((100, 160), 35, dtype=np.uint8)
    img[8:92, 0:16] = 170
    img[8:92, 144:160] = 170
    img[8:20, :] = 170
    img[80:92, 16:144] = 140
    return img
