"""A trial's per-frame trace (`robotctl scenario run --trace FILE.csv`): one CSV row per camera frame the VSLAM
tracked, with what it reported, what the executive was doing and where the robot truly was. This is the first
thing to read when a trial lost tracking or stalled: the frames before a loss show whether the count fell with the
features (a plain view) or alone (points seen from elsewhere), and whether a turn was stopped in time."""

from __future__ import annotations

import csv
import math
from pathlib import Path

from scenario.score import frame_key, map_to_world

COLUMNS = ("t", "state", "associated", "features", "keyframe", "phase", "true_x", "true_y", "true_theta_deg",
           "vslam_x", "vslam_y", "vslam_theta_deg", "pose_error_m")


def trace_rows(rec) -> list[dict]:
    """The rows of a TrialRecord's trace: world frame throughout (the VSLAM pose mapped with the trial's start);
    empty cells where a frame has no true pose or no trusted VSLAM pose."""
    vslam = {frame_key(t): p for t, p in rec.vslam}
    rows = []
    for (t, state, assoc), (_, features, kf, phase) in zip(rec.tracking, rec.frame_details, strict=True):
        k = frame_key(t)
        row = {"t": f"{t:.3f}", "state": state, "associated": assoc, "features": features, "keyframe": int(kf),
               "phase": phase}
        truth = rec.frame_truth.get(k)
        if truth is not None:
            row.update(true_x=f"{truth[0]:.3f}", true_y=f"{truth[1]:.3f}", true_theta_deg=f"{math.degrees(truth[2]):.1f}")
        est = vslam.get(k)
        if est is not None:
            w = map_to_world(rec.start_world, est)
            row.update(vslam_x=f"{w[0]:.3f}", vslam_y=f"{w[1]:.3f}", vslam_theta_deg=f"{math.degrees(w[2]):.1f}")
            if truth is not None:
                row["pose_error_m"] = f"{math.hypot(w[0] - truth[0], w[1] - truth[1]):.3f}"
        rows.append(row)
    return rows


def write_trace(rec, path: str | Path) -> int:
    """Write the trace CSV; returns the number of rows."""
    rows = trace_rows(rec)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, restval="")
        w.writeheader()
        w.writerows(rows)
    return len(rows)
