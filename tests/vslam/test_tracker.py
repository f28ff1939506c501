"""The tracker core on rendered simulator frames: pose, MAM bookkeeping, LOST, relocalisation, bad input."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest
import vslam_helpers as H  # noqa: I001  (tests/vslam on sys.path via conftest)

from vslam.config import VslamConfig
from vslam.persist import load_map, save_map
from vslam.tracker import FrameInput, State, Tracker

# rendering and tracking a few hundred frames: minutes when the machine is shared, seconds alone
pytestmark = [pytest.mark.slow, pytest.mark.timeout(600)]


@pytest.fixture(scope="module")
def corridor_run():
    seq = H.corridor()
    tr = Tracker(seq.camera, local_ba="inline")
    results, snapshots = [], []
    for i in range(len(seq)):
        before = (tr.map.n_visible[: tr.map.n].copy(), tr.map.n_found[: tr.map.n].copy())
        r = tr.track(seq.frame(i))
        results.append(r)
        snapshots.append(before)
    return seq, tr, results, snapshots


def test_tracks_the_corridor_close_to_the_truth(corridor_run):
    seq, tr, results, _ = corridor_run
    assert all(r.state == State.OK for r in results)
    assert min(r.associated for r in results) >= 100
    for i, r in enumerate(results):
        dist, ang = H.pose_error(r.T_map_camera, seq.true_map_camera(i))
        assert dist < 0.06 and ang < 2.0, (i, dist, ang)
    # map = base_link at the first frame: the first camera pose is the mount
    assert np.allclose(results[0].T_map_camera, seq.camera.T_base_camera)


def test_associated_map_points_are_the_inliers_and_counted_found(corridor_run):
    seq, tr, results, snapshots = corridor_run
    m = tr.map
    for i in range(1, len(results)):
        r = results[i]
        ids = r.associated_ids
        assert r.associated == len(ids) == len(np.unique(ids))
        nv0, nf0 = snapshots[i]
        nf1 = snapshots[i + 1][1] if i + 1 < len(results) else m.n_found[: m.n]
        nv1 = snapshots[i + 1][0] if i + 1 < len(results) else m.n_visible[: m.n]
        k = len(nf0)
        d_found = nf1[:k] - nf0
        d_vis = nv1[:k] - nv0
        old = ids[ids < k]
        # found + 1 exactly for the associated points, nothing else; each was predicted visible too
        assert np.all(d_found[old] == 1) and d_found.sum() == len(old), i
        assert np.all(d_vis[old] == 1) and np.all((d_vis == 0) | (d_vis == 1)), i


def test_map_points_carry_every_mam_attribute(corridor_run):
    seq, tr, results, _ = corridor_run
    from vslam.convert import point_set

    m = tr.map
    pts, n_obs, desc, levels = point_set(m)
    assert len(pts) == m.n_points() > 500
    assert np.all(pts.n_found <= pts.n_visible) and np.all(pts.n_found >= 1)
    assert np.all(0 < pts.d_min) and np.all(pts.d_min < pts.d_max)
    assert desc.shape == (len(pts), 32) and desc.dtype == np.uint8
    assert np.all((levels >= 0) & (levels < tr.cfg.n_levels))
    for j, pid in enumerate(pts.ids.astype(np.int64).tolist()):
        obs = m.obs[pid]
        assert n_obs[j] == len(obs) >= 1
        P = m.pos[pid]
        dirs = []
        for kfid, kp in obs.items():
            kf = m.keyframes[kfid]
            assert kf.points[kp] == pid
            d = P - kf.centre
            dirs.append(d / np.linalg.norm(d))
        mean = np.mean(dirs, axis=0)
        # normal: the mean viewing direction, from the cameras to the point (ORB-SLAM's mNormalVector)
        assert np.allclose(pts.normals[j], mean / np.linalg.norm(mean), atol=1e-6)
        ref = m.keyframes[int(m.ref_kf[pid])]
        dist = np.linalg.norm(P - ref.centre)
        scale = tr.cfg.scale_factor ** levels[j]
        assert pts.d_max[j] == pytest.approx(dist * scale) and pts.d_min[j] == pytest.approx(
            pts.d_max[j] / tr.cfg.scale_factor ** (tr.cfg.n_levels - 1))
        # the distinctive descriptor is one of the observations' descriptors
        assert any(np.array_equal(desc[j], m.keyframes[k].feats.desc[kp]) for k, kp in obs.items())


@functools.cache
def corner_run(odom: bool):
    seq = H.corner()
    tr = Tracker(seq.camera, local_ba="inline")
    return seq, tr, [tr.track(seq.frame(i, odom=odom)) for i in range(len(seq))]


@pytest.mark.parametrize("odom", [True, False], ids=["odometry", "no-odometry"])
def test_lost_facing_the_featureless_wall_then_relocalised_in_the_same_map(odom):
    seq, tr, results = corner_run(odom)
    heading = seq.poses[:, 2]
    facing = np.abs(heading) < 0.1  # the plain outer wall fills the view
    assert facing.sum() >= 20
    states = np.array([r.state for r in results])
    assert np.all(states[facing] == State.LOST)
    # never a pose while LOST; LOST judged on the associated map points
    for r in results:
        assert (r.T_map_camera is None) == (r.state in (State.LOST, State.NOT_INITIALIZED))
        if r.state == State.LOST:
            assert r.associated < tr.cfg.lost_threshold
    reloc = [i for i, r in enumerate(results) if r.state == State.RELOCALIZED]
    assert len(reloc) == 1 and reloc[0] > np.flatnonzero(facing)[-1]
    i = reloc[0]
    dist, ang = H.pose_error(results[i].T_map_camera, seq.true_map_camera(i))
    # with odometry (as the stack runs) within 5 cm of the truth; without, relocalised on appearance alone into
    # a map whose last keyframe before the loss (at the edge of the plain wall) had drifted 4 cm already
    assert dist < (0.05 if odom else 0.08), (dist, ang)
    assert results[i].associated >= tr.cfg.reloc_min_inliers
    assert tr.counters["losses"] == 1 and tr.counters["relocalizations"] == 1
    # then tracked to the end, in the one map
    assert all(r.state == State.OK for r in results[i + 1:])
    assert len(tr.map.keyframes) == results[-1].keyframes


def test_bad_input_is_skipped_or_lost_with_a_counted_reason_never_a_crash():
    seq = H.corridor()
    tr = Tracker(seq.camera, local_ba="inline")
    for i in range(10):
        assert tr.track(seq.frame(i)).state == State.OK
    f = seq.frame(10)
    big = FrameInput(f.stamp, np.zeros((480, 640, 3), np.uint8), np.zeros((480, 640), np.float32))
    r = tr.track(big)  # intrinsics (320x240) that do not match the image
    assert r.skipped == "size_mismatch" and r.T_map_camera is None and tr.counters["size_mismatch"] == 1
    r = tr.track(dataclasses.replace(seq.frame(9)))  # repeated timestamp
    assert r.skipped == "timestamp_not_increasing" and r.T_map_camera is None
    r = tr.track(dataclasses.replace(seq.frame(5)))  # backward
    assert r.skipped == "timestamp_not_increasing" and tr.counters["timestamp_not_increasing"] == 2
    r = tr.track(FrameInput(f.stamp, seq.rgb[10], np.zeros((240, 320, 3), np.float32)))
    assert r.skipped == "bad_depth_array"
    r = tr.track(FrameInput(f.stamp, seq.rgb[10].astype(np.float32), seq.depth[10]))
    assert r.skipped == "bad_image_array"
    assert tr.state == State.OK  # nothing above touched the tracking
    # missing or all-invalid depth: tracked on the map alone (no keyframe from it), counted
    r = tr.track(dataclasses.replace(seq.frame(10), depth_m=None))
    assert "no_valid_depth" in r.problems and r.state == State.OK and not r.keyframe_inserted
    r = tr.track(dataclasses.replace(seq.frame(11), depth_m=np.full((240, 320), np.nan, np.float32)))
    assert "no_valid_depth" in r.problems and tr.counters["no_valid_depth"] == 2
    # black and saturated images: LOST, no pose
    r = tr.track(dataclasses.replace(seq.frame(12), image=np.zeros_like(seq.rgb[12])))
    assert "black_image" in r.problems and r.state == State.LOST and r.T_map_camera is None
    r = tr.track(dataclasses.replace(seq.frame(13), image=np.full_like(seq.rgb[13], 255)))
    assert "saturated_image" in r.problems and r.state == State.LOST and r.T_map_camera is None
    # a big time gap (and a good frame again): counted, relocalised into the same map
    r = tr.track(FrameInput(seq.frame(20).stamp + 5.0, seq.rgb[20], seq.depth[20], None))
    assert "time_gap" in r.problems and r.state == State.RELOCALIZED
    dist, _ = H.pose_error(r.T_map_camera, seq.true_map_camera(20))
    assert dist < 0.05
    assert tr.counters["losses"] == 1


def test_saved_map_loads_with_its_id_and_relocalises(tmp_path, corridor_run):
    seq, tr, results, _ = corridor_run
    save_map(tr.map, tmp_path / "m")
    m2, meta = load_map(tmp_path / "m")
    m = tr.map
    assert m2.map_id == m.map_id and meta["keyframes"] == len(m.keyframes)
    for name in ("pos", "desc", "normal", "dmin", "dmax", "n_visible", "n_found", "bad"):
        assert np.array_equal(getattr(m2, name)[: m2.n], getattr(m, name)[: m.n]), name
    assert m2.obs == m.obs
    tr2 = Tracker(seq.camera, map_=m2, local_ba="inline")
    assert tr2.state == State.LOST  # until it finds itself in the loaded map
    r = None
    for i in range(40, 50):
        r = tr2.track(seq.frame(i, odom=False))
        if r.state == State.RELOCALIZED:
            break
    assert r.state == State.RELOCALIZED and tr2.map.map_id == m.map_id
    assert H.pose_error(r.T_map_camera, seq.true_map_camera(i))[0] < 0.05


def test_without_odometry_a_relocalisation_the_robot_cannot_have_reached_is_refused():
    """A repeated texture or poster can match a frame far from where the robot was lost: without odometry the
    relocalised pose must lie within what the robot can drive and turn since its last tracked frame."""
    seq = H.corridor()
    tr = Tracker(seq.camera, local_ba="off")
    for i in range(0, len(seq), 2):  # every other frame (3 cm apart) keeps the test short
        assert tr.track(seq.frame(i, odom=False)).state == State.OK
    last = seq.frame(i, odom=False).stamp
    assert tr.track(FrameInput(last + 0.05, np.zeros_like(seq.rgb[0]), seq.depth[0])).state == State.LOST
    # the view from the start of the corridor, 1.5 m back, 0.1 s after the last tracked frame: refused
    for k in range(3):
        r = tr.track(FrameInput(last + 0.1 + 0.05 * k, seq.rgb[0], seq.depth[0]))
        assert r.state == State.LOST and r.T_map_camera is None
    assert tr.counters["reloc_rejected_motion"] >= 1
    # the same view 5 s later is reachable: relocalised there, in the same map
    for k in range(3):
        r = tr.track(FrameInput(last + 5.0 + 0.05 * k, seq.rgb[0], seq.depth[0]))
        if r.state == State.RELOCALIZED:
            break
    assert r.state == State.RELOCALIZED
    assert H.pose_error(r.T_map_camera, seq.true_map_camera(0))[0] < 0.05


def test_a_sudden_turn_the_motion_model_did_not_predict_is_recovered_not_trusted_wrong():
    """Standing still, then 0.2 rad between frames (a turn starting with frames dropped): the constant-velocity
    prediction is 50 px off. Without the retry the frame kept 32 inliers on a pose 0.85 m and 6 degrees off,
    trusted as OK; with it the pose is found from the last pose / by PnP on the last frame's points."""
    heading = np.concatenate([np.zeros(11), [0.2, 0.4, 0.6, 0.8]])
    stamps = np.concatenate([10.0 + np.arange(11) / H.RATE, 10.5 + 0.2 * np.arange(1, 5)])
    seq = H.render("paper_env1", np.stack([np.full(15, 0.8), np.full(15, 0.8), heading], 1))
    tr = Tracker(seq.camera, local_ba="off")
    for i in range(len(seq)):
        r = tr.track(FrameInput(float(stamps[i]), seq.rgb[i], seq.depth[i]))
        assert r.state == State.OK, i
        dist, ang = H.pose_error(r.T_map_camera, seq.true_map_camera(i))
        assert dist < 0.05 and ang < 1.5, (i, dist, ang)
    assert tr.counters["recovered"] >= 1


