"""The uncertain region: a rectangle of cells whose traversability is unknown before a mission.

One type for every stage: scenario files (:mod:`filterplan.missions.scenario`) parse it, the
plan manager attaches influences to it, the simulated world blocks it. A blocked region makes
its own cells obstacles, nothing else. Rects are half-open ``[x0, y0, x1, y1)`` in cells
(x = column, y = row); cells outside the map do not exist, so :meth:`UncertainRegion.mask`
keeps the part of the rect inside the map (a scenario refuses rects that leave the map).

>>> r = UncertainRegion(name="lane", rect=(2, 1, 5, 3), p_blocked=0.5)
>>> int(r.mask((4, 6)).sum()), r.centre
(6, (3.0, 1.5))
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

__all__ = ["UncertainRegion", "NAME_PATTERN", "int_list"]

#: names of regions and robots: a letter, then letters, digits, ``_`` or ``-``
NAME_PATTERN = r"^[A-Za-z][A-Za-z0-9_-]*$"


def int_list(value: Any, n: int, what: str) -> Any:
    """A list of ``n`` integers, checked before pydantic (one message, not one per item)."""
    ok = isinstance(value, list | tuple) and len(value) == n
    ok = ok and all(
        not isinstance(v, bool)
        and isinstance(v, int | float | np.integer)
        and float(v).is_integer()
        for v in value
    )
    if not ok:
        raise ValueError(f"must be {what}, got {value!r}")
    return tuple(int(v) for v in value)


class UncertainRegion(BaseModel):
    """A rectangle blocked with probability ``p_blocked`` (all its cells, or none)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str = Field(pattern=NAME_PATTERN)
    rect: tuple[int, int, int, int] = Field(description="[x0, y0, x1, y1), cells")
    p_blocked: float = Field(default=0.5, ge=0, le=1)

    @field_validator("rect", mode="before")
    @classmethod
    def _four(cls, value: Any) -> Any:
        return int_list(value, 4, "[x0, y0, x1, y1] (four integers, cells)")

    @field_validator("rect")
    @classmethod
    def _non_empty(cls, rect: tuple[int, int, int, int]) -> tuple[int, int, int, int]:
        x0, y0, x1, y1 = rect
        if x1 <= x0 or y1 <= y0:
            raise ValueError(f"rect {list(rect)} is empty: it needs x0 < x1 and y0 < y1")
        return rect

    @classmethod
    def of(cls, region: Any) -> UncertainRegion:
        """From any object with ``name``, ``rect`` and ``p_blocked`` (or a mapping of them)."""
        if isinstance(region, UncertainRegion):
            return region
        if isinstance(region, dict):
            return cls.model_validate(region)
        return cls(name=region.name, rect=tuple(region.rect), p_blocked=region.p_blocked)

    @property
    def centre(self) -> tuple[float, float]:
        """Centre of the rect in cell coordinates (x, y), fractional."""
        x0, y0, x1, y1 = self.rect
        return ((x0 + x1 - 1) / 2.0, (y0 + y1 - 1) / 2.0)

    def clipped(self, shape: tuple[int, int]) -> tuple[int, int, int, int]:
        """The rect cut to a map of ``shape`` = (height, width); may be empty."""
        h, w = shape
        x0, y0, x1, y1 = self.rect
        return (min(max(x0, 0), w), min(max(y0, 0), h), min(max(x1, 0), w), min(max(y1, 0), h))

    def mask(self, shape: tuple[int, int]) -> np.ndarray:
        """The region's cells inside a map of ``shape`` as a boolean (H, W) mask."""
        m = np.zeros(shape, dtype=bool)
        x0, y0, x1, y1 = self.clipped(shape)
        m[y0:y1, x0:x1] = True
        return m

    def contains(self, cells: Any) -> np.ndarray:
        """For (n, 2) cells (x, y): which lie inside the rect."""
        c = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        x0, y0, x1, y1 = self.rect
        return (c[:, 0] >= x0) & (c[:, 0] < x1) & (c[:, 1] >= y0) & (c[:, 1] < y1)

    def distance(self, cells: Any) -> np.ndarray:
        """For (n, 2) cells: distance in cells to the nearest cell of the rect (0 inside)."""
        c = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
        x0, y0, x1, y1 = self.rect
        dx = np.maximum(np.maximum(x0 - c[:, 0], c[:, 0] - (x1 - 1)), 0)
        dy = np.maximum(np.maximum(y0 - c[:, 1], c[:, 1] - (y1 - 1)), 0)
        return np.hypot(dx, dy)
