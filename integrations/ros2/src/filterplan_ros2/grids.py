"""nav_msgs/OccupancyGrid and nav2_msgs/Costmap to and from CostGrid.

Geometry: ``info.origin`` is the pose of the corner of cell (0, 0); ROS rows run up from it (row 0
at the lowest y), so they are flipped into CostGrid's top-left convention: ROS row ``r`` is grid
row ``height - 1 - r``. The origin's position becomes the grid's ``origin`` (its lower-left
corner) and its yaw the grid's ``yaw``; a tilted origin (roll or pitch) is refused.

Values to costs (``free_cost`` s/m, default 1; ``max_cost`` default 10 x free; ``unknown_cost``
default 2 x free, as :func:`filterplan.maps.ros.load_ros_map`):

* OccupancyGrid (int8): -1 unknown (the unknown mask, at ``unknown_cost``); a value at or above
  ``obstacle_threshold`` (default 99) an obstacle -- 100 is occupied, and 99 is what Nav2's
  costmaps publish for *inscribed* cells (253), where the robot's centre cannot be; below it
  ``free_cost + (max_cost - free_cost) * v / 100``. Values outside -1..100 are refused.
* Costmap (uint8): 255 (NO_INFORMATION) unknown; at or above ``obstacle_threshold`` (default 253:
  INSCRIBED_INFLATED_OBSTACLE and LETHAL_OBSTACLE) an obstacle; below it
  ``free_cost + (max_cost - free_cost) * v / 252``.

Writing inverts these rules: obstacles 100 (254 lethal), unknown cells -1 (255), other cells
the nearest level below the obstacle levels (98, 252) on the same scale; the default scale puts
the grid's cheapest known cost at level 0 and its dearest at the top level. The writers return
the (free_cost, max_cost) that reads the message back.

>>> import numpy as np
>>> from filterplan.maps.grid import CostGrid
>>> msg, scale = grid_to_occupancy(CostGrid(np.array([[1.0, np.inf]]), resolution=0.05))
>>> msg.data.tolist(), msg.info.width, msg.info.height
([0, 100], 2, 1)
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from filterplan.errors import InputError
from filterplan.maps.grid import DEFAULT_MAX_CELLS, CostGrid
from filterplan_ros2.bags import COSTMAP, OCCUPANCY_GRID, read_message, typestore, write_messages

__all__ = [
    "read_occupancy_grid",
    "write_occupancy_grid",
    "write_costmap",
    "message_to_grid",
    "grid_to_occupancy",
    "grid_to_costmap",
    "yaw_from_quaternion",
    "quaternion_from_yaw",
]

# Nav2 costmap values (nav2_costmap_2d/cost_values.hpp)
NO_INFORMATION, LETHAL, INSCRIBED = 255, 254, 253
# How far from a pure yaw a quaternion may be (roll and pitch components).
_TILT_TOL = 1e-6


# -- orientation -------------------------------------------------------------------------------
def quaternion_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``yaw`` radians about z."""
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def yaw_from_quaternion(x: float, y: float, z: float, w: float, *, name: str = "origin") -> float:
    """The yaw (radians) of a rotation about z; InputError for a tilted or zero quaternion.

    Stable through messages: of the yaws next to ``2 atan2(z, w)``, one whose
    :func:`quaternion_from_yaw` is bit for bit ``(z, w)`` is returned, so a yaw read from a
    message writes the same message again (yaws one ulp apart can share a quaternion).
    """
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(n) or n == 0:
        raise InputError(f"{name} orientation is not a rotation (quaternion {x, y, z, w})")
    if abs(x) > _TILT_TOL * n or abs(y) > _TILT_TOL * n:
        raise InputError(
            f"{name} orientation is tilted (roll or pitch, quaternion {x, y, z, w}); "
            "a map is planar: only a rotation about z can be represented"
        )
    yaw = 2.0 * math.atan2(z, w)
    if yaw > math.pi or yaw <= -math.pi:  # (z, w) and (-z, -w) are the same rotation
        yaw = 2.0 * math.atan2(-z, -w)
    for candidate in (yaw, math.nextafter(yaw, math.inf), math.nextafter(yaw, -math.inf)):
        if quaternion_from_yaw(candidate)[2:] == (z, w):
            return candidate
    return yaw


