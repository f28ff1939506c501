"""Run the mapper service: `python -m mapper` (pose source from ROBOT_POSE_SOURCE: vslam or odom)."""

import sys

from mapper.node import MapperNode, MapperSettings
from runtime.node import run_service

if __name__ == "__main__":
    sys.exit(run_service(MapperNode, MapperSettings))
