"""MPU-6050-like IMU for the simulator: accelerometer with gravity, gyro with bias and noise.

Frames: the IMU's axes are base_link's (x forward, y left, z up; robot.yaml gives only its
position). The accelerometer measures specific force (acceleration minus gravity), so a level robot
at rest reads (0, 0, +g). Body pitch is positive nose down (the camera's convention in robot.yaml):
braking tips the robot forward. Report eq. (18) recovers the forward tilt from a reading:
tilt = atan(|a_x - a_x0| / a_z), with a_x0 the reading of the initial (mounting) tilt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from runtime.robot import rot_x, rot_y

GRAVITY = 9.80665  # [m/s^2]
#: MPU-6050 sensitivities by full scale (data sheet, AFS_SEL / FS_SEL 0..3)
ACCEL_LSB_PER_G = {2: 16384.0, 4: 8192.0, 8: 4096.0, 16: 2048.0}
GYRO_LSB_PER_DPS = {250: 131.0, 500: 65.5, 1000: 32.8, 2000: 16.4}


@dataclass(frozen=True)
class ImuParams:
    """Sensor model; defaults follow the MPU-6050 data sheet at a ~44 Hz low-pass setting.

    Noise sigmas are per sample. Biases are drawn once per axis at start (N(0, sigma)); the gyro
    bias then random-walks. Full scales: the power-on defaults, +-2 g and +-250 deg/s, which the
    firmware keeps (it only wakes the chip; note a full-PWM turn in place, ~6 rad/s, saturates the
    gyro at 4.36 rad/s). With `quantise` readings are the 16-bit codes times the data sheet's
    sensitivity (16384 LSB/g, 131 LSB per deg/s at those scales); `to_raw` gives the codes.
    """

    accel_noise: float = 0.026  # [m/s^2] (400 ug/sqrt(Hz) * sqrt(44 Hz))
    gyro_noise: float = 0.0009  # [rad/s] (0.05 deg/s rms)
    accel_bias_sigma: float = 0.05  # [m/s^2]
    gyro_bias_sigma: float = 0.0035  # [rad/s] (0.2 deg/s, after the usual at-rest offset trim)
    gyro_bias_walk: float = 2e-5  # [rad/s/sqrt(s)]
    mount_pitch: float = 0.0  # [rad], positive nose down: the construction error behind a_x0
    mount_roll: float = 0.0  # [rad]
    accel_fs_g: int = 2  # full scale [g]: 2, 4, 8 or 16
    gyro_fs_dps: int = 250  # full scale [deg/s]: 250, 500, 1000 or 2000
    quantise: bool = True
    temperature: float = 30.0  # [degC] die temperature
    temperature_noise: float = 0.05  # [degC]

    def __post_init__(self) -> None:
        if self.accel_fs_g not in ACCEL_LSB_PER_G:
            raise ValueError(f"ImuParams.accel_fs_g must be one of {sorted(ACCEL_LSB_PER_G)}, got {self.accel_fs_g}")
        if self.gyro_fs_dps not in GYRO_LSB_PER_DPS:
            raise ValueError(f"ImuParams.gyro_fs_dps must be one of {sorted(GYRO_LSB_PER_DPS)}, got {self.gyro_fs_dps}")

    @property
    def accel_lsb(self) -> float:
        """One accelerometer code [m/s^2]."""
        return GRAVITY / ACCEL_LSB_PER_G[self.accel_fs_g]

    @property
    def gyro_lsb(self) -> float:
        """One gyro code [rad/s]."""
        return math.radians(1.0 / GYRO_LSB_PER_DPS[self.gyro_fs_dps])

    @property
    def accel_range(self) -> float:
        """Largest reading [m/s^2]."""
        return self.accel_fs_g * GRAVITY

    @property
    def gyro_range(self) -> float:
        """Largest reading [rad/s]."""
        return math.radians(self.gyro_fs_dps)

    @classmethod
    def ideal(cls, **kw) -> ImuParams:
        """No noise, no bias, no quantisation (for tests and ground truth)."""
        base = dict(accel_noise=0.0, gyro_noise=0.0, accel_bias_sigma=0.0, gyro_bias_sigma=0.0,
                    gyro_bias_walk=0.0, quantise=False, temperature_noise=0.0)
        base.update(kw)
        return cls(**base)


@dataclass(frozen=True)
class ImuReading:
    """accel (3,) [m/s^2] specific force incl. gravity; gyro (3,) [rad/s]; temperature [degC]."""

    accel: np.ndarray
    gyro: np.ndarray
    temperature: float


@dataclass(frozen=True)
class BodyMotion:
    """Motion of base_link at one instant, in its heading-aligned level frame.

    v forward speed [m/s]; ax forward acceleration [m/s^2]; wz yaw rate [rad/s], CCW positive;
    alpha yaw acceleration [rad/s^2]; pitch body tilt [rad], positive nose down; pitch_rate [rad/s].
    """

    v: float = 0.0
    ax: float = 0.0
    wz: float = 0.0
    alpha: float = 0.0
    pitch: float = 0.0
    pitch_rate: float = 0.0


def ideal_imu(m: BodyMotion, offset: tuple[float, float, float] = (0.0, 0.0, 0.0),
              mount_pitch: float = 0.0, mount_roll: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Noise-free (specific force (3,) [m/s^2], angular rate (3,) [rad/s]) in the IMU frame.

    offset: IMU position in base_link [m] (the planar lever arm adds tangential and centripetal
    terms). The IMU frame is the level heading frame tilted by pitch (about y, nose down) and
    mount roll (about x).
    """
    px, py, _ = offset
    w2 = m.wz * m.wz
    ax = m.ax - w2 * px - m.alpha * py
    ay = m.v * m.wz - w2 * py + m.alpha * px
    f_level = np.array([ax, ay, GRAVITY])
    # body -> level rotation: a nose-down pitch p is a rotation by +p about y (the x axis dips),
    # so a nose-down pitch rate is a positive rate about y
    w_level = np.array([0.0, m.pitch_rate, m.wz])
    R = rot_y(m.pitch + mount_pitch) @ rot_x(mount_roll)
    return R.T @ f_level, R.T @ w_level


