"""python -m gateway: the REST gateway (settings from ROBOT_*; ROBOT_API_TOKEN or ROBOT_API_TOKEN_FILE is required)."""

import sys

from gateway.node import GatewayNode, GatewaySettings
from runtime.node import run_service

sys.exit(run_service(GatewayNode, GatewaySettings))
