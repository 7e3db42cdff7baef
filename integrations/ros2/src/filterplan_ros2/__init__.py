"""filterplan for ROS 2 users, without a ROS install: maps from rosbag2 bags and messages
(nav_msgs/OccupancyGrid, nav2_msgs/Costmap) as CostGrids, and plans back as nav_msgs/Path and
geometry_msgs/PolygonStamped messages, all through real rosbag2 files written and read by
``rosbags`` (sqlite3 and mcap storage).

>>> import filterplan_ros2
>>> sorted(filterplan_ros2.__all__)[:3]
['grid_to_costmap', 'grid_to_occupancy', 'message_to_grid']
"""

from __future__ import annotations

from filterplan_ros2.bags import read_message, typestore, write_messages
from filterplan_ros2.grids import (
    grid_to_costmap,
    grid_to_occupancy,
    message_to_grid,
    quaternion_from_yaw,
    read_occupancy_grid,
    write_costmap,
    write_occupancy_grid,
    yaw_from_quaternion,
)
from filterplan_ros2.paths import outline_messages, path_message, write_paths

__all__ = [
    "grid_to_costmap",
    "grid_to_occupancy",
    "message_to_grid",
    "outline_messages",
    "path_message",
    "quaternion_from_yaw",
    "read_message",
    "read_occupancy_grid",
    "typestore",
    "write_costmap",
    "write_messages",
    "write_occupancy_grid",
    "write_paths",
    "yaw_from_quaternion",
]