# -- messages to grids -------------------------------------------------------------------------
def message_to_grid(
    msg: Any,
    *,
    free_cost: float = 1.0,
    unknown_cost: float | None = None,
    max_cost: float | None = None,
    obstacle_threshold: int | None = None,
    name: str = "",
    max_cells: int = DEFAULT_MAX_CELLS,
) -> CostGrid:
    """A CostGrid from an OccupancyGrid or Costmap message (rosbags' classes or any object with
    the same fields), by the rules of the module docstring."""
    free, unknown_c, max_c = _costs(free_cost, unknown_cost, max_cost)
    if hasattr(msg, "info"):  # nav_msgs/OccupancyGrid
        info, kind = msg.info, OCCUPANCY_GRID
        width, height, res = int(info.width), int(info.height), float(info.resolution)
        levels, unknown_value = 100.0, -1
        threshold = 99 if obstacle_threshold is None else int(obstacle_threshold)
    elif hasattr(msg, "metadata"):  # nav2_msgs/Costmap
        info, kind = msg.metadata, COSTMAP
        width, height, res = int(info.size_x), int(info.size_y), float(info.resolution)
        levels, unknown_value = float(INSCRIBED - 1), NO_INFORMATION
        threshold = INSCRIBED if obstacle_threshold is None else int(obstacle_threshold)
    else:
        raise InputError(
            f"expected an OccupancyGrid or a Costmap message, got {type(msg).__name__}"
        )
    if width * height > max_cells:
        raise InputError(
            f"map has {width * height} cells, over the limit of {max_cells} (raise max_cells)"
        )
    data = np.asarray(msg.data)
    if data.size != width * height:
        raise InputError(
            f"{kind}: data has {data.size} values, width x height is {width} x {height}"
        )
    values = data.astype(np.int16).reshape(height, width)[::-1]  # ROS row 0 is the bottom
    if kind == OCCUPANCY_GRID:
        bad = (values < -1) | (values > 100)
        if bad.any():
            r, c = np.argwhere(bad)[0]
            raise InputError(
                f"{kind}: value {int(values[r, c])} at cell ({c}, {r}) is outside -1..100"
            )
    unknown = values == unknown_value
    obstacle = (values >= threshold) & ~unknown
    cost = free + (max_c - free) * np.clip(values, 0, None) / levels
    cost[obstacle] = np.inf
    cost[unknown] = unknown_c
    p = info.origin
    yaw = yaw_from_quaternion(
        p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w, name=f"{kind} origin"
    )
    try:
        return CostGrid(
            cost,
            resolution=res,
            origin=(float(p.position.x), float(p.position.y)),
            yaw=yaw,
            unknown=unknown if unknown.any() else None,
            unknown_cost=unknown_c if unknown.any() else None,
            name=name,
            max_cells=max_cells,
        )
    except InputError as e:
        raise InputError(f"{kind}: {e}") from None


def read_occupancy_grid(
    bag_or_msg: Any,
    topic: str = "/map",
    *,
    index: int = -1,
    free_cost: float = 1.0,
    unknown_cost: float | None = None,
    max_cost: float | None = None,
    obstacle_threshold: int | None = None,
    max_cells: int = DEFAULT_MAX_CELLS,
) -> CostGrid:
    """A CostGrid from a nav_msgs/OccupancyGrid or nav2_msgs/Costmap: a message, or message
    ``index`` (default the last) of ``topic`` in a rosbag2 bag (directory, .db3 or .mcap).

    >>> grid = read_occupancy_grid("run.bag", "/global_costmap/costmap")  # doctest: +SKIP
    """
    if isinstance(bag_or_msg, str | os.PathLike):
        msg, _ = read_message(bag_or_msg, topic, (OCCUPANCY_GRID, COSTMAP), index)
        name = topic.strip("/").replace("/", "_")
    else:
        msg, name = bag_or_msg, ""
    return message_to_grid(
        msg,
        free_cost=free_cost,
        unknown_cost=unknown_cost,
        max_cost=max_cost,
        obstacle_threshold=obstacle_threshold,
        name=name,
        max_cells=max_cells,
    )


# -- grids to messages -------------------------------------------------------------------------
def grid_to_occupancy(
    grid: CostGrid,
    *,
    frame_id: str = "map",
    stamp_ns: int = 0,
    free_cost: float | None = None,
    max_cost: float | None = None,
) -> tuple[Any, tuple[float, float]]:
    """An OccupancyGrid message of ``grid`` and the (free_cost, max_cost) scale it used."""
    ts = typestore()
    free, max_c = _scale(grid, free_cost, max_cost, 100.0, 98)
    values = _levels(grid, free, max_c, 100.0, 98).astype(np.int8)
    values[grid.unknown_mask & grid.passable] = -1
    values[grid.obstacles] = 100
    T = ts.types
    info = T["nav_msgs/msg/MapMetaData"](
        map_load_time=_time(ts, stamp_ns),
        resolution=float(grid.resolution),
        width=grid.width,
        height=grid.height,
        origin=_pose(ts, grid),
    )
    msg = T[OCCUPANCY_GRID](
        header=_header(ts, frame_id, stamp_ns),
        info=info,
        data=np.ascontiguousarray(values[::-1]).ravel(),
    )
    return msg, (free, max_c)


