"""Fixtures of the MAM tests."""

from __future__ import annotations

import mam
import pytest
from mam_helpers import ROBOT_YAML


@pytest.fixture(scope="session")
def camera() -> mam.CameraModel:
    return mam.camera_from_robot_yaml(ROBOT_YAML)
