"""Vision tests. This folder is a plain directory (a package tests/vision would shadow the `vision`
service in importlib mode), so its helper module is put on the path here."""

from __future__ import annotations

import sys
from pathlib import Path

import cv2

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.append(_HERE)

cv2.setNumThreads(1)