def grid_to_costmap(
    grid: CostGrid,
    *,
    frame_id: str = "map",
    stamp_ns: int = 0,
    layer: str = "master",
    free_cost: float | None = None,
    max_cost: float | None = None,
) -> tuple[Any, tuple[float, float]]:
    """A nav2_msgs/Costmap message of ``grid`` (obstacles lethal) and the scale it used."""
    ts = typestore()
    levels = float(INSCRIBED - 1)
    free, max_c = _scale(grid, free_cost, max_cost, levels, INSCRIBED - 1)
    values = _levels(grid, free, max_c, levels, INSCRIBED - 1).astype(np.uint8)
    values[grid.unknown_mask & grid.passable] = NO_INFORMATION
    values[grid.obstacles] = LETHAL
    T = ts.types
    meta = T["nav2_msgs/msg/CostmapMetaData"](
        map_load_time=_time(ts, stamp_ns),
        update_time=_time(ts, stamp_ns),
        layer=layer,
        resolution=float(grid.resolution),
        size_x=grid.width,
        size_y=grid.height,
        origin=_pose(ts, grid),
    )
    msg = T[COSTMAP](
        header=_header(ts, frame_id, stamp_ns),
        metadata=meta,
        data=np.ascontiguousarray(values[::-1]).ravel(),
    )
    return msg, (free, max_c)


def write_occupancy_grid(
    grid: CostGrid,
    bag: str | os.PathLike[str],
    topic: str = "/map",
    *,
    frame_id: str = "map",
    stamp_ns: int = 0,
    storage: str = "sqlite3",
    free_cost: float | None = None,
    max_cost: float | None = None,
) -> tuple[float, float]:
    """Write ``grid`` as one nav_msgs/OccupancyGrid on ``topic`` to a new bag; returns the
    (free_cost, max_cost) scale, which :func:`read_occupancy_grid` takes to read it back."""
    msg, scale = grid_to_occupancy(
        grid, frame_id=frame_id, stamp_ns=stamp_ns, free_cost=free_cost, max_cost=max_cost
    )
    write_messages(bag, [(topic, OCCUPANCY_GRID, stamp_ns, msg)], storage=storage)
    return scale


def write_costmap(
    grid: CostGrid,
    bag: str | os.PathLike[str],
    topic: str = "/global_costmap/costmap_raw",
    *,
    frame_id: str = "map",
    stamp_ns: int = 0,
    storage: str = "sqlite3",
    free_cost: float | None = None,
    max_cost: float | None = None,
) -> tuple[float, float]:
    """Write ``grid`` as one nav2_msgs/Costmap on ``topic`` to a new bag; returns the scale."""
    msg, scale = grid_to_costmap(
        grid, frame_id=frame_id, stamp_ns=stamp_ns, free_cost=free_cost, max_cost=max_cost
    )
    write_messages(bag, [(topic, COSTMAP, stamp_ns, msg)], storage=storage)
    return scale


# -- helpers -----------------------------------------------------------------------------------
def _costs(free: Any, unknown: Any, max_c: Any) -> tuple[float, float, float]:
    f = _positive(free, "free_cost")
    u = 2.0 * f if unknown is None else _positive(unknown, "unknown_cost")
    m = 10.0 * f if max_c is None else _positive(max_c, "max_cost")
    if m < f:
        raise InputError(f"max_cost ({m}) must be >= free_cost ({f})")
    return f, u, m


def _positive(v: Any, name: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
        raise InputError(f"{name} must be a finite number > 0, got {v!r}")
    return float(v)


def _scale(grid: CostGrid, free: Any, max_c: Any, levels: float, top: int) -> tuple[float, float]:
    """The (free_cost, max_cost) to write with: as given, or from the grid's known costs, its
    dearest at the top level (so that reading with the returned scale gives the costs back)."""
    known = grid.cost[grid.passable & ~grid.unknown_mask]
    f = _positive(free, "free_cost") if free is not None else float(known.min(initial=1.0))
    if max_c is not None:
        m = _positive(max_c, "max_cost")
    else:
        dearest = float(known.max(initial=f))
        m = f + (dearest - f) * levels / top if dearest > f else 10.0 * f
    if m < f:
        raise InputError(f"max_cost ({m}) must be >= free_cost ({f})")
    return f, m


def _levels(grid: CostGrid, free: float, max_c: float, levels: float, top: int) -> np.ndarray:
    """Each passable cell's level: cost = free + (max - free) * level / levels, rounded."""
    cost = np.where(grid.passable, grid.cost, free)
    v = np.rint((cost - free) / (max_c - free) * levels) if max_c > free else np.zeros(grid.shape)
    return np.clip(v, 0, top).astype(np.int16)


def _time(ts: Any, stamp_ns: int) -> Any:
    sec, nsec = divmod(int(stamp_ns), 10**9)
    return ts.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)


def _header(ts: Any, frame_id: str, stamp_ns: int) -> Any:
    if not isinstance(frame_id, str) or not frame_id:
        raise InputError(f"frame_id must be a non-empty string, got {frame_id!r}")
    return ts.types["std_msgs/msg/Header"](stamp=_time(ts, stamp_ns), frame_id=frame_id)


def _pose(ts: Any, grid: CostGrid) -> Any:
    T = ts.types
    qx, qy, qz, qw = quaternion_from_yaw(grid.yaw)
    return T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=grid.origin[0], y=grid.origin[1], z=0.0),
        orientation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
    )
