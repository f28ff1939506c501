"""The simulator core: a world, the true robot (physics) and its RGB-D camera, on sim time.

Pure: no bus, no threads. The node (replay/node.py) paces it, publishes its outputs and lets the
Arduino stand-in drive the wheels. Randomness comes from one seeded generator, split per part, so
a run is reproducible for a seed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from replay.physics import Collision, Physics
from replay.render import RgbdCamera, camera_pose, depth_to_mm
from replay.world import World
from runtime.camera import CameraModel
from runtime.robot import RobotDescription


class Driver(Protocol):
    def advance(self, t_end: float) -> None:
        """Step the physics up to sim time t_end [s], setting the motors' PWM on the way."""


@dataclass
class Frame:
    t: float  # sim time of capture [s]
    rgb: np.ndarray  # (H, W, 3) uint8
    depth_mm: np.ndarray  # (H, W) uint16, 0 = invalid
    pose_world_base: tuple[float, float, float]
    T_world_camera: np.ndarray


@dataclass
class SimConfig:
    physics_dt: float = 0.002  # s
    camera_rate: float = 30.0  # Hz
    width: int = 640
    height: int = 480


@dataclass
class Simulator:
    world: World
    robot: RobotDescription
    config: SimConfig
    rng: np.random.Generator
    # true deviations of the simulated robot from its description (calibration is not circular)
    deviations: dict | None = None
    physics: Physics = field(init=False)
    camera: RgbdCamera = field(init=False)
    t: float = 0.0
    # What drives the wheels: an object with advance(t_end) that steps the physics itself (the
    # Arduino stand-in: firmware core + paced serial line); None leaves the motors unpowered.
    driver: Driver | None = None
    _next_frame: float = 0.0

    def __post_init__(self) -> None:
        r_phys, self._r_cam = self.rng.spawn(2)
        self.physics = Physics.from_world(self.world, self.robot, rng=r_phys, deviations=self.deviations)
        cam = self.robot.camera
        intr = CameraModel.from_robot(cam, self.config.width, self.config.height)
        self.camera = RgbdCamera(self.world, intr)
        self._T_base_camera = cam.T_base_camera()
        self._frame_period = 1.0 / self.config.camera_rate

    def step(self) -> list[Collision]:
        """Advance one physics step; returns the collisions it caused."""
        t_end = self.t + self.config.physics_dt
        if self.driver is not None:
            self.driver.advance(t_end)
        else:
            self.physics.step(self.config.physics_dt, 0.0, 0.0)
        self.t = t_end
        return self.physics.collisions()

    def frame_due(self) -> bool:
        return self.t + 1e-9 >= self._next_frame

    def take_shot(self) -> tuple[float, tuple[float, float, float]]:
        """The exposure now: (sim time, true pose of base_link in world); schedules the next frame."""
        self._next_frame += self._frame_period
        if self._next_frame < self.t:  # fell behind: skip, never burst
            self._next_frame = self.t + self._frame_period
        return self.t, self.physics.true_pose()

    def render(self, t: float, pose: tuple[float, float, float]) -> Frame:
        """The camera's frame for an exposure (may run on another thread than the physics)."""
        T = camera_pose(*pose, self._T_base_camera)
        rgb, depth = self.camera.capture(T, self._r_cam)
        return Frame(t, rgb, depth_to_mm(depth), pose, T)

    def capture(self) -> Frame:
        """Render the camera at the current true pose (and schedule the next frame)."""
        return self.render(*self.take_shot())
