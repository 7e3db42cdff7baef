"""`CostGrid`: the terrain model every stage reads.

Costs are travel time: a cell's cost is seconds per metre (1 / max speed); +inf marks an obstacle.
Cells are addressed ``(x, y)`` = (column, row) with the origin at the top-left cell, as in MovingAI
maps and images; arrays are indexed ``[y, x]``.

World coordinates follow the ROS map convention: ``origin`` is the world position (metres) of the
*lower-left* corner of the map, x grows with the column and y grows *upwards* (so with decreasing
row); ``yaw`` (radians, counter-clockwise) turns the map about that corner, as the third value of
a ROS map's ``origin`` does. A cell's world position is its centre. ``crs`` names the coordinate
reference system of world coordinates (e.g. ``"EPSG:32632"`` from a GeoTIFF), None for a local
frame.

>>> g = CostGrid([[1.0, 1.0], [1.0, 1.0]], resolution=0.5, origin=(10.0, 20.0))
>>> g.cell_to_world((0, 1)).tolist()
[10.25, 20.25]
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from filterplan.errors import InputError
from filterplan.limits import (
    DEFAULT_MAX_CELLS,
    MAX_COORDINATE,
    MAX_COST,
    MAX_RESOLUTION,
    MIN_RESOLUTION,
    check_cells,
    integer,
    number,
)

__all__ = ["CostGrid", "TerrainClass", "ClassTable", "DEFAULT_MAX_CELLS", "parse_cell"]


class TerrainClass(BaseModel):
    """One row of a class table: ``greyscale class max_speed name``.

    Examples
    --------
    >>> from filterplan.maps import TerrainClass
    >>> TerrainClass(greyscale=170, id=3, max_speed=1.0, name="grass").name
    'grass'
    """

    model_config = ConfigDict(frozen=True)

    greyscale: int = Field(ge=0, le=65535)
    id: int = Field(ge=0)
    max_speed: float = Field(ge=0, description="metres per second; 0 = obstacle")
    name: str

    @property
    def is_obstacle(self) -> bool:
        return self.max_speed == 0

    @property
    def is_unknown(self) -> bool:
        return self.name.lower() == "unknown"


class ClassTable(BaseModel):
    """The terrain classes of a class raster, looked up by class id or greyscale value.

    Examples
    --------
    >>> from filterplan.maps import ClassTable, TerrainClass
    >>> table = ClassTable(classes=[TerrainClass(greyscale=170, id=3, max_speed=1.0, name="grass")])
    >>> table.by_greyscale(170).max_speed
    1.0
    """

    model_config = ConfigDict(frozen=True)

    classes: list[TerrainClass]

    def by_greyscale(self, value: int) -> TerrainClass:
        """The class of a raster value (greyscale values are unique; class ids need not be)."""
        for c in self.classes:
            if c.greyscale == value:
                return c
        raise KeyError(value)

    def names(self) -> dict[int, str]:
        """greyscale value -> class name."""
        return {c.greyscale: c.name for c in self.classes}


def parse_cell(value: Any, name: str = "cell") -> tuple[int, int]:
    """Parse ``"X,Y"``, ``(x, y)`` or ``[x, y]`` into an integer cell; InputError otherwise."""
    if isinstance(value, str):
        parts = value.replace(" ", "").split(",")
        if len(parts) != 2:
            raise InputError(f"{name} must be X,Y (two integers), got {value!r}")
        try:
            return int(parts[0]), int(parts[1])
        except ValueError:
            raise InputError(f"{name} must be X,Y (two integers), got {value!r}") from None
    if isinstance(value, np.ndarray) and value.shape == (2,):
        value = value.tolist()
    if isinstance(value, Sequence) and len(value) == 2:
        try:
            # bools are not coordinates: (True, 50) is a mistake, not (1, 50)
            x, y = (integer(v, name) for v in value)
            return x, y
        except InputError:
            pass
    raise InputError(f"{name} must be a pair of integers (x, y), got {_short(value)}")


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else f"{text[:57]}..."


def _numeric(value: Any, what: str) -> np.ndarray:
    """A float64 copy of a real-valued array; InputError for strings, objects, complex."""
    if isinstance(value, str | bytes) or value is None:
        raise InputError(f"{what} must be a 2-D array of numbers, got {type(value).__name__}")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):  # ragged nested lists
        raise InputError(f"{what} must be a 2-D array of numbers (rows of one length)") from None
    if arr.dtype.kind not in "uif":
        raise InputError(f"{what} must hold real numbers, got dtype {arr.dtype}")
    return np.array(arr, dtype=np.float64, copy=True)


def _cost_array(cost: Any, max_cells: int) -> np.ndarray:
    if isinstance(cost, np.ndarray) and cost.ndim == 2:
        check_cells(cost.size, max_cells, "cost grid")  # before the float64 copy is made
    arr = _numeric(cost, "cost grid")
    if arr.ndim != 2 or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise InputError(f"cost grid must be a non-empty 2-D array, got shape {arr.shape}")
    check_cells(arr.size, max_cells, "cost grid")
    return arr


def _check_cost_range(arr: np.ndarray, what: str) -> None:
    """Finite costs at most MAX_COST s/m: path sums stay far inside the float range, so none
    overflows to +inf and reads as "no path". (Tiny costs are valid for navigation; a corridor
    plan refuses an optimum below its finest unit, limits.check_plan_range.)"""
    high = np.isfinite(arr) & (arr > MAX_COST)
    if high.any():
        y, x = np.argwhere(high)[0]
        raise InputError(
            f"{what} has cost {float(arr[y, x])!r} s/m at cell ({x}, {y}); passable costs "
            f"must be <= {MAX_COST:g} s/m (use +inf for an obstacle)"
        )


class CostGrid:
    """A terrain cost grid: seconds per metre per cell, +inf = obstacle.

    ``CostGrid(array)`` builds one from a float array. Optional layers: an obstacle mask (ORed
    into the costs), an unknown mask with the prior cost used for unknown cells, a per-cell cost
    standard deviation and, for maps made from terrain classes, the class raster (the raw
    greyscale value of every cell) and its table.

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.maps import CostGrid
    >>> grid = CostGrid(np.array([[1.0, 2.0], [np.inf, 1.0]]), resolution=0.5)
    >>> grid.shape, grid.resolution, bool(grid.passable[1, 0])
    ((2, 2), 0.5, False)
    """

    __slots__ = (
        "cost",
        "resolution",
        "origin",
        "yaw",
        "crs",
        "unknown",
        "unknown_cost",
        "cost_std",
        "classes",
        "class_table",
        "name",
    )

    def __init__(
        self,
        cost: Any,
        *,
        resolution: float = 1.0,
        origin: tuple[float, float] = (0.0, 0.0),
        yaw: float = 0.0,
        crs: str | None = None,
        obstacles: Any = None,
        unknown: Any = None,
        unknown_cost: float | None = None,
        cost_std: Any = None,
        classes: Any = None,
        class_table: ClassTable | None = None,
        name: str = "",
        max_cells: int = DEFAULT_MAX_CELLS,
    ) -> None:
        max_cells = integer(max_cells, "max_cells", lo=1)
        arr = _cost_array(cost, max_cells)
        if np.isnan(arr).any():
            n = int(np.isnan(arr).sum())
            raise InputError(f"cost grid has {n} NaN cost(s); use +inf for obstacles")
        if (arr <= 0).any():
            bad = np.argwhere(arr <= 0)[0]
            raise InputError(
                f"cost grid has non-positive cost {float(arr[bad[0], bad[1]])!r} at cell "
                f"({bad[1]}, {bad[0]}); costs are seconds per metre and must be > 0"
            )
        _check_cost_range(arr, "cost grid")
        res = number(resolution, "resolution", lo=MIN_RESOLUTION, hi=MAX_RESOLUTION, unit="m/cell")
        if obstacles is not None:
            obs = self._mask(obstacles, arr.shape, "obstacle mask")
            arr[obs] = np.inf
        unk = None
        if unknown is not None:
            unk = self._mask(unknown, arr.shape, "unknown mask")
        if unknown_cost is not None:
            unknown_cost = number(
                unknown_cost, "unknown_cost", lo=0, lo_open=True, hi=MAX_COST, unit="s/m"
            )
            if unk is not None:
                arr[unk & np.isfinite(arr)] = unknown_cost
        std = None
        if cost_std is not None:
            std = _numeric(cost_std, "cost_std")
            if std.shape != arr.shape:
                raise InputError(f"cost_std has shape {std.shape}, the grid has {arr.shape}")
            if not np.isfinite(std).all() or (std < 0).any():
                raise InputError("cost_std must be finite and >= 0 everywhere")
        cls = None
        if classes is not None:
            cls = np.asarray(classes)
            if cls.shape != arr.shape:
                raise InputError(f"class raster has shape {cls.shape}, the grid has {arr.shape}")
            if cls.dtype.kind not in "ui":
                raise InputError(f"class raster must hold integers, got {cls.dtype}")
        if class_table is not None and not isinstance(class_table, ClassTable):
            raise InputError(f"class_table must be a ClassTable, got {type(class_table).__name__}")
        if not isinstance(name, str):
            raise InputError(f"name must be a string, got {type(name).__name__}")
        self.cost = arr
        self.resolution = res
        self.origin = _origin(origin)
        self.yaw = _yaw(yaw)
        if crs is not None and (not isinstance(crs, str) or not crs.strip()):
            raise InputError(f"crs must be a non-empty string such as 'EPSG:32632', got {crs!r}")
        self.crs = crs
        self.unknown = unk
        self.unknown_cost = None if unknown_cost is None else float(unknown_cost)
        self.cost_std = std
        self.classes = cls
        self.class_table = class_table
        self.name = name

    @staticmethod
    def _mask(mask: Any, shape: tuple[int, int], what: str) -> np.ndarray:
        m = np.asarray(mask)
        if m.dtype != np.bool_:
            if m.dtype.kind not in "ui" or ((m != 0) & (m != 1)).any():
                raise InputError(f"{what} must be a boolean array, got {m.dtype}")
            m = m.astype(bool)
        if m.shape != shape:
            raise InputError(f"{what} has shape {m.shape}, the grid has {shape}")
        return m.copy()

    # -- shape and cells -------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        """(height, width), as numpy."""
        return self.cost.shape

    @property
    def width(self) -> int:
        return int(self.cost.shape[1])

    @property
    def height(self) -> int:
        return int(self.cost.shape[0])

    @property
    def obstacles(self) -> np.ndarray:
        """Boolean mask of impassable cells."""
        return ~np.isfinite(self.cost)

    @property
    def passable(self) -> np.ndarray:
        return np.isfinite(self.cost)

    @property
    def unknown_mask(self) -> np.ndarray:
        """The unknown mask, all False when the map has none."""
        if self.unknown is None:
            return np.zeros(self.shape, dtype=bool)
        return self.unknown

    def in_bounds(self, cell: tuple[int, int]) -> bool:
        x, y = cell
        return 0 <= x < self.width and 0 <= y < self.height

    def is_passable(self, cell: tuple[int, int]) -> bool:
        x, y = cell
        return self.in_bounds(cell) and bool(np.isfinite(self.cost[y, x]))

    def check_cell(self, cell: Any, name: str = "cell") -> tuple[int, int]:
        """Parse a cell and check it is on the map and passable; InputError naming it otherwise."""
        x, y = parse_cell(cell, name)
        if not self.in_bounds((x, y)):
            raise InputError(
                f"{name} ({x}, {y}) is outside the map (width {self.width}, height {self.height})"
            )
        if not np.isfinite(self.cost[y, x]):
            raise InputError(f"{name} ({x}, {y}) is inside an obstacle")
        return x, y

    # -- world coordinates -----------------------------------------------------------------
    def cell_to_world(self, cells: Any) -> np.ndarray:
        """World coordinates (metres, y up) of cell centres; ``cells``: (x, y) or (n, 2).

        Fractional cells are allowed: (x, y) is the centre of cell (x, y), (x - 0.5, y + 0.5)
        the lower-left corner of that cell.
        """
        c = np.asarray(cells, dtype=np.float64)
        lx = (c[..., 0] + 0.5) * self.resolution
        ly = (self.height - c[..., 1] - 0.5) * self.resolution
        if self.yaw == 0.0:
            # exact for unrotated maps (no cos/sin rounding)
            return np.stack([self.origin[0] + lx, self.origin[1] + ly], axis=-1)
        cy, sy = math.cos(self.yaw), math.sin(self.yaw)
        wx = self.origin[0] + cy * lx - sy * ly
        wy = self.origin[1] + sy * lx + cy * ly
        return np.stack([wx, wy], axis=-1)

    def world_to_cell_coords(self, points: Any) -> np.ndarray:
        """Fractional cell coordinates (x, y) of world points: cell centres are whole numbers.

        The inverse of :meth:`cell_to_world` for fractional cells.
        """
        p = np.asarray(points, dtype=np.float64)
        dx, dy = p[..., 0] - self.origin[0], p[..., 1] - self.origin[1]
        if self.yaw != 0.0:
            cy, sy = math.cos(self.yaw), math.sin(self.yaw)
            dx, dy = cy * dx + sy * dy, -sy * dx + cy * dy
        x = dx / self.resolution - 0.5
        y = self.height - dy / self.resolution - 0.5
        return np.stack([x, y], axis=-1)

    def world_to_cell(self, points: Any) -> np.ndarray:
        """The cell (x, y) containing each world point."""
        p = np.asarray(points, dtype=np.float64)
        if self.yaw == 0.0:
            x = np.floor((p[..., 0] - self.origin[0]) / self.resolution)
            y = self.height - 1 - np.floor((p[..., 1] - self.origin[1]) / self.resolution)
            return np.stack([x, y], axis=-1).astype(np.int64)
        c = self.world_to_cell_coords(p)
        return np.floor(c + 0.5).astype(np.int64)

    # -- derived grids ---------------------------------------------------------------------
    def copy(self, **changes: Any) -> CostGrid:
        """A copy with some layers replaced (same keywords as the constructor)."""
        kw: dict[str, Any] = dict(
            cost=self.cost,
            resolution=self.resolution,
            origin=self.origin,
            yaw=self.yaw,
            crs=self.crs,
            unknown=self.unknown,
            unknown_cost=None,
            cost_std=self.cost_std,
            classes=self.classes,
            class_table=self.class_table,
            name=self.name,
        )
        kw.update(changes)
        g = CostGrid(kw.pop("cost"), **kw)
        if "unknown_cost" not in changes:
            g.unknown_cost = self.unknown_cost
        return g

    def summary(self) -> dict[str, Any]:
        """Size, resolution, passable and unknown fractions, and class cell counts."""
        n = self.cost.size
        out: dict[str, Any] = {
            "name": self.name,
            "width": self.width,
            "height": self.height,
            "cells": int(n),
            "resolution": self.resolution,
            "origin": [*self.origin, self.yaw],
            "crs": self.crs,
            "passable_fraction": float(self.passable.sum() / n),
            "unknown_fraction": float(self.unknown_mask.sum() / n),
        }
        finite = self.cost[np.isfinite(self.cost)]
        if finite.size:
            out["cost_min"] = float(finite.min())
            out["cost_max"] = float(finite.max())
        if self.classes is not None and self.class_table is not None:
            values, counts = np.unique(self.classes, return_counts=True)
            count_of = dict(zip(values.tolist(), counts.tolist(), strict=True))
            out["classes"] = [
                {
                    "id": c.id,
                    "name": c.name,
                    "greyscale": c.greyscale,
                    "max_speed": c.max_speed,
                    "cells": int(count_of.get(c.greyscale, 0)),
                }
                for c in self.class_table.classes
            ]
        return out

    def __repr__(self) -> str:
        geo = f", yaw={self.yaw:g}" if self.yaw else ""
        geo += f", crs={self.crs!r}" if self.crs else ""
        return (
            f"CostGrid({self.width}x{self.height}, resolution={self.resolution}{geo}, "
            f"name={self.name!r})"
        )


def _origin(origin: Any) -> tuple[float, float]:
    """``origin`` as two finite floats within MAX_COORDINATE metres; InputError otherwise."""
    shown = _short(origin)
    if not isinstance(origin, Sequence | np.ndarray) or isinstance(origin, str) or len(origin) != 2:
        raise InputError(f"origin must be two numbers (x, y) in metres, got {shown}")
    try:
        ox, oy = (number(v, "origin") for v in origin)
    except InputError as e:
        if "finite" in str(e):
            raise InputError(f"origin must be finite, got {shown}") from None
        raise InputError(f"origin must be two numbers (x, y) in metres, got {shown}") from None
    for v in (ox, oy):
        number(v, "origin", lo=-MAX_COORDINATE, hi=MAX_COORDINATE, unit="m")
    return ox, oy


def _yaw(yaw: Any) -> float:
    """``yaw`` (radians) as a finite float; InputError otherwise (bools and strings too)."""
    return number(yaw, "yaw")
