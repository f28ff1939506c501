"""Gateway tests. A plain directory (a package tests/gateway would shadow the `gateway` service in
importlib mode), so its helper modules are put on the path here."""

from __future__ import annotations

import sys
from pathlib import Path

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.append(_HERE)
