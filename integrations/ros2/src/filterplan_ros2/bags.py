"""rosbag2 files through rosbags: the type store (ROS 2 Jazzy plus nav2_msgs' costmap messages),
reading one message of a topic, writing messages to a new bag (sqlite3 or mcap).

>>> ts = typestore()
>>> "nav2_msgs/msg/Costmap" in ts.types and "nav_msgs/msg/OccupancyGrid" in ts.types
True
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from functools import lru_cache
from pathlib import Path
from typing import Any

from filterplan.errors import InputError

__all__ = [
    "typestore",
    "read_message",
    "write_messages",
    "STORAGES",
    "COSTMAP",
    "OCCUPANCY_GRID",
    "NAV2_MSGS",
]

OCCUPANCY_GRID = "nav_msgs/msg/OccupancyGrid"
COSTMAP = "nav2_msgs/msg/Costmap"
#: rosbag2 storage plugins a bag can be written with.
STORAGES = ("sqlite3", "mcap")

#: nav2_msgs definitions the ROS 2 type stores lack (nav2_msgs/msg/*.msg, Nav2 Humble..Kilted).
NAV2_MSGS = {
    "nav2_msgs/msg/CostmapMetaData": """\
builtin_interfaces/Time map_load_time
builtin_interfaces/Time update_time
string layer
float32 resolution
uint32 size_x
uint32 size_y
geometry_msgs/Pose origin
""",
    COSTMAP: """\
std_msgs/Header header
nav2_msgs/CostmapMetaData metadata
uint8[] data
""",
}


@lru_cache(maxsize=1)
def typestore() -> Any:
    """The ROS 2 Jazzy type store with nav2_msgs/Costmap and CostmapMetaData registered."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    types: dict[str, Any] = {}
    for name, text in NAV2_MSGS.items():
        types.update(get_types_from_msg(text, name))
    ts.register(types)
    return ts


def read_message(
    bag: str | os.PathLike[str], topic: str, msgtypes: tuple[str, ...], index: int = -1
) -> tuple[Any, str]:
    """Message ``index`` (default the last) of ``topic`` in a rosbag2 bag, and its type.

    ``bag`` is the bag directory or its .db3 / .mcap file. InputError names the problem: no
    bag, no such topic (listing those there are), another message type, no message.
    """
    from rosbags.rosbag2 import Reader

    p = Path(bag)
    if not p.exists():
        raise InputError(f"bag not found: {p}")
    try:
        with Reader(p) as reader:
            conns = [c for c in reader.connections if c.topic == topic]
            if not conns:
                there = ", ".join(sorted({c.topic for c in reader.connections})) or "none"
                raise InputError(f"{p.name}: no topic {topic!r} in the bag (topics: {there})")
            wrong = sorted({c.msgtype for c in conns} - set(msgtypes))
            if wrong:
                raise InputError(
                    f"{p.name}: topic {topic} carries {', '.join(wrong)}, "
                    f"expected {' or '.join(msgtypes)}"
                )
            raws = [(con.msgtype, raw) for con, _, raw in reader.messages(connections=conns)]
    except InputError:
        raise
    except Exception as e:  # rosbags raises ReaderError, KeyError, sqlite and mcap errors
        raise InputError(f"{p.name}: cannot read the bag ({type(e).__name__}: {e})") from None
    if not raws:
        raise InputError(f"{p.name}: topic {topic} has no message")
    if not -len(raws) <= index < len(raws):
        raise InputError(f"{p.name}: topic {topic} has {len(raws)} message(s), no index {index}")
    msgtype, raw = raws[index]
    try:
        return typestore().deserialize_cdr(raw, msgtype), msgtype
    except Exception as e:
        raise InputError(f"{p.name}: cannot decode {msgtype} on {topic} ({e})") from None


def write_messages(
    bag: str | os.PathLike[str],
    messages: Iterable[tuple[str, str, int, Any]],
    *,
    storage: str = "sqlite3",
) -> Path:
    """Write ``(topic, msgtype, timestamp_ns, message)`` items to a new rosbag2 bag.

    rosbag2 bags are directories written once: an existing path is refused, never replaced.
    A failed write removes the half-written bag.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer

    if storage not in STORAGES:
        raise InputError(f"storage must be one of {', '.join(STORAGES)}, got {storage!r}")
    p = Path(bag)
    if p.exists():
        raise InputError(f"bag {p} exists already: rosbag2 bags are written new, choose a new path")
    if not p.parent.is_dir():
        raise InputError(f"cannot write bag {p}: directory {p.parent} does not exist")
    plugin = StoragePlugin.SQLITE3 if storage == "sqlite3" else StoragePlugin.MCAP
    ts = typestore()
    writer = Writer(p, version=Writer.VERSION_LATEST, storage_plugin=plugin)
    try:
        writer.open()
        conns: dict[str, Any] = {}
        for topic, msgtype, stamp, msg in messages:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=ts)
            writer.write(conns[topic], int(stamp), ts.serialize_cdr(msg, msgtype))
        writer.close()
    except BaseException as e:
        _abort(writer, p)
        if isinstance(e, InputError | KeyboardInterrupt):
            raise
        raise InputError(f"cannot write bag {p}: {type(e).__name__}: {e}") from None
    return p


def _abort(writer: Any, p: Path) -> None:
    import contextlib
    import shutil

    with contextlib.suppress(Exception):  # the writer may not have opened: nothing to close
        writer.abort()
    shutil.rmtree(p, ignore_errors=True)
