"""The depth "laser scan" (report 6.4): a thin horizontal slice of the depth cloud turned into beams.

The depth image is back-projected into base_link (x forward, y left, z up); the points of the box
x_near <= x <= x_far, |y| <= half_width, z_min < z < z_max form the slice; it is cut into beams
`beam_width` wide across y (the report: 0.005 m over the robot's 0.23 m width), and each beam's
nearest point is its hit. The hits mark thin obstacles and wall edges the IR sensors miss.

Where the slice is blind follows from the camera mount (`slice_geometry`): the camera sits 0.29 m
high pitched down 0.263 rad, so the lowest image row meets the slice's height only some way ahead,
and the depth sensor's minimum range (0.35 m along the optical axis) pushes that further out. With
the robot description's camera and the default slice (0.05-0.06 m) the slice sees from about 0.38 m
ahead of base_link; nearer than that (under the camera, beside the robot, behind it) it is blind, and
so is everything beyond x_far (the slice is a bumper, not a mapper: OctoMap maps the rest).
Only the image rows that can see the slice box are read, so the scan is cheap at any resolution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from runtime.camera import CameraModel


@dataclass(frozen=True)
class SliceConfig:
    """Slice box in base_link [m]: heights z_min < z < z_max, lateral |y| <= half_width, beams beam_width
    wide, out to x_far (x_near comes from the camera mount unless `x_near` is set > 0)."""

    z_min: float = 0.05
    z_max: float = 0.06
    half_width: float = 0.115
    beam_width: float = 0.005
    x_far: float = 0.8
    x_near: float = 0.0

    def __post_init__(self) -> None:
        for name in ("z_min", "z_max", "half_width", "beam_width", "x_far", "x_near"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"SliceConfig.{name} must be finite")
        if not 0.0 <= self.z_min < self.z_max:
            raise ValueError(f"SliceConfig needs 0 <= z_min < z_max, got {self.z_min}, {self.z_max}")
        if self.half_width <= 0 or self.beam_width <= 0 or self.beam_width > 2 * self.half_width:
            raise ValueError("SliceConfig needs half_width > 0 and 0 < beam_width <= 2 half_width")
        if self.x_far <= 0 or self.x_near < 0:
            raise ValueError("SliceConfig needs x_far > 0 and x_near >= 0")


@dataclass(frozen=True)
class SliceGeometry:
    """What the slice can see with a camera: x_near..x_far [m] ahead of base_link, and the image rows
    v0 <= v < v1 that look at the slice box."""

    x_near: float
    x_far: float
    v0: int
    v1: int

    @property
    def blind(self) -> str:
        return (f"blind nearer than {self.x_near:.3f} m ahead of base_link (below the image / inside the depth "
                f"sensor's minimum range) and beyond {self.x_far:.3f} m")


def _visible(cam: CameraModel, pts_base: np.ndarray) -> np.ndarray:
    T_cb = np.linalg.inv(cam.T_base_camera)
    P = pts_base @ T_cb[:3, :3].T + T_cb[:3, 3]
    _, inside = cam.project(P)
    return inside & (P[:, 2] >= cam.depth_min) & (P[:, 2] <= cam.depth_max)


def slice_geometry(cam: CameraModel, config: SliceConfig = SliceConfig(), step: float = 0.002) -> SliceGeometry:
    """The near limit: the smallest x from which the whole cross-section of the slice (every y within
    half_width, top and bottom height) is in view with valid depth; the far limit: x_far, or less when the
    depth range ends sooner. Raises ValueError when the camera cannot see the slice at all."""
    xs = np.arange(0.0, config.x_far + step / 2, step)
    ys = np.linspace(-config.half_width, config.half_width, 9)
    zs = np.array([config.z_min, config.z_max])
    X, Y, Z = np.meshgrid(xs, ys, zs, indexing="ij")
    vis = _visible(cam, np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)).reshape(X.shape)
    whole = vis.all(axis=(1, 2))
    if not whole.any():
        raise ValueError(f"the camera cannot see the slice {config.z_min}-{config.z_max} m within {config.x_far} m")
    x_near = max(float(xs[np.argmax(whole)]), config.x_near)
    x_far = float(xs[len(whole) - 1 - np.argmax(whole[::-1])])
    # image rows that look at the slice box between x_near and x_far
    box = np.array([[x, y, z] for x in (x_near, x_far) for y in (-config.half_width, config.half_width)
                    for z in (config.z_min, config.z_max)])
    T_cb = np.linalg.inv(cam.T_base_camera)
    uv, _ = cam.project(box @ T_cb[:3, :3].T + T_cb[:3, 3])
    v0 = max(int(math.floor(uv[:, 1].min())) - 1, 0)
    v1 = min(int(math.ceil(uv[:, 1].max())) + 2, cam.height)
    return SliceGeometry(x_near, x_far, v0, v1)


@dataclass(frozen=True)
class Beams:
    """One scan: beam centres y (B,) [m] in base_link and each beam's nearest hit x (B,) [m] (NaN: none)."""

    y: np.ndarray
    x_hit: np.ndarray
    x_near: float
    x_far: float

    @property
    def hits(self) -> int:
        return int(np.isfinite(self.x_hit).sum())


def scan(depth_m: np.ndarray, cam: CameraModel, geometry: SliceGeometry, config: SliceConfig = SliceConfig()) -> Beams:
    """The beams of one depth image [m] (0 / NaN = no return) from a camera mounted as `cam` says."""
    d = np.asarray(depth_m, dtype=np.float64)
    if d.shape != (cam.height, cam.width):
        raise ValueError(f"depth image is {d.shape}, camera is {cam.height}x{cam.width}")
    v0, v1 = geometry.v0, geometry.v1
    rows = d[v0:v1]
    ok = np.isfinite(rows) & (rows >= cam.depth_min) & (rows <= cam.depth_max)
    vv, uu = np.nonzero(ok)
    z = rows[vv, uu]
    P = np.stack([(uu - cam.cx) / cam.fx * z, (vv + v0 - cam.cy) / cam.fy * z, z], axis=1)
    T = cam.T_base_camera
    B = P @ T[:3, :3].T + T[:3, 3]
    n = int(round(2 * config.half_width / config.beam_width))
    y_edges = -config.half_width + config.beam_width * np.arange(n + 1)
    x_hit = np.full(n, np.nan)
    inb = ((B[:, 0] >= geometry.x_near) & (B[:, 0] <= geometry.x_far) & (B[:, 2] > config.z_min)
           & (B[:, 2] < config.z_max) & (np.abs(B[:, 1]) <= config.half_width))
    if inb.any():
        b = np.clip(((B[inb, 1] + config.half_width) / config.beam_width).astype(np.int64), 0, n - 1)
        xs = B[inb, 0]
        best = np.full(n, np.inf)
        np.minimum.at(best, b, xs)
        x_hit = np.where(np.isfinite(best), best, np.nan)
    return Beams(0.5 * (y_edges[:-1] + y_edges[1:]), x_hit, geometry.x_near, geometry.x_far)
