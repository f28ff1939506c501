"""Frame processing, whatever the driver: units, invalid depth, registration, downsampling, rate.

Pure functions on numpy arrays. Depth leaves as 16-bit millimetres with invalid pixels 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from runtime.camera import CameraModel


@dataclass(frozen=True)
class ProcessConfig:
    depth_min: float = 0.35  # m; closer readings are invalid (0)
    depth_max: float = 4.5  # m; farther readings are invalid (0)
    downsample: int = 1  # 1, 2 or 4
    colour_encoding_in: str = "rgb8"


def depth_to_mm(depth: np.ndarray, unit_m: float, depth_min: float, depth_max: float) -> np.ndarray:
    """Device depth (any unit, 0 or NaN = no return) to uint16 mm with out-of-range set to 0."""
    d = depth.astype(np.float32) * np.float32(unit_m * 1000.0)
    valid = np.isfinite(d) & (d >= depth_min * 1000.0) & (d <= depth_max * 1000.0)
    out = np.zeros(depth.shape, np.uint16)
    out[valid] = np.rint(d[valid]).astype(np.uint16)
    return out


def register_depth(depth_mm: np.ndarray, K_depth: CameraModel, K_colour: CameraModel,
                   T_colour_depth: np.ndarray) -> np.ndarray:
    """Reproject a depth image (mm) into the colour camera; nearest return wins, holes stay 0."""
    h, w = depth_mm.shape
    v, u = np.nonzero(depth_mm)
    z = depth_mm[v, u].astype(np.float64) / 1000.0
    pts = np.stack([(u - K_depth.cx) / K_depth.fx * z, (v - K_depth.cy) / K_depth.fy * z, z], axis=1)
    pc = pts @ T_colour_depth[:3, :3].T + T_colour_depth[:3, 3]
    front = pc[:, 2] > 1e-6
    pc = pc[front]
    uc = np.rint(pc[:, 0] / pc[:, 2] * K_colour.fx + K_colour.cx).astype(np.int64)
    vc = np.rint(pc[:, 1] / pc[:, 2] * K_colour.fy + K_colour.cy).astype(np.int64)
    inside = (uc >= 0) & (uc < K_colour.width) & (vc >= 0) & (vc < K_colour.height)
    uc, vc, zmm = uc[inside], vc[inside], np.rint(pc[inside, 2] * 1000.0).astype(np.uint16)
    out = np.full((K_colour.height, K_colour.width), np.iinfo(np.uint16).max, np.uint16)
    np.minimum.at(out, (vc, uc), zmm)
    out[out == np.iinfo(np.uint16).max] = 0
    return out


def to_rgb(colour: np.ndarray, encoding: str) -> np.ndarray:
    if encoding == "rgb8":
        return colour
    if encoding == "bgr8":
        return np.ascontiguousarray(colour[..., ::-1])
    if encoding == "mono8":
        return np.repeat(colour[..., None], 3, axis=2)
    raise ValueError(f"unsupported colour encoding {encoding!r} (rgb8, bgr8, mono8)")


def downsample(rgb: np.ndarray, depth_mm: np.ndarray, factor: int) -> tuple[np.ndarray, np.ndarray]:
    """Area-average the colour; take every factor-th depth pixel (never average across edges)."""
    if factor == 1:
        return rgb, depth_mm
    h, w = depth_mm.shape
    rgb_s = cv2.resize(rgb, (w // factor, h // factor), interpolation=cv2.INTER_AREA)
    off = factor // 2
    return rgb_s, np.ascontiguousarray(depth_mm[off::factor, off::factor][: h // factor, : w // factor])


class RateLimiter:
    """Pass at most `max_rate` frames per second of stamp time (0 = unlimited)."""

    def __init__(self, max_rate: float):
        self.period = 1.0 / max_rate if max_rate > 0 else 0.0
        self._next = -np.inf

    def admit(self, stamp: float) -> bool:
        if stamp + 1e-9 < self._next:
            return False
        # keep the cadence, but never let a gap build up a burst
        self._next = max(self._next + self.period, stamp) if np.isfinite(self._next) else stamp + self.period
        if self._next < stamp:
            self._next = stamp + self.period
        return True
