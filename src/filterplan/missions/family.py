"""Missions nobody placed by hand: a family of worlds sampled from a spec file.

A family spec (YAML; ``domains/scenarios/families/default.yaml`` is the default; every field
below is required unless it has a default) gives the ranges; world ``i`` is drawn from
``numpy.random.default_rng([seed, i])`` in a fixed order, so a world depends on the spec and its
index only:

1. a map (``maps``, by weight): ``dfki`` (the shared DFKI track, 0.1 m/cell), a MovingAI map by
   name (shared data, 1 m/cell), or ``generated`` (``generate_terrain(400, 300, seed)``,
   0.5 m/cell); maps whose data is missing are left out (said in the run's notes);
2. a query: start and goal on passable cells at least ``min_distance`` x the map's diagonal
   apart (straight line), redrawn until the corridor planner finds a plan;
3. the margin (share of the optimum) — the corridor plan is made now, on the map;
4. ``count`` uncertain patches over the plan's near-optimal region: each centred on the optimal
   route with probability ``on_route`` (else anywhere in the region), a square whose half-side is
   ``size`` x the region's half-width there (so a patch can close a corridor or leave a way
   round), never holding the start or the goal; each blocked with its own ``p_blocked``;
5. one UAV at the rover's start: ``speed`` x the rover's mean speed on the optimal route,
   ``survey_time``, a ``flight_budget`` of ``budget`` x the optimal mission time (unlimited with
   probability ``unlimited``), ``miss_rate``;
6. the travel-time ``noise`` (lognormal sigma); the world's own seed.

>>> spec = load_family(DEFAULT_FAMILY)
>>> spec.name, spec.worlds, spec.patches.count
('default', 320, (1, 10))

World 0 of the default family is on the DFKI track: it needs the external data (without it,
world 0 is another world, drawn on the maps that are there):

>>> w = sample_world_of(spec, 0)  # doctest: +SKIP
>>> w.mission.name, len(w.mission.regions)  # doctest: +SKIP
('dfki-w0', 10)
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from filterplan.errors import InputError, NoPathError
from filterplan.manager.regions import UncertainRegion
from filterplan.manager.simulation import UavSpec
from filterplan.resources import domain_path

__all__ = ["FamilySpec", "SampledWorld", "load_family", "sample_world_of", "DEFAULT_FAMILY"]

#: the family the bench runs by default
DEFAULT_FAMILY = domain_path("scenarios", "families", "default.yaml")
_MAX_QUERIES = 60


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


def _range(value: Any) -> Any:
    ok = isinstance(value, list | tuple) and len(value) == 2
    ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    if not ok or not all(math.isfinite(v) for v in value) or value[0] > value[1]:
        raise ValueError(f"must be a range [low, high] of numbers with low <= high, got {value!r}")
    return (float(value[0]), float(value[1]))


class MapChoice(_Model):
    """One map of the family and how often it is drawn."""

    map: str = Field(description="dfki, generated, or a MovingAI map's name")
    weight: float = Field(default=1.0, gt=0)


class Patches(_Model):
    count: tuple[int, int] = Field(description="[low, high] patches per world")
    on_route: float = Field(ge=0, le=1)
    size: tuple[float, float]
    p_blocked: tuple[float, float]

    @field_validator("count", mode="before")
    @classmethod
    def _count(cls, v: Any) -> Any:
        lo, hi = _range(v)
        if not (lo.is_integer() and hi.is_integer() and lo >= 1):
            raise ValueError(f"must be a range of whole numbers >= 1, got {v!r}")
        return (int(lo), int(hi))

    @field_validator("size", "p_blocked", mode="before")
    @classmethod
    def _ranges(cls, v: Any) -> Any:
        return _range(v)

    @field_validator("size")
    @classmethod
    def _positive(cls, v: tuple[float, float]) -> tuple[float, float]:
        if v[0] <= 0:
            raise ValueError(f"must be > 0, got {list(v)}")
        return v

    @field_validator("p_blocked")
    @classmethod
    def _prob(cls, v: tuple[float, float]) -> tuple[float, float]:
        if v[0] < 0 or v[1] > 1:
            raise ValueError(f"must lie in [0, 1], got {list(v)}")
        return v


class Uavs(_Model):
    speed: tuple[float, float] = Field(description="x the rover's mean speed")
    survey_time: tuple[float, float]
    budget: tuple[float, float] = Field(description="x the optimal mission time")
    unlimited: float = Field(ge=0, le=1)
    miss_rate: tuple[float, float]

    @field_validator("speed", "survey_time", "budget", "miss_rate", mode="before")
    @classmethod
    def _ranges(cls, v: Any) -> Any:
        return _range(v)

    @field_validator("speed", "budget")
    @classmethod
    def _positive(cls, v: tuple[float, float]) -> tuple[float, float]:
        if v[0] <= 0:
            raise ValueError(f"must be > 0, got {list(v)}")
        return v

    @field_validator("survey_time")
    @classmethod
    def _non_negative(cls, v: tuple[float, float]) -> tuple[float, float]:
        if v[0] < 0:
            raise ValueError(f"must be >= 0, got {list(v)}")
        return v

    @field_validator("miss_rate")
    @classmethod
    def _prob(cls, v: tuple[float, float]) -> tuple[float, float]:
        if v[0] < 0 or v[1] > 1:
            raise ValueError(f"must lie in [0, 1], got {list(v)}")
        return v


class FamilySpec(_Model):
    """The ranges a family of missions is drawn from (see the module's docstring)."""

    name: str = Field(min_length=1)
    description: str = ""
    worlds: int = Field(ge=1)
    seed: int = Field(ge=0)
    maps: list[MapChoice] = Field(min_length=1)
    min_distance: float = Field(gt=0, lt=1)
    margin: tuple[float, float]
    patches: Patches
    uavs: Uavs
    noise: tuple[float, float]
    sensing_range: float = Field(default=2.0, ge=0)
    control: bool = Field(default=True, description="also run with nothing uncertain")

    @field_validator("margin", "noise", mode="before")
    @classmethod
    def _ranges(cls, v: Any) -> Any:
        return _range(v)

    @field_validator("margin")
    @classmethod
    def _margin(cls, v: tuple[float, float]) -> tuple[float, float]:
        if v[0] <= 0:
            raise ValueError(f"must be > 0 (a share of the optimum), got {list(v)}")
        return v

    @field_validator("noise")
    @classmethod
    def _noise(cls, v: tuple[float, float]) -> tuple[float, float]:
        if v[0] < 0:
            raise ValueError(f"must be >= 0, got {list(v)}")
        return v


def load_family(path: str | os.PathLike[str]) -> FamilySpec:
    """Read and validate a family spec; InputError with one line naming the field if bad."""
    from filterplan.files import load_yaml
    from filterplan.missions.scenario import pydantic_error_line

    p = Path(path)
    # size, nesting and alias expansion bounded, as for scenarios: a hostile spec is one line
    data = load_yaml(p, "family spec")
    if not isinstance(data, dict):
        raise InputError(f"{p.name}: a family spec must be a mapping of fields")
    try:
        spec = FamilySpec.model_validate(data)
    except ValidationError as exc:
        raise InputError(pydantic_error_line(exc, p.name)) from None
    for m in spec.maps:
        if m.map not in ("dfki", "generated") and not m.map.replace("-", "").isalnum():
            raise InputError(f"{p.name}: maps: {m.map!r} is not a map name")
    return spec


@lru_cache(maxsize=6)
def _map(name: str, seed: int = 0) -> Any:
    """A family's map by name (cached per process)."""
    if name == "generated":
        from filterplan.maps.generate import generate_terrain

        return generate_terrain(400, 300, seed)
    from filterplan.bench.experiments import load_grid

    return load_grid(name)


def available_maps(spec: FamilySpec) -> list[MapChoice]:
    """The spec's maps whose data is here (the shared data may be missing)."""
    out = []
    for m in spec.maps:
        if m.map == "generated":
            out.append(m)
            continue
        try:
            _map(m.map)
        except InputError:
            continue
        out.append(m)
    return out


@dataclass
class SampledWorld:
    """One world of a family: the mission, its plan, the world's seed and what was drawn."""

    index: int
    mission: Any  # filterplan.missions.run.Mission
    plan: Any  # the PlanningResult the patches were placed on
    world_seed: int
    noise: float
    features: dict[str, Any] = field(default_factory=dict)


def _query(grid: Any, rng: np.random.Generator, min_distance: float):
    free = np.argwhere(np.isfinite(grid.cost))
    diag = math.hypot(grid.width, grid.height)
    for _ in range(200):
        a, b = free[rng.integers(len(free))], free[rng.integers(len(free))]
        if math.hypot(*(a - b)) >= min_distance * diag:
            return (int(a[1]), int(a[0])), (int(b[1]), int(b[0]))
    raise InputError("no start and goal far enough apart on this map")  # pragma: no cover


def _patches(spec: FamilySpec, plan: Any, route: np.ndarray, rng, start, goal, shape):
    from scipy import ndimage

    region = plan.region_mask()
    half_width = ndimage.distance_transform_edt(region)
    inside = np.argwhere(region)
    n = int(rng.integers(spec.patches.count[0], spec.patches.count[1] + 1))
    out, on_route = [], 0
    for k in range(n):
        for _ in range(50):
            on = bool(rng.random() < spec.patches.on_route)
            cx, cy = (
                route[rng.integers(len(route))] if on else inside[rng.integers(len(inside))][::-1]
            )
            half = max(1, int(round(rng.uniform(*spec.patches.size) * half_width[cy, cx])))
            rect = (
                max(0, int(cx) - half),
                max(0, int(cy) - half),
                min(shape[1], int(cx) + half + 1),
                min(shape[0], int(cy) + half + 1),
            )
            r = UncertainRegion(
                name=f"p{k}", rect=rect, p_blocked=float(rng.uniform(*spec.patches.p_blocked))
            )
            if not r.contains([start, goal]).any():
                out.append(r)
                on_route += int(on)
                break
    return out, on_route


def sample_world_of(spec: FamilySpec, index: int) -> SampledWorld:
    """World ``index`` of the family (see the module's docstring for the draws)."""
    from filterplan.corridors.plan import plan_corridors_full
    from filterplan.missions.run import Mission

    maps = available_maps(spec)
    if not maps:
        raise InputError("none of the family's maps is available here")
    rng = np.random.default_rng([spec.seed, index])
    w = np.array([m.weight for m in maps])
    choice = maps[int(rng.choice(len(maps), p=w / w.sum()))].map
    gen_seed = int(rng.integers(2**31))
    grid = _map(choice, gen_seed if choice == "generated" else 0)
    margin = float(rng.uniform(*spec.margin))
    attempt = 0
    for attempt in range(_MAX_QUERIES):  # noqa: B007 - the count is reported
        start, goal = _query(grid, rng, spec.min_distance)
        try:
            result = plan_corridors_full(grid, start, goal, f"{100 * margin:.2f}%")
        except (NoPathError, InputError):
            continue
        break
    else:
        raise InputError(f"world {index}: no query with a corridor plan on {choice}")
    plan = result.plan
    best = plan.best()
    assert best is not None  # plan_corridors_full found a plan: it has a sequence
    # the tube route, as when the spec was committed: a world's patches stay where they were
    route = np.asarray(plan.route(best, grid, by="cuts").cells, dtype=np.int64)
    regions, on_route = _patches(spec, plan, route, rng, start, goal, grid.shape)
    steps = np.abs(np.diff(route, axis=0)).sum(axis=1)
    length = float(np.where(steps == 2, math.sqrt(2), 1.0).sum() * grid.resolution)
    speed = length / plan.optimal_cost if plan.optimal_cost > 0 else 1.0
    u = spec.uavs
    speed_x = float(rng.uniform(*u.speed))
    survey = float(rng.uniform(*u.survey_time))
    unlimited = bool(rng.random() < u.unlimited)
    budget_x = float(rng.uniform(*u.budget))
    budget = math.inf if unlimited else budget_x * plan.optimal_cost
    miss = float(rng.uniform(*u.miss_rate))
    noise = float(rng.uniform(*spec.noise))
    world_seed = int(rng.integers(2**31))
    unknown = grid.unknown_mask.copy()
    for r in regions:
        unknown |= r.mask(grid.shape)
    mission = Mission(
        f"{choice}-w{index}",
        grid.copy(unknown=unknown),
        start,
        goal,
        regions,
        {"uav": UavSpec(start, speed_x * speed, survey, budget, miss)},
        f"{100 * margin:.2f}%",
        spec.sensing_range,
        "rover",
    )
    feats = {
        "world": index,
        "map": choice,
        "margin": margin,
        "optimal": float(plan.optimal_cost),
        "sequences": int(plan.num_sequences),
        "patches": len(regions),
        "on_route": on_route,
        "p_mean": float(np.mean([r.p_blocked for r in regions])) if regions else 0.0,
        "uav_speed": speed_x,
        "survey_time": survey,
        "budget": math.inf if unlimited else budget_x,
        "miss_rate": miss,
        "noise": noise,
        "queries": attempt + 1,
    }
    return SampledWorld(index, mission, result, world_seed, noise, feats)
