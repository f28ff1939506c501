"""IMU: gravity at rest, tilt (report eq. 18), yaw rate, accelerations, noise, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from replay.imu import GRAVITY, BodyMotion, ImuModel, ImuParams, ideal_imu, tilt_from_accel
from replay.ir import IrNoise
from replay.physics import Physics, PhysicsParams
from runtime.robot import load_robot

ROBOT = load_robot()
R = ROBOT.drive.wheel_radius
B = ROBOT.drive.base_width


def physics(imu_params: ImuParams, params: PhysicsParams | None = None, seed: int = 0) -> Physics:
    return Physics(ROBOT, [], rng=np.random.default_rng(seed), params=params or PhysicsParams.ideal(),
                   ir_noise=IrNoise(0.0, 0.0), imu_params=imu_params)


def test_ideal_imu_at_rest_reads_gravity():
    ph = physics(ImuParams.ideal())
    ph.step(0.01, 0, 0)
    r = ph.imu()
    assert r.accel.tolist() == [0.0, 0.0, GRAVITY]
    assert r.gyro.tolist() == [0.0, 0.0, 0.0]


def test_noisy_imu_at_rest_reads_gravity_within_bias_and_noise():
    ph = physics(ImuParams(), seed=2)
    acc, gyr, temp = [], [], []
    for _ in range(500):
        ph.step(0.02, 0, 0)
        r = ph.imu()
        acc.append(r.accel)
        gyr.append(r.gyro)
        temp.append(r.temperature)
    acc, gyr = np.array(acc), np.array(gyr)
    p = ImuParams()
    assert np.linalg.norm(acc.mean(axis=0) - [0, 0, GRAVITY]) < 5 * p.accel_bias_sigma
    assert np.all(np.abs(acc.std(axis=0) / p.accel_noise - 1) < 0.2)
    assert np.all(np.abs(gyr.mean(axis=0)) < 5 * p.gyro_bias_sigma)
    assert np.all(np.abs(gyr.std(axis=0) / p.gyro_noise - 1) < 0.25)
    assert np.mean(temp) == pytest.approx(p.temperature, abs=0.05)
    # quantised to the MPU-6050 codes at the power-on full scale (16384 LSB/g), as the firmware reads them
    lsb = GRAVITY / 16384
    assert np.allclose(acc / lsb, np.rint(acc / lsb), atol=1e-6)
    a_raw, g_raw, t_raw = ph.imu_raw()
    assert a_raw.dtype == np.int16 and g_raw.dtype == np.int16
    assert abs(int(a_raw[2]) - 16384) < 200  # 1 g, give or take the bias
    assert a_raw.tolist() == np.rint(ph.imu().accel / lsb).astype(int).tolist()
    assert t_raw / 340 + 36.53 == pytest.approx(ph.imu().temperature, abs=1e-9)
    assert np.allclose(g_raw, np.degrees(ph.imu().gyro) * 131, atol=0.5)


@given(st.floats(-0.3, 0.3))
def test_static_tilt_follows_report_eq_18(pitch):
    # a static reading of a robot tipped forward by `pitch`: eq. (18) with a_x0 = 0 recovers |pitch|
    a, _ = ideal_imu(BodyMotion(pitch=pitch))
    assert a[0] == pytest.approx(-GRAVITY * math.sin(pitch), abs=1e-12)
    assert a[2] == pytest.approx(GRAVITY * math.cos(pitch), abs=1e-12)
    assert tilt_from_accel(a) == pytest.approx(abs(pitch), abs=1e-12)
    assert math.atan(abs(a[0] - 0.0) / a[2]) == tilt_from_accel(a)


def test_eq_18_removes_the_mounting_tilt():
    # the IMU is mounted 2 deg nose-down; a_x0 is stored at rest, then the robot tips 3 deg more
    p = ImuParams.ideal(mount_pitch=math.radians(2.0))
    rng = np.random.default_rng(0)
    imu = ImuModel(rng, (0.0, 0.0, 0.1), p)
    ax0 = imu.read(BodyMotion(), 0.0).accel[0]
    tipped = imu.read(BodyMotion(pitch=math.radians(3.0)), 0.1).accel
    assert tilt_from_accel(tipped, ax0) == pytest.approx(math.radians(3.0), abs=math.radians(0.2))
    assert tilt_from_accel(tipped) == pytest.approx(math.radians(5.0), abs=1e-9)
    # with noise and bias: still within a few tenths of a degree
    noisy = ImuModel(np.random.default_rng(1), (0.0, 0.0, 0.1), ImuParams(mount_pitch=math.radians(2.0)))
    ax0 = np.mean([noisy.read(BodyMotion(), 0.01 * i).accel[0] for i in range(100)])
    tilt = np.mean([tilt_from_accel(noisy.read(BodyMotion(pitch=math.radians(3.0)), 1 + 0.01 * i).accel, ax0)
                    for i in range(100)])
    assert tilt == pytest.approx(math.radians(3.0), abs=math.radians(0.3))


def test_gyro_reads_yaw_rate_in_turn_in_place():
    ph = physics(ImuParams.ideal())
    for _ in range(1000):
        ph.step(0.001, -150, 151)
    wz = 2 * R * 6.0 / B  # both wheels at 6 rad/s, opposite
    assert ph.imu().gyro[2] == pytest.approx(wz, rel=1e-6)
    assert ph.imu().accel[:2] == pytest.approx([0.0, 0.0], abs=1e-6)  # IMU on the rotation axis
    cw = physics(ImuParams.ideal())
    for _ in range(1000):
        cw.step(0.001, 150, -151)
    assert cw.imu().gyro[2] == pytest.approx(-wz, rel=1e-6)


def test_accelerometer_sees_forward_and_centripetal_acceleration():
    ph = physics(ImuParams.ideal())
    ph.step(0.001, 255, 255)
    tau = PhysicsParams().motor_time_constant
    a0 = R * ROBOT.drive.max_wheel_speed / tau  # initial acceleration of a first-order motor
    assert ph.imu().accel[0] == pytest.approx(a0, rel=0.01)
    for _ in range(2000):
        ph.step(0.001, 120, 220)  # steady arc
    v, wz = ph.body_velocity()
    a = ph.imu().accel
    assert a[0] == pytest.approx(0.0, abs=1e-6)
    assert a[1] == pytest.approx(v * wz, rel=1e-6) and a[1] > 0


def test_hard_braking_tips_forward_and_saturates():
    ph = physics(ImuParams.ideal(), PhysicsParams.ideal(tilt_per_accel=0.01))
    for _ in range(1000):
        ph.step(0.001, 255, 255)
    pitches = []
    for _ in range(100):
        ph.step(0.001, 0, 0)
        pitches.append(ph.body_motion().pitch)
    assert max(pitches) > 0.02  # nose down while decelerating
    r = ph.imu()
    assert tilt_from_accel(r.accel) > 0.0
    sat = ImuModel(np.random.default_rng(0), params=ImuParams.ideal()).read(BodyMotion(ax=-100.0, wz=6.0), 0.0)
    assert sat.accel[0] == -2 * GRAVITY and sat.gyro[2] == math.radians(250)
    model = ImuModel(np.random.default_rng(0), params=ImuParams())
    a_raw, g_raw, _ = model.to_raw(model.read(BodyMotion(ax=-100.0, wz=-6.0), 0.0))
    assert a_raw[0] == -32768 and g_raw[2] == -32768


def test_imu_is_deterministic_for_a_seed():
    def trace(seed):
        ph = physics(ImuParams(), seed=seed)
        out = []
        for i in range(300):
            ph.step(0.005, 200 if i < 150 else 0, 100)
            out.append(np.concatenate([ph.imu().accel, ph.imu().gyro]))
        return np.array(out)

    assert np.array_equal(trace(7), trace(7))
    assert not np.array_equal(trace(7), trace(8))
