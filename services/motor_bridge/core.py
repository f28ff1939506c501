"""Motor bridge core: twist -> wheel speeds, wheel odometry, IR calibration and filtering, IMU tilt.

Pure: plain numbers in and out, no bus, no serial port, no environment. Units SI (m, rad, s).
Frames: base_link x forward, y left, theta counter-clockwise positive: dtheta = (d_r - d_l) / B (the report's
eq. 9 has the sign reversed).

- Kinematics, report eq. 3-4: w_l = (v - B/2 w) / R, w_r = (v + B/2 w) / R, after clamping the twist
  to the description's limits (and, if a wheel would still exceed max_wheel_speed, scaling both
  wheels down together so the curvature is kept).
- Odometry, report eq. 5-8 with the sign fix: each step between two encoder readings is integrated
  as an exact arc (constant curvature), theta wrapped to (-pi, pi]. Counts are int32 on the wire and
  may wrap; only differences modulo 2**32 are used.
- IR, report 3.1.1: ADC code -> voltage -> distance through the sensor model's CSV table
  (`deploy/ir/<model>.csv`, `distance_cm,voltage_v`), inverted on its falling branch (from the peak
  on); a reading that may be closer than the sensor's minimum range is TOO_NEAR, one below the
  voltage at its maximum range TOO_FAR, and neither carries a distance.
- Kalman, report 3.1.2: per sensor x_{t+1} = x_t + eps, z_t = x_t + delta, eps ~ N(0, Q),
  delta ~ N(0, R); out-of-range readings only predict (the variance grows).
- Tilt, report eq. 18: phi = atan(|a_x - a_x0| / a_z), a_x0 the reading at rest (initial tilt).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from enum import IntEnum
from pathlib import Path

from runtime.irtable import CSV_HEADER, IrTableError, read_ir_table  # noqa: F401 (re-exported)

TWO_PI = 2.0 * math.pi
GRAVITY = 9.80665  # [m/s^2]
ADC_MAX = 1023  # the board's 10-bit converter
ADC_VREF = 5.0  # [V], AVcc reference
# MPU-6050 at the power-on full scales the firmware keeps (+-2 g, +-250 deg/s)
ACCEL_LSB = GRAVITY / 16384.0  # [m/s^2 per code]
GYRO_LSB = math.radians(1.0 / 131.0)  # [rad/s per code]


def wrap_angle(a: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    w = math.remainder(a, TWO_PI)
    return math.pi if w <= -math.pi else w


# ------------------------------------------------------------------------ kinematics


@dataclass(frozen=True)
class DriveParams:
    """What the kinematics needs from the robot description (drive + limits)."""

    wheel_radius: float  # R [m]
    base_width: float  # B [m]
    ticks_per_rev: int  # M
    max_wheel_speed: float  # [rad/s]
    max_linear: float  # [m/s]
    max_angular: float  # [rad/s]
    max_linear_accel: float = math.inf  # [m/s^2]
    max_angular_accel: float = math.inf  # [rad/s^2]

    @classmethod
    def from_robot(cls, robot) -> DriveParams:
        d, lim = robot.drive, robot.limits
        return cls(d.wheel_radius, d.base_width, d.ticks_per_rev, d.max_wheel_speed, lim.linear_velocity,
                   lim.angular_velocity, lim.linear_acceleration, lim.angular_acceleration)


@dataclass(frozen=True)
class WheelTargets:
    """Wheel angular speeds [rad/s] for a twist, the twist actually used, and what was clamped."""

    left: float
    right: float
    linear: float  # [m/s] after clamping
    angular: float  # [rad/s] after clamping
    clamped: tuple[str, ...] = ()  # human-readable reasons, empty if the command was within limits


def clamp(x: float, lim: float) -> float:
    return max(-lim, min(lim, x))


def wheels_from_twist(v: float, w: float, p: DriveParams) -> WheelTargets:
    """Report eq. 3-4 after clamping (v, w) to the limits; non-finite input is treated as 0 and reported."""
    reasons: list[str] = []
    if not math.isfinite(v):
        reasons.append(f"linear {v} is not finite, using 0")
        v = 0.0
    if not math.isfinite(w):
        reasons.append(f"angular {w} is not finite, using 0")
        w = 0.0
    if abs(v) > p.max_linear:
        reasons.append(f"linear {v:.3f} m/s clamped to +-{p.max_linear} m/s")
        v = clamp(v, p.max_linear)
    if abs(w) > p.max_angular:
        reasons.append(f"angular {w:.3f} rad/s clamped to +-{p.max_angular} rad/s")
        w = clamp(w, p.max_angular)
    half = 0.5 * p.base_width
    wl = (v - half * w) / p.wheel_radius
    wr = (v + half * w) / p.wheel_radius
    top = max(abs(wl), abs(wr))
    if top > p.max_wheel_speed:
        s = p.max_wheel_speed / top
        reasons.append(f"wheel speed {top:.2f} rad/s scaled to {p.max_wheel_speed} rad/s")
        wl, wr, v, w = wl * s, wr * s, v * s, w * s
    return WheelTargets(wl, wr, v, w, tuple(reasons))


def ramp(current: float, target: float, max_rate: float, dt: float) -> float:
    """Move `current` toward `target` by at most max_rate * dt."""
    step = max_rate * max(dt, 0.0)
    return target if abs(target - current) <= step else current + math.copysign(step, target - current)


# ------------------------------------------------------------------------ odometry


@dataclass(frozen=True)
class Pose2D:
    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0


def arc_step(pose: Pose2D, d: float, dtheta: float) -> Pose2D:
    """Pose after travelling d [m] along an arc turning by dtheta [rad] (exact for constant curvature)."""
    x, y, th = pose.x, pose.y, pose.theta
    if abs(dtheta) < 1e-9:
        h = th + 0.5 * dtheta  # second-order exact as dtheta -> 0
        return Pose2D(x + d * math.cos(h), y + d * math.sin(h), wrap_angle(th + dtheta))
    r = d / dtheta
    t1 = th + dtheta
    return Pose2D(x + r * (math.sin(t1) - math.sin(th)), y - r * (math.cos(t1) - math.cos(th)), wrap_angle(t1))


def wheel_travel(ticks: int, p_ticks_per_rev: int, wheel_radius: float) -> float:
    """Report eq. 5-6: distance [m] a wheel rolled for `ticks` counts."""
    return TWO_PI * wheel_radius * ticks / p_ticks_per_rev


def tick_delta(new: int, old: int) -> int:
    """new - old for cumulative int32 counters that may wrap."""
    return ((int(new) - int(old) + (1 << 31)) % (1 << 32)) - (1 << 31)


def odom_step(pose: Pose2D, dticks_left: int, dticks_right: int, ticks_per_rev: int, wheel_radius: float,
              base_width: float) -> tuple[Pose2D, float, float]:
    """One odometry step from tick increments: (new pose, distance d [m], dtheta [rad])."""
    dl = wheel_travel(dticks_left, ticks_per_rev, wheel_radius)
    dr = wheel_travel(dticks_right, ticks_per_rev, wheel_radius)
    d = 0.5 * (dl + dr)
    dth = (dr - dl) / base_width
    return arc_step(pose, d, dth), d, dth


class Odometer:
    """Integrates cumulative encoder counts into a pose in `odom`; the first reading sets the baseline."""

    def __init__(self, ticks_per_rev: int, wheel_radius: float, base_width: float, start: Pose2D = Pose2D()):
        self.M, self.R, self.B = ticks_per_rev, wheel_radius, base_width
        self.pose = start
        self._last: tuple[int, int] | None = None
        self.linear = 0.0  # [m/s] over the last step
        self.angular = 0.0  # [rad/s]

    def rebase(self) -> None:
        """Forget the last counts (a reconnect or a board reset): the next reading is a new baseline."""
        self._last = None

    def update(self, left: int, right: int, dt: float = 0.0) -> Pose2D:
        if self._last is not None:
            dlt, drt = tick_delta(left, self._last[0]), tick_delta(right, self._last[1])
            self.pose, d, dth = odom_step(self.pose, dlt, drt, self.M, self.R, self.B)
            if dt > 0:
                self.linear, self.angular = d / dt, dth / dt
        self._last = (int(left), int(right))
        return self.pose


def replay_ticks(rows: Iterable[tuple[float, int, int]], ticks_per_rev: int, wheel_radius: float,
                 base_width: float, start: Pose2D = Pose2D()) -> list[tuple[float, Pose2D]]:
    """(t, cumulative left, cumulative right) rows -> (t, pose) per row; the first row is the start pose."""
    odo = Odometer(ticks_per_rev, wheel_radius, base_width, Pose2D(start.x, start.y, wrap_angle(start.theta)))
    return [(t, odo.update(left, right)) for t, left, right in rows]


# ------------------------------------------------------------------------ IR


class RangeStatus(IntEnum):
    """Same values as robot.sensors.v1.RangeStatus."""

    OK = 1
    TOO_NEAR = 2
    TOO_FAR = 3
    INVALID = 4


@dataclass(frozen=True)
class IrCalibration:
    """A sensor model's table [m] -> [V] and its rated range [m]; inverts voltages to distances."""

    model: str
    distance: tuple[float, ...]  # [m], strictly increasing
    voltage: tuple[float, ...]  # [V]
    min_range: float
    max_range: float

    @classmethod
    def load(cls, path: str | os.PathLike[str], min_range: float, max_range: float,
             model: str | None = None) -> IrCalibration:
        path = Path(path)
        d, v = read_ir_table(path)
        return cls.from_points(model or path.stem, d, v, min_range, max_range, str(path))

    @classmethod
    def from_points(cls, model: str, distance: Sequence[float], voltage: Sequence[float], min_range: float,
                    max_range: float, where: str = "table") -> IrCalibration:
        if len(distance) < 2 or len(distance) != len(voltage):
            raise IrTableError(f"{where}: need at least 2 rows")
        if any(b <= a for a, b in zip(distance, distance[1:], strict=False)):
            raise IrTableError(f"{where}: distances must be strictly increasing")
        k = max(range(len(voltage)), key=lambda i: voltage[i])
        if any(b >= a for a, b in zip(voltage[k:], voltage[k + 1:], strict=False)):
            raise IrTableError(f"{where}: voltage must fall strictly from the peak to the last row")
        if not distance[k] <= min_range < max_range <= distance[-1]:
            raise IrTableError(f"{where}: rated range [{min_range}, {max_range}] m must lie in the falling branch "
                               f"[{distance[k]}, {distance[-1]}] m")
        return cls(model, tuple(map(float, distance)), tuple(map(float, voltage)), float(min_range), float(max_range))

    @property
    def _peak(self) -> int:
        return max(range(len(self.voltage)), key=lambda i: self.voltage[i])

    def voltage_at(self, distance: float) -> float:
        """Typical output [V] at distance [m] (linear between rows, clamped to the table's ends)."""
        return _interp(distance, self.distance, self.voltage)

    @property
    def near_voltage(self) -> float:
        """Output at the minimum range: anything above may come from a closer obstacle."""
        return self.voltage_at(self.min_range)

    @property
    def far_voltage(self) -> float:
        """Output at the maximum range: anything below is beyond it."""
        return self.voltage_at(self.max_range)

    def distance_at(self, voltage: float) -> float:
        """Distance [m] on the falling branch (peak onward) for a voltage, clamped to that branch."""
        k = self._peak
        v = self.voltage[k:][::-1]  # increasing
        d = self.distance[k:][::-1]
        return _interp(voltage, v, d)

    def convert(self, adc: int) -> tuple[float, RangeStatus, float]:
        """(voltage [V], status, range [m]; range is NaN unless status is OK)."""
        volt = voltage_from_adc(adc)
        if volt > self.near_voltage:
            return volt, RangeStatus.TOO_NEAR, math.nan
        if volt < self.far_voltage:
            return volt, RangeStatus.TOO_FAR, math.nan
        return volt, RangeStatus.OK, min(max(self.distance_at(volt), self.min_range), self.max_range)


