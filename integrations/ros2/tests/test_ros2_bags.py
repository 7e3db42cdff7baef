"""ROS 2 without ROS: real rosbag2 files (sqlite3 and mcap) written and read back with rosbags --
maps exact cell by cell with their resolution (float32), origin and yaw; Nav2 costmap values;
nav_msgs/Path per sequence in cost order; corridor outlines."""

from __future__ import annotations

import math

import numpy as np
import pytest
from filterplan_ros2 import (
    grid_to_costmap,
    grid_to_occupancy,
    message_to_grid,
    quaternion_from_yaw,
    read_occupancy_grid,
    typestore,
    write_costmap,
    write_messages,
    write_occupancy_grid,
    write_paths,
    yaw_from_quaternion,
)
from rosbags.rosbag2 import Reader
from shapely.geometry import Polygon

from filterplan.corridors.plan import plan_corridors_full
from filterplan.errors import InputError
from filterplan.maps.generate import DEFAULT_GOAL, DEFAULT_START, load_default_map
from filterplan.maps.grid import CostGrid

STORAGES = ("sqlite3", "mcap")


def occupancy_msg(data: np.ndarray, res=0.05, origin=(-12.5, 3.25), yaw=0.4, frame="map"):
    """A nav_msgs/OccupancyGrid as a ROS node publishes it (ROS rows: row 0 at the bottom)."""
    ts = typestore()
    T = ts.types
    h, w = data.shape
    qx, qy, qz, qw = quaternion_from_yaw(yaw)
    info = T["nav_msgs/msg/MapMetaData"](
        map_load_time=T["builtin_interfaces/msg/Time"](sec=0, nanosec=0),
        resolution=res,
        width=w,
        height=h,
        origin=T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=origin[0], y=origin[1], z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        ),
    )
    header = T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=5, nanosec=0), frame_id=frame
    )
    return T["nav_msgs/msg/OccupancyGrid"](
        header=header, info=info, data=data.astype(np.int8).ravel()
    )


