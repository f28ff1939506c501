"""Core types and board frames <-> bus messages (robot.drive.v1, robot.sensors.v1)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import boardproto as bp
from motor_bridge.core import ImuSample, IrReading, Pose2D
from runtime.msgs import common, drive, sensors

ODOM_FRAME = "odom"
BASE_FRAME = "base_link"
IMU_FRAME = "imu"


def odometry(header: common.Header, pose: Pose2D, linear: float, angular: float, tel: bp.Telemetry) -> drive.Odometry:
    msg = drive.Odometry(header=header, child_frame_id=BASE_FRAME, linear=linear, angular=angular,
                         ticks_left=tel.enc_left, ticks_right=tel.enc_right,
                         wheel_speed_left=tel.speed_left_rad_s, wheel_speed_right=tel.speed_right_rad_s,
                         last_command_seq=tel.last_cmd_seq, board_flags=tel.status)
    msg.pose_odom_base.x, msg.pose_odom_base.y, msg.pose_odom_base.theta = pose.x, pose.y, pose.theta
    return msg


def ir_ranges(header: common.Header, readings: Sequence[IrReading]) -> sensors.IrRanges:
    msg = sensors.IrRanges(header=header)
    for r in readings:
        msg.ranges.add(name=r.name, model=r.model, adc=r.adc, voltage=r.voltage, status=int(r.status),
                       range=r.range if math.isfinite(r.range) else 0.0,
                       range_filtered=r.range_filtered, variance=r.variance,
                       min_range=r.min_range, max_range=r.max_range)
    return msg


def imu(header: common.Header, s: ImuSample, tilt: float) -> sensors.Imu:
    msg = sensors.Imu(header=header, tilt=tilt, present=s.present)
    msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = s.accel
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = s.gyro
    return msg
