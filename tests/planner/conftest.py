"""Fixtures of the planner tests (a plain folder, like tests/mam: a package would shadow `planner`)."""

from __future__ import annotations

import sys
from pathlib import Path

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.append(_HERE)