def tilt_from_accel(accel: np.ndarray, ax0: float = 0.0) -> float:
    """Forward tilt [rad] from an accelerometer reading, report eq. (18): atan(|a_x - a_x0| / a_z)."""
    return math.atan(abs(float(accel[0]) - ax0) / float(accel[2]))


class ImuModel:
    """Noisy, biased, saturating, quantised IMU at `offset` in base_link [m]; seeded rng injected."""

    def __init__(self, rng: np.random.Generator, offset: tuple[float, float, float] = (0.0, 0.0, 0.1),
                 params: ImuParams = ImuParams()):
        self.params = params
        self.offset = offset
        self._rng = rng
        self.accel_bias = params.accel_bias_sigma * rng.standard_normal(3)
        self.gyro_bias = params.gyro_bias_sigma * rng.standard_normal(3)
        self._t_last: float | None = None

    def read(self, m: BodyMotion, t: float) -> ImuReading:
        """One sample at sim time t [s] for body motion m."""
        p = self.params
        rng = self._rng
        f, w = ideal_imu(m, self.offset, p.mount_pitch, p.mount_roll)
        if p.gyro_bias_walk > 0 and self._t_last is not None and t > self._t_last:
            self.gyro_bias = self.gyro_bias + p.gyro_bias_walk * math.sqrt(t - self._t_last) * rng.standard_normal(3)
        self._t_last = t
        accel = f + self.accel_bias
        gyro = w + self.gyro_bias
        if p.accel_noise > 0:
            accel = accel + p.accel_noise * rng.standard_normal(3)
        if p.gyro_noise > 0:
            gyro = gyro + p.gyro_noise * rng.standard_normal(3)
        temp = p.temperature
        if p.temperature_noise > 0:
            temp += p.temperature_noise * float(rng.standard_normal())
        if p.quantise:  # 16-bit codes, saturating
            accel = np.clip(np.rint(accel / p.accel_lsb), -32768, 32767) * p.accel_lsb
            gyro = np.clip(np.rint(gyro / p.gyro_lsb), -32768, 32767) * p.gyro_lsb
            temp = round((temp - 36.53) * 340.0) / 340.0 + 36.53  # MPU-6050: T = raw / 340 + 36.53
        else:
            accel = np.clip(accel, -p.accel_range, p.accel_range)
            gyro = np.clip(gyro, -p.gyro_range, p.gyro_range)
        accel.setflags(write=False)
        gyro.setflags(write=False)
        return ImuReading(accel, gyro, float(temp))

    def to_raw(self, reading: ImuReading) -> tuple[np.ndarray, np.ndarray, int]:
        """The register values the firmware reads: (accel (3,) int16, gyro (3,) int16, temperature int16)."""
        return to_raw(reading, self.params)


def to_raw(reading: ImuReading, params: ImuParams) -> tuple[np.ndarray, np.ndarray, int]:
    """MPU-6050 codes of a reading: accel and gyro (3,) int16 at the full scales of `params`, and the
    temperature code (T = raw / 340 + 36.53 degC)."""
    a = np.clip(np.rint(reading.accel / params.accel_lsb), -32768, 32767).astype(np.int16)
    g = np.clip(np.rint(reading.gyro / params.gyro_lsb), -32768, 32767).astype(np.int16)
    t = int(np.clip(round((reading.temperature - 36.53) * 340.0), -32768, 32767))
    return a, g, t
