"""The corridor plan as a Nav2 Route Server graph (GeoJSON, ``nav2_route``'s GeoJSON loader).

Nodes are the plan's end regions (start, goal, crossroads, split points): ``Point`` features
with an integer ``id`` and the ``frame`` their coordinates are in. Edges are corridor crossings:
one ``LineString`` feature per corridor and direction of travel that near-optimal sequences use
(a corridor crossed both ways gives two edges), with an integer ``id``, ``startid`` and
``endid`` (node ids), ``cost`` (the crossing time, seconds) and, in ``metadata``, the corridor
id, the direction, ``abs_time_taken`` (the same seconds, which Nav2's TimeScorer reads), length
and width. Ids are unique across nodes and edges, as the Route Server requires. Coordinates are
map-frame metres (a map with a CRS: that CRS's projected coordinates, named by a ``crs`` member).

The graph keeps the plan's corridors and directions but not which corridors may follow which
in an end region: the Route Server's cheapest route is the plan's best sequence; routes through
other combinations may exist in the graph that the plan does not count as near-optimal.

>>> from filterplan.corridors.nav2_route import EDGE_GEOMETRY
>>> EDGE_GEOMETRY
'LineString'
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

from filterplan.errors import InputError

if TYPE_CHECKING:  # pragma: no cover
    from filterplan.corridors.model import CorridorPlan

__all__ = ["plan_to_nav2_route", "export_geojson_file", "EDGE_GEOMETRY", "GEOJSON_FORMATS"]

EDGE_GEOMETRY = "LineString"
#: ``filterplan export --format`` values this module writes.
GEOJSON_FORMATS = ("nav2-route", "geojson")


def plan_to_nav2_route(plan: CorridorPlan, *, frame: str = "map") -> dict[str, Any]:
    """The Route Server graph of ``plan`` as a GeoJSON dict (see the module docstring).

    Nodes are the end regions (Point features with integer ``id``), edges the corridor
    crossings in the directions near-optimal sequences use (LineString features with ``id``,
    ``startid``, ``endid`` and ``cost`` in seconds).

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.corridors import plan_corridors, plan_to_nav2_route
    >>> from filterplan.maps import CostGrid
    >>> plan = plan_corridors(CostGrid(np.ones((30, 60))), (2, 15), (57, 15))
    >>> graph = plan_to_nav2_route(plan)
    >>> sorted({f["geometry"]["type"] for f in graph["features"]})
    ['LineString', 'Point']
    """
    from filterplan.corridors.model import FORWARD

    if not frame or not isinstance(frame, str):
        raise InputError(f"frame must be a non-empty frame id, got {frame!r}")
    if not plan.corridors:
        raise InputError("the plan has no corridors (start = goal): a route graph needs edges")
    node_id = {r.id: n for n, r in enumerate(plan.end_regions)}
    feats: list[dict[str, Any]] = []
    for r in plan.end_regions:
        feats.append(
            {
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": [float(v) for v in r.world]},
                "properties": {
                    "id": node_id[r.id],
                    "frame": frame,
                    "metadata": {
                        "region": r.id,
                        "kind": r.kind,
                        "cost_to_goal_s": float(r.cost_to_goal),
                    },
                },
            }
        )
    next_id = len(plan.end_regions)
    for c in plan.corridors:
        for d in sorted(c.directions, reverse=True):  # forward first
            src, dst = c.ends(d)
            line = [list(p) for p in (c.median_world if d == FORWARD else c.median_world[::-1])]
            ends = [list(plan.end_region[src].world), list(plan.end_region[dst].world)]
            # join the median to the nodes, so that the edge is drawn between them
            line = ([ends[0]] if not line or line[0] != ends[0] else []) + line
            line = line + ([ends[1]] if line[-1] != ends[1] else [])
            cost = float(c.cost_of(d))
            feats.append(
                {
                    "type": "Feature",
                    "geometry": {"type": EDGE_GEOMETRY, "coordinates": line},
                    "properties": {
                        "id": next_id,
                        "startid": node_id[src],
                        "endid": node_id[dst],
                        "cost": cost,
                        "overridable": True,
                        "metadata": {
                            "corridor": c.id,
                            "direction": "forward" if d == FORWARD else "backward",
                            "abs_time_taken": cost,
                            "length_m": float(c.length),
                            "min_width_m": float(c.min_width),
                            "mean_width_m": float(c.mean_width),
                            "redundancy": int(c.redundancy),
                            "critical": bool(c.critical),
                        },
                    },
                }
            )
            next_id += 1
    out: dict[str, Any] = {"type": "FeatureCollection", "name": plan.map.name or "filterplan"}
    crs = plan.map.crs
    m = re.fullmatch(r"\s*EPSG:(\d+)\s*", crs or "", flags=re.IGNORECASE)
    if m is not None:
        out["crs"] = {"type": "name", "properties": {"name": f"urn:ogc:def:crs:EPSG::{m[1]}"}}
    out["features"] = feats
    return out


def export_geojson_file(
    plan_path: str | os.PathLike[str], out: str | os.PathLike[str], fmt: str, frame: str = "map"
) -> Path:
    """``filterplan export PLAN --format nav2-route|geojson --out FILE``: write the file."""
    from filterplan.corridors.model import CorridorPlan

    if fmt not in GEOJSON_FORMATS:
        raise InputError(f"unknown format {fmt!r}; choose from {', '.join(GEOJSON_FORMATS)}")
    o = Path(out)
    if o.is_dir():
        raise InputError(f"--out {o} is a directory: for --format {fmt} it names the file")
    if not o.parent.is_dir():
        raise InputError(f"cannot write {o}: directory {o.parent} does not exist")
    plan = CorridorPlan.load(plan_path)
    data = (
        plan_to_nav2_route(plan, frame=frame)
        if fmt == "nav2-route"
        else plan.to_geojson(frame=frame)
    )
    text = json.dumps(data, allow_nan=False) + "\n"
    tmp = o.with_name(f".{o.name}.tmp")
    try:
        tmp.write_text(text)
        tmp.replace(o)  # a failed write never leaves half a file in place of the old one
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise InputError(f"cannot write {o}: {exc.strerror or exc}") from None
    return o