def test_an_in_place_turn_into_unseen_space_gets_keyframes_before_the_count_falls_low():
    """Turning in place at the start of paper_env1 (0.6 rad/s, 20 Hz: 1.7 deg a frame, as the robot explores at
    10 Hz). A new keyframe's own points have one observation, so ORB-SLAM's reference count alone asked for the
    next keyframe only when the inliers fell to 30 % of the first frame's (in paper_env2's closed-loop trials:
    91 of a 944-point keyframe, under the executive's proximity floor of 100); the count of the frames since
    the last keyframe keeps it above half."""
    seq = H.render("paper_env1", H.turn(0.8, 0.8, 0.0, 1.4, rate=0.6))
    low = {}
    for peak in (1.0, 0.0):
        tr = Tracker(seq.camera, VslamConfig(keyframe_peak=peak), local_ba="inline")
        rs = [tr.track(seq.frame(i)) for i in range(len(seq))]
        assert all(r.state == State.OK for r in rs)
        for i, r in enumerate(rs):
            assert H.pose_error(r.T_map_camera, seq.true_map_camera(i))[0] < 0.05
        a = np.array([r.associated for r in rs])
        low[peak] = a[12:].min() / a[0]
    assert low[1.0] > 0.45 and low[0.0] < 0.35, low


