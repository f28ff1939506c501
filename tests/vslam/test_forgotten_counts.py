"""The map points' forgotten found/visible counts (the MAM's association ratio), on plain values."""

from __future__ import annotations

import numpy as np
import pytest

import mam
from mam.reference import decayed_ratio_weight
from mam.types import RATIO_ONE
from robot.slam.v1 import slam_pb2
from runtime.msgs import common
from vslam.config import VslamConfig
from vslam.convert import map_points_msg, point_set
from vslam.features import Features
from vslam.map import Map
from vslam.persist import load_map, save_map


def _feats(n: int) -> Features:
    return Features(uv=np.tile([160.0, 120.0], (n, 1)), octave=np.zeros(n, np.int64), angle=np.zeros(n),
                    desc=np.zeros((n, 32), np.uint8), depth=np.full(n, 1.5), cell=16.0, ncols=1, nrows=1,
                    grid_start=np.array([0, n], np.int64), grid_idx=np.arange(n, dtype=np.int64))


def _map(n: int = 3) -> tuple[Map, np.ndarray]:
    m = Map(8, 1.2)
    kf = m.new_keyframe(0.0, np.eye(4), _feats(n))
    pos = np.c_[np.linspace(-0.2, 0.2, n), np.zeros(n), np.full(n, 1.5)]
    ids = m.add_points(kf, np.arange(n), pos)
    m.normal[ids] = (0.0, 0.0, 1.0)
    m.dmin[ids], m.dmax[ids] = 0.5, 3.0
    return m, ids


def test_new_points_start_as_the_cumulative_counts():
    m, ids = _map()
    assert m.vis_decay[ids].tolist() == [1.0] * 3 and m.found_decay[ids].tolist() == [1.0] * 3
    assert m.n_visible[ids].tolist() == [1] * 3 and m.n_found[ids].tolist() == [1] * 3


def test_a_point_found_then_missed_n_times_falls_as_by_hand():
    """Point 0 is found once more, then predicted visible but missed 5 times (lam 0.9); point 1 is never
    predicted visible; point 2 is found every time. By hand: after the find v = 0.9 + 1 = 1.9, f = 1.9; after
    5 misses v = 1.9 * 0.9**5 + (1 - 0.9**5) / 0.1, f = 1.9 * 0.9**5."""
    lam = 0.9
    m, ids = _map()
    m.count_sightings(np.array([0, 2]), np.array([0, 2]), lam)
    assert m.vis_decay[0] == pytest.approx(1.9) and m.found_decay[0] == pytest.approx(1.9)
    weights = []
    for _ in range(5):
        m.count_sightings(np.array([0, 2]), np.array([2]), lam)
        weights.append((m.found_decay[0] + 1.0) / (m.vis_decay[0] + 2.0))
    v = 1.9 * lam**5 + (1 - lam**5) / (1 - lam)
    f = 1.9 * lam**5
    assert m.vis_decay[0] == pytest.approx(v) and m.found_decay[0] == pytest.approx(f)
    assert v == pytest.approx(5.2170, abs=1e-4) and f == pytest.approx(1.1219, abs=1e-4)
    # the cumulative counts: 7 sightings, 2 finds; the forgotten ratio falls at every miss
    assert m.n_visible[0] == 7 and m.n_found[0] == 2
    assert all(b < a for a, b in zip(weights, weights[1:], strict=False))
    assert weights[-1] == pytest.approx((1.1219 + 1) / (5.2170 + 2), abs=1e-4)  # 0.294
    # never predicted visible: untouched; always found: f == v
    assert m.vis_decay[1] == 1.0 and m.found_decay[1] == 1.0
    assert m.found_decay[2] == pytest.approx(m.vis_decay[2])
    # the MAM weighs point 0 by exactly that (forgotten counts, prior (1, 2)) when the point set carries them
    pts = point_set(m)[0]
    w = pts.weights(mam.DEFAULT_CONFIG)
    assert w[0] == decayed_ratio_weight(float(m.found_decay[0]), float(m.vis_decay[0]), 1.0, 2.0)
    assert w[0] / RATIO_ONE == pytest.approx(0.294, abs=1e-3)
    assert w[1] == RATIO_ONE * 2 // 3 + 1  # (1 + 1) / (1 + 2), rounded up
    # and by the cumulative ratio (2 / (7 + 1)) with ratio_forget off
    assert pts.weights(mam.MamConfig(ratio_forget=False))[0] == RATIO_ONE // 4


def test_forget_one_is_the_cumulative_count():
    m, ids = _map()
    for k in range(7):
        m.count_sightings(ids, ids[: 1 + k % 3], 1.0)
    assert m.vis_decay[ids].tolist() == m.n_visible[ids].astype(float).tolist()
    assert m.found_decay[ids].tolist() == m.n_found[ids].astype(float).tolist()


def test_the_forget_factor_is_validated():
    assert VslamConfig().ratio_forget == 0.95
    for bad in (0.0, 1.5, -0.1):
        with pytest.raises(ValueError, match="ratio_forget"):
            VslamConfig(ratio_forget=bad)


def test_the_counts_travel_in_map_points_and_survive_a_round_trip():
    m, ids = _map()
    m.count_sightings(ids, ids[:1], 0.95)
    msg = slam_pb2.MapPoints.FromString(map_points_msg(m, common.Header(), 1, True).SerializeToString())
    assert msg.visible_decayed.dtype == "<f4" and list(msg.visible_decayed.shape) == [3]
    back = mam.convert.from_msg(msg)
    assert back.has_decayed
    np.testing.assert_array_equal(back.visible_decayed, m.vis_decay[ids].astype(np.float32).astype(np.float64))
    np.testing.assert_array_equal(back.found_decayed, m.found_decay[ids].astype(np.float32).astype(np.float64))
    assert back.visible_decayed.tolist() == pytest.approx([1.95, 1.95, 1.95])
    assert back.found_decayed.tolist() == pytest.approx([1.95, 0.95, 0.95])


def test_the_counts_are_saved_with_the_map(tmp_path):
    m, ids = _map()
    m.count_sightings(ids, ids[1:], 0.9)
    save_map(m, tmp_path / "map")
    back, _ = load_map(tmp_path / "map")
    assert back.vis_decay[ids].tolist() == m.vis_decay[ids].tolist()
    assert back.found_decay[ids].tolist() == m.found_decay[ids].tolist()
    # a map saved before the forgotten counts existed starts them at the cumulative counts
    a = dict(np.load(tmp_path / "map" / "map.npz"))
    del a["vis_decay"], a["found_decay"]
    np.savez_compressed(tmp_path / "map" / "map.npz", **a)
    old, _ = load_map(tmp_path / "map")
    assert old.vis_decay[ids].tolist() == [2.0, 2.0, 2.0]
    assert old.found_decay[ids].tolist() == [1.0, 2.0, 2.0]
