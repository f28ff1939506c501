"""Map-points Association Model (MAM): how many map points the VSLAM will associate at a robot pose.

Pure library (no bus, no I/O except `camera_from_robot_yaml` given a path). See `mam.model` for the
fast path, `mam.reference` for the brute-force definition it equals, `mam.convert` for messages.
"""

from mam.camera import camera_from_robot_yaml
from mam.model import MapPointAssociationModel, predict
from mam.types import DEFAULT_CONFIG, PAPER_CODE, CameraModel, MamConfig, MapPointSet, OccupancyGrid

__all__ = [
    "DEFAULT_CONFIG",
    "PAPER_CODE",
    "CameraModel",
    "MamConfig",
    "MapPointAssociationModel",
    "MapPointSet",
    "OccupancyGrid",
    "camera_from_robot_yaml",
    "predict",
]
