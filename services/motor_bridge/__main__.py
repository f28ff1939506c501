"""python -m motor_bridge: the motor bridge service (settings from ROBOT_*; ROBOT_PORT names the serial port)."""

import sys

from motor_bridge.node import MotorBridgeNode, MotorBridgeSettings
from runtime.node import run_service

sys.exit(run_service(MotorBridgeNode, MotorBridgeSettings))