def _interp(x: float, xs: Sequence[float], ys: Sequence[float]) -> float:
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    lo, hi = 0, len(xs) - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xs[mid] <= x:
            lo = mid
        else:
            hi = mid
    f = (x - xs[lo]) / (xs[hi] - xs[lo])
    return ys[lo] + f * (ys[hi] - ys[lo])


def voltage_from_adc(code: int, vref: float = ADC_VREF, adc_max: int = ADC_MAX) -> float:
    """V = adc * vref / 1023 (the inverse of the board's round(V / vref * 1023))."""
    return float(code) * vref / adc_max


class Kalman1D:
    """Constant-state Kalman filter: x_{t+1} = x_t + eps (Q), z_t = x_t + delta (R)."""

    def __init__(self, q: float = 0.04, r: float = 0.01):
        if not (q >= 0 and r > 0):
            raise ValueError(f"Kalman1D needs q >= 0 and r > 0, got q={q}, r={r}")
        self.q, self.r = q, r
        self.x = math.nan
        self.p = math.inf

    @property
    def initialised(self) -> bool:
        return math.isfinite(self.x)

    def predict(self) -> None:
        if self.initialised:
            self.p += self.q

    def update(self, z: float) -> float:
        """Predict, then correct with measurement z; returns the estimate."""
        if not self.initialised:
            self.x, self.p = float(z), self.r
            return self.x
        self.predict()
        k = self.p / (self.p + self.r)
        self.x += k * (z - self.x)
        self.p *= 1.0 - k
        return self.x