@pytest.mark.parametrize("drop, expected", [(0.5, True), (0.0, False)])
def test_a_collapse_of_the_inliers_since_the_last_frame_makes_a_keyframe(corridor_run, drop, expected, monkeypatch):
    """keyframe_drop: in paper_env1 seed 7 a look-back near the corner went 399 -> 327 -> 257 -> 117 -> 23 inliers
    (LOST) with no keyframe, the reference keyframe's count (its points seen by 3 keyframes) still asking for none
    at 117. The rule on those numbers: the reference count 150 (117 >= 0.75 x 150: ORB-SLAM's test says no), no
    close features (no "need close"), one frame since the last keyframe; 117 < 0.5 x 257 asks for one."""
    seq, tr0, _, _ = corridor_run
    tr = Tracker(seq.camera, VslamConfig(keyframe_drop=drop), local_ba="off")
    tr.map, tr.ref_kf, tr.last_kf, tr.frames_since_kf = tr0.map, tr0.ref_kf, tr0.last_kf, 1
    monkeypatch.setattr(tr.map, "tracked_points", lambda kf, min_obs: 150)  # the reference count of that trial
    feats = type("F", (), {"depth": np.full(335, 5.0)})()  # beyond th_depth: none close
    pids = np.full(335, -1)
    pids[:117] = np.arange(117)
    assert tr._need_keyframe(feats, pids, 117, last_inliers=257) is expected
    assert tr._need_keyframe(feats, pids, 117, last_inliers=200) is False  # a fall to 0.58: the saw-tooth's kind
