"""python -m executive: the mission executive (settings from ROBOT_*; ROBOT_STATE_DIR keeps the queue)."""

import sys

from executive.node import ExecutiveNode, ExecutiveSettings
from runtime.node import run_service

sys.exit(run_service(ExecutiveNode, ExecutiveSettings))
