"""Differential-drive physics for the simulator: motors, wheel slip, encoders, pose, collisions, sensors.

This is the Arduino stand-in's view of the robot: PWM per wheel in, encoder counts, IR voltages and
IMU readings out, plus ground truth (true pose, collisions) for `sim/**`.

Model, per step of dt [s] (World frame: x, y [m], theta [rad] counter-clockwise; base_link x forward,
y left):

- Motor: first-order, time constant tau. Steady-state wheel speed for a command u in -255..255 is
  sign(u) * gain * max_wheel_speed * (|u| - deadband) / (pwm_max - deadband) above the dead-band
  (report section 4: 45 left, 47 right) and zero at or below it. The speed and the wheel angle are
  integrated exactly over the step for a command held constant.
- Encoder: the wheel angle phi [rad], cumulative and signed; count = floor(phi / (2 pi / M)).
- Ground travel of a wheel: R * (1 + slip) * dphi * (1 + eps), slip systematic per wheel, eps a
  seeded Ornstein-Uhlenbeck process over travelled distance (stationary sigma, correlation length),
  so the slip noise does not depend on dt. Encoders see dphi, the pose sees the ground travel.
- Pose: dtheta = (d_r - d_l) / B, d = (d_l + d_r) / 2, integrated as an exact arc (the report's
  eq. 9 has the sign of dtheta reversed).
- Collision: the footprint (length x width, rotating with theta) against wall and object polygons.
  A step that would overlap is cut (bisection along its arc, to within contact_tolerance) at the last
  free pose; the wheels stall (speed 0). One Collision event is queued when a contact begins; the
  contact ends once a free step leaves more than contact_release of clearance.

The "true" robot is the description passed in: build it with `load_robot(overrides={...})` to make
it differ from what the stack believes (e.g. wheel radius), and use `PhysicsParams` for what the
description does not hold (per-wheel slip and motor gain).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from replay.geometry import FootprintChecker
from replay.imu import BodyMotion, ImuModel, ImuParams, ImuReading
from replay.ir import IrArray, IrNoise, IrTable, adc_from_voltage, beam_obstacles
from runtime.robot import RobotDescription

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class PhysicsParams:
    """What the robot description does not say about the true robot and the simulation."""

    motor_time_constant: float = 0.07  # [s]
    motor_gain_left: float = 1.0  # true max speed / described max speed
    motor_gain_right: float = 1.0
    slip_left: float = 0.0  # systematic: ground travel = (1 + slip) * R * wheel angle
    slip_right: float = 0.0
    slip_sigma: float = 0.01  # stationary std of the relative slip noise (~1 deg heading per metre)
    slip_correlation: float = 0.05  # [m] of travel over which the slip noise decorrelates
    tilt_per_accel: float = 0.005  # [rad per m/s^2] nose-down pitch when braking (0: no tilt)
    tilt_time_constant: float = 0.05  # [s]
    tilt_max: float = 0.05  # [rad]
    max_check_motion: float = 0.01  # [m] largest footprint motion between two collision tests
    contact_tolerance: float = 1e-4  # [m] a colliding step is cut this close to the contact
    contact_release: float = 2e-3  # [m] clearance that ends a contact (and allows a new event)
    collide_objects: bool = True
    include_hollow: bool = True  # hollow objects (invisible to depth) still block and reflect IR

    def __post_init__(self) -> None:
        for name in ("motor_time_constant", "slip_correlation", "tilt_time_constant", "max_check_motion",
                     "contact_tolerance", "contact_release"):
            if not getattr(self, name) > 0:
                raise ValueError(f"PhysicsParams.{name} must be > 0, got {getattr(self, name)}")
        for name in ("slip_sigma", "tilt_per_accel", "tilt_max"):
            if getattr(self, name) < 0:
                raise ValueError(f"PhysicsParams.{name} must be >= 0, got {getattr(self, name)}")

    @classmethod
    def ideal(cls, **kw) -> PhysicsParams:
        """No slip noise and no tilt (exact kinematics, for tests)."""
        base: dict = dict(slip_sigma=0.0, tilt_per_accel=0.0)
        base.update(kw)
        return cls(**base)


@dataclass(frozen=True)
class Collision:
    """The footprint touched an obstacle: sim time [s], stopped pose (x, y, theta) in the world,
    a world point in the contact region [m], and the obstacle's label ("wall:3", "object:cube_0")."""

    t: float
    pose: tuple[float, float, float]
    contact: tuple[float, float]
    what: str


class StartInCollision(ValueError):
    """The start pose overlaps an obstacle."""


