"""Pure core: kinematics, odometry against exact values, IR conversion, Kalman filter, tilt."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motor_bridge import core
from motor_bridge.core import Pose2D, RangeStatus
from runtime.robot import REPO_ROOT, load_robot

ROBOT = load_robot()
P = core.DriveParams.from_robot(ROBOT)
M, R, B = P.ticks_per_rev, P.wheel_radius, P.base_width
IR_DIR = REPO_ROOT / "deploy" / "ir"


def ticks_for(distance: float) -> int:
    return round(distance / (2 * math.pi * R) * M)


# ---------------------------------------------------------------- kinematics


def test_wheels_from_twist_is_eq_3_4_within_limits():
    t = core.wheels_from_twist(0.2, 0.5, P)
    assert t.left == pytest.approx((0.2 - B / 2 * 0.5) / R)
    assert t.right == pytest.approx((0.2 + B / 2 * 0.5) / R)
    assert t.clamped == ()


def test_twist_beyond_limits_is_clamped_and_says_why():
    t = core.wheels_from_twist(2.0, -5.0, P)
    assert (t.linear, t.angular) == (P.max_linear, -P.max_angular)
    assert len(t.clamped) == 2 and "linear" in t.clamped[0] and "angular" in t.clamped[1]
    nan = core.wheels_from_twist(math.nan, 0.0, P)
    assert (nan.left, nan.right) == (0.0, 0.0) and nan.clamped


def test_wheel_speed_limit_keeps_the_curvature():
    p = core.DriveParams(R, B, M, max_wheel_speed=4.0, max_linear=1.0, max_angular=10.0)
    t = core.wheels_from_twist(0.3, 2.0, p)
    assert max(abs(t.left), abs(t.right)) == pytest.approx(4.0)
    assert t.angular / t.linear == pytest.approx(2.0 / 0.3)


def test_ramp():
    assert core.ramp(0.0, 1.0, 0.5, 0.1) == pytest.approx(0.05)
    assert core.ramp(0.0, 0.01, 0.5, 0.1) == 0.01
    assert core.ramp(0.3, -0.3, 1.0, 0.1) == pytest.approx(0.2)


# ---------------------------------------------------------------- odometry


def test_straight_line_exact():
    n = ticks_for(1.0)
    pose, d, dth = core.odom_step(Pose2D(1.0, 2.0, math.pi / 4), n, n, M, R, B)
    want = 2 * math.pi * R * n / M
    assert d == pytest.approx(want) and dth == 0.0
    assert (pose.x, pose.y, pose.theta) == pytest.approx((1 + want / math.sqrt(2), 2 + want / math.sqrt(2), math.pi / 4))


def test_turn_in_place_exact_and_ccw_positive():
    # right wheel forward, left backward: counter-clockwise, theta grows
    n = 90
    pose, d, dth = core.odom_step(Pose2D(), -n, n, M, R, B)
    assert d == pytest.approx(0.0, abs=1e-15)
    assert dth == pytest.approx(2 * (2 * math.pi * R * n / M) / B)
    assert (pose.x, pose.y) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert pose.theta == pytest.approx(core.wrap_angle(dth))


def test_arc_exact_against_circle():
    # a quarter circle of radius rho = 0.3 m: wheels on radii 0.2 and 0.4 m roll 0.1 pi and 0.2 pi m,
    # i.e. exactly 360 and 720 ticks with R = 0.05 m, M = 360; in 90 equal steps of (4, 8) ticks
    assert (M, R, B) == (360, 0.05, 0.20)
    odo = core.Odometer(M, R, B)
    for i in range(91):
        odo.update(4 * i, 8 * i)
    assert (odo.pose.x, odo.pose.y, odo.pose.theta) == pytest.approx((0.3, 0.3, math.pi / 2), abs=1e-12)
    # and clockwise (right wheel on the inner radius) ends at (rho, -rho, -pi/2)
    odo = core.Odometer(M, R, B)
    for i in range(91):
        odo.update(8 * i, 4 * i)
    assert (odo.pose.x, odo.pose.y, odo.pose.theta) == pytest.approx((0.3, -0.3, -math.pi / 2), abs=1e-12)


def test_arc_integration_matches_one_step_for_constant_curvature():
    odo = core.Odometer(M, R, B, Pose2D(0.2, -0.1, 3.0))
    for i in range(101):
        odo.update(30 * i, 50 * i)
    one, _, _ = core.odom_step(Pose2D(0.2, -0.1, 3.0), 3000, 5000, M, R, B)
    assert (odo.pose.x, odo.pose.y, odo.pose.theta) == pytest.approx((one.x, one.y, one.theta), abs=1e-9)
    assert -math.pi < odo.pose.theta <= math.pi


def test_tick_counters_wrap_as_int32():
    assert core.tick_delta(-(2**31) + 5, 2**31 - 5) == 10
    odo = core.Odometer(M, R, B)
    odo.update(2**31 - 10, 2**31 - 10)
    odo.update(-(2**31) + 10, -(2**31) + 10)
    assert odo.pose.x == pytest.approx(2 * math.pi * R * 20 / M)


def test_wrap_angle():
    assert core.wrap_angle(math.pi) == math.pi
    assert core.wrap_angle(-math.pi) == math.pi
    assert core.wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.integers(-50, 50), st.integers(-50, 50)), min_size=1, max_size=30))
def test_odometry_theta_is_tick_difference_and_wrapped(steps):
    odo = core.Odometer(M, R, B)
    odo.update(0, 0)
    cl = cr = 0
    for a, b in steps:
        cl, cr = cl + a, cr + b
        odo.update(cl, cr)
    want = 2 * math.pi * R * (cr - cl) / M / B
    assert -math.pi < odo.pose.theta <= math.pi
    assert math.cos(odo.pose.theta - want) == pytest.approx(1.0, abs=1e-9)


def test_replay_ticks_first_row_is_start():
    rows = [(0.0, 100, 100), (1.0, 100 + ticks_for(0.5), 100 + ticks_for(0.5))]
    out = core.replay_ticks(rows, M, R, B, Pose2D(1.0, 1.0, math.pi / 2))
    assert out[0][1] == Pose2D(1.0, 1.0, math.pi / 2)
    assert (out[1][1].x, out[1][1].y) == pytest.approx((1.0, 1.0 + 2 * math.pi * R * ticks_for(0.5) / M))


# ---------------------------------------------------------------- IR


@pytest.fixture(scope="module")
def gp2d12():
    return core.IrCalibration.load(IR_DIR / "GP2D12.csv", 0.10, 0.80)


@pytest.fixture(scope="module")
def gp2d120():
    return core.IrCalibration.load(IR_DIR / "GP2D120.csv", 0.04, 0.30)


def adc_of(volt: float) -> int:
    return int(round(volt / 5.0 * 1023))


@pytest.mark.parametrize("d", [0.12, 0.2, 0.35, 0.5, 0.7])
def test_ir_round_trip_through_table_and_adc(gp2d12, d):
    v, status, rng = gp2d12.convert(adc_of(gp2d12.voltage_at(d)))
    assert status is RangeStatus.OK
    # one ADC code is ~4.9 mV; at 0.7 m the curve falls ~6 mV/cm
    assert rng == pytest.approx(d, rel=0.03)


def test_ir_out_of_range_reported_not_as_a_distance(gp2d12, gp2d120):
    v, status, rng = gp2d12.convert(adc_of(0.35))  # below 0.40 V at 80 cm
    assert status is RangeStatus.TOO_FAR and math.isnan(rng)
    v, status, rng = gp2d12.convert(adc_of(2.55))  # above 2.45 V at 10 cm: closer than 10 cm
    assert status is RangeStatus.TOO_NEAR and math.isnan(rng)
    assert gp2d120.convert(0)[1] is RangeStatus.TOO_FAR
    assert gp2d120.convert(adc_of(2.9))[1] is RangeStatus.TOO_NEAR
    assert gp2d120.convert(adc_of(gp2d120.voltage_at(0.1)))[1] is RangeStatus.OK


def test_ir_table_errors_name_the_file(tmp_path):
    bad = tmp_path / "X.csv"
    bad.write_text("distance_cm,voltage_v\n0,0.3\nabc,1\n")
    with pytest.raises(core.IrTableError, match=r"X.csv:3"):
        core.IrCalibration.load(bad, 0.04, 0.3)
    with pytest.raises(core.IrTableError, match="not found"):
        core.IrCalibration.load(tmp_path / "none.csv", 0.04, 0.3)


def test_matches_the_simulator_inversion(gp2d12):
    from replay.ir import IrTable

    t = IrTable.for_model("GP2D12")
    for v in (0.5, 0.9, 1.3, 2.0, 2.4):
        assert gp2d12.distance_at(v) == pytest.approx(float(t.distance_at(v)), abs=1e-12)


# ---------------------------------------------------------------- Kalman


def test_kalman_steady_state_gain_and_variance():
    kf = core.Kalman1D(0.04, 0.01)
    for _ in range(50):
        kf.update(0.3)
    # Riccati fixed point: P- = P + Q, P = P- R / (P- + R)
    p = kf.p
    pm = p + 0.04
    assert p == pytest.approx(pm * 0.01 / (pm + 0.01), rel=1e-9)
    assert kf.x == pytest.approx(0.3)


def test_kalman_reduces_noise_and_predict_grows_variance():
    import numpy as np

    rng = np.random.default_rng(1)
    kf = core.Kalman1D(q=1e-5, r=0.01)
    z = 0.5 + 0.1 * rng.standard_normal(500)
    est = [kf.update(float(v)) for v in z]
    assert np.std(np.asarray(est[100:]) - 0.5) < 0.3 * np.std(z - 0.5)
    p = kf.p
    kf.predict()
    assert kf.p == pytest.approx(p + 1e-5)


def test_ir_channel_filters_only_ok_readings(gp2d12):
    ch = core.IrSensorChannel("front", 4, gp2d12, 0.04, 0.01)
    r = ch.process(0)
    assert r.status is RangeStatus.TOO_FAR and math.isnan(r.range_filtered) and math.isinf(r.variance)
    r = ch.process(adc_of(gp2d12.voltage_at(0.3)))
    assert r.range_filtered == pytest.approx(r.range) and r.variance == pytest.approx(0.01)
    r2 = ch.process(0)
    assert r2.range_filtered == r.range_filtered and r2.variance == pytest.approx(0.05)


def test_front_bumper(gp2d12):
    ch = core.IrSensorChannel("front", 4, gp2d12, 0.04, 0.01)
    assert core.front_blocked(ch.process(adc_of(gp2d12.voltage_at(0.15))), 0.2)
    assert not core.front_blocked(ch.process(adc_of(gp2d12.voltage_at(0.4))), 0.2)
    assert core.front_blocked(ch.process(adc_of(2.55)), 0.2)  # too near
    assert not core.front_blocked(ch.process(0), 0.2)  # nothing in range


# ---------------------------------------------------------------- IMU


def test_imu_raw_scales_and_tilt_eq18():
    s = core.imu_from_raw((0, 0, 16384), (131, 0, 0), True)
    assert s.accel[2] == pytest.approx(core.GRAVITY) and s.gyro[0] == pytest.approx(math.radians(1))
    assert core.tilt(core.GRAVITY * math.sin(0.05), core.GRAVITY * math.cos(0.05)) == pytest.approx(0.05)
    est = core.TiltEstimator(calibration_samples=3)
    for _ in range(3):
        est.update(0.2, 9.8)
    assert est.ax0 == pytest.approx(0.2)
    assert est.update(0.2 + 9.8 * math.tan(0.03), 9.8) == pytest.approx(0.03)
    assert math.isnan(core.tilt(1.0, 0.0))
