"""Run the VSLAM service: `python -m vslam` (settings: ROBOT_WIDTH, ROBOT_LOAD_MAP, ... see vslam.node)."""

import sys

from runtime.node import run_service
from vslam.node import VslamNode, VslamSettings

if __name__ == "__main__":
    sys.exit(run_service(VslamNode, VslamSettings))
