"""Each condition of the model on constructed cases (fast path and reference alike)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from mam_helpers import camera_centre, count, paper_code, point_seen_at, points, viewed_point

import mam

POSE = (1.0, 2.0, 0.7)


def test_point_on_the_optical_axis_counts(camera):
    assert count(viewed_point(camera, POSE), camera, POSE) == 1


def test_point_behind_the_camera_does_not_count(camera):
    p = point_seen_at(camera, POSE, camera.cx, camera.cy, -2.0)
    c = camera_centre(camera, POSE)
    pts = points([p], [(p - c) / np.linalg.norm(p - c)])
    assert count(pts, camera, POSE) == 0
    assert count(pts, camera, POSE, paper_code(fov=False)) == 1


@pytest.mark.parametrize(
    ("u", "v", "inside"),
    [
        (0.01, 240.0, True),
        (-0.01, 240.0, False),
        (639.99, 240.0, True),
        (640.01, 240.0, False),
        (320.0, 0.01, True),
        (320.0, -0.01, False),
        (320.0, 479.99, True),
        (320.0, 480.01, False),
    ],
)
def test_image_border(camera, u, v, inside):
    pts = viewed_point(camera, POSE, u=u, v=v, depth=1.5)
    assert count(pts, camera, POSE) == int(inside)
    assert count(pts, camera, POSE, paper_code(fov=False)) == 1


@pytest.mark.parametrize(
    ("depth_over_dmin", "expected"),
    [(0.78, 0), (0.82, 1), (1.1, 1)],
)
def test_too_near(camera, depth_over_dmin, expected):
    d_min = 2.0
    # On the optical axis the depth equals the distance to the camera centre.
    pts = viewed_point(camera, POSE, depth=depth_over_dmin * d_min, d_min=d_min, d_max=10.0)
    assert count(pts, camera, POSE) == expected
    assert count(pts, camera, POSE, paper_code(scale=False)) == 1


def test_paper_region_without_slack(camera):
    pts = viewed_point(camera, POSE, depth=0.9, d_min=1.0, d_max=2.0)
    assert count(pts, camera, POSE) == 1  # ORB-SLAM2's 0.8 d_min slack
    assert count(pts, camera, POSE, paper_code(scale_near=1.0, scale_far=1.0)) == 0
    pts = viewed_point(camera, POSE, depth=2.1, d_min=1.0, d_max=2.0)
    assert count(pts, camera, POSE) == 1
    assert count(pts, camera, POSE, paper_code(scale_near=1.0, scale_far=1.0)) == 0


def test_global_distance_range(camera):
    """The paper's code also bounds the distance to 0.5-6 m, on top of each point's region."""
    code = paper_code(distance_min=0.5, distance_max=6.0)
    far = viewed_point(camera, POSE, depth=7.0, d_min=1.0, d_max=10.0)
    assert count(far, camera, POSE) == 1
    assert count(far, camera, POSE, code) == 0
    assert count(far, camera, POSE, paper_code(distance_min=0.5, distance_max=6.0, scale=False)) == 1
    near = viewed_point(camera, POSE, depth=0.45, d_min=0.3, d_max=1.0)
    assert count(near, camera, POSE) == 1
    assert count(near, camera, POSE, code) == 0
    inside = viewed_point(camera, POSE, depth=3.0, d_min=1.0, d_max=10.0)
    assert count(inside, camera, POSE, code) == 1


@pytest.mark.parametrize(("depth_over_dmax", "expected"), [(1.18, 1), (1.22, 0), (3.0, 0)])
def test_too_far(camera, depth_over_dmax, expected):
    pts = viewed_point(camera, POSE, depth=depth_over_dmax * 2.0, d_min=0.5, d_max=2.0)
    assert count(pts, camera, POSE) == expected
    assert count(pts, camera, POSE, paper_code(scale=False)) == 1


@pytest.mark.parametrize(
    ("tilt_deg", "expected"), [(0.0, 1), (25.0, 1), (-29.5, 1), (30.5, 0), (-35.0, 0), (120.0, 0), (180.0, 0)]
)
def test_seen_from_the_side(camera, tilt_deg, expected):
    pts = viewed_point(camera, POSE, normal_tilt=math.radians(tilt_deg))
    assert count(pts, camera, POSE) == expected
    assert count(pts, camera, POSE, paper_code(angle=False)) == 1


def test_alpha_max_is_configurable(camera):
    pts = viewed_point(camera, POSE, normal_tilt=math.radians(35.0))
    assert count(pts, camera, POSE) == 0
    assert count(pts, camera, POSE, paper_code(alpha_max=math.radians(40.0))) == 1


def test_angle_has_no_wrap_at_pi(camera):
    # Viewing rays near yaw +-pi: the paper's code compares yaw windows and breaks there; vectors do not.
    for theta in (math.pi - 0.01, -math.pi + 0.01, math.pi):
        pose = (0.0, 0.0, theta)
        for tilt in (math.radians(20), math.radians(-20)):
            assert count(viewed_point(camera, pose, u=100.0, normal_tilt=tilt), camera, pose) == 1


def test_normals_need_not_be_unit(camera):
    pts = viewed_point(camera, POSE, normal_tilt=math.radians(20))
    scaled = points(pts.positions, pts.normals * 7.5)
    assert count(scaled, camera, POSE) == 1


def _wall_grid(x_wall: float, resolution: float = 0.05):
    """Occupied column at x in [x_wall, x_wall + 0.1) over y in [-5, 5), in a grid from (-5, -5)."""
    n = int(round(10 / resolution))
    occ = np.zeros((n, n), dtype=np.uint8)
    i0 = int(round((x_wall + 5.0) / resolution))
    occ[:, i0 : i0 + 2] = 1
    return mam.OccupancyGrid(occ, resolution, (-5.0, -5.0))


def _point_at_x(camera, x: float, y: float = 0.0, z: float = 0.1):
    pose = (0.0, 0.0, 0.0)
    p = np.array([x, y, z])
    c = camera_centre(camera, pose)
    return pose, points([p], [(p - c) / np.linalg.norm(p - c)])


OCC = paper_code(occlusion=True)


def test_behind_a_wall(camera):
    grid = _wall_grid(2.0)
    pose, pts = _point_at_x(camera, 2.5)
    assert count(pts, camera, pose, OCC, grid) == 0
    assert count(pts, camera, pose, paper_code(), grid) == 1


def test_on_the_wall_surface(camera):
    grid = _wall_grid(2.0)
    for x in (1.99, 2.0, 2.02, 2.05):  # in front, on the face, 2 and 5 cm inside the occupied cells
        pose, pts = _point_at_x(camera, x, y=0.13)
        assert count(pts, camera, pose, OCC, grid) == 1, x


def test_occlusion_margin_rule(camera):
    """Hidden iff the ray meets an occupied cell more than occlusion_margin before the point (floor plane)."""
    grid = _wall_grid(2.0)  # occupied x in [2.0, 2.1)
    c = camera_centre(camera, (0.0, 0.0, 0.0))
    for margin in (0.0, 0.05, 0.08, 0.2):
        cfg = paper_code(occlusion=True, occlusion_margin=margin)
        for x in (2.03, 2.07, 2.12, 2.15, 2.25, 2.4):
            pose, pts = _point_at_x(camera, x)
            hidden = (2.0 - c[0]) < (x - c[0]) - margin
            assert count(pts, camera, pose, cfg, grid) == int(not hidden), (margin, x)


def test_occlusion_needs_a_grid(camera):
    with pytest.raises(ValueError, match="OccupancyGrid"):
        mam.MapPointAssociationModel(viewed_point(camera, POSE), camera, OCC)


def test_ray_through_a_gap_along_a_grid_line_and_past_a_corner(camera):
    res = 0.1
    occ = np.zeros((40, 40), dtype=bool)
    occ[10:20, 30] = True  # wall x in [1.0, 1.1), y in [-1.0, 0.0)
    occ[21:30, 30] = True  # wall x in [1.0, 1.1), y in [0.1, 1.0): a gap at y in [0, 0.1)
    grid = mam.OccupancyGrid(occ, res, (-2.0, -2.0))
    cfg = paper_code(occlusion=True, occlusion_margin=0.0, fov=False, angle=False)
    pose = (0.0, 0.0, 0.0)
    assert camera_centre(camera, pose)[1] == 0.0  # camera centre (0.08, 0): rays to y = 0 run along a grid line
    assert count(points([[1.5, 0.05, 0.2]]), camera, pose, cfg, grid) == 1  # through the gap
    assert count(points([[1.5, -0.5, 0.2]]), camera, pose, cfg, grid) == 0  # through the lower wall
    assert count(points([[1.5, 0.5, 0.2]]), camera, pose, cfg, grid) == 0  # through the upper wall
    # Along y = 0: it touches the lower wall's top edge (no overlap of positive length) and lies in the
    # gap's cells (half-open [y0, y1)), so it passes.
    assert count(points([[1.5, 0.0, 0.2]]), camera, pose, cfg, grid) == 1
    occ2 = occ.copy()
    occ2[20, 30] = True  # close the gap: the ray along y = 0 now runs inside occupied cells
    assert count(points([[1.5, 0.0, 0.2]]), camera, pose, cfg, mam.OccupancyGrid(occ2, res, (-2.0, -2.0))) == 0
    # Past a corner: the ray from (0.08, 0) to (1.5, 0.0999) only clips the gap's cells, not the upper wall.
    assert count(points([[1.2, 0.099, 0.2]]), camera, pose, cfg, grid) == 1


def test_point_outside_the_grid_and_camera_outside(camera):
    occ = np.zeros((10, 10), dtype=bool)
    occ[:, 5] = True  # x in [0.5, 0.6)
    grid = mam.OccupancyGrid(occ, 0.1, (0.0, 0.0))
    cfg = paper_code(occlusion=True, fov=False, angle=False)
    assert count(points([[3.0, 0.5, 0.2]]), camera, (-2.0, 0.5, 0.0), cfg, grid) == 0
    assert count(points([[3.0, 1.5, 0.2]]), camera, (-2.0, 1.5, 0.0), cfg, grid) == 1


def test_ratio_weighting_and_floor(camera):
    pose = POSE
    base = viewed_point(camera, pose)
    p = np.repeat(base.positions, 5, axis=0)
    n = np.repeat(base.normals, 5, axis=0)

    def c(n_visible, n_found, **kw):
        return count(points(p, n, n_visible=n_visible, n_found=n_found), camera, pose, paper_code(**kw))

    assert c([3, 3, 3, 1, 1], [1, 1, 1, 0, 0]) == 1  # 1/3 * 3 = 1 exactly, not 0.999...
    assert c([10, 10, 10, 10, 10], [9, 9, 9, 9, 9]) == 4  # 4.5 -> 4
    assert c([10, 10, 10, 10, 10], [10, 10, 10, 10, 9]) == 4  # 4.9 -> 4
    assert c([10, 10, 10, 10, 10], [10, 10, 10, 10, 10]) == 5
    assert c([0, 0, 0, 0, 0], [0, 0, 0, 0, 0]) == 0  # never visible: ratio 0
    assert c([0, 0, 0, 0, 0], [0, 0, 0, 0, 0], ratio=False) == 5
    assert c([2, 2, 2, 2, 2], [5, 5, 5, 5, 5]) == 5  # found > visible is clipped to 1
    assert c([10, 10, 10, 10, 10], [1, 2, 3, 4, 5], ratio=False) == 5
    assert c([7, 7, 7, 7, 7], [0, 0, 0, 0, 0]) == 0


def test_many_points_sum(camera):
    base = viewed_point(camera, POSE)
    n = 1000
    pts = points(
        np.repeat(base.positions, n, 0), np.repeat(base.normals, n, 0), n_visible=np.full(n, 10), n_found=np.full(n, 7)
    )
    assert count(pts, camera, POSE) == 700


def test_detector_border_at_the_predicted_level(camera):
    """ORB finds no keypoint within 19 px of each pyramid level's border (at the VSLAM's 320 px wide images: 38 px
    of this 640 px camera at level 0); the tracker searches down to the level below the predicted one."""
    cfg = mam.MamConfig(scale=False, angle=False, ratio=False)
    depth = 1.5
    for u, d_max, inside in [
        (37.9, depth, False),  # level 0: margin 38 px
        (38.1, depth, True),
        (45.0, depth, True),
        (45.0, depth * 1.2**3, False),  # predicted level 3: margin 38 * 1.2**2 = 54.7 px
        (56.0, depth * 1.2**3, True),
        (640.0 - 38.1, depth, True),
        (640.0 - 37.9, depth, False),
    ]:
        pts = viewed_point(camera, POSE, u=u, depth=depth, d_min=0.1, d_max=d_max)
        assert count(pts, camera, POSE, cfg) == int(inside), (u, d_max)
        assert count(pts, camera, POSE, dataclasses.replace(cfg, border_px=0.0)) == 1
    assert count(viewed_point(camera, POSE, v=30.0, depth=depth, d_max=depth), camera, POSE, cfg) == 0
    assert count(viewed_point(camera, POSE, v=30.0, depth=depth, d_max=depth), camera, POSE,
                 dataclasses.replace(cfg, feature_width=640)) == 1  # 19 px at 640 px wide


def test_default_ratio_is_laplace_on_the_trackers_trials(camera):
    """Counts start at visible 1, found 1 when the point is made; n_found / (n_visible + 1) is Laplace's rule
    (found - 1 + 1) / (visible - 1 + 2) over the tracker's own trials."""
    base = viewed_point(camera, POSE, depth=1.5, d_min=0.5, d_max=2.0)
    p = np.repeat(base.positions, 4, axis=0)
    n = np.repeat(base.normals, 4, axis=0)

    def c(n_visible, n_found, **kw):
        return count(points(p, n, d_min=0.5, d_max=2.0, n_visible=n_visible, n_found=n_found), camera, POSE,
                     mam.MamConfig(**kw))

    assert c([1, 1, 1, 1], [1, 1, 1, 1]) == 2  # just made: 1/2 each
    assert c([9, 9, 9, 9], [9, 9, 9, 9]) == 3  # 0.9 each
    assert c([9, 9, 9, 9], [9, 9, 9, 9], ratio_prior_visible=0) == 4
    assert c([3, 3, 3, 3], [0, 0, 0, 0], ratio_prior_found=1, ratio_prior_visible=2) == 0  # 1/5 each
    assert c([0, 0, 0, 0], [0, 0, 0, 0]) == 0
