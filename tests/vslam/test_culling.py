"""Map-point culling at a keyframe (ORB-SLAM's MapPointCulling, with the tracking's found count), on plain values."""

from __future__ import annotations

import numpy as np
import pytest

from runtime.camera import CameraModel
from runtime.robot import load_robot
from vslam.config import VslamConfig
from vslam.features import Features
from vslam.map import Map
from vslam.tracker import Tracker


def _feats(n: int) -> Features:
    return Features(uv=np.tile([160.0, 120.0], (n, 1)), octave=np.zeros(n, np.int64), angle=np.zeros(n),
                    desc=np.zeros((n, 32), np.uint8), depth=np.full(n, 1.5), cell=16.0, ncols=1, nrows=1,
                    grid_start=np.array([0, n], np.int64), grid_idx=np.arange(n, dtype=np.int64))


def _tracker(cfg: VslamConfig) -> tuple[Tracker, Map, np.ndarray]:
    """Keyframe 0 made four points (one observation with depth each) and keyframes 1, 2 came without seeing them;
    returns (tracker, map, point ids) ready for the culling at keyframe 2."""
    cam = CameraModel.from_robot(load_robot().camera, 320)
    m = Map(cfg.n_levels, cfg.scale_factor)
    tr = Tracker(cam, cfg, m, local_ba="off")
    kf0 = m.new_keyframe(0.0, np.eye(4), _feats(4))
    ids = m.add_points(kf0, np.arange(4), np.array([[0.0, 0.0, 1.5]] * 4))
    for k in (1, 2):
        m.new_keyframe(float(k), np.eye(4), _feats(1))
    tr.recent_points = [ids]
    return tr, m, ids


@pytest.mark.parametrize("keep", [3, None])  # the found count; the default: ORB-SLAM's rule alone
def test_a_point_tracking_keeps_finding_is_not_culled_for_having_one_keyframe(keep):
    """Found in 10 of 12 frames (ratio 0.83) but by no keyframe's frame since it was made (a turn moved on before
    the next keyframe): ORB-SLAM's "one keyframe two keyframes on" rule alone (the default) erases it; with
    cull_keep_found it stays. A point found in too few frames still goes by that rule, one tracking fails to find by the ratio rule."""
    tr, m, ids = _tracker(VslamConfig() if keep is None else VslamConfig(cull_keep_found=keep))
    found_often, found_once, unfound, fresh_lone = ids.tolist()
    m.n_visible[found_often], m.n_found[found_often] = 12, 10
    m.n_visible[found_once], m.n_found[found_once] = 2, 2
    m.n_visible[unfound], m.n_found[unfound] = 12, 2  # ratio 0.17 < 0.25
    m.first_kf[fresh_lone] = 1  # one keyframe old: the observation rule waits
    tr._cull(m.keyframes[2], np.zeros(0, np.int64))
    assert m.bad[found_once] and m.bad[unfound]
    assert not m.bad[fresh_lone]
    assert m.bad[found_often] == (keep is None)
