"""The fast path equals the brute-force reference, integer for integer, on random maps and poses."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mam
from mam import synthetic
from mam.reference import predict_reference

SETTINGS = settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _camera_centres(camera, poses):
    t = camera.T_base_camera[:3, 3]
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    return np.c_[poses[:, 0] + c * t[0] - s * t[1], poses[:, 1] + s * t[0] + c * t[1], np.full(len(poses), t[2])]


@st.composite
def scenes(draw, occlusion: bool | None = None):
    """(points, poses, config, grid, cluster_size), built from a seed plus a few drawn switches.

    `snap` puts poses and points on multiples of the grid resolution, so that rays run exactly along
    grid lines (dx or dy == 0), through cell corners, and points sit exactly on cell boundaries.
    """
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    res = draw(st.sampled_from([0.05, 0.1, 0.25, 0.5]))
    snap = draw(st.booleans())
    n_poses = draw(st.integers(1, 8))
    poses = np.c_[rng.uniform(-3, 3, (n_poses, 2)), rng.uniform(-math.pi, math.pi, n_poses)]
    if snap:
        poses[:, :2] = np.round(poses[:, :2] / res) * res
        poses[:, 2] = rng.choice([0.0, math.pi / 2, math.pi, -math.pi / 2, math.pi / 4, rng.uniform(-3, 3)], n_poses)
    n = draw(st.integers(0, 60))
    pos = np.c_[rng.uniform(-3.5, 3.5, (n, 2)), rng.uniform(-0.5, 1.5, n)]
    if snap:
        pos[:, :2] = np.round(pos[:, :2] / res) * res
        # A few ulps off the lattice: rays that pass within rounding of cell corners.
        ulps = rng.integers(-3, 4, (n, 2))
        pos[:, :2] = pos[:, :2] + ulps * np.spacing(pos[:, :2])
    pose_base = dict(CAMERA["pose_base"])
    pose_base["x"] = draw(st.sampled_from([0.08, 0.0, 0.25]))
    pose_base["pitch"] = draw(st.sampled_from([0.263, 0.0, -0.2]))
    pose_base["yaw"] = draw(st.sampled_from([0.0, 0.0, 0.3]))
    camera = mam.camera_from_robot_yaml({"camera": {**CAMERA, "pose_base": pose_base}})
    centres = _camera_centres(camera, poses)
    # Mean viewing directions mostly from one of the poses' camera centres (so condition 3 is often
    # close to its limit), some random.
    q = centres[rng.integers(0, n_poses, n)] if n else np.zeros((0, 3))
    view = pos - q
    view[np.linalg.norm(view, axis=1) < 1e-6] = [1.0, 0.0, 0.0]
    view /= np.linalg.norm(view, axis=1)[:, None]
    noise = rng.normal(0, draw(st.sampled_from([0.0, 0.2, 0.6])), (n, 3))
    random_dir = rng.random(n) < 0.2
    nrm = np.where(random_dir[:, None], rng.normal(size=(n, 3)), view + noise)
    nrm[np.linalg.norm(nrm, axis=1) < 1e-6] = [0.0, 0.0, 1.0]
    dist = np.linalg.norm(pos - q, axis=1)
    d_max = np.maximum(dist * rng.uniform(0.5, 2.0, n), 0.0)
    d_min = d_max / 1.2**7 * rng.uniform(0.5, 12.0, n)
    d_min = np.minimum(d_min, d_max)
    n_visible = rng.integers(0, 6, n) * rng.integers(1, 40, n)
    n_found = rng.integers(0, n_visible + 3)
    decayed = ()
    if draw(st.booleans()):  # forgotten (float) counts, some zero, some found above visible (clipped)
        vd = rng.uniform(0.0, 30.0, n) * (rng.random(n) < 0.9)
        decayed = (vd, vd * rng.uniform(0.0, 1.2, n))
    points = mam.MapPointSet(np.arange(n), pos, nrm, d_min, d_max, n_visible, n_found, *decayed)
    flags = {f: draw(st.booleans()) for f in ("fov", "scale", "angle", "ratio", "ratio_forget")}
    flags["occlusion"] = draw(st.booleans()) if occlusion is None else occlusion
    config = mam.MamConfig(
        alpha_max=draw(st.floats(0.05, 3.0)),
        scale_near=draw(st.sampled_from([0.8, 1.0, 0.5])),
        scale_far=draw(st.sampled_from([1.2, 1.0, 1.5])),
        occlusion_margin=draw(st.sampled_from([0.0, 0.01, 0.08, 0.3])),
        border_px=draw(st.sampled_from([0.0, 19.0, 60.0, 150.0])),
        border_scale=draw(st.sampled_from([1.2, 1.0, 1.5])),
        border_levels=draw(st.sampled_from([8, 1, 3])),
        feature_width=draw(st.sampled_from([320, 640])),
        **dict(
            zip(
                ("ratio_prior_found", "ratio_prior_visible"),
                draw(st.sampled_from([(0, 0), (2, 5), (1, 1), (0, 3), (7, 7)])),
                strict=True,
            )
        ),
        **dict(
            zip(
                ("forget_prior_found", "forget_prior_visible"),
                draw(st.sampled_from([(1.0, 2.0), (0.0, 0.0), (0.6, 1.0), (0.0, 1.0), (0.3, 0.7)])),
                strict=True,
            )
        ),
        **dict(
            zip(
                ("distance_min", "distance_max"),
                draw(st.sampled_from([(0.0, math.inf), (0.5, 6.0), (1.0, 2.5)])),
                strict=True,
            )
        ),
        **flags,
    )
    rows, cols = draw(st.integers(1, 40)), draw(st.integers(1, 40))
    occ = rng.random((rows, cols)) < draw(st.sampled_from([0.0, 0.05, 0.2, 0.5]))
    origin = rng.uniform(-4, -1, 2)
    if snap:
        origin = np.round(origin / res) * res
    grid = mam.OccupancyGrid(occ, res, tuple(origin))
    sizes = (draw(st.sampled_from([0.05, 0.5, 2.0, 100.0])), draw(st.sampled_from([0.1, 1.0, 3.0, 1000.0])))
    return camera, points, poses, config, grid, sizes


CAMERA = {
    "width": 640,
    "height": 480,
    "fx": 525.0,
    "fy": 525.0,
    "cx": 319.5,
    "cy": 239.5,
    "pose_base": {"x": 0.08, "y": 0.0, "z": 0.29, "roll": 0.0, "pitch": 0.263, "yaw": 0.0},
}


def _check(camera, points, poses, config, grid, sizes):
    model = mam.MapPointAssociationModel(points, camera, config, grid, cluster_size=sizes[0], group_size=sizes[1])
    fast = model.predict(poses)
    ref = predict_reference(points, camera, poses, config, grid)
    assert fast.dtype == np.int64 and fast.shape == (len(poses),)
    assert fast.tolist() == ref.tolist()
    for k in range(min(2, len(poses))):
        assert model.predict_one(*poses[k]) == ref[k]


@SETTINGS
@given(scenes(occlusion=False))
def test_fast_equals_reference_without_occlusion(scene):
    _check(*scene)


@SETTINGS
@given(scenes(occlusion=True))
def test_fast_equals_reference_with_occlusion(scene):
    _check(*scene)


@settings(max_examples=150, deadline=None)
@given(scenes())
def test_fast_equals_reference_random_flags(scene):
    _check(*scene)


@pytest.mark.parametrize("occlusion", [False, True])
def test_fast_equals_reference_on_the_synthetic_room(occlusion):
    rng = np.random.default_rng(7)
    grid = synthetic.wall_grid(0.05)
    points = synthetic.room_map(3000, rng, grid)
    poses = synthetic.free_poses(grid, 60, rng)
    camera = mam.camera_from_robot_yaml({"camera": CAMERA})
    for base, least in ((mam.DEFAULT_CONFIG, 15), (mam.PAPER_CODE, 20)):
        config = dataclasses.replace(base, occlusion=occlusion)
        fast = mam.MapPointAssociationModel(points, camera, config, grid).predict(poses)
        ref = predict_reference(points, camera, poses, config, grid)
        assert fast.tolist() == ref.tolist()
        assert fast.max() > least  # the scene is not trivially empty


@pytest.mark.parametrize("forget", [False, True])
def test_fast_equals_reference_with_forgotten_counts(forget):
    rng = np.random.default_rng(11)
    grid = synthetic.wall_grid(0.05)
    p = synthetic.room_map(3000, rng, grid)
    vd = rng.uniform(0.0, 20.0, len(p))
    points = mam.MapPointSet(p.ids, p.positions, p.normals, p.d_min, p.d_max, p.n_visible, p.n_found, vd,
                             vd * rng.uniform(0.0, 1.0, len(p)))
    poses = synthetic.free_poses(grid, 60, rng)
    camera = mam.camera_from_robot_yaml({"camera": CAMERA})
    config = dataclasses.replace(mam.DEFAULT_CONFIG, ratio_forget=forget)
    fast = mam.MapPointAssociationModel(points, camera, config, grid).predict(poses)
    ref = predict_reference(points, camera, poses, config, grid)
    assert fast.tolist() == ref.tolist()
    assert fast.max() > 15
    # the forgotten counts are what the model weighs by (or not)
    cumulative = mam.MapPointAssociationModel(p, camera, config, grid).predict(poses)
    assert (fast.tolist() == cumulative.tolist()) == (not forget)


def test_parallel_kernel_gives_the_same_counts():
    rng = np.random.default_rng(3)
    grid = synthetic.wall_grid(0.05)
    points = synthetic.room_map(2000, rng, grid)
    poses = synthetic.free_poses(grid, 300, rng)
    camera = mam.camera_from_robot_yaml({"camera": CAMERA})
    model = mam.MapPointAssociationModel(points, camera, mam.MamConfig(occlusion=True), grid)
    assert model.predict(poses, parallel=True).tolist() == model.predict(poses).tolist()


def test_empty_inputs():
    camera = mam.camera_from_robot_yaml({"camera": CAMERA})
    model = mam.MapPointAssociationModel(mam.MapPointSet.empty(), camera)
    assert model.predict(np.zeros((4, 3))).tolist() == [0, 0, 0, 0]
    assert model.predict(np.zeros((0, 3))).shape == (0,)
    assert model.predict_one(0.0, 0.0, 0.0) == 0


def test_bad_poses_are_rejected():
    camera = mam.camera_from_robot_yaml({"camera": CAMERA})
    model = mam.MapPointAssociationModel(mam.MapPointSet.empty(), camera)
    with pytest.raises(ValueError, match="shape"):
        model.predict(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="finite"):
        model.predict(np.array([[0.0, np.nan, 0.0]]))
