"""Renderer geometry and the depth sensor model."""

import math
import textwrap

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from replay.render import RgbdCamera, Scene, SensorModel
from replay.world import parse_world
from runtime.camera import CameraModel

cv2.setNumThreads(1)

INTR = CameraModel(525.0, 525.0, 319.5, 239.5, 640, 480)


def wall_world(dist: float, texture: str = "paint_white", extra: str = "") -> str:
    """A wall whose face is the plane x = dist, 4 m high, 8 m wide; camera expected at the origin."""
    c = dist + 0.05
    return textwrap.dedent(f"""\
        bounds: [-1, -4, {dist + 1}, 4]
        walls:
          - {{from: [{c}, -4], to: [{c}, 4], thickness: 0.1, height: 4.0, texture: {texture}}}
        lights: {{ambient: 0.9}}
        robot: {{start: {{x: 0, y: 0}}}}
        goals: {{goal: {{x: 0.1, y: 0}}}}
        """) + extra + "\n"


def T_looking_along_x(x=0.0, y=0.0, z=1.0, yaw=0.0):
    """Optical frame at (x, y, z) looking along world +x rotated by yaw, level."""
    c, s = math.cos(yaw), math.sin(yaw)
    fwd = np.array([c, s, 0.0])
    right = np.array([s, -c, 0.0])
    down = np.array([0.0, 0.0, -1.0])
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = right, down, fwd
    T[:3, 3] = (x, y, z)
    return T


@pytest.mark.parametrize("dist", [0.8, 2.0, 3.5])
def test_wall_at_known_distance(dist):
    w = parse_world(wall_world(dist), "w.yaml")
    cam = RgbdCamera(w, INTR)
    ideal = cam.ideal(T_looking_along_x())
    top = ideal.depth[:200]  # rows above the horizon: all wall (camera 1 m high, wall 4 m)
    assert np.allclose(top, dist, atol=1e-4)
    _, depth = cam.capture(T_looking_along_x(), np.random.default_rng(1))
    d = depth[:200]
    valid = d > 0
    assert valid.mean() > 0.95
    sm = SensorModel()
    sigma = sm.sigma_a + sm.sigma_b * (dist - 0.4) ** 2
    step = dist**2 / (sm.focal_baseline * sm.subpixel)
    assert abs(np.median(d[valid]) - dist) < 0.5 * step + sigma
    assert np.abs(d[valid] - dist).max() < 6 * sigma + step
    # noise grows with distance
    assert d[valid].std() == pytest.approx(math.hypot(sigma, step / math.sqrt(12)), rel=0.35)


def test_point_projects_where_expected():
    # a red ball 2.0 m ahead, 0.3 m left, 0.2 m below the camera, in front of a far wall
    r = 0.1
    extra = "objects:\n  - {kind: ball, colour: red, size: 0.2, x: 2.0, y: 0.3, z: 0, theta: 0}"
    text = wall_world(4.0, extra=extra).replace(", z: 0, theta: 0", "")
    w = parse_world(text, "w.yaml")
    cam = RgbdCamera(w, INTR)
    z_cam = r + 0.2  # camera height so that the ball centre is 0.2 m below it
    T = T_looking_along_x(z=z_cam + r)
    ideal = cam.ideal(T)
    # ball centre in the optical frame: x right = -y_world, y down, z forward
    X, Y, Z = -0.3, (z_cam + r) - r, 2.0
    u_exp, v_exp = INTR.fx * X / Z + INTR.cx, INTR.fy * Y / Z + INTR.cy
    mask = (ideal.rgb[:, :, 0] > 120) & (ideal.rgb[:, :, 1] < 80)
    vs, us = np.nonzero(mask)
    assert abs(us.mean() - u_exp) < 1.0 and abs(vs.mean() - v_exp) < 1.0
    # depth on the ray through the centre: nearest surface point z = Z - r * |ray| ... solve exactly
    d = np.array([X / Z, Y / Z, 1.0])
    c = np.array([X, Y, Z])
    b = d @ c
    lam = (b - math.sqrt(b * b - (d @ d) * (c @ c - r * r))) / (d @ d)
    assert ideal.depth[int(round(v_exp)), int(round(u_exp))] == pytest.approx(lam, abs=3e-3)


@pytest.mark.parametrize(("dist", "valid_fraction"), [(0.30, (0.0, 0.0)), (4.3, (0.9, 1.0)), (5.0, (0.0, 0.0))])
def test_depth_valid_only_in_range(dist, valid_fraction):
    w = parse_world(wall_world(dist), "w.yaml")
    cam = RgbdCamera(w, INTR)
    rgb, depth = cam.capture(T_looking_along_x(), np.random.default_rng(2))
    frac = (depth[:200] > 0).mean()
    assert valid_fraction[0] <= frac <= valid_fraction[1]
    assert depth.dtype == np.float32 and rgb.dtype == np.uint8 and rgb.shape == (480, 640, 3)
    assert ((depth == 0) | ((depth >= 0.35) & (depth <= 4.5))).all()
    assert rgb[:200].mean() > 150  # the colour camera still sees the wall