def random_occupancy(h=37, w=53, seed=1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    values = np.concatenate([[-1, 100], np.arange(0, 99)])
    return rng.choice(values, size=(h, w)).astype(np.int8)


def bag_messages(path) -> list[tuple[str, str, int, object]]:
    ts = typestore()
    with Reader(path) as r:
        return [
            (c.topic, c.msgtype, t, ts.deserialize_cdr(raw, c.msgtype))
            for c, t, raw in r.messages()
        ]


# -- maps --------------------------------------------------------------------------------------
@pytest.mark.parametrize("storage", STORAGES)
def test_occupancy_grid_round_trip_through_a_real_bag(tmp_path, storage):
    data = random_occupancy()
    data[data == 99] = 100  # 99 reads as an obstacle and is written back as 100
    src = occupancy_msg(data, yaw=0.4)
    bag = tmp_path / "map_bag"
    write_messages(bag, [("/map", "nav_msgs/msg/OccupancyGrid", 1, src)], storage=storage)
    g = read_occupancy_grid(bag, "/map")
    # the message's rows run up from the origin: CostGrid row 0 is the top
    assert g.shape == data.shape
    np.testing.assert_array_equal(g.unknown_mask, data[::-1] == -1)
    np.testing.assert_array_equal(g.obstacles, data[::-1] == 100)
    free = (data[::-1] >= 0) & (data[::-1] < 99)
    np.testing.assert_array_equal(g.cost[free], 1.0 + 9.0 * data[::-1][free] / 100.0)
    assert g.resolution == float(np.float32(0.05))  # the message's float32
    assert g.origin == (-12.5, 3.25) and g.yaw == 0.4
    # back into a second bag and read again: equal cell by cell
    bag2 = tmp_path / "map_bag2"
    scale = write_occupancy_grid(g, bag2, "/map", free_cost=1.0, max_cost=10.0, storage=storage)
    assert scale == (1.0, 10.0)
    h = read_occupancy_grid(bag2)
    np.testing.assert_array_equal(h.cost, g.cost)
    np.testing.assert_array_equal(h.unknown_mask, g.unknown_mask)
    assert (h.resolution, h.origin, h.yaw) == (g.resolution, g.origin, g.yaw)
    ((_, _, _, msg),) = bag_messages(bag2)
    np.testing.assert_array_equal(msg.data, data.ravel())  # the same message data
    assert msg.header.frame_id == "map"


@pytest.mark.parametrize("storage", STORAGES)
def test_any_grid_round_trips_with_the_returned_scale(tmp_path, storage):
    grid = load_default_map()
    grid = grid.copy(origin=(4.0, -7.5), yaw=-2.1, unknown=grid.cost > 2.5)
    scale = write_occupancy_grid(grid, tmp_path / "b", storage=storage)
    h = read_occupancy_grid(tmp_path / "b", free_cost=scale[0], max_cost=scale[1])
    np.testing.assert_array_equal(h.obstacles, grid.obstacles)
    np.testing.assert_array_equal(h.unknown_mask, grid.unknown_mask & grid.passable)
    known = grid.passable & ~grid.unknown_mask
    # 99 levels: costs within half a level of the original
    half = (scale[1] - scale[0]) / 200
    assert np.abs(h.cost[known] - grid.cost[known]).max() <= half * (1 + 1e-9)
    assert (h.origin, h.yaw) == (grid.origin, grid.yaw)
    assert h.resolution == float(np.float32(grid.resolution))
    # world coordinates agree: the same cell is at the same place
    cells = np.array([[0, 0], [399, 0], [0, 299], [123, 45]])
    np.testing.assert_allclose(h.cell_to_world(cells), grid.cell_to_world(cells), atol=1e-9)


@pytest.mark.parametrize("storage", STORAGES)
def test_nav2_costmap_values(tmp_path, storage):
    ts = typestore()
    T = ts.types
    raw = np.array([[0, 1, 126, 252], [253, 254, 255, 0]], dtype=np.uint8)  # ROS rows
    qx, qy, qz, qw = quaternion_from_yaw(-0.25)
    meta = T["nav2_msgs/msg/CostmapMetaData"](
        map_load_time=T["builtin_interfaces/msg/Time"](sec=0, nanosec=0),
        update_time=T["builtin_interfaces/msg/Time"](sec=0, nanosec=0),
        layer="master",
        resolution=0.1,
        size_x=4,
        size_y=2,
        origin=T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=1.5, y=-2.0, z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        ),
    )
    header = T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="map"
    )
    msg = T["nav2_msgs/msg/Costmap"](header=header, metadata=meta, data=raw.ravel())
    bag = tmp_path / "costmap"
    write_messages(bag, [("/costmap_raw", "nav2_msgs/msg/Costmap", 7, msg)], storage=storage)
    g = read_occupancy_grid(bag, "/costmap_raw")
    top, bottom = g.cost  # grid row 0 is ROS row 1
    assert bottom[0] == 1.0 and bottom[1] == pytest.approx(1 + 9 / 252)
    assert bottom[2] == pytest.approx(1 + 9 * 126 / 252) and bottom[3] == 10.0
    assert np.isinf(top[0]) and np.isinf(top[1])  # inscribed and lethal
    assert g.unknown_mask.tolist() == [[False, False, True, False], [False] * 4]
    assert (g.origin, g.yaw, g.resolution) == ((1.5, -2.0), -0.25, float(np.float32(0.1)))
    # inscribed cells passable on request, at the highest cost
    soft = read_occupancy_grid(bag, "/costmap_raw", obstacle_threshold=254)
    assert soft.cost[0, 0] == pytest.approx(1 + 9 * 253 / 252) and np.isinf(soft.cost[0, 1])
    # written back as a Costmap: the same values (inscribed become lethal)
    bag2 = tmp_path / "costmap2"
    write_costmap(g, bag2, free_cost=1.0, max_cost=10.0, storage=storage)
    ((topic, msgtype, _, out),) = bag_messages(bag2)
    assert (topic, msgtype) == ("/global_costmap/costmap_raw", "nav2_msgs/msg/Costmap")
    expect = raw.copy()
    expect[1, 0] = 254
    np.testing.assert_array_equal(out.data.reshape(2, 4), expect)


