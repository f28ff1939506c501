"""Run the camera ingest service: `python -m camera_ingest` (driver from ROBOT_DRIVER)."""

import sys

from camera_ingest.node import CameraIngestNode, CameraIngestSettings
from runtime.node import run_service

if __name__ == "__main__":
    sys.exit(run_service(CameraIngestNode, CameraIngestSettings))