def test_320x240_same_geometry():
    w = parse_world(wall_world(2.0), "w.yaml")
    small = INTR.scaled(320, 240)
    assert (small.fx, small.cx, small.cy) == (262.5, 159.5, 119.5)
    scene = Scene(w)
    big = RgbdCamera(scene, INTR).ideal(T_looking_along_x(yaw=0.4))
    sm = RgbdCamera(scene, small).ideal(T_looking_along_x(yaw=0.4))
    assert sm.depth.shape == (240, 320)
    # pixel (u, v) at 320 corresponds to (2u + 0.5, 2v + 0.5) at 640
    assert np.allclose(sm.depth[:90, 100], 0.5 * (big.depth[:180:2, 200] + big.depth[1:181:2, 201]), atol=2e-3)


def test_noise_is_seeded():
    w = parse_world(wall_world(2.0), "w.yaml")
    scene = Scene(w)
    a = RgbdCamera(scene, INTR).capture(T_looking_along_x(), np.random.default_rng(7))
    b = RgbdCamera(scene, INTR).capture(T_looking_along_x(), np.random.default_rng(7))
    c = RgbdCamera(scene, INTR).capture(T_looking_along_x(), np.random.default_rng(8))
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[1], c[1]) and not np.array_equal(a[0], c[0])


def test_grazing_wall_loses_depth():
    # looking almost along the wall: the far part is seen at grazing incidence and returns nothing
    w = parse_world(wall_world(1.0), "w.yaml")
    cam = RgbdCamera(w, INTR)
    T = T_looking_along_x(x=0.95, y=-3.0, yaw=math.radians(88))
    ideal = cam.ideal(T)
    _, depth = cam.capture(T, np.random.default_rng(3))
    wall = np.isfinite(ideal.depth[:200]) & (ideal.cos[:200] < 0.05) & (ideal.depth[:200] < 4.0)
    assert wall.sum() > 500
    assert (depth[:200][wall] == 0).mean() > 0.95


def test_hollow_objects_mostly_invisible_to_depth():
    extra = ("objects:\n  - {kind: hollow_cube, colour: green, size: 0.3, x: 1.2, y: 0}\n"
             "  - {kind: cube, colour: blue, size: 0.3, x: 1.2, y: 0.6}")
    w = parse_world(wall_world(3.0, extra=extra), "w.yaml")
    cam = RgbdCamera(w, INTR)
    T = T_looking_along_x(z=0.5)
    ideal = cam.ideal(T)
    _, depth = cam.capture(T, np.random.default_rng(4))
    green = (ideal.rgb[:, :, 1] > 100) & (ideal.rgb[:, :, 0] < 60) & (ideal.rgb[:, :, 2] < 90)
    blue = (ideal.rgb[:, :, 2] > 120) & (ideal.rgb[:, :, 0] < 60)
    assert green.sum() > 2000 and blue.sum() > 2000
    assert ideal.hollow[green].mean() > 0.9
    assert (depth[green] > 0).mean() < 0.15
    assert (depth[blue] > 0).mean() > 0.8


def test_plain_paint_is_featureless_and_photos_are_not():
    orb = cv2.ORB_create(1000)
    counts = {}
    for tex in ("paint_beige", "brick"):
        w = parse_world(wall_world(1.5, texture=tex), "w.yaml")
        rgb, _ = RgbdCamera(w, INTR).capture(T_looking_along_x(), np.random.default_rng(5))
        counts[tex] = len(orb.detect(cv2.cvtColor(rgb[:200], cv2.COLOR_RGB2GRAY), None))
    assert counts["paint_beige"] < 10 < 200 < counts["brick"]


_PROP_SCENE = {}


def _prop_camera():
    if "cam" not in _PROP_SCENE:
        _PROP_SCENE["cam"] = RgbdCamera(parse_world(wall_world(3.0), "w.yaml"), INTR.scaled(160, 120))
    return _PROP_SCENE["cam"]


@settings(max_examples=25, deadline=None)
@given(x=st.floats(-0.5, 2.0), y=st.floats(-1.0, 1.0), z=st.floats(0.2, 1.5),
       yaw=st.floats(-0.8, 0.8), pitch=st.floats(-0.4, 0.4))
def test_ideal_depth_is_the_ray_plane_intersection(x, y, z, yaw, pitch):
    cam = _prop_camera()
    intr = cam.intr
    T = T_looking_along_x(x, y, z, yaw)
    c, s = math.cos(pitch), math.sin(pitch)
    T[:3, :3] = T[:3, :3] @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]])  # pitch about the optical x axis
    ideal = cam.ideal(T)
    us, vs = np.meshgrid(np.arange(intr.width), np.arange(intr.height))
    rays = np.stack([(us - intr.cx) / intr.fx, (vs - intr.cy) / intr.fy, np.ones_like(us, float)], axis=-1)
    rw = rays @ T[:3, :3].T
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (3.0 - x) / rw[..., 0]
        hz = z + lam * rw[..., 2]
        hy = y + lam * rw[..., 1]
    on_wall = (lam > 0.05) & (hz > 0.01) & (hz < 3.99) & (np.abs(hy) < 3.9)
    assert on_wall.sum() > 100
    assert np.allclose(ideal.depth[on_wall], lam[on_wall], rtol=1e-4, atol=1e-4)
