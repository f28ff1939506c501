"""Validation of the value types and the camera built from the robot description."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from mam_helpers import ROBOT_YAML

import mam


def _arrays(n=3):
    return dict(
        ids=np.arange(n),
        positions=np.zeros((n, 3)),
        normals=np.tile([0.0, 0.0, 2.0], (n, 1)),
        d_min=np.full(n, 0.5),
        d_max=np.full(n, 2.0),
        n_visible=np.full(n, 3),
        n_found=np.full(n, 2),
    )


def test_map_point_set_normalises_and_freezes():
    pts = mam.MapPointSet(**_arrays())
    assert np.allclose(pts.normals, [0, 0, 1])
    assert pts.positions.dtype == np.float64 and pts.n_visible.dtype == np.int64 and pts.ids.dtype == np.uint64
    with pytest.raises(ValueError):
        pts.positions[0, 0] = 1.0
    assert np.allclose(pts.ratio(), 2 / 3)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("positions", np.zeros((3, 2)), "positions"),
        ("positions", np.array([[0, 0, 0], [0, np.inf, 0], [0, 0, 0]], float), "finite"),
        ("normals", np.zeros((3, 3)), "non-zero"),
        ("normals", np.full((3, 3), np.nan), "finite"),
        ("d_min", np.full(3, 3.0), "d_min must be <= d_max"),
        ("d_max", np.full(2, 3.0), "d_max"),
        ("d_min", np.full(3, -1.0), ">= 0"),
        ("n_visible", np.full(3, -1), "n_visible"),
        ("n_found", np.full(3, 0.5), "n_found"),
        ("ids", np.zeros((3, 1)), "1-D"),
    ],
)
def test_map_point_set_rejects(field, value, match):
    kw = _arrays()
    kw[field] = value
    with pytest.raises(ValueError, match=match):
        mam.MapPointSet(**kw)


def test_forgotten_count_weights_by_hand():
    """(min(f, s) + 1) / (s + 2) rounded up to 2**-32, the cumulative ratio without forgotten counts."""
    kw = _arrays(4)
    pts = mam.MapPointSet(**kw, visible_decayed=np.array([2.0, 0.0, 6.0, 3.0]),
                          found_decayed=np.array([1.0, 0.0, 0.0, 5.0]))
    w = pts.weights(mam.DEFAULT_CONFIG)
    one = 2**32
    # 2/4 = 0.5, 1/2, 1/8, found above visible clipped: 4/5 (rounded up)
    assert w.tolist() == [one // 2, one // 2, one // 8, -(-4 * one // 5)]
    assert pts.weights(mam.MamConfig(forget_prior_found=0.0, forget_prior_visible=0.0)).tolist() == [
        one // 2, 0, 0, one]
    # off: the cumulative ratio (2 / (3 + 1)), the ratio off: all one
    assert pts.weights(mam.MamConfig(ratio_forget=False)).tolist() == [one // 2] * 4
    assert pts.weights(mam.MamConfig(ratio=False)).tolist() == [one] * 4
    assert mam.MapPointSet(**kw).weights(mam.DEFAULT_CONFIG).tolist() == [one // 2] * 4
    assert mam.PAPER_CODE.ratio_forget is False


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (dict(visible_decayed=np.ones(3)), "together"),
        (dict(visible_decayed=np.ones(3), found_decayed=-np.ones(3)), "found_decayed"),
        (dict(visible_decayed=np.full(3, np.nan), found_decayed=np.ones(3)), "visible_decayed"),
        (dict(visible_decayed=np.ones(2), found_decayed=np.ones(2)), "shape"),
    ],
)
def test_map_point_set_rejects_bad_forgotten_counts(extra, match):
    with pytest.raises(ValueError, match=match):
        mam.MapPointSet(**_arrays(), **extra)


@pytest.mark.parametrize(
    "kw",
    [
        dict(forget_prior_found=3.0, forget_prior_visible=2.0),
        dict(forget_prior_visible=-1.0),
        dict(forget_prior_found=float("nan")),
        dict(ratio_forget=1),
        dict(alpha_max=0.0),
        dict(alpha_max=math.pi),
        dict(alpha_max=float("nan")),
        dict(scale_near=0.0),
        dict(scale_far=-1.0),
        dict(occlusion_margin=-0.1),
        dict(distance_min=2.0, distance_max=1.0),
        dict(distance_min=-1.0),
        dict(fov=1),
        dict(border_px=-1.0),
        dict(border_scale=0.9),
        dict(border_levels=0),
        dict(feature_width=0),
        dict(ratio_prior_found=2, ratio_prior_visible=1),
        dict(ratio_prior_visible=-1),
        dict(ratio_prior_visible=1.5),
    ],
)
def test_config_rejects(kw):
    with pytest.raises(ValueError, match="MamConfig"):
        mam.MamConfig(**kw)


def test_config_defaults_are_the_calibrated_model():
    cfg = mam.MamConfig()
    assert cfg == mam.DEFAULT_CONFIG
    assert cfg.alpha_max == pytest.approx(math.radians(30)) and (cfg.scale_near, cfg.scale_far) == (1.0, 1.0)
    assert (cfg.border_px, cfg.border_scale, cfg.border_levels, cfg.feature_width) == (19.0, 1.2, 8, 320)
    assert (cfg.ratio_prior_found, cfg.ratio_prior_visible) == (0, 1)
    assert cfg.fov and cfg.scale and cfg.angle and cfg.ratio and not cfg.occlusion


def test_paper_code_config():
    cfg = mam.PAPER_CODE
    assert cfg.alpha_max == pytest.approx(math.radians(30)) and (cfg.scale_near, cfg.scale_far) == (0.8, 1.2)
    assert cfg.border_px == 0.0 and (cfg.ratio_prior_found, cfg.ratio_prior_visible) == (0, 0)


def test_camera_from_robot_description(camera):
    with ROBOT_YAML.open() as f:
        desc = yaml.safe_load(f)
    for source in (desc, desc["camera"], str(ROBOT_YAML)):
        other = mam.camera_from_robot_yaml(source)
        assert other == camera
    T = camera.T_base_camera
    assert (camera.fx, camera.fy, camera.cx, camera.cy, camera.width, camera.height) == (
        525,
        525,
        319.5,
        239.5,
        640,
        480,
    )
    np.testing.assert_allclose(T[:3, 3], [0.08, 0.0, 0.29])
    pitch = 0.263
    np.testing.assert_allclose(
        T[:3, 2], [math.cos(pitch), 0.0, -math.sin(pitch)], atol=1e-12
    )  # optical z: forward, down
    np.testing.assert_allclose(T[:3, 0], [0.0, -1.0, 0.0], atol=1e-12)  # optical x: right
    assert T[2, 1] < -0.9  # optical y: mostly down


def test_the_bottom_row_meets_the_floor_035_m_ahead(camera):
    """robot.yaml: the pitch is chosen so that the bottom image row sees the floor 0.35 m ahead of the lens."""
    T_camera_base = np.linalg.inv(camera.T_base_camera)
    X, Y, Z, _ = T_camera_base @ np.array([0.08 + 0.35, 0.0, 0.0, 1.0])
    v = camera.fy * Y / Z + camera.cy
    assert abs(v - 480.0) < 1.0


def test_camera_rejects():
    with pytest.raises(ValueError, match="fx"):
        mam.camera_from_robot_yaml({"width": 640, "height": 480, "fy": 1, "cx": 1, "cy": 1, "pose_base": {}})
    T = np.eye(4)
    with pytest.raises(ValueError, match="width"):
        mam.CameraModel(1.0, 1.0, 0.0, 0.0, 0, 480, T)
    T[0, 0] = 2.0
    with pytest.raises(ValueError, match="rigid"):
        mam.CameraModel(1.0, 1.0, 0.0, 0.0, 640, 480, T)


def test_grid_validation():
    g = mam.OccupancyGrid(np.array([[0, 3], [1, 0]], dtype=np.uint8), 0.05, (1.0, 2.0))
    assert g.occupied.dtype == bool and g.occupied.tolist() == [[False, True], [True, False]]
    with pytest.raises(ValueError, match="resolution"):
        mam.OccupancyGrid(np.zeros((2, 2), bool), 0.0)
    with pytest.raises(ValueError, match="2-D"):
        mam.OccupancyGrid(np.zeros(4, bool), 0.1)
