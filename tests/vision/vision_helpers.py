"""Rendered frames for the vision tests: small worlds with known objects, seen from known poses."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from replay.render import RgbdCamera, camera_pose
from replay.world import Lights, PointLight, Wall, World, WorldObject
from runtime.camera import CameraModel
from runtime.robot import load_robot
from vision.core import Frame, Recognizer
from vision.train import DEFAULT_MODEL, load_model

ROBOT = load_robot()
CAM = CameraModel.from_robot(ROBOT.camera, 320)


@lru_cache(maxsize=1)
def model():
    return load_model(DEFAULT_MODEL)


def recognizer(**kw) -> Recognizer:
    return Recognizer(model(), rng=np.random.default_rng(0), **kw)


def world(objects: list[WorldObject], floor: str = "floor_yellow", wall_at: float | None = 2.0,
          ambient: float = 0.6) -> World:
    """Objects on a floor around the origin, a wood-like wall across x = wall_at (robot looks along +x)."""
    walls = [Wall((wall_at, -2.0), (wall_at, 2.0), 0.05, 0.4, "paint_beige")] if wall_at is not None else \
        [Wall((-3.0, -3.0), (-3.0, -2.9), 0.05, 0.4, "paint_beige")]
    lights = Lights(ambient, (PointLight(0.5, 0.5, 2.5, 0.4, 3.0), PointLight(1.5, -0.5, 2.5, 0.4, 3.0)))
    return World("test", None, (-1.5, -2.5, 3.0, 2.5), walls, objects, [], (0.0, 0.0, 0.0), {"goal": (1.0, 0.0, None)},
                 floor, lights)


def obj(kind: str, colour: str, x: float, y: float, theta: float = 0.3, hollow: bool | None = None,
        size: float | None = None, oid: str | None = None) -> WorldObject:
    sizes = {"cube": 0.05, "ball": 0.045, "cylinder": 0.05, "triangle": 0.06, "cross": 0.06, "star": 0.07,
             "hollow_cube": 0.05}
    h = (kind == "hollow_cube") if hollow is None else hollow
    return WorldObject(oid or f"{colour}_{kind}", kind, colour, size or sizes[kind], x, y, theta, h)


def capture(w: World, pose=(0.0, 0.0, 0.0), seed: int = 0, camera: CameraModel = CAM,
            T_base_camera: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Noisy (rgb, depth [m]) from the robot at `pose` (the camera mounted as `T_base_camera`, default the
    robot description's)."""
    T = camera_pose(*pose, camera.T_base_camera if T_base_camera is None else T_base_camera)
    return RgbdCamera(w, camera).capture(T, np.random.default_rng(seed))


def frame(w: World, pose=(0.0, 0.0, 0.0), seed: int = 0, **kw) -> Frame:
    rgb, depth = capture(w, pose, seed, **kw)
    return Frame(rgb, depth, CAM)


def in_base(pose, x, y) -> np.ndarray:
    bx, by, th = pose
    c, s = math.cos(th), math.sin(th)
    return np.array([c * (x - bx) + s * (y - by), -s * (x - bx) + c * (y - by)])
