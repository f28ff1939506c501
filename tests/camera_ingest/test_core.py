"""Camera ingest processing on plain arrays."""

from __future__ import annotations

import numpy as np
import pytest

from camera_ingest import core
from runtime.camera import CameraModel

K = CameraModel(525.0, 525.0, 319.5, 239.5, 640, 480)


def test_depth_units_and_invalid_ranges():
    raw = np.array([[0, 3000, 3500, 20000], [45000, 45001, 100, 65535]], np.uint16)  # 0.1 mm units
    mm = core.depth_to_mm(raw, 0.0001, 0.35, 4.5)
    assert mm.dtype == np.uint16
    assert mm.tolist() == [[0, 0, 350, 2000], [4500, 0, 0, 0]]


def test_float_depth_with_nan():
    d = np.array([[np.nan, 1.2346, -1.0, 5.0, np.inf]], np.float32)
    assert core.depth_to_mm(d, 1.0, 0.35, 4.5).tolist() == [[0, 1235, 0, 0, 0]]


def test_registration_of_a_plane_shifts_by_the_disparity():
    depth = np.zeros((480, 640), np.uint16)
    depth[200:280, 300:340] = 2000  # a patch at 2 m
    T = np.eye(4)
    T[0, 3] = 0.025  # colour camera sees the depth camera's points 2.5 cm to the right
    reg = core.register_depth(depth, K, K, T)
    cols = np.nonzero(reg[240])[0]
    shift = 525.0 * 0.025 / 2.0  # 6.56 px
    assert cols.min() == pytest.approx(300 + shift, abs=1.0)
    assert set(np.unique(reg[reg > 0])) == {2000}


def test_registration_keeps_the_nearest_return():
    depth = np.zeros((480, 640), np.uint16)
    depth[240, 320] = 1000
    depth[240, 321] = 3000
    T = np.eye(4)
    T[0, 3] = 0.01
    reg = core.register_depth(depth, K, K, T)
    assert reg.max() == 3000 and (reg == 1000).sum() == 1


def test_downsample_shapes_and_intrinsics():
    rgb = np.zeros((480, 640, 3), np.uint8)
    rgb[:, :320] = 200
    d = np.arange(480 * 640, dtype=np.uint32).reshape(480, 640).astype(np.uint16)
    r2, d2 = core.downsample(rgb, d, 2)
    assert r2.shape == (240, 320, 3) and d2.shape == (240, 320)
    assert d2[0, 0] == d[1, 1]  # taken, never averaged
    K2 = K.downsampled(2)
    assert (K2.width, K2.height, K2.fx, K2.cx) == (320, 240, 262.5, 159.5)


def test_colour_encodings():
    bgr = np.zeros((2, 2, 3), np.uint8)
    bgr[..., 0] = 255
    assert core.to_rgb(bgr, "bgr8")[0, 0].tolist() == [0, 0, 255]
    assert core.to_rgb(np.full((2, 2), 7, np.uint8), "mono8").shape == (2, 2, 3)
    with pytest.raises(ValueError, match="unsupported colour encoding"):
        core.to_rgb(bgr, "yuv422")


def test_rate_limiter():
    lim = core.RateLimiter(10.0)
    stamps = np.arange(0, 1.0, 1 / 30)  # 30 Hz in, 10 Hz out
    assert sum(lim.admit(float(t)) for t in stamps) == 10
    assert all(core.RateLimiter(0).admit(float(t)) for t in stamps)
