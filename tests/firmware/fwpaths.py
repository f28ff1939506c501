"""Paths the firmware tests share (import as firmware.fwpaths; tests/ is on pythonpath)."""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
FIRMWARE = REPO / "firmware"
FIXTURES = FIRMWARE / "fixtures"
HARNESS = FIRMWARE / "build" / "fw_harness"
ELF = FIRMWARE / "build" / "robot_board.elf"
