"""The benchmark drives shipped as named waypoints in the world files: `detour` (the feature-aware drive
of replay.world_check) in both paper worlds, and a closed `loop` of at least 10 m in the maze."""

import math

import numpy as np
import pytest

from replay.route import robot_route_radius
from replay.trajectory import waypoint_poses
from replay.world import load_world
from replay.world_check import detour_waypoints


def clearance(world, xy: np.ndarray) -> float:
    best = math.inf
    for w in world.walls:
        a, b = np.array(w.a, float), np.array(w.b, float)
        u = (b - a) / np.linalg.norm(b - a)
        a2, b2 = a - u * w.thickness / 2, b + u * w.thickness / 2
        d = b2 - a2
        t = np.clip((xy - a2) @ d / (d @ d), 0, 1)
        best = min(best, float((np.linalg.norm(xy - (a2 + t[:, None] * d), axis=1) - w.thickness / 2).min()))
    return best


@pytest.mark.parametrize("name", ["paper_env1", "paper_env2"])
def test_paper_worlds_ship_their_detour(name):
    w = load_world(name)
    wps = detour_waypoints(w)
    assert wps[0] == pytest.approx(w.start)
    gx, gy, _ = w.goal("goal")
    assert math.hypot(wps[-1][0] - gx, wps[-1][1] - gy) < 1e-6
    xy = np.array(waypoint_poses(wps))[:, :2]
    assert clearance(w, xy) > robot_route_radius()


def test_maze_loop_is_closed_long_and_clear_of_the_walls():
    w = load_world("maze")
    poses = np.array(waypoint_poses(w.waypoints["loop"], 0.05, math.radians(3)))
    length = float(np.sum(np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1)))
    assert length >= 10.0
    assert poses[-1][:2] == pytest.approx(poses[0][:2])
    # in the west corridor, beside the robot's start (0.1 m north of it: facing the south wall from the start
    # itself the camera would stop 0.4 m from it, at the edge of its depth range)
    assert math.hypot(poses[0][0] - w.start[0], poses[0][1] - w.start[1]) <= 0.15 and poses[0][2] == pytest.approx(
        w.start[2])
    assert clearance(w, poses[:, :2]) > robot_route_radius()


def test_a_world_without_a_detour_is_named_in_the_error():
    with pytest.raises(KeyError, match="maze"):
        detour_waypoints(load_world("maze"))
