"""Run the replay service in simulator mode: `python -m replay` (world from ROBOT_WORLD)."""

import sys

from runtime.node import run_service

from replay.node import ReplayNode, ReplaySettings

if __name__ == "__main__":
    sys.exit(run_service(ReplayNode, ReplaySettings))
