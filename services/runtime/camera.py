"""The one pinhole camera model of the stack: intrinsics, image size, depth range, mount on the base.

Every part that projects or back-projects (the simulator's renderer, camera ingest, the MAM, VSLAM,
the mapper, vision) uses `CameraModel`. Pure: numpy only. Frames: the optical frame (z forward,
x right, y down); `T_base_camera` takes optical coordinates to base_link (x forward, y left, z up).
Pixel (u, v) = (column, row); pixel centres are integers: (0, 0) is the centre of the top-left pixel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64, copy=True, order="C")
    a.setflags(write=False)
    return a


_IDENTITY = _frozen(np.eye(4))


@dataclass(frozen=True, eq=False)
class CameraModel:
    """Pinhole camera without distortion, and its optical frame's pose on the base.

    fx, fy, cx, cy [px]; width, height [px]: a point projects into the image when
    0 <= u < width and 0 <= v < height (the MAM's field-of-view condition uses the same rule). depth_min,
    depth_max [m]: the depth sensor's valid range. T_base_camera: 4x4 rigid transform taking
    optical coordinates to base_link (identity when the mount does not matter).
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    T_base_camera: np.ndarray = field(default_factory=lambda: _IDENTITY, repr=False)
    depth_min: float = 0.35
    depth_max: float = 4.5

    def __post_init__(self) -> None:
        for name in ("fx", "fy", "cx", "cy", "depth_min", "depth_max"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, int | float | np.floating | np.integer) and math.isfinite(v)):
                raise ValueError(f"CameraModel.{name} must be a finite number, got {v!r}")
            object.__setattr__(self, name, float(v))
        if self.fx <= 0 or self.fy <= 0:
            raise ValueError(f"CameraModel focal lengths must be > 0, got fx={self.fx}, fy={self.fy}")
        if not 0.0 <= self.depth_min < self.depth_max:
            raise ValueError(f"CameraModel depth range must satisfy 0 <= depth_min < depth_max, got "
                             f"{self.depth_min}, {self.depth_max}")
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v <= 0:
                raise ValueError(f"CameraModel.{name} must be a positive integer, got {v!r}")
            object.__setattr__(self, name, int(v))
        T = np.asarray(self.T_base_camera, dtype=np.float64)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise ValueError(f"CameraModel.T_base_camera must be a finite 4x4 matrix, got shape {T.shape}")
        R = T[:3, :3]
        if not np.allclose(R.T @ R, np.eye(3), atol=1e-9) or not np.allclose(T[3], [0, 0, 0, 1]):
            raise ValueError("CameraModel.T_base_camera must be a rigid transform (orthonormal rotation)")
        if np.linalg.det(R) < 0:
            raise ValueError("CameraModel.T_base_camera rotation must be proper (det = +1)")
        object.__setattr__(self, "T_base_camera", T if T is _IDENTITY else _frozen(T))

    def _key(self) -> tuple:
        return (self.fx, self.fy, self.cx, self.cy, self.width, self.height, self.depth_min, self.depth_max,
                self.T_base_camera.tobytes())

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, CameraModel):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    # ---- construction -----------------------------------------------------------------
    @classmethod
    def from_robot(cls, camera, width: int | None = None, height: int | None = None) -> CameraModel:
        """From the robot description's camera (`runtime.robot.Camera`), optionally rescaled to width x height.

        Without `height`, the height keeps the aspect ratio (640 x 480 -> 320 x 240).
        """
        base = cls(fx=camera.fx, fy=camera.fy, cx=camera.cx, cy=camera.cy, width=camera.width,
                   height=camera.height, T_base_camera=camera.T_base_camera(), depth_min=camera.depth_min,
                   depth_max=camera.depth_max)
        if width is None:
            return base
        return base.scaled(width, height if height is not None else round(camera.height * width / camera.width))

    def scaled(self, width: int, height: int) -> CameraModel:
        """The same camera delivering width x height images (pixel centres kept: u' + 0.5 = s (u + 0.5))."""
        sx, sy = width / self.width, height / self.height
        return self._with(self.fx * sx, self.fy * sy, (self.cx + 0.5) * sx - 0.5, (self.cy + 0.5) * sy - 0.5,
                          width, height)

    def downsampled(self, factor: int) -> CameraModel:
        """The camera of the image downsampled by an integer factor (width // factor, pixel centres kept)."""
        if isinstance(factor, bool) or not isinstance(factor, int) or factor < 1:
            raise ValueError(f"downsampling factor must be a positive integer, got {factor!r}")
        if factor == 1:
            return self
        return self._with(self.fx / factor, self.fy / factor, (self.cx + 0.5) / factor - 0.5,
                          (self.cy + 0.5) / factor - 0.5, self.width // factor, self.height // factor)

    def _with(self, fx: float, fy: float, cx: float, cy: float, width: int, height: int) -> CameraModel:
        return CameraModel(fx, fy, cx, cy, width, height, self.T_base_camera, self.depth_min, self.depth_max)

    # ---- geometry ---------------------------------------------------------------------
    def K(self) -> np.ndarray:
        """3x3 intrinsic matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def project(self, points_camera: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3) optical-frame points -> (N, 2) pixel coordinates (u, v) and (N,) bool: in front and in the image."""
        P = np.asarray(points_camera, dtype=np.float64).reshape(-1, 3)
        z = P[:, 2]
        front = z > 1e-9
        zs = np.where(front, z, 1.0)
        uv = np.stack([self.fx * P[:, 0] / zs + self.cx, self.fy * P[:, 1] / zs + self.cy], axis=1)
        inside = front & (uv[:, 0] >= 0) & (uv[:, 0] < self.width) & (uv[:, 1] >= 0) & (uv[:, 1] < self.height)
        return uv, inside

    def backproject(self, depth_m: np.ndarray) -> np.ndarray:
        """A (height, width) depth image [m] (0 or NaN = no return) -> (height, width, 3) optical-frame points.

        Pixels without a valid return give NaN points.
        """
        d = np.asarray(depth_m, dtype=np.float64)
        if d.shape != (self.height, self.width):
            raise ValueError(f"depth image is {d.shape[1] if d.ndim > 1 else '?'}x{d.shape[0]}, "
                             f"camera is {self.width}x{self.height}")
        d = np.where(np.isfinite(d) & (d > 0), d, np.nan)
        u = (np.arange(self.width) - self.cx) / self.fx
        v = (np.arange(self.height) - self.cy) / self.fy
        return np.stack([u[None, :] * d, v[:, None] * d, d], axis=-1)