def test_nav2_inscribed_cells_published_as_occupancy_99_are_obstacles():
    data = np.array([[0, 98, 99, 100, -1]], dtype=np.int8)
    g = message_to_grid(occupancy_msg(data))
    assert np.isinf(g.cost[0, 2:4]).all() and np.isfinite(g.cost[0, :2]).all()
    g = message_to_grid(occupancy_msg(data), obstacle_threshold=100, free_cost=2.0, max_cost=4.0)
    assert g.cost[0, 2] == 2.0 + 2.0 * 0.99 and g.unknown_cost == 4.0


def test_yaw_from_quaternion_is_exact_for_written_yaws():
    rng = np.random.default_rng(3)
    for yaw in [0.0, math.pi, -math.pi / 2, *rng.uniform(-math.pi, math.pi, 2000)]:
        yaw = float(yaw)
        q = quaternion_from_yaw(yaw)
        got = yaw_from_quaternion(*q)
        # the same message again, and the same yaw to the ulp (some yaws share a quaternion)
        assert quaternion_from_yaw(got) == q
        assert abs(got - yaw) <= 2 * math.ulp(yaw) or abs(abs(got) - math.pi) < 1e-15
    assert yaw_from_quaternion(0, 0, 0, 2.0) == 0.0  # not normalised: still a rotation
    with pytest.raises(InputError, match="tilted"):
        yaw_from_quaternion(0.3, 0.0, 0.0, 0.95)
    with pytest.raises(InputError, match="not a rotation"):
        yaw_from_quaternion(0, 0, 0, 0)


# -- paths and outlines ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def planned():
    grid = load_default_map().copy(origin=(30.0, -20.0), yaw=0.3)
    return grid, plan_corridors_full(grid, DEFAULT_START, DEFAULT_GOAL, "10%").plan


@pytest.mark.parametrize("storage", STORAGES)
def test_write_paths_one_path_per_sequence_in_cost_order(tmp_path, planned, storage):
    grid, plan = planned
    bag = tmp_path / "paths"
    counts = write_paths(plan, grid, bag, map_topic="/map", storage=storage, stamp_ns=10**9)
    seqs = list(plan.sequences(limit=100))
    assert counts == {"/map": 1, "/filterplan/paths": len(seqs), "/filterplan/corridors": 7}
    msgs = bag_messages(bag)
    paths = sorted((t, m) for topic, _, t, m in msgs if topic == "/filterplan/paths")
    assert len(paths) == len(seqs) >= 2
    for (stamp, msg), seq in zip(paths, seqs, strict=True):
        route = plan.route(seq, grid)
        world = route.world(grid)
        xy = np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses])
        np.testing.assert_array_equal(xy, world)  # float64 positions, map frame, yaw applied
        assert msg.header.frame_id == "map" and all(p.header.frame_id == "map" for p in msg.poses)
        assert stamp == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        # orientation along the route: each pose faces the next one
        for a, b in zip(msg.poses[:-1], msg.poses[1:], strict=True):
            q = a.pose.orientation
            yaw = yaw_from_quaternion(q.x, q.y, q.z, q.w)
            dx, dy = b.pose.position.x - a.pose.position.x, b.pose.position.y - a.pose.position.y
            assert yaw == pytest.approx(math.atan2(dy, dx), abs=1e-12)
        ends = [grid.world_to_cell(xy[0]).tolist(), grid.world_to_cell(xy[-1]).tolist()]
        assert ends == [list(plan.start), list(plan.goal)]
    stamps = [s for s, _ in paths]
    assert stamps == sorted(stamps) and stamps[0] == 10**9
    outlines = [m for topic, _, _, m in msgs if topic == "/filterplan/corridors"]
    for m in outlines:
        ring = [(p.x, p.y) for p in m.polygon.points]
        poly = Polygon(ring)
        assert poly.is_valid and poly.exterior.is_ccw and ring[0] != ring[-1]
    ((_, _, _, occ),) = [m for m in msgs if m[0] == "/map"]
    assert (occ.info.width, occ.info.height) == (grid.width, grid.height)


