"""The simulated world a mission runs in: the truth about the uncertain regions, the true
travel times, what the rover senses while it drives and what a UAV survey reports.

A world is drawn from a seed (:meth:`World.sample`), always in the same order, so that every
strategy run with that seed meets the same world:

1. each uncertain region is blocked with its ``p_blocked`` (regions holding the rover's start or
   goal stay clear); a blocked region makes **its own cells** obstacles, nothing else;
2. one uniform draw per region decides whether a survey of it *misses* (reports a blocked
   region free): a UAV with ``miss_rate`` m misses where the draw is below m, so every survey of
   that region by that UAV, in every strategy, reports the same thing;
3. the travel-time noise: a mean-one lognormal factor per cell, ``exp(noise N(0,1) - noise²/2)``.

The true cost of a cell is its map cost times its factor (+inf when blocked); a step costs its
length times the mean of its two cells' true costs, as on any grid (so the oracle's optimum is
an ordinary shortest path on :attr:`World.truth`).

>>> import numpy as np
>>> from filterplan.maps.grid import CostGrid
>>> from filterplan.manager.regions import UncertainRegion
>>> grid = CostGrid(np.ones((5, 10)))
>>> w = World.sample(grid, [UncertainRegion(name="r", rect=(4, 0, 6, 5), p_blocked=1.0)], 0)
>>> w.blocked, bool(np.isinf(w.truth.cost[2, 4]))
({'r': True}, True)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from filterplan.errors import InputError
from filterplan.manager.regions import UncertainRegion
from filterplan.maps.grid import CostGrid

__all__ = ["World", "Drive", "drive", "sight_indices", "UavSpec", "flight_time"]

Cell = tuple[int, int]


@dataclass(frozen=True)
class UavSpec:
    """A UAV: start cell, flight speed (m/s), seconds over a region, how many seconds of flight
    and survey it has in all (``flight_budget``), and its chance to report a blocked region free
    (``miss_rate``)."""

    #: a cell; a UAV in flight carries on from where its last survey left it (between cells)
    start: tuple[float, float]
    speed: float
    survey_time: float = 5.0
    flight_budget: float = math.inf
    miss_rate: float = 0.0


def flight_time(a: tuple[float, float], b: tuple[float, float], resolution: float, speed: float):
    """Seconds of a straight flight between two cell positions."""
    return math.hypot(b[0] - a[0], b[1] - a[1]) * resolution / speed


@dataclass
class World:
    """The truth: blocked regions, survey misses and travel-time noise."""

    grid: CostGrid
    regions: list[UncertainRegion]
    blocked: dict[str, bool]
    noise: float = 0.0
    factor: np.ndarray | None = None
    seed: int | None = None
    #: region -> the uniform draw its surveys are judged by (miss when below the miss rate)
    miss_draw: dict[str, float] | None = None

    def __post_init__(self) -> None:
        self.regions = [UncertainRegion.of(r) for r in self.regions]
        names = {r.name for r in self.regions}
        if set(self.blocked) != names:
            raise InputError(
                f"world: blocked states given for {sorted(self.blocked)}, regions {sorted(names)}"
            )
        if self.miss_draw is None:
            self.miss_draw = dict.fromkeys(names, 1.0)  # never a miss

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
        """Draw the world of ``seed`` (see the module's docstring for the order of the draws)."""
        if not (isinstance(noise, int | float) and math.isfinite(noise) and noise >= 0):
            raise InputError(f"noise must be a number >= 0, got {noise!r}")
        specs = [UncertainRegion.of(r) for r in regions]
        rng = np.random.default_rng(seed)
        blocked = {}
        for r in specs:
            draw = bool(rng.random() < r.p_blocked)
            held = bool(len(protect)) and bool(r.contains(list(protect)).any())
            blocked[r.name] = draw and not held
        miss = {r.name: float(rng.random()) for r in specs}
        factor = None
        if noise > 0:
            # mean-one lognormal: the map's costs stay the expected travel times
            factor = np.exp(noise * rng.standard_normal(grid.shape) - 0.5 * noise**2)
        return cls(grid, specs, blocked, float(noise), factor, seed, miss)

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

    @cached_property
    def truth(self) -> CostGrid:
        """The true grid: map costs times the noise, blocked regions' cells +inf."""
        cost = self.grid.cost if self.factor is None else self.grid.cost * self.factor
        return self.grid.copy(cost=np.where(self.blocked_mask, np.inf, cost))

    def survey_report(self, region: str, miss_rate: float = 0.0) -> bool:
        """What a survey of ``region`` by a UAV with ``miss_rate`` reports: True = blocked."""
        assert self.miss_draw is not None
        return bool(self.blocked[region]) and not self.miss_draw[region] < miss_rate

    def step_times(self, cells: np.ndarray) -> np.ndarray:
        """True seconds of each step of a cell chain (its cells must not be blocked)."""
        from filterplan.navigation import step_costs

        return step_costs(self.truth, cells)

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
    #: (index of the cell it was sensed from, region, blocked), at the drive's last cell
    sensed: list[tuple[int, str, bool]]
    #: the region whose blockage the rest of the path would enter (the rover stopped short)
    obstructed_by: str | None
    #: whether the rover reached the last cell of the path it was given
    reached_end: bool = False

    @property
    def end_time(self) -> float:
        """When the drive ended, seconds."""
        return float(self.times[-1])


def sight_indices(world: World, cells: Any, sensing_range: float) -> dict[str, int]:
    """Region -> index of the first of ``cells`` from which a rover driving them sees it: within
    ``sensing_range`` metres, and always the next cell (what :func:`drive` stops at).

    >>> from filterplan.maps.grid import CostGrid
    >>> from filterplan.manager.regions import UncertainRegion
    >>> p = UncertainRegion(name="p", rect=(8, 0, 9, 4), p_blocked=0.5)
    >>> w = World(CostGrid(np.ones((5, 12))), [p], {"p": False})
    >>> sight_indices(w, [(x, 2) for x in range(12)], 2.0)
    {'p': 6}
    """
    arr = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    res = world.grid.resolution
    reach = max(float(sensing_range), 1.5 * res) / res  # cells; it always sees the next cell
    return sensing_index(world, arr, reach)


def sensing_index(world: World, arr: np.ndarray, reach_cells: float) -> dict[str, int]:
    """Region -> index of the first cell of ``arr`` from which it is within reach."""
    out = {}
    for r in world.regions:
        close = np.flatnonzero(r.distance(arr) <= reach_cells)
        if close.size:
            out[r.name] = int(close[0])
    return out


def _obstructions(world: World, arr: np.ndarray) -> dict[str, int]:
    """Blocked region -> index of the first step of ``arr`` it makes impossible: into one of its
    cells, or diagonally past one (no corner cutting)."""
    out: dict[str, int] = {}
    if len(arr) < 2:
        return out
    a, b = arr[:-1], arr[1:]
    for r in world.regions:
        if not world.blocked[r.name]:
            continue
        bad = r.contains(b)
        diag = (a[:, 0] != b[:, 0]) & (a[:, 1] != b[:, 1])
        corner = r.contains(np.stack([a[:, 0], b[:, 1]], axis=1)) | r.contains(
            np.stack([b[:, 0], a[:, 1]], axis=1)
        )
        k = np.flatnonzero(bad | (diag & corner))
        if k.size:
            out[r.name] = int(k[0])
    return out


def drive(
    world: World,
    cells: Any,
    t0: float,
    sensing_range: float,
    known: Mapping[str, bool] = {},
    *,
    stop_on_sensing: bool = True,
) -> Drive:
    """Drive along ``cells`` from time ``t0``.

    The rover sees a region (blocked or not) once it is within ``sensing_range`` metres of it
    (always at least the next cell). It stops at the first cell from which it sees a region it
    did not know (``known``: the regions it saw before), so that whoever drives it can decide
    again; with ``stop_on_sensing=False`` it only stops short of a blocked region the rest of
    the path enters. A path always ends before entering a blocked region.
    """
    arr = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    first = sight_indices(world, arr, sensing_range)
    stop, by = len(arr) - 1, None
    hits = _obstructions(world, arr)
    for name, i in sorted(first.items(), key=lambda kv: (kv[1], kv[0])):
        if i > stop:
            break
        if name in hits and hits[name] >= i:
            stop, by = i, name
            break
        if stop_on_sensing and name not in known:
            stop = i
            break
    sensed = sorted(
        (i, n, bool(world.blocked[n])) for n, i in first.items() if i == stop and n not in known
    )
    if not stop_on_sensing:
        sensed = sorted(
            (i, n, bool(world.blocked[n])) for n, i in first.items() if i <= stop and n not in known
        )
    part = arr[: stop + 1]
    dt = world.step_times(part)
    times = t0 + np.concatenate([[0.0], np.cumsum(dt)])
    dist = float(world.step_lengths(part).sum())
    return Drive(part, times, dist, sensed, by, reached_end=stop == len(arr) - 1 and by is None)
