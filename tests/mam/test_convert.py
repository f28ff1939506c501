"""MapPoints message <-> MapPointSet."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import mam
from mam import convert, synthetic
from robot.common.v1 import common_pb2
from robot.slam.v1 import slam_pb2
from runtime import codec


def _f32_points(n: int, seed: int = 0) -> mam.MapPointSet:
    """Points whose float fields are float32 values (what travels on the wire)."""
    rng = np.random.default_rng(seed)
    p = synthetic.room_map(n, rng) if n else mam.MapPointSet.empty()
    f32 = lambda a: a.astype(np.float32).astype(np.float64)  # noqa: E731
    return mam.MapPointSet(
        ids=rng.integers(0, 2**63, n, dtype=np.uint64) | np.uint64(2**63),
        positions=f32(p.positions),
        normals=p.normals,
        d_min=f32(p.d_min),
        d_max=f32(p.d_max),
        n_visible=p.n_visible,
        n_found=p.n_found,
    )


@pytest.mark.parametrize("n", [0, 1, 257])
def test_round_trip_through_bytes(n):
    pts = _f32_points(n)
    wire = convert.to_msg(pts).SerializeToString()
    msg = slam_pb2.MapPoints.FromString(wire)
    assert msg.total == n
    assert msg.positions.dtype == "<f4" and list(msg.positions.shape) == [n, 3]
    assert msg.ids.dtype == "<u8" and msg.n_visible.dtype == "<u4"
    back = convert.from_msg(msg)
    assert np.array_equal(back.ids, pts.ids)  # uint64 ids above 2**63 survive
    for name in ("positions", "d_min", "d_max", "n_visible", "n_found"):
        assert np.array_equal(getattr(back, name), getattr(pts, name)), name
    np.testing.assert_allclose(back.normals, pts.normals, atol=1e-6)
    # The wire is the fixed point: message -> points -> message is the identity on everything but normals.
    again = convert.to_msg(back)
    for name in ("ids", "positions", "min_distance", "max_distance", "n_visible", "n_found"):
        assert getattr(again, name) == getattr(msg, name), name


def test_ndarray_helpers():
    a = np.arange(24, dtype="<i2").reshape(2, 3, 4)
    nd = codec.to_ndarray(a)
    assert nd.dtype == "<i2" and list(nd.shape) == [2, 3, 4] and nd.data == a.tobytes()
    assert np.array_equal(codec.from_ndarray(nd), a)
    f = np.asfortranarray(np.arange(6, dtype=">f8").reshape(2, 3))
    assert np.array_equal(codec.from_ndarray(codec.to_ndarray(f)), f)


def test_bad_messages_are_rejected():
    msg = convert.to_msg(_f32_points(5))
    msg.positions.data = msg.positions.data[:-4]
    with pytest.raises(ValueError, match="bytes"):
        convert.from_msg(msg)
    msg = convert.to_msg(_f32_points(5))
    codec.to_ndarray(np.zeros((4, 3), np.float32), msg.normals)
    with pytest.raises(ValueError, match="normals"):
        convert.from_msg(msg)
    msg = convert.to_msg(_f32_points(5))
    msg.ClearField("n_found")
    with pytest.raises(ValueError, match="n_found"):
        convert.from_msg(msg)
    with pytest.raises(ValueError, match="dtype"):
        codec.from_ndarray(common_pb2.NdArray(dtype="|O", shape=[1], data=b"\0" * 8))
    msg = convert.to_msg(_f32_points(5))
    pos = codec.from_ndarray(msg.positions).copy()
    pos[2, 1] = np.nan
    codec.to_ndarray(pos, msg.positions)
    with pytest.raises(ValueError, match="finite"):
        convert.from_msg(msg)


def test_an_empty_message_is_an_empty_set():
    assert len(convert.from_msg(slam_pb2.MapPoints())) == 0


def test_predictions_survive_the_wire(camera):
    rng = np.random.default_rng(5)
    pts = _f32_points(2000, seed=5)
    poses = synthetic.free_poses(synthetic.wall_grid(), 50, rng)
    direct = mam.predict(pts, camera, poses)
    via_wire = mam.predict(
        convert.from_msg(slam_pb2.MapPoints.FromString(convert.to_msg(pts).SerializeToString())), camera, poses
    )
    assert direct.tolist() == via_wire.tolist()


def _with_decayed(pts: mam.MapPointSet, seed: int = 1) -> mam.MapPointSet:
    rng = np.random.default_rng(seed)
    f32 = lambda a: a.astype(np.float32).astype(np.float64)  # noqa: E731
    vd = f32(rng.uniform(0.0, 20.0, len(pts)))
    return mam.MapPointSet(pts.ids, pts.positions, pts.normals, pts.d_min, pts.d_max, pts.n_visible, pts.n_found,
                           vd, f32(vd * rng.uniform(0.0, 1.0, len(pts))))


@pytest.mark.parametrize("n", [0, 1, 257])
def test_forgotten_counts_round_trip(n):
    pts = _with_decayed(_f32_points(n))
    msg = slam_pb2.MapPoints.FromString(convert.to_msg(pts).SerializeToString())
    assert msg.visible_decayed.dtype == "<f4" and list(msg.visible_decayed.shape) == [n]
    back = convert.from_msg(msg)
    assert back.has_decayed
    for name in ("visible_decayed", "found_decayed", "n_visible", "n_found"):
        assert np.array_equal(getattr(back, name), getattr(pts, name)), name
    again = convert.to_msg(back)
    assert again.visible_decayed == msg.visible_decayed and again.found_decayed == msg.found_decayed


def test_an_older_publisher_without_forgotten_counts_gets_the_cumulative_ratio(camera):
    pts = _with_decayed(_f32_points(2000, seed=5))
    msg = convert.to_msg(pts)
    msg.ClearField("visible_decayed")
    msg.ClearField("found_decayed")
    back = convert.from_msg(msg)
    assert not back.has_decayed and back.visible_decayed is None and back.found_decayed is None
    poses = synthetic.free_poses(synthetic.wall_grid(), 50, np.random.default_rng(5))
    cumulative = dataclasses.replace(mam.DEFAULT_CONFIG, ratio_forget=False)
    assert mam.predict(back, camera, poses).tolist() == mam.predict(pts, camera, poses, cumulative).tolist()
    assert mam.predict(back, camera, poses).tolist() != mam.predict(pts, camera, poses).tolist()
    # only one of the two: refused
    msg = convert.to_msg(pts)
    msg.ClearField("found_decayed")
    with pytest.raises(ValueError, match="together"):
        convert.from_msg(msg)
