"""The robot description (deploy/robot.yaml): one validated model every service reads.

Units are SI (m, rad, s). Frames follow docs/interfaces.md: base_link x forward, y left, z up;
the camera pose is the optical frame (z forward, x right, y down) in base_link.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_ROBOT_YAML = REPO_ROOT / "deploy" / "robot.yaml"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Drive(_Strict):
    wheel_radius: float = Field(0.05, gt=0, description="wheel radius R [m]")
    base_width: float = Field(0.20, gt=0, description="distance between the wheels B [m]")
    ticks_per_rev: int = Field(360, gt=0, description="encoder ticks per wheel revolution M")
    max_wheel_speed: float = Field(12.0, gt=0, description="wheel speed at full PWM [rad/s]")
    pwm_deadband_left: int = Field(45, ge=0, le=255)
    pwm_deadband_right: int = Field(47, ge=0, le=255)
    pwm_max: int = Field(255, gt=0, le=255)


class Footprint(_Strict):
    length: float = Field(0.23, gt=0)
    width: float = Field(0.23, gt=0)
    height: float = Field(0.29, gt=0)
    clearance: float = Field(0.05, ge=0, description="kept free around the footprint when planning [m]")

    @property
    def radius(self) -> float:
        """Radius of the disc enclosing the footprint [m]."""
        return 0.5 * math.hypot(self.length, self.width)


class Limits(_Strict):
    linear_velocity: float = Field(0.3, gt=0)
    angular_velocity: float = Field(1.0, gt=0)
    linear_acceleration: float = Field(0.5, gt=0)
    angular_acceleration: float = Field(2.0, gt=0)


class PoseRPY(_Strict):
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0


class Camera(_Strict):
    model: str = "primesense-1.09"
    width: int = Field(640, gt=0)
    height: int = Field(480, gt=0)
    fx: float = Field(525.0, gt=0)
    fy: float = Field(525.0, gt=0)
    cx: float = 319.5
    cy: float = 239.5
    depth_min: float = Field(0.35, gt=0)
    depth_max: float = Field(4.5, gt=0)
    depth_scale: float = Field(0.001, gt=0, description="metres per depth unit on the bus")
    rate: float = Field(30.0, gt=0)
    pose_base: PoseRPY = PoseRPY(x=0.08, z=0.29, pitch=0.263)

    @model_validator(mode="after")
    def _check(self) -> Camera:
        if self.depth_max <= self.depth_min:
            raise ValueError(f"camera.depth_max ({self.depth_max}) must exceed camera.depth_min ({self.depth_min})")
        return self

    def K(self) -> np.ndarray:
        """3x3 intrinsic matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def T_base_camera(self) -> np.ndarray:
        """4x4 transform of the optical frame in base_link.

        The camera body (x forward, y left, z up) is pitched down by `pitch` and yawed by
        `yaw` on the base; the optical frame is the body rotated so z is forward.
        """
        p = self.pose_base
        R_body = rot_z(p.yaw) @ rot_y(p.pitch) @ rot_x(p.roll)
        T = np.eye(4)
        T[:3, :3] = R_body @ R_BODY_OPTICAL
        T[:3, 3] = (p.x, p.y, p.z)
        return T


class IrSensor(_Strict):
    name: str
    model: Literal["GP2D120", "GP2D12"]
    x: float
    y: float
    z: float
    yaw: float
    adc_channel: int = Field(ge=0, le=15)

    @property
    def min_range(self) -> float:
        return {"GP2D120": 0.04, "GP2D12": 0.10}[self.model]

    @property
    def max_range(self) -> float:
        return {"GP2D120": 0.30, "GP2D12": 0.80}[self.model]


class Imu(_Strict):
    model: str = "mpu6050"
    x: float = 0.0
    y: float = 0.0
    z: float = 0.10
    rate: float = Field(50.0, gt=0)


class Serial(_Strict):
    baud: int = Field(115200, gt=0)
    telemetry_rate: float = Field(50.0, gt=0)


def _default_ir() -> list[IrSensor]:
    return [
        IrSensor(name="left_front", model="GP2D120", x=0.07, y=0.10, z=0.08, yaw=math.pi / 2, adc_channel=0),
        IrSensor(name="left_rear", model="GP2D120", x=-0.07, y=0.10, z=0.08, yaw=math.pi / 2, adc_channel=1),
        IrSensor(name="right_front", model="GP2D120", x=0.07, y=-0.10, z=0.08, yaw=-math.pi / 2, adc_channel=2),
        IrSensor(name="right_rear", model="GP2D120", x=-0.07, y=-0.10, z=0.08, yaw=-math.pi / 2, adc_channel=3),
        IrSensor(name="front", model="GP2D12", x=0.02, y=0.0, z=0.12, yaw=0.0, adc_channel=4),
        IrSensor(name="rear", model="GP2D12", x=-0.02, y=0.0, z=0.12, yaw=math.pi, adc_channel=5),
    ]


class RobotDescription(_Strict):
    name: str = "robot"
    drive: Drive = Drive()
    footprint: Footprint = Footprint()
    limits: Limits = Limits()
    camera: Camera = Camera()
    ir_sensors: list[IrSensor] = Field(default_factory=_default_ir)
    imu: Imu = Imu()
    serial: Serial = Serial()

    @model_validator(mode="after")
    def _check(self) -> RobotDescription:
        names = [s.name for s in self.ir_sensors]
        if len(set(names)) != len(names):
            raise ValueError(f"ir_sensors: duplicate names in {names}")
        chans = [s.adc_channel for s in self.ir_sensors]
        if len(set(chans)) != len(chans):
            raise ValueError(f"ir_sensors: duplicate adc_channel in {chans}")
        return self


class RobotDescriptionError(ValueError):
    """The robot description file is missing or invalid; the message names the field."""


def load_robot(path: str | os.PathLike[str] | None = None, overrides: dict | None = None) -> RobotDescription:
    """Load and validate a robot description (default: deploy/robot.yaml, or $ROBOT_DESCRIPTION).

    `overrides` is a nested dict merged over the file (used by the simulator for "true"
    deviations such as a slightly different wheel radius).
    """
    path = Path(path or os.environ.get("ROBOT_DESCRIPTION") or DEFAULT_ROBOT_YAML)
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except FileNotFoundError:
        raise RobotDescriptionError(f"robot description not found: {path}") from None
    except yaml.YAMLError as e:
        raise RobotDescriptionError(f"{path}: not valid YAML: {e}") from None
    if overrides:
        data = _merge(data, overrides)
    try:
        return RobotDescription.model_validate(data)
    except ValidationError as e:
        lines = [f"{path}: invalid robot description:"]
        for err in e.errors():
            loc = ".".join(str(p) for p in err["loc"])
            lines.append(f"  {loc}: {err['msg']}")
        raise RobotDescriptionError("\n".join(lines)) from None


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


#: Optical axes in a body frame (x forward, y left, z up): optical x = -y, y = -z, z = +x.
R_BODY_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