def steady_wheel_speed(pwm: float, deadband: float, pwm_max: float, max_speed: float) -> float:
    """Steady-state wheel speed [rad/s] for a PWM command (clipped to +-pwm_max)."""
    u = min(max(float(pwm), -pwm_max), pwm_max)
    a = abs(u)
    if a <= deadband or pwm_max <= deadband:
        return 0.0
    return math.copysign(max_speed * (a - deadband) / (pwm_max - deadband), u)


def arc(x: float, y: float, theta: float, d: float, dtheta: float) -> tuple[float, float, float]:
    """Pose after travelling d [m] along an arc turning by dtheta [rad] (exact, constant curvature)."""
    if abs(dtheta) < 1e-9:
        h = theta + 0.5 * dtheta
        return x + d * math.cos(h), y + d * math.sin(h), theta + dtheta
    r = d / dtheta
    t1 = theta + dtheta
    return x + r * (math.sin(t1) - math.sin(theta)), y - r * (math.cos(t1) - math.cos(theta)), t1


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def wrap_angle(a: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    w = math.remainder(a, TWO_PI)
    return math.pi if w <= -math.pi else w


class Physics:
    """The simulated robot in a static world; see the module docstring for the model.

    robot: the robot description; `deviations` (a nested dict like load_robot's overrides, e.g.
    {"drive": {"wheel_radius": 0.051}}) is merged over it to make the true robot, which is what
    the physics uses. walls: closed polygons (K, 2) [m] in the world frame.
    objects: replay.world.WorldObject-like items (id, kind, size, x, y, theta, hollow).
    rng: seeded generator; independent child streams drive slip, IR and IMU noise, so how often
    the sensors are read never changes the trajectory. start: (x, y, theta) of base_link.
    """

    def __init__(
        self,
        robot: RobotDescription,
        walls: Sequence[np.ndarray],
        objects: Sequence = (),
        *,
        rng: np.random.Generator,
        start: tuple[float, float, float] = (0.0, 0.0, 0.0),
        params: PhysicsParams | None = None,
        ir_noise: IrNoise | None = None,
        imu_params: ImuParams | None = None,
        ir_tables: dict[str, IrTable] | None = None,
        deviations: dict | None = None,
    ):
        if deviations:
            robot = RobotDescription.model_validate(_merge(robot.model_dump(), deviations))
        params = params or PhysicsParams()
        ir_noise = ir_noise or IrNoise()
        imu_params = imu_params or ImuParams()
        self.robot = robot
        self.params = params
        d = robot.drive
        self._B = d.base_width
        self._tick = TWO_PI / d.ticks_per_rev
        self._Rl = d.wheel_radius * (1.0 + params.slip_left)
        self._Rr = d.wheel_radius * (1.0 + params.slip_right)
        self._db = (float(d.pwm_deadband_left), float(d.pwm_deadband_right))
        self._pwm_max = float(d.pwm_max)
        self._wmax = (d.max_wheel_speed * params.motor_gain_left, d.max_wheel_speed * params.motor_gain_right)
        self._tau = params.motor_time_constant
        slip_rng, ir_rng, imu_rng = rng.spawn(3)
        self._slip_rng = slip_rng
        self._ir_rng = ir_rng
        self._normals = np.zeros(0)
        self._ni = 0

        solid = beam_obstacles(walls, objects if params.collide_objects else (), None, params.include_hollow)
        fp = robot.footprint
        self._checker = FootprintChecker(solid, fp.length, fp.width)
        self._labels = solid.labels
        self._ir = IrArray(robot.ir_sensors, walls, objects, ir_tables, ir_noise, params.include_hollow)
        im = robot.imu
        self._imu = ImuModel(imu_rng, (im.x, im.y, im.z), imu_params)

        self._dt_cached = -1.0
        self._decay = self._gain = self._tilt_decay = 0.0
        self._t = 0.0
        self._steps = 0
        self._phi_l = self._phi_r = 0.0  # wheel angles [rad]
        self._wl = self._wr = 0.0  # wheel speeds [rad/s]
        self._eps_l = self._eps_r = 0.0  # slip noise state
        self._v = self._wz = self._ax = self._alpha = 0.0
        self._pitch = self._pitch_rate = 0.0
        self._contact = False
        self._events: list[Collision] = []
        self._ir_cache: tuple[int, np.ndarray, np.ndarray] | None = None
        self._imu_cache: tuple[int, ImuReading] | None = None
        self._x, self._y, self._th = (float(v) for v in start)
        c = self._checker.check(self._x, self._y, self._th)
        if c is not None:
            raise StartInCollision(f"start pose {start} overlaps {self._labels[c.owner]} near ({c.x:.3f}, {c.y:.3f})")

    @classmethod
    def from_world(cls, world, robot: RobotDescription, *, rng: np.random.Generator, **kw) -> Physics:
        """Physics in a replay.world.World (walls, objects), starting at the world's robot start."""
        kw.setdefault("start", tuple(world.start))
        return cls(robot, world.wall_polygons(), world.objects, rng=rng, **kw)

    # ------------------------------------------------------------------ stepping

    def _normal(self) -> float:
        if self._ni >= len(self._normals):
            self._normals = self._slip_rng.standard_normal(4096)
            self._ni = 0
        z = self._normals[self._ni]
        self._ni += 1
        return float(z)

    def _slip(self, eps: float, travel: float) -> float:
        """Advance the slip-noise state over |travel| [m] (Ornstein-Uhlenbeck in distance)."""
        rho = math.exp(-abs(travel) / self.params.slip_correlation)
        return eps * rho + self.params.slip_sigma * math.sqrt(1.0 - rho * rho) * self._normal()

    def step(self, dt: float, pwm_left: float, pwm_right: float) -> None:
        """Advance by dt [s] with PWM commands (-255..255) held constant over the step."""
        if not dt > 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        if not (math.isfinite(pwm_left) and math.isfinite(pwm_right)):
            raise ValueError(f"PWM commands must be finite, got ({pwm_left}, {pwm_right})")
        p = self.params
        if dt != self._dt_cached:
            self._dt_cached = dt
            self._decay = math.exp(-dt / self._tau)
            self._gain = self._tau * (1.0 - self._decay)
            self._tilt_decay = math.exp(-dt / p.tilt_time_constant)
        a, k = self._decay, self._gain
        sl_ss = steady_wheel_speed(pwm_left, self._db[0], self._pwm_max, self._wmax[0])
        sr_ss = steady_wheel_speed(pwm_right, self._db[1], self._pwm_max, self._wmax[1])
        wl0, wr0 = self._wl, self._wr
        dphi_l = sl_ss * dt + (wl0 - sl_ss) * k
        dphi_r = sr_ss * dt + (wr0 - sr_ss) * k
        wl1 = sl_ss + (wl0 - sl_ss) * a
        wr1 = sr_ss + (wr0 - sr_ss) * a

        dl = self._Rl * dphi_l
        dr = self._Rr * dphi_r
        if p.slip_sigma > 0.0:
            if dl != 0.0:
                self._eps_l = self._slip(self._eps_l, dl)
                dl *= max(0.0, 1.0 + self._eps_l)
            if dr != 0.0:
                self._eps_r = self._slip(self._eps_r, dr)
                dr *= max(0.0, 1.0 + self._eps_r)
        ds = 0.5 * (dl + dr)
        dth = (dr - dl) / self._B

        frac = 1.0
        if ds != 0.0 or dth != 0.0:
            frac = self._advance(ds, dth)
        if frac < 1.0:  # blocked: the wheels stall where the footprint touched
            self._phi_l += frac * dphi_l
            self._phi_r += frac * dphi_r
            self._wl = self._wr = 0.0
        else:
            self._phi_l += dphi_l
            self._phi_r += dphi_r
            self._wl, self._wr = wl1, wr1
        self._t += dt
        self._steps += 1

        # body motion for the IMU: mean accelerations over the step, noise-free wheel speeds
        v = 0.5 * (self._Rl * self._wl + self._Rr * self._wr)
        wz = (self._Rr * self._wr - self._Rl * self._wl) / self._B
        self._ax = (v - self._v) / dt
        self._alpha = (wz - self._wz) / dt
        self._v, self._wz = v, wz
        if p.tilt_per_accel > 0.0:
            target = min(max(-p.tilt_per_accel * self._ax, -p.tilt_max), p.tilt_max)
            pitch = target + (self._pitch - target) * self._tilt_decay
            self._pitch_rate = (pitch - self._pitch) / dt
            self._pitch = pitch

    def _advance(self, ds: float, dth: float) -> float:
        """Move along the step's arc as far as it is free; return the fraction travelled (1 = all)."""
        x0, y0, th0 = self._x, self._y, self._th
        chk = self._checker
        bound = abs(ds) + chk.radius * abs(dth)
        n = max(1, math.ceil(bound / self.params.max_check_motion))
        lo, hit = 0.0, None
        for i in range(1, n + 1):
            f = i / n
            x, y, th = arc(x0, y0, th0, f * ds, f * dth)
            c = chk.check(x, y, th)
            if c is not None:
                hit, hi = c, f
                break
            lo = f
        if hit is None:
            self._x, self._y, self._th = x, y, th
            if self._contact and chk.clearance(x, y, th) > self.params.contact_release:
                self._contact = False
            return 1.0
        tol = self.params.contact_tolerance
        while (hi - lo) * bound > tol:
            mid = 0.5 * (lo + hi)
            x, y, th = arc(x0, y0, th0, mid * ds, mid * dth)
            c = chk.check(x, y, th)
            if c is None:
                lo = mid
            else:
                hi, hit = mid, c
        self._x, self._y, self._th = arc(x0, y0, th0, lo * ds, lo * dth)
        if not self._contact:
            self._events.append(Collision(self._t + self._dt_cached, self.true_pose(), (hit.x, hit.y),
                                          self._labels[hit.owner]))
        self._contact = True
        return lo

    def teleport(self, x: float, y: float, theta: float) -> None:
        """Put the robot at rest at a new world pose (encoder counts continue); raises if it overlaps."""
        self._checker.reset()
        c = self._checker.check(x, y, theta)
        if c is not None:
            self._checker.reset()
            raise StartInCollision(f"pose ({x}, {y}, {theta}) overlaps {self._labels[c.owner]}")
        self._x, self._y, self._th = float(x), float(y), float(theta)
        self._wl = self._wr = self._v = self._wz = self._ax = self._alpha = 0.0
        self._pitch = self._pitch_rate = 0.0
        self._contact = False
        self._steps += 1  # invalidate sensor caches

    # ------------------------------------------------------------------ readers

    @property
    def time(self) -> float:
        """Simulated time [s] since construction."""
        return self._t

    @property
    def in_contact(self) -> bool:
        """True while the footprint is held against an obstacle."""
        return self._contact

    def true_pose(self) -> tuple[float, float, float]:
        """(x, y, theta) of base_link in the world [m, m, rad], theta in (-pi, pi]."""
        return self._x, self._y, wrap_angle(self._th)

    def wheel_speeds(self) -> tuple[float, float]:
        """True (left, right) wheel angular speeds [rad/s]."""
        return self._wl, self._wr

    def wheel_angles(self) -> tuple[float, float]:
        """True cumulative (left, right) wheel angles [rad]."""
        return self._phi_l, self._phi_r

    def body_velocity(self) -> tuple[float, float]:
        """(forward speed [m/s], yaw rate [rad/s]) of base_link, slip noise excluded."""
        return self._v, self._wz

    def encoder_counts(self) -> tuple[int, int]:
        """Cumulative signed (left, right) encoder counts: floor(wheel angle / (2 pi / M))."""
        return math.floor(self._phi_l / self._tick), math.floor(self._phi_r / self._tick)

    def ir_ranges(self) -> np.ndarray:
        """True distance [m] along each IR beam (description order), inf beyond the table's end."""
        return self._ir_reading()[0].copy()

    def ir_voltages(self) -> np.ndarray:
        """IR output voltages (6,) [V] in description order; one noisy draw per step, cached."""
        return self._ir_reading()[1].copy()

    def adc_values(self) -> np.ndarray:
        """IR readings (6,) as 10-bit ADC codes at a 5 V reference (int64)."""
        return adc_from_voltage(self._ir_reading()[1])

    def adc_by_channel(self, n_channels: int = 6) -> np.ndarray:
        """IR ADC codes (n_channels,) indexed by each sensor's adc_channel, as the board samples them
        (channels without a sensor read 0)."""
        out = np.zeros(n_channels, dtype=np.int64)
        codes = self.adc_values()
        for code, s in zip(codes, self.robot.ir_sensors, strict=True):
            if s.adc_channel < n_channels:
                out[s.adc_channel] = code
        return out

    def _ir_reading(self) -> tuple[np.ndarray, np.ndarray]:
        if self._ir_cache is None or self._ir_cache[0] != self._steps:
            r = self._ir.ranges(self._x, self._y, self._th)
            v = self._ir.voltages(r, self._ir_rng)
            self._ir_cache = (self._steps, r, v)
        return self._ir_cache[1], self._ir_cache[2]

    def body_motion(self) -> BodyMotion:
        """Noise-free motion of base_link over the last step (what the IMU senses)."""
        return BodyMotion(self._v, self._ax, self._wz, self._alpha, self._pitch, self._pitch_rate)

    def imu(self) -> ImuReading:
        """IMU sample at the current step (one noisy draw per step, cached)."""
        if self._imu_cache is None or self._imu_cache[0] != self._steps:
            self._imu_cache = (self._steps, self._imu.read(self.body_motion(), self._t))
        return self._imu_cache[1]

    def imu_raw(self) -> tuple[np.ndarray, np.ndarray, int]:
        """The current IMU sample as MPU-6050 codes: (accel (3,) int16, gyro (3,) int16, temperature)."""
        return self._imu.to_raw(self.imu())

    def collisions(self) -> list[Collision]:
        """Collision events since the last call (each contact is reported once, when it begins)."""
        out, self._events = self._events, []
        return out

    @property
    def ir_names(self) -> list[str]:
        return list(self._ir.names)
