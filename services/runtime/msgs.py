"""One import point for the generated message modules of proto/robot/**."""

from __future__ import annotations

from google.protobuf.message import Message

from robot.common.v1 import common_pb2 as common
from robot.drive.v1 import drive_pb2 as drive
from robot.map.v1 import map_pb2 as map
from robot.mission.v1 import mission_pb2 as mission
from robot.planning.v1 import planning_pb2 as planning
from robot.sensors.v1 import sensors_pb2 as sensors
from robot.sim.v1 import sim_pb2 as sim
from robot.slam.v1 import slam_pb2 as slam
from robot.system.v1 import system_pb2 as system
from robot.vision.v1 import vision_pb2 as vision

MODULES = (common, drive, map, mission, planning, sensors, sim, slam, system, vision)


def all_types() -> dict[str, type[Message]]:
    """Every top-level message class by full protobuf name."""
    out: dict[str, type[Message]] = {}
    for mod in MODULES:
        for name in mod.DESCRIPTOR.message_types_by_name:
            cls = getattr(mod, name)
            out[cls.DESCRIPTOR.full_name] = cls
    return out


__all__ = ["common", "drive", "map", "mission", "planning", "sensors", "sim", "slam", "system", "vision", "all_types"]
