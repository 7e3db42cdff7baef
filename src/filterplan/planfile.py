"""Corridor plan files that may be damaged or made to hurt: capped reads and consistency checks.

:func:`read_plan_bytes` caps the file size, the memory parsing will take and the nesting depth
before anything is parsed (a deeply nested or huge JSON file once ended in RecursionError or
MemoryError); :func:`check_plan` checks a parsed plan for internal consistency so that a plan
file cannot break ``export`` or counting later or give a wrong optimum: unique ids, references
to existing corridors and end regions, directions +-1, finite costs, integer plan units in range
and matching the costs, a region encoding that covers exactly the map (checked without decoding
it), cells on the map. Each error names the field.

This module knows nothing of the plan model (no import of it): the model reads its files
through it (:func:`filterplan.corridors.model.read_plan`, ``CorridorPlan.load``).

Examples
--------
>>> from filterplan.corridors.model import read_plan
>>> read_plan("plan.json")                                  # doctest: +SKIP
InputError: plan.json: corridors.3.entry: 'r9' is not an end region
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path
from typing import Any

from filterplan import files
from filterplan.errors import InputError
from filterplan.limits import (
    DEFAULT_MAX_CELLS,
    MAX_COST_UNITS,
    MAX_SLACK_UNITS,
    check_stage_memory,
)

__all__ = ["MAX_PLAN_BYTES", "MAX_PLAN_DEPTH", "read_plan_bytes", "check_plan"]

#: A 2048 x 2048 plan is 2.4 MB of JSON, the 4096 x 4096 benchmark plans under 10 MB.
MAX_PLAN_BYTES = 64 << 20
#: A plan nests 5 levels deep (plan, corridors, corridor, median, cell); leave room for more.
MAX_PLAN_DEPTH = 32
#: pydantic holds a parsed plan in about 6 bytes per byte of JSON; dense number lists more.
_BYTES_PER_JSON_BYTE = 40

_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"', re.DOTALL)


def read_plan_bytes(path: str | os.PathLike[str]) -> bytes:
    """The bytes of a plan file, refused in one line when too big or too deeply nested.

    Raises
    ------
    InputError
        Over :data:`MAX_PLAN_BYTES`, over the memory parsing would need, or nested deeper than
        :data:`MAX_PLAN_DEPTH`; also for a missing file, a folder or a FIFO.
    """
    p = Path(path)
    data = files.read_bytes(p, "corridor plan", MAX_PLAN_BYTES)
    check_stage_memory(0, "plan file", p.name, extra_bytes=len(data) * _BYTES_PER_JSON_BYTE)
    depth = _depth(data)
    if depth > MAX_PLAN_DEPTH:
        raise InputError(f"{p.name}: JSON nested {depth} levels deep (a plan has fewer than 10)")
    return data


def _depth(data: bytes) -> int:
    """Deepest nesting of [ and { outside strings (numpy, so 64 MB take a fraction of a s)."""
    import numpy as np

    bare = np.frombuffer(_STRING.sub(b'""', data), dtype=np.uint8)
    step = np.isin(bare, (ord("["), ord("{"))).astype(np.int32)
    step -= np.isin(bare, (ord("]"), ord("}")))
    return int(np.cumsum(step).max(initial=0))


def check_plan(plan: Any, *, source: str = "corridor plan", max_cells: int = DEFAULT_MAX_CELLS):
    """Refuse a plan whose parts do not fit together; InputError naming the first bad field.

    The checks cost time linear in the plan's size and allocate nothing of the map's size.
    Returns the plan.
    """
    _Checker(plan, source, max_cells).run()
    return plan


class _Checker:
    def __init__(self, plan: Any, source: str, max_cells: int) -> None:
        self.plan = plan
        self.source = source
        self.max_cells = max_cells

    def fail(self, field: str, message: str) -> InputError:
        return InputError(f"{self.source}: {field}: {message}")

    def run(self) -> None:
        self.map_and_region()
        self.numbers()
        regions = self.end_regions()
        corridors = self.corridors(regions)
        self.region_links(regions, corridors)
        self.connections(regions, corridors)

    # -- map, region ---------------------------------------------------------------------
    def map_and_region(self) -> None:
        from filterplan.limits import MAX_COORDINATE, MAX_RESOLUTION, MIN_RESOLUTION

        m = self.plan.map
        if m.width < 1 or m.height < 1:
            raise self.fail("map", f"size {m.width} x {m.height} must be at least 1 x 1")
        cells = m.width * m.height
        if cells > self.max_cells:
            raise self.fail(
                "map", f"{m.width} x {m.height} = {cells} cells, over the limit of {self.max_cells}"
            )
        if not (MIN_RESOLUTION <= m.resolution <= MAX_RESOLUTION):
            raise self.fail("map.resolution", f"{m.resolution!r} m/cell is out of range")
        if not all(math.isfinite(v) and abs(v) <= MAX_COORDINATE for v in m.origin):
            raise self.fail("map.origin", f"{list(m.origin)!r} is not a finite position")
        runs = self.plan.region_rle
        if any(r < 0 for r in runs):
            raise self.fail("region_rle", "run lengths must be >= 0")
        total = sum(runs)
        if total != cells:
            raise self.fail("region_rle", f"covers {total} cells, the map has {cells}")
        for name in ("start", "goal"):
            self.cell(getattr(self.plan, name), name)
        n = len(self.plan.corridors)
        # run-length labels [index + 1, run, ...]; a cut's index n is "no sequence uses it"
        for field, top in (("corridor_cells", n), ("cuts", n + 1)):
            labels = getattr(self.plan, field, None)
            if labels is not None:
                self.labels(labels, field, top, cells)

    def labels(self, labels: list[int], field: str, top: int, cells: int) -> None:
        if len(labels) % 2:
            raise self.fail(field, "must hold (index + 1, run) pairs")
        if any(not 0 <= v <= top for v in labels[0::2]):
            raise self.fail(field, f"corridor indices must be in 0..{top}")
        if any(r < 0 for r in labels[1::2]):
            raise self.fail(field, "run lengths must be >= 0")
        covered = sum(labels[1::2])
        if covered != cells:
            raise self.fail(field, f"covers {covered} cells, the map has {cells}")

    def cell(self, c: Any, field: str) -> None:
        x, y = c
        m = self.plan.map
        if not (0 <= x < m.width and 0 <= y < m.height):
            raise self.fail(field, f"cell ({x}, {y}) is outside the {m.width} x {m.height} map")

    def cells(self, cs: list, field: str) -> None:
        m = self.plan.map
        for k, (x, y) in enumerate(cs):
            if not (0 <= x < m.width and 0 <= y < m.height):
                raise self.fail(
                    f"{field}.{k}", f"cell ({x}, {y}) is outside the {m.width} x {m.height} map"
                )

    # -- numbers -------------------------------------------------------------------------
    def finite(self, value: float, field: str, *, positive: bool = False) -> None:
        if not math.isfinite(value) or value < 0 or (positive and value == 0):
            need = "> 0" if positive else ">= 0"
            raise self.fail(field, f"must be a finite number {need}, got {value!r}")

    def units(self, value: int, field: str) -> None:
        if not 0 <= value <= MAX_COST_UNITS:
            raise self.fail(field, f"must be within 0..{MAX_COST_UNITS} plan units, got {value}")

    def numbers(self) -> None:
        p = self.plan
        self.finite(p.cost_scale, "cost_scale", positive=True)
        if p.cost_scale > 1e9:
            raise self.fail("cost_scale", f"{p.cost_scale!r} units per second is over 1e+09")
        for name in ("margin_s", "optimal_cost", "bound"):
            self.finite(getattr(p, name), name)
        if abs(p.bound - (p.optimal_cost + p.margin_s)) > 1e-6 * max(1.0, p.bound):
            raise self.fail("bound", f"{p.bound!r} is not optimal_cost + margin_s")
        self.units(p.best_cost_units, "best_cost_units")
        self.units(p.sequence_bound_units, "sequence_bound_units")
        slack = p.sequence_bound_units - p.best_cost_units
        if slack < 0 and p.num_sequences > 0:
            raise self.fail("sequence_bound_units", "is below best_cost_units")
        if slack > MAX_SLACK_UNITS:
            raise self.fail(
                "sequence_bound_units",
                f"is {slack} units above the best sequence, over the limit of {MAX_SLACK_UNITS} "
                "(counting allocates that many entries per state)",
            )
        if p.num_sequences < 0:
            raise self.fail("num_sequences", f"must be >= 0, got {p.num_sequences}")

    # -- parts ---------------------------------------------------------------------------
    def unique(self, items: list, field: str) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, item in enumerate(items):
            if item.id in out:
                raise self.fail(f"{field}.{k}.id", f"{item.id!r} is used twice")
            out[item.id] = item
        return out

    def end_regions(self) -> dict[str, Any]:
        p = self.plan
        regions = self.unique(p.end_regions, "end_regions")
        for field, rid, kind in (
            ("start_region", p.start_region, "start"),
            ("goal_region", p.goal_region, "goal"),
        ):
            if rid not in regions:
                raise self.fail(field, f"{rid!r} is not an end region")
            if p.start_region != p.goal_region and regions[rid].kind != kind:
                raise self.fail(field, f"{rid!r} is a {regions[rid].kind}, not the {kind}")
        for k, r in enumerate(p.end_regions):
            f = f"end_regions.{k}"
            self.cell(r.cell, f"{f}.cell")
            self.cell(r.portal, f"{f}.portal")
            self.cells(r.cells, f"{f}.cells")
            self.finite(r.cost_to_goal, f"{f}.cost_to_goal")
            if not all(math.isfinite(v) for v in r.world):
                raise self.fail(f"{f}.world", "must be finite")
        return regions

    def corridors(self, regions: dict[str, Any]) -> dict[str, Any]:
        corridors = self.unique(self.plan.corridors, "corridors")
        for k, c in enumerate(self.plan.corridors):
            self.corridor(c, f"corridors.{k}", regions)
        return corridors

    def corridor(self, c: Any, f: str, regions: dict[str, Any]) -> None:
        scale = self.plan.cost_scale
        for end in ("entry", "exit"):
            if getattr(c, end) not in regions:
                raise self.fail(f"{f}.{end}", f"{getattr(c, end)!r} is not an end region")
        if not c.directions or len(set(c.directions)) != len(c.directions):
            raise self.fail(f"{f}.directions", f"must be [1], [-1] or both, got {c.directions}")
        for d in c.directions:
            if d not in (1, -1):
                raise self.fail(f"{f}.directions", f"{d} is not 1 (forward) or -1 (backward)")
        for name, units in (("cost", "cost_units"), ("backward_cost", "backward_cost_units")):
            seconds, u = getattr(c, name), getattr(c, units)
            self.finite(seconds, f"{f}.{name}")
            self.units(u, f"{f}.{units}")
            if abs(seconds * scale - u) > 0.5 + 1e-9 * u:
                raise self.fail(f"{f}.{units}", f"{u} does not match {name} {seconds!r} s")
        for name in ("regret", "backward_regret", "median_cost", "length", "min_width"):
            self.finite(getattr(c, name), f"{f}.{name}")
        for name in ("mean_width", "cost_to_goal_entry", "cost_to_goal_exit"):
            self.finite(getattr(c, name), f"{f}.{name}")
        if not 0 <= c.unknown_fraction <= 1:
            raise self.fail(f"{f}.unknown_fraction", f"must be in [0, 1], got {c.unknown_fraction}")
        if not c.median:
            raise self.fail(f"{f}.median", "is empty")
        self.cells(c.median, f"{f}.median")
        n = len(c.median)
        for name in ("median_world", "width"):
            if len(getattr(c, name)) != n:
                raise self.fail(f"{f}.{name}", f"has {len(getattr(c, name))} points, median {n}")
        for name in ("median_world", "left", "right"):
            if not all(math.isfinite(a) and math.isfinite(b) for a, b in getattr(c, name)):
                raise self.fail(f"{f}.{name}", "holds a non-finite coordinate")
        if not all(math.isfinite(w) and w >= 0 for w in c.width):
            raise self.fail(f"{f}.width", "widths must be finite and >= 0")
        if c.redundancy < 0:
            raise self.fail(f"{f}.redundancy", f"must be >= 0, got {c.redundancy}")

    def region_links(self, regions: dict[str, Any], corridors: dict[str, Any]) -> None:
        for k, r in enumerate(self.plan.end_regions):
            for cid in r.corridors:
                c = corridors.get(cid)
                if c is None:
                    raise self.fail(f"end_regions.{k}.corridors", f"{cid!r} is not a corridor")
                if r.id not in (c.entry, c.exit):
                    raise self.fail(f"end_regions.{k}.corridors", f"{cid!r} does not end here")

    def connections(self, regions: dict[str, Any], corridors: dict[str, Any]) -> None:
        for k, con in enumerate(self.plan.connections):
            f = f"connections.{k}"
            if con.region not in regions:
                raise self.fail(f"{f}.region", f"{con.region!r} is not an end region")
            for side, cid, d in (
                ("from", con.from_corridor, con.from_direction),
                ("to", con.to_corridor, con.to_direction),
            ):
                c = corridors.get(cid)
                if c is None:
                    raise self.fail(f"{f}.{side}_corridor", f"{cid!r} is not a corridor")
                if d not in c.directions:
                    raise self.fail(f"{f}.{side}_direction", f"{cid} is not crossed in {d}")
                src, dst = c.ends(d)
                if (dst if side == "from" else src) != con.region:
                    raise self.fail(f"{f}.{side}_corridor", f"{cid} does not meet {con.region}")
            if con.usage < 0:
                raise self.fail(f"{f}.usage", f"must be >= 0, got {con.usage}")
            if not math.isfinite(con.turn_angle):
                raise self.fail(f"{f}.turn_angle", "must be finite")
