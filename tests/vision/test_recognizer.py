"""The recognizer's stages on rendered frames: floor removal, colour, shape, hollow, MAP, position, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from vision_helpers import CAM, capture, frame, in_base, obj, recognizer, world

from vision import core
from vision.core import Frame, Recognizer


@pytest.mark.parametrize("floor", ["floor_yellow", "floor_grey"])
def test_an_empty_floor_and_a_wall_give_no_detections(floor):
    rec = recognizer()
    for seed in range(3):
        res = rec.process(frame(world([], floor=floor), seed=seed))
        assert res.status == core.OK, res.reason
        assert res.detections == []
        assert res.floor.refined and res.floor.plane.h == pytest.approx(0.29, abs=0.005)


CASES = [  # kind, colour, hollow, x, y, floor (theta 0.8: the model's accuracy is the benchmark's business)
    ("cube", "red", False, 0.6, 0.05, "floor_yellow"),
    ("ball", "blue", False, 0.7, -0.1, "floor_grey"),
    ("cylinder", "light_green", False, 0.55, 0.12, "floor_yellow"),
    ("cube", "yellow", False, 0.65, 0.0, "floor_yellow"),  # the hard case: yellow on yellow
    ("star", "orange", True, 0.6, -0.05, "floor_yellow"),  # the report's Patric: no depth of its own
    ("hollow_cube", "green", True, 0.55, 0.1, "floor_grey"),
    ("cross", "purple", True, 0.7, 0.1, "floor_yellow"),
]


@pytest.mark.parametrize("kind,colour,hollow,x,y,floor", CASES)
def test_objects_are_named_by_colour_and_shape_and_placed(kind, colour, hollow, x, y, floor):
    w = world([obj(kind, colour, x, y, theta=0.8, hollow=hollow)], floor=floor)
    shape = kind if kind == "hollow_cube" or not hollow else f"hollow_{kind}"
    rec = recognizer()
    for seed in range(2):
        res = rec.process(frame(w, seed=seed))
        assert res.status == core.OK, res.reason
        assert len(res.detections) == 1, [d.label for d in res.detections]
        d = res.detections[0]
        assert (d.colour, d.shape, d.hollow) == (colour, shape, hollow), (d.label, d.shape_probabilities)
        assert d.label == f"{colour}_{shape}"
        assert 0.0 < d.probability <= 1.0
        assert d.probability == pytest.approx(d.colour_probabilities[colour] * d.shape_probabilities[shape])
        assert sum(d.colour_probabilities.values()) == pytest.approx(1.0)
        assert sum(d.shape_probabilities.values()) == pytest.approx(1.0)
        err = float(np.hypot(*(d.position_base[:2] - in_base((0, 0, 0), x, y))))
        assert err < 0.03, err
        assert (d.coverage < 0.3) == hollow  # report eq. 25: hollow objects return little depth


def test_two_objects_side_by_side_are_two_detections():
    w = world([obj("cube", "red", 0.6, 0.08), obj("ball", "green", 0.6, -0.08)])
    res = recognizer().process(frame(w))
    got = sorted(d.label for d in res.detections)
    assert got == ["green_ball", "red_cube"]


def test_objects_beyond_max_range_or_above_max_height_are_ignored():
    w = world([obj("cube", "red", 2.6, 0.0)], wall_at=3.0)
    res = recognizer().process(frame(w))
    assert res.detections == []  # 2.5 m away, beyond max_range 2.0


def test_tilt_from_the_imu_rotates_the_predicted_floor():
    """A robot pitched forward (braking): the frame is rendered with the body tilted; the prediction from the
    IMU's tilt starts the floor fit at the right plane."""
    from vision.floor import plane_from_mount, tilted_mount

    tilt = 0.04
    T_tilted = tilted_mount(CAM.T_base_camera, tilt)
    rgb, depth = capture(world([obj("cube", "blue", 0.6, 0.0)]), T_base_camera=T_tilted)
    res = recognizer().process(Frame(rgb, depth, CAM, tilt=tilt))
    assert res.status == core.OK
    true = plane_from_mount(T_tilted)
    assert res.floor.plane.angle_to(true) < math.radians(0.3)
    assert [d.label for d in res.detections] == ["blue_cube"]


@pytest.mark.parametrize("tilt", [0.12, 0.2])
def test_braking_read_as_tilt_does_not_lose_the_floor(tilt):
    """The IMU's tilt (eq. 18) is the accelerometer's forward reading, so braking at 1-2 m/s^2 reads as
    0.1-0.2 rad while the camera stays nearly level (the maze test saw no_floor from this): the level floor
    is still found and the same object named."""
    f = frame(world([obj("cube", "red", 0.7, 0.0)], floor="floor_grey"))
    res = recognizer().process(Frame(f.rgb, f.depth, CAM, tilt=tilt))
    assert res.status == core.OK, res.reason
    assert res.floor.plane.h == pytest.approx(0.29, abs=0.005)
    assert [d.label for d in res.detections] == ["red_cube"]


def test_a_frame_gives_the_same_result_whatever_came_before():
    """RANSAC is seeded per frame (by its stamp): skipped or extra frames before it change nothing."""
    w = world([obj("ball", "blue", 0.7, -0.1)], floor="floor_grey")
    f = frame(w, seed=1)
    f.stamp = 12.3
    a = recognizer().process(f)
    rec = recognizer()
    for seed in range(3):
        rec.process(frame(w, seed=seed))
    b = rec.process(f)
    assert a.floor.inliers == b.floor.inliers and np.array_equal(a.floor.plane.n, b.floor.plane.n)
    assert [(d.label, tuple(d.position_base)) for d in a.detections] == \
        [(d.label, tuple(d.position_base)) for d in b.detections]


def test_bad_input_is_reported_and_gives_no_detections():
    rec = recognizer()
    f = frame(world([obj("cube", "red", 0.6, 0.0)]))
    no_depth = rec.process(Frame(f.rgb, np.zeros_like(f.depth), CAM))
    assert (no_depth.status, no_depth.detections) == (core.NO_DEPTH, [])
    assert "no depth" in no_depth.reason
    bright = rec.process(Frame(np.full_like(f.rgb, 255), f.depth, CAM))
    assert (bright.status, bright.detections) == (core.OVER_EXPOSED, [])
    dark = rec.process(Frame((f.rgb // 20).astype(np.uint8), f.depth, CAM))
    assert (dark.status, dark.detections) == (core.UNDER_EXPOSED, [])
    wrong = rec.process(Frame(f.rgb[:, :100], f.depth, CAM))
    assert wrong.status == core.BAD_FRAME and "differ" in wrong.reason
    none = Recognizer(None).process(f)
    assert (none.status, none.detections) == (core.NO_MODEL, [])


def test_no_floor_in_view_gives_no_detections():
    """The camera faces a wall 0.3 m away: no floor in view, nothing is claimed."""
    w = world([], wall_at=0.45)
    res = recognizer().process(frame(w))
    assert res.status == core.NO_FLOOR and res.detections == []
    assert "floor not in view" in res.reason
