"""The benchmark runs end to end and keeps its output contract (a smoke test, not a timing test)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_bench_prints_a_table_then_one_json_line():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO / "services"), str(REPO / "proto" / "python")])
    args = ["--sizes", "10000", "--poses", "40", "--repeats", "1", "--check-poses", "3", "--no-cold-compile"]
    out = subprocess.run(
        [sys.executable, "-m", "mam.bench", *args], env=env, capture_output=True, text=True, timeout=120, check=True
    )
    lines = out.stdout.strip().splitlines()
    assert any("poses/s" in line for line in lines[:-1])
    summary = json.loads(lines[-1])
    for key in ("mam_poses_per_s", "mam_poses_per_s_occlusion", "points", "poses", "grid_resolution", "alpha_max_deg"):
        assert key in summary, key
    assert summary["mam_poses_per_s"] > 0 and summary["mam_poses_per_s_occlusion"] > 0
    assert summary["reference_check_equal"] is True and summary["reference_check_poses"] == 6
    assert summary["numba"] is True and summary["points"] == 10000 and summary["poses"] == 40
