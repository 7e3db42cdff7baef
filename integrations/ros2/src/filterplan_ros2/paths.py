"""Corridor plans into rosbag2: one nav_msgs/Path per near-optimal sequence (cost order) and the
corridor outlines as geometry_msgs/PolygonStamped.

A sequence's path is :meth:`CorridorPlan.route` -- the cheapest 8-connected grid path that stays
in its corridors -- as poses at the cell centres in the map frame (``grid.cell_to_world``, so a
rotated or georeferenced map's coordinates), each facing the next pose (the last one keeps the
heading of the step before it). A corridor's outline is the exterior ring of its polygon from
:func:`filterplan.corridors.geojson.corridor_geometries` (map-frame metres; geometry_msgs/Point32 is
float32, so keep the map frame's coordinates small, as ROS does, for centimetre precision).

>>> write_paths(plan, grid, "paths_bag", limit=5)  # doctest: +SKIP
{'/filterplan/paths': 5, '/filterplan/corridors': 12}
"""

from __future__ import annotations

import math
import os
import time
from typing import Any

import numpy as np

from filterplan.errors import InputError
from filterplan_ros2.bags import OCCUPANCY_GRID, typestore, write_messages
from filterplan_ros2.grids import _header, grid_to_occupancy, quaternion_from_yaw

__all__ = ["write_paths", "path_message", "outline_messages", "PATH", "POLYGON_STAMPED"]

PATH = "nav_msgs/msg/Path"
POLYGON_STAMPED = "geometry_msgs/msg/PolygonStamped"


def path_message(world: np.ndarray, *, frame_id: str = "map", stamp_ns: int = 0) -> Any:
    """A nav_msgs/Path through world points (n, 2), each pose facing the next one."""
    ts = typestore()
    T = ts.types
    pts = np.asarray(world, dtype=np.float64).reshape(-1, 2)
    if pts.shape[0] == 0:
        raise InputError("a path needs at least one point")
    header = _header(ts, frame_id, stamp_ns)
    yaws = _headings(pts)
    poses = []
    for (x, y), yaw in zip(pts.tolist(), yaws, strict=True):
        qx, qy, qz, qw = quaternion_from_yaw(yaw)
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        )
        poses.append(T["geometry_msgs/msg/PoseStamped"](header=header, pose=pose))
    return T[PATH](header=header, poses=poses)


def _headings(pts: np.ndarray) -> list[float]:
    """Yaw of each point towards the next; the last keeps the previous one (0 for one point)."""
    if len(pts) < 2:
        return [0.0] * len(pts)
    d = np.diff(pts, axis=0)
    yaws = [math.atan2(dy, dx) for dx, dy in d.tolist()]
    return [*yaws, yaws[-1]]


def outline_messages(
    plan: Any, grid: Any = None, *, frame_id: str = "map", stamp_ns: int = 0
) -> list[tuple[str, Any]]:
    """(corridor id, geometry_msgs/PolygonStamped) per corridor with cells: its outer boundary
    (the largest part's, for a corridor in several parts), counter-clockwise, not closed (ROS
    polygons close implicitly)."""
    from filterplan.corridors.geojson import corridor_geometries

    ts = typestore()
    T = ts.types
    out = []
    for c, g in zip(plan.corridors, corridor_geometries(plan, grid), strict=True):
        if g.is_empty:
            continue
        part = g if g.geom_type == "Polygon" else max(g.geoms, key=lambda p: p.area)
        ring = np.asarray(part.exterior.coords, dtype=np.float64)[:-1]
        points = [T["geometry_msgs/msg/Point32"](x=x, y=y, z=0.0) for x, y in ring.tolist()]
        msg = T[POLYGON_STAMPED](
            header=_header(ts, frame_id, stamp_ns),
            polygon=T["geometry_msgs/msg/Polygon"](points=points),
        )
        out.append((c.id, msg))
    return out


def write_paths(
    plan: Any,
    grid: Any,
    bag: str | os.PathLike[str],
    topic: str = "/filterplan/paths",
    frame_id: str = "map",
    *,
    limit: int | None = 100,
    outlines_topic: str | None = "/filterplan/corridors",
    map_topic: str | None = None,
    storage: str = "sqlite3",
    stamp_ns: int | None = None,
) -> dict[str, int]:
    """Write the plan's sequences as nav_msgs/Path messages on ``topic`` to a new bag.

    One Path per near-optimal sequence in non-decreasing cost (at most ``limit``; None: all),
    stamped 1 ms apart from ``stamp_ns`` (default now) in that order; the corridor outlines on
    ``outlines_topic`` and the grid as an OccupancyGrid on ``map_topic`` unless None. Returns
    the number of messages written per topic.
    """
    from filterplan.corridors.model import CorridorPlan
    from filterplan.maps.grid import CostGrid

    if not isinstance(plan, CorridorPlan):
        raise InputError(f"plan must be a CorridorPlan, got {type(plan).__name__}")
    if not isinstance(grid, CostGrid):
        raise InputError(f"grid must be a CostGrid, got {type(grid).__name__}")
    if grid.shape != (plan.map.height, plan.map.width):
        raise InputError(
            f"grid is {grid.width} x {grid.height}, the plan's map "
            f"{plan.map.width} x {plan.map.height}"
        )
    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, int) or limit < 0):
        raise InputError(f"limit must be an integer >= 0 or None, got {limit!r}")
    for name, t in (("topic", topic), ("outlines_topic", outlines_topic), ("map_topic", map_topic)):
        if t is not None and (not isinstance(t, str) or not t.startswith("/") or len(t) < 2):
            raise InputError(
                f"{name} must be a ROS topic name such as /filterplan/paths, got {t!r}"
            )
    t0 = time.time_ns() if stamp_ns is None else int(stamp_ns)
    counts: dict[str, int] = {}

    def messages():
        if map_topic is not None:
            msg, _ = grid_to_occupancy(grid, frame_id=frame_id, stamp_ns=t0)
            counts[map_topic] = 1
            yield map_topic, OCCUPANCY_GRID, t0, msg
        for n, seq in enumerate(plan.sequences(limit=limit)):
            world = plan.route(seq, grid).world(grid)
            stamp = t0 + n * 1_000_000
            counts[topic] = counts.get(topic, 0) + 1
            yield topic, PATH, stamp, path_message(world, frame_id=frame_id, stamp_ns=stamp)
        if outlines_topic is not None:
            for _, msg in outline_messages(plan, grid, frame_id=frame_id, stamp_ns=t0):
                counts[outlines_topic] = counts.get(outlines_topic, 0) + 1
                yield outlines_topic, POLYGON_STAMPED, t0, msg

    write_messages(bag, messages(), storage=storage)
    return counts
