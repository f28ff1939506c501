"""Rendered simulator sequences for the VSLAM tests (320x240, 20 Hz, the noisy sensor model)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np

from replay.render import RgbdCamera, camera_pose
from replay.world import load_world
from runtime.camera import CameraModel
from runtime.robot import load_robot
from vslam.geometry import inv, planar
from vslam.tracker import FrameInput

ROBOT = load_robot()
RATE = 20.0


@dataclass(frozen=True, eq=False)
class Sequence:
    world: str
    camera: CameraModel
    poses: np.ndarray  # (N, 3) base_link in world
    rgb: tuple
    depth: tuple
    T_world_camera: tuple

    def __len__(self) -> int:
        return len(self.poses)

    def frame(self, i: int, odom: bool = True, t0: float = 10.0) -> FrameInput:
        return FrameInput(t0 + i / RATE, self.rgb[i], self.depth[i], tuple(self.poses[i]) if odom else None)

    def true_map_camera(self, i: int) -> np.ndarray:
        """True T_map_camera: map is base_link at the first frame."""
        return inv(planar(*self.poses[0])) @ self.T_world_camera[i]


def render(world: str, poses: np.ndarray, width: int = 320, seed: int = 0) -> Sequence:
    w = load_world(world)
    cam = CameraModel.from_robot(ROBOT.camera, width)
    rc = RgbdCamera(w, cam)
    T_bc = ROBOT.camera.T_base_camera()
    rng = np.random.default_rng(seed)
    rgbs, depths, Ts = [], [], []
    for x, y, th in poses:
        T = camera_pose(float(x), float(y), float(th), T_bc)
        rgb, depth = rc.capture(T, rng)
        rgbs.append(rgb)
        depths.append(depth)
        Ts.append(T)
    return Sequence(world, cam, np.asarray(poses, float), tuple(rgbs), tuple(depths), tuple(Ts))


def straight(x0, y0, th, length, speed=0.3) -> np.ndarray:
    n = int(round(length / speed * RATE)) + 1
    s = np.linspace(0.0, length, n)
    return np.stack([x0 + s * math.cos(th), y0 + s * math.sin(th), np.full(n, th)], 1)


def turn(x, y, th0, th1, hold_frames=0, rate=1.0) -> np.ndarray:
    n = int(round(abs(th1 - th0) / rate * RATE)) + 1
    th = np.concatenate([np.linspace(th0, th1, n), np.full(hold_frames, th1)])
    return np.stack([np.full(len(th), x), np.full(len(th), y), np.arctan2(np.sin(th), np.cos(th))], 1)


@cache
def corridor() -> Sequence:
    """paper_env1: 1.5 m straight along corridor 1 from the start (textured walls)."""
    return render("paper_env1", straight(0.8, 0.8, 0.0, 1.5))


@cache
def corner() -> Sequence:
    """paper_env1, in the corner: look back along corridor 1, turn left to face the plain outer wall,
    hold, and turn back."""
    x, y = 5.6, 0.8
    p = np.concatenate([
        turn(x, y, math.pi, math.pi, hold_frames=8),
        turn(x, y, math.pi, 2 * math.pi, hold_frames=20)[1:],
        turn(x, y, 2 * math.pi, math.pi, hold_frames=10)[1:],
    ])
    return render("paper_env1", p)


def pose_error(T_est: np.ndarray, T_true: np.ndarray) -> tuple[float, float]:
    """Position error [m] and rotation error [deg] between two camera poses."""
    from vslam.geometry import rotation_angle

    E = inv(T_true) @ T_est
    return float(np.linalg.norm(T_est[:3, 3] - T_true[:3, 3])), math.degrees(rotation_angle(E[:3, :3]))
