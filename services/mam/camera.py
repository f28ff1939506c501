"""CameraModel from the robot description (deploy/robot.yaml)."""

from __future__ import annotations

from collections.abc import Mapping
from os import PathLike
from pathlib import Path
from typing import Any

from runtime.camera import CameraModel
from runtime.robot import Camera

_REQUIRED = ("fx", "fy", "cx", "cy", "width", "height", "pose_base")


def camera_from_robot_yaml(path_or_dict: str | PathLike[str] | Mapping[str, Any]) -> CameraModel:
    """CameraModel from the robot description: a path to the YAML, the parsed whole, or its `camera` section.

    A mapping with a `camera` key is taken as the whole description, otherwise as the section itself. The
    intrinsics and the mount must be given (no defaults), and the section is validated as `runtime.robot`
    does. Reading a path is the only I/O of the package (the caller's shell normally does it).
    """
    if isinstance(path_or_dict, Mapping):
        data: Mapping[str, Any] = path_or_dict
    else:
        import yaml

        with Path(path_or_dict).open("r", encoding="utf-8") as f:
            data = yaml.safe_load(f)
        if not isinstance(data, Mapping):
            raise ValueError(f"{path_or_dict}: robot description must be a mapping")
    section = data["camera"] if "camera" in data else data
    if not isinstance(section, Mapping):
        raise ValueError("robot description: camera section must be a mapping")
    for key in _REQUIRED:
        if key not in section:
            raise ValueError(f"robot description camera section lacks {key!r}")
    return CameraModel.from_robot(Camera.model_validate(dict(section)))
