"""The per-frame trace's rows from a trial record (plain values)."""

from __future__ import annotations

import csv
import math

from scenario.score import TrialRecord, frame_key
from scenario.trace import COLUMNS, trace_rows, write_trace


def _record() -> TrialRecord:
    rec = TrialRecord(start_world=(1.0, 2.0, math.pi / 2), goal_world=(0.0, 0.0, None))
    for k, (state, n, f, kf, phase) in enumerate([("ok", 300, 600, True, "following"),
                                                  ("ok", 120, 200, False, "proximity_exploration"),
                                                  ("lost", 10, 25, False, "recovering")]):
        t = 0.1 * (k + 1)
        rec.tracking.append((t, state, n))
        rec.frame_details.append((t, f, kf, phase))
        if k < 2:
            rec.frame_truth[frame_key(t)] = (1.0, 2.0 + 0.1 * k, math.pi / 2)
        if state == "ok":
            rec.vslam.append((t, (0.1 * k + 0.01, 0.0, 0.0)))  # map frame: 0.01 m off along the map's x
    return rec


def test_rows_are_in_the_world_frame_with_the_pose_error_and_empty_cells_where_nothing_is_known(tmp_path):
    rows = trace_rows(_record())
    assert [r["phase"] for r in rows] == ["following", "proximity_exploration", "recovering"]
    assert rows[0]["keyframe"] == 1 and rows[1]["features"] == 200
    assert (rows[0]["vslam_x"], rows[0]["vslam_y"], rows[0]["vslam_theta_deg"]) == ("1.000", "2.010", "90.0")
    assert rows[0]["pose_error_m"] == "0.010" and rows[1]["pose_error_m"] == "0.010"
    assert "true_x" not in rows[2] and "vslam_x" not in rows[2]  # no truth, no trusted pose: left empty
    path = tmp_path / "sub" / "t.csv"
    assert write_trace(_record(), path) == 3
    with open(path, newline="") as f:
        back = list(csv.DictReader(f))
    assert tuple(back[0]) == COLUMNS and back[2]["true_x"] == "" and back[2]["state"] == "lost"