@dataclass(frozen=True)
class IrReading:
    name: str
    model: str
    adc: int
    voltage: float
    status: RangeStatus
    range: float  # [m], NaN unless OK
    range_filtered: float  # [m], NaN until the first OK reading
    variance: float  # [m^2], inf until the first OK reading
    min_range: float
    max_range: float


class IrSensorChannel:
    """One IR sensor: its calibration and its Kalman filter."""

    def __init__(self, name: str, adc_channel: int, cal: IrCalibration, q: float, r: float):
        self.name, self.adc_channel, self.cal = name, adc_channel, cal
        self.kf = Kalman1D(q, r)

    def process(self, adc: int) -> IrReading:
        volt, status, rng = self.cal.convert(adc)
        if status is RangeStatus.OK:
            self.kf.update(rng)
        else:
            self.kf.predict()
        return IrReading(self.name, self.cal.model, int(adc), volt, status, rng, self.kf.x, self.kf.p,
                         self.cal.min_range, self.cal.max_range)


def front_blocked(reading: IrReading | None, stop_distance: float) -> bool:
    """The report's IR bumper: an obstacle closer than stop_distance [m] (or too near to range)."""
    if reading is None:
        return False
    if reading.status is RangeStatus.TOO_NEAR:
        return True
    return reading.status is RangeStatus.OK and reading.range < stop_distance


