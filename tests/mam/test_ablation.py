"""The ablation switches: each removes exactly its condition."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from mam_helpers import paper_code

import mam
from mam import synthetic
from mam.reference import predict_reference

FLAGS = ("fov", "scale", "angle", "ratio", "occlusion")


@pytest.fixture(scope="module")
def room(camera):
    rng = np.random.default_rng(11)
    grid = synthetic.wall_grid(0.05)
    return synthetic.room_map(3000, rng, grid), grid, synthetic.free_poses(grid, 200, rng)


def _predict(room, camera, **flags):
    points, grid, poses = room
    return mam.MapPointAssociationModel(points, camera, paper_code(**flags), grid).predict(poses)


def test_switching_a_condition_off_never_lowers_the_count_and_matters(room, camera):
    full = dict.fromkeys(FLAGS, True)
    base = _predict(room, camera, **full)
    for flag in FLAGS:
        off = _predict(room, camera, **{**full, flag: False})
        assert np.all(off >= base), flag
        assert np.any(off > base), f"switching {flag} off changed nothing on the room map"


def test_everything_off_counts_every_point(room, camera):
    points, _, poses = room
    counts = _predict(room, camera, **dict.fromkeys(FLAGS, False))
    assert counts.tolist() == [len(points)] * len(poses)


def test_only_the_ratio_on_sums_all_ratios(room, camera):
    points, _, poses = room
    counts = _predict(room, camera, **{**dict.fromkeys(FLAGS, False), "ratio": True})
    assert counts.tolist() == [int(np.floor(points.ratio().sum()))] * len(poses)


def test_ratio_off_counts_each_point_once(camera, room):
    points, grid, poses = room
    on = paper_code(occlusion=True)
    off = dataclasses.replace(on, ratio=False)
    # With the ratio off, the count is the number of points that satisfy the geometric conditions;
    # with it on, each of those weighs its ratio (<= 1).
    c_off = mam.MapPointAssociationModel(points, camera, off, grid).predict(poses[:20])
    c_on = mam.MapPointAssociationModel(points, camera, on, grid).predict(poses[:20])
    assert np.all(c_on <= c_off)
    assert c_off.tolist() == predict_reference(points, camera, poses[:20], off, grid).tolist()
    uniform = dataclasses.replace(points, n_visible=np.full(len(points), 4), n_found=np.full(len(points), 4))
    assert mam.MapPointAssociationModel(uniform, camera, on, grid).predict(poses[:20]).tolist() == c_off.tolist()


def test_single_condition_models_on_a_line_of_points(camera):
    """Points along the optical axis from 0.1 to 10 m: the scale region alone picks those inside it."""
    pose = np.array([[0.0, 0.0, 0.0]])
    T = camera.T_base_camera
    depths = np.linspace(0.1, 10.0, 100)
    pos = T[:3, 3] + depths[:, None] * T[:3, 2]
    n = len(depths)
    pts = mam.MapPointSet(
        np.arange(n), pos, np.tile(T[:3, 2], (n, 1)), np.full(n, 2.0), np.full(n, 4.0), np.ones(n, int), np.ones(n, int)
    )
    for scale_near, scale_far in ((0.8, 1.2), (1.0, 1.0)):
        cfg = paper_code(fov=False, angle=False, scale_near=scale_near, scale_far=scale_far)
        want = int(np.sum((depths >= 2.0 * scale_near - 1e-9) & (depths <= 4.0 * scale_far + 1e-9)))
        assert mam.MapPointAssociationModel(pts, camera, cfg).predict(pose)[0] == want
