"""Run the replay service in simulator mode: `python -m replay` (world from ROBOT_WORLD)."""

import sys

from replay.node import ReplayNode, ReplaySettings
from runtime.node import run_service

if __name__ == "__main__":
    sys.exit(run_service(ReplayNode, ReplaySettings))