# ------------------------------------------------------------------------ IMU


@dataclass(frozen=True)
class ImuSample:
    accel: tuple[float, float, float]  # [m/s^2], specific force incl. gravity
    gyro: tuple[float, float, float]  # [rad/s]
    present: bool


def imu_from_raw(accel: Sequence[int], gyro: Sequence[int], present: bool) -> ImuSample:
    a = tuple(float(c) * ACCEL_LSB for c in accel)
    g = tuple(float(c) * GYRO_LSB for c in gyro)
    return ImuSample(a, g, present)  # type: ignore[arg-type]


def tilt(ax: float, az: float, ax0: float = 0.0) -> float:
    """Report eq. 18: forward tilt [rad] = atan(|a_x - a_x0| / a_z); NaN if a_z is not positive."""
    if not az > 0:
        return math.nan
    return math.atan(abs(ax - ax0) / az)


class TiltEstimator:
    """Eq. 18 with a_x0 calibrated as the mean a_x of the first `calibration_samples` samples (at rest)."""

    def __init__(self, calibration_samples: int = 25, ax0: float | None = None):
        self.n = calibration_samples
        self._sum = 0.0
        self._count = 0
        self.ax0 = ax0

    def update(self, ax: float, az: float) -> float:
        if self.ax0 is None:
            self._sum += ax
            self._count += 1
            if self._count >= max(1, self.n):
                self.ax0 = self._sum / self._count
            return tilt(ax, az, self._sum / self._count)
        return tilt(ax, az, self.ax0)
