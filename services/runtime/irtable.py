"""The IR calibration tables (deploy/ir/*.csv, `distance_cm,voltage_v`): one reader for every user.

The simulator looks voltages up in them (replay.ir) and the motor bridge inverts them
(motor_bridge.core); both read the files through `read_ir_table`.
"""

from __future__ import annotations

import os
from pathlib import Path

from runtime.robot import REPO_ROOT

IR_TABLE_DIR = REPO_ROOT / "deploy" / "ir"
CSV_HEADER = "distance_cm,voltage_v"


class IrTableError(ValueError):
    """A calibration table file is missing or malformed; the message names the file and row."""


def read_ir_table(path: str | os.PathLike[str]) -> tuple[list[float], list[float]]:
    """(distances [m], voltages [V]) of a table file: header row required, no comments, blank lines skipped."""
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except FileNotFoundError:
        raise IrTableError(f"IR table not found: {path}") from None
    if not lines or lines[0].strip() != CSV_HEADER:
        raise IrTableError(f"{path}:1: header must be {CSV_HEADER!r}")
    d, v = [], []
    for i, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        parts = line.split(",")
        try:
            if len(parts) != 2:
                raise ValueError
            d.append(float(parts[0]) / 100.0)
            v.append(float(parts[1]))
        except ValueError:
            raise IrTableError(f"{path}:{i}: expected 'distance_cm,voltage_v' numbers, got {line!r}") from None
    return d, v