def test_write_paths_limit_and_bad_input(tmp_path, planned):
    grid, plan = planned
    assert write_paths(plan, grid, tmp_path / "one", limit=1, outlines_topic=None) == {
        "/filterplan/paths": 1
    }
    with pytest.raises(InputError, match="exists already"):
        write_paths(plan, grid, tmp_path / "one")
    with pytest.raises(InputError, match="grid is 2 x 2"):
        write_paths(plan, CostGrid(np.ones((2, 2))), tmp_path / "x")
    with pytest.raises(InputError, match="ROS topic name"):
        write_paths(plan, grid, tmp_path / "x", topic="paths")
    with pytest.raises(InputError, match="limit must be"):
        write_paths(plan, grid, tmp_path / "x", limit=-1)
    with pytest.raises(InputError, match="storage must be"):
        write_paths(plan, grid, tmp_path / "x", storage="bag")
    assert not (tmp_path / "x").exists()


# -- bad input ---------------------------------------------------------------------------------
def test_bad_bags_and_messages_give_one_line(tmp_path):
    data = random_occupancy(3, 4)
    bag = tmp_path / "b"
    write_messages(bag, [("/map", "nav_msgs/msg/OccupancyGrid", 1, occupancy_msg(data))])
    cases = [
        (lambda: read_occupancy_grid(tmp_path / "missing"), "bag not found"),
        (
            lambda: read_occupancy_grid(bag, "/costmap"),
            "no topic '/costmap' in the bag (topics: /map)",
        ),
        (lambda: read_occupancy_grid(bag, index=3), "has 1 message(s), no index 3"),
        (lambda: read_occupancy_grid(bag, free_cost=0), "free_cost must be"),
        (lambda: read_occupancy_grid(bag, max_cells=5), "over the limit of 5"),
        (lambda: message_to_grid(object()), "expected an OccupancyGrid or a Costmap"),
        (lambda: grid_to_occupancy(CostGrid(np.ones((2, 2))), frame_id=""), "frame_id must be"),
    ]
    for call, message in cases:
        with pytest.raises(InputError) as exc:
            call()
        assert message in str(exc.value) and "\n" not in str(exc.value)
    bad = occupancy_msg(data)
    bad.data[0] = -5
    with pytest.raises(InputError, match=r"value -5 at cell \(0, 2\) is outside -1..100"):
        message_to_grid(bad)
    short = occupancy_msg(data)
    short.data = short.data[:-1]
    with pytest.raises(InputError, match="data has 11 values, width x height is 4 x 3"):
        message_to_grid(short)
    tilted = occupancy_msg(data)
    tilted.info.origin.orientation.x = 0.5
    with pytest.raises(InputError, match="tilted"):
        message_to_grid(tilted)
    # a topic of another type
    other = tmp_path / "other"
    grid = CostGrid(np.ones((2, 2)))
    msg, _ = grid_to_costmap(grid)
    write_messages(other, [("/map", "nav2_msgs/msg/Costmap", 1, msg)])
    assert read_occupancy_grid(other).shape == (2, 2)  # Costmap is accepted too
    path_bag = tmp_path / "paths"
    plan = plan_corridors_full(load_default_map(), DEFAULT_START, DEFAULT_GOAL, "10%").plan
    write_paths(plan, load_default_map(), path_bag, limit=1, outlines_topic=None)
    with pytest.raises(InputError, match="carries nav_msgs/msg/Path, expected"):
        read_occupancy_grid(path_bag, "/filterplan/paths")
    # the .db3 file itself works as well as the bag directory
    (db3,) = bag.glob("*.db3")
    assert read_occupancy_grid(db3).shape == (3, 4)
