"""The simulated world a mission runs in: the truth about the uncertain regions, travel times,
and what the rover senses while it drives.

The world holds the truth: which uncertain regions are blocked (their cells are obstacles) and,
optionally, a per-cell multiplicative noise on travel times. The rover drives cell paths and
senses a region when it comes within its sensing range; the UAVs fly straight.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from filterplan.errors import InputError
from filterplan.manager.regions import UncertainRegion
from filterplan.maps.grid import CostGrid

__all__ = ["World", "Drive", "drive", "UavSpec"]

Cell = tuple[int, int]


# -- the world --------------------------------------------------------------------------------
@dataclass
class World:
    """The truth the executor simulates: blocked regions and travel-time noise."""

    grid: CostGrid
    regions: list[UncertainRegion]
    blocked: dict[str, bool]
    noise: float = 0.0
    factor: np.ndarray | None = None
    seed: int | None = None

    @classmethod
    def sample(
        cls,
        grid: CostGrid,
        regions: Sequence[Any],
        seed: int = 0,
        *,
        noise: float = 0.0,
        protect: Sequence[Cell] = (),
    ) -> World:
        """Draw each region blocked with its p_blocked (``default_rng(seed)``, in order), then
        the noise field ``exp(noise * N(0, 1))`` per cell. Regions holding a ``protect`` cell
        (the rover's start and goal) stay clear."""
        if not (isinstance(noise, int | float) and math.isfinite(noise) and noise >= 0):
            raise InputError(f"noise must be a number >= 0, got {noise!r}")
        specs = [UncertainRegion.of(r) for r in regions]
        rng = np.random.default_rng(seed)
        blocked = {}
        for r in specs:
            draw = bool(rng.random() < r.p_blocked)
            x0, y0, x1, y1 = r.rect
            held = any(x0 <= x < x1 and y0 <= y < y1 for x, y in protect)
            blocked[r.name] = draw and not held
        factor = None
        if noise > 0:
            # mean-one lognormal: the map's costs stay the expected travel times
            factor = np.exp(noise * rng.standard_normal(grid.shape) - 0.5 * noise**2)
        return cls(grid, specs, blocked, float(noise), factor, seed)

    def region(self, name: str) -> UncertainRegion:
        """The uncertain region called ``name``."""
        for r in self.regions:
            if r.name == name:
                return r
        raise KeyError(name)

    def mask(self, names: Sequence[str]) -> np.ndarray:
        """The cells of the named regions."""
        m = np.zeros(self.grid.shape, dtype=bool)
        for n in names:
            m |= self.region(n).mask(self.grid.shape)
        return m

    @property
    def blocked_mask(self) -> np.ndarray:
        """The cells of every blocked region."""
        return self.mask([n for n, b in self.blocked.items() if b])

    def step_times(self, cells: np.ndarray) -> np.ndarray:
        """True seconds of each step of a cell chain (map cost x noise)."""
        from filterplan.navigation import step_costs

        base = step_costs(self.grid, cells)
        if self.factor is None or len(cells) < 2:
            return base
        f = self.factor[cells[:, 1], cells[:, 0]]
        return base * 0.5 * (f[:-1] + f[1:])

    def step_lengths(self, cells: np.ndarray) -> np.ndarray:
        """Metres of each step of a cell chain."""
        if len(cells) < 2:
            return np.zeros(0)
        d = np.abs(np.diff(cells, axis=0)).sum(axis=1)
        return np.where(d == 2, math.sqrt(2.0), 1.0) * self.grid.resolution


@dataclass
class Drive:
    """The part of a cell path the rover drove, with times and what it sensed on the way."""

    cells: np.ndarray
    times: np.ndarray
    distance: float
    #: (index of the cell it was sensed from, region, blocked)
    sensed: list[tuple[int, str, bool]]
    obstructed_by: str | None

    @property
    def end_time(self) -> float:
        """When the drive ended, seconds."""
        return float(self.times[-1])


def drive(
    world: World, cells: Any, t0: float, sensing_range: float, known: Mapping[str, bool] = {}
) -> Drive:
    """Drive along ``cells`` from time ``t0`` until the end or until a blocked region the rest
    of the path enters comes within sensing range (the rover stops where it saw it)."""
    arr = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    res = world.grid.resolution
    reach = max(float(sensing_range), 1.5 * res)  # it always sees the next cell
    seen: list[tuple[int, str, bool]] = []
    for r in world.regions:
        x0, y0, x1, y1 = r.rect
        dx = np.maximum(np.maximum(x0 - arr[:, 0], arr[:, 0] - (x1 - 1)), 0)
        dy = np.maximum(np.maximum(y0 - arr[:, 1], arr[:, 1] - (y1 - 1)), 0)
        close = np.flatnonzero(np.hypot(dx, dy) * res <= reach)
        if close.size:
            seen.append((int(close[0]), r.name, bool(world.blocked[r.name])))
    seen.sort()
    stop, by = len(arr) - 1, None
    for i, name, blocked in seen:
        if i > stop:
            break
        if not blocked:
            continue
        x0, y0, x1, y1 = world.region(name).rect
        rest = arr[i:]
        inside = (rest[:, 0] >= x0) & (rest[:, 0] < x1) & (rest[:, 1] >= y0) & (rest[:, 1] < y1)
        if inside.any():
            stop, by = i, name
            break
    sensed = [s for s in seen if s[0] <= stop and s[1] not in known]
    part = arr[: stop + 1]
    dt = world.step_times(part)
    times = t0 + np.concatenate([[0.0], np.cumsum(dt)])
    return Drive(part, times, float(world.step_lengths(part).sum()), sensed, by)


@dataclass(frozen=True)
class UavSpec:
    """A UAV: start cell, flight speed (m/s), seconds over a region."""

    start: Cell
    speed: float
    survey_time: float = 5.0
