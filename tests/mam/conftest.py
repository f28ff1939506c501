"""Fixtures of the MAM tests.

pytest runs in importlib mode with only tests/ on sys.path, and a package tests/mam would shadow the
`mam` library; so this folder stays a plain directory and its helper module is put on the path here.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.append(_HERE)

from mam_helpers import ROBOT_YAML  # noqa: E402

import mam  # noqa: E402


@pytest.fixture(scope="session")
def camera() -> mam.CameraModel:
    return mam.camera_from_robot_yaml(ROBOT_YAML)
