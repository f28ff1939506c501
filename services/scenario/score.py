"""Scoring a trial from ground truth alone, and the statistics of many trials.

Pure. A trial succeeds when the executive says it reached the goal and the truth agrees: the true pose
ends within the goal tolerance (position, and heading when the goal has one), no frame was LOST, the
VSLAM pose was within `max_pose_error` of the truth on every frame it gave one (so a VSLAM that is lost
without saying so fails too), the robot never collided, and all of it within the time limit. Otherwise
the failure cause is the first of these to happen, in time; if none did, the executive's own cause.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

Pose2 = tuple[float, float, float]


def wrap(a: float) -> float:
    return math.remainder(a, 2.0 * math.pi)


def world_to_map(T_world_map: Pose2, p: Pose2) -> Pose2:
    """A world-frame pose in `map` (map = base_link at the start, whose world pose is T_world_map)."""
    x0, y0, t0 = T_world_map
    c, s = math.cos(t0), math.sin(t0)
    dx, dy = p[0] - x0, p[1] - y0
    return c * dx + s * dy, -s * dx + c * dy, wrap(p[2] - t0)


def map_to_world(T_world_map: Pose2, p: Pose2) -> Pose2:
    x0, y0, t0 = T_world_map
    c, s = math.cos(t0), math.sin(t0)
    return x0 + c * p[0] - s * p[1], y0 + s * p[0] + c * p[1], wrap(p[2] + t0)


@dataclass
class TrialRecord:
    """What a trial observed (world frame for truth, map frame for the robot's own estimates)."""

    start_world: Pose2
    goal_world: tuple[float, float, float | None]
    truth: list[tuple[float, Pose2]] = field(default_factory=list)  # (t, true pose) at 50 Hz
    frame_truth: dict[int, Pose2] = field(default_factory=dict)  # frame time [ms] -> true pose
    vslam: list[tuple[float, Pose2]] = field(default_factory=list)  # (frame time, pose in map), trusted ones
    tracking: list[tuple[float, str, int]] = field(default_factory=list)  # (frame time, state, associated)
    # (frame time, ORB features, keyframe, the executive's phase then): what `--trace` writes besides the above
    frame_details: list[tuple[float, int, bool, str]] = field(default_factory=list)
    collisions: list[tuple[float, str]] = field(default_factory=list)
    mission_state: str = ""  # succeeded / failed / canceled / active (time ran out)
    mission_cause: str = ""
    mission_reason: str = ""
    replans: int = 0
    proximity_explorations: int = 0
    end_time: float = 0.0
    planned_paths: list[list[Pose2]] = field(default_factory=list)  # map frame


def frame_key(t: float) -> int:
    return int(round(t * 1000))


def path_length(truth: list[tuple[float, Pose2]]) -> float:
    return sum(math.hypot(b[1][0] - a[1][0], b[1][1] - a[1][1]) for a, b in zip(truth, truth[1:], strict=False))


def score(rec: TrialRecord, tolerance_xy: float, tolerance_theta: float, max_pose_error: float,
          time_limit: float) -> dict:
    """The per-trial JSON fields (without the seed)."""
    events: list[tuple[float, str, str]] = []  # (time, cause, detail)
    if rec.collisions:
        t, what = rec.collisions[0]
        events.append((t, "collision", f"collided with {what} at t={t:.1f} s"))
    lost = [t for t, st, _ in rec.tracking if st == "lost"]
    if lost:
        events.append((lost[0], "tracking_lost", f"tracking LOST at t={lost[0]:.1f} s ({len(lost)} frames)"))
    max_err, first_bad = 0.0, None
    for t, p in rec.vslam:
        tp = rec.frame_truth.get(frame_key(t))
        if tp is None:
            continue
        tm = world_to_map(rec.start_world, tp)
        e = math.hypot(p[0] - tm[0], p[1] - tm[1])
        max_err = max(max_err, e)
        if e > max_pose_error and first_bad is None:
            first_bad = (t, e)
    if first_bad is not None:
        events.append((first_bad[0], "pose_error", f"VSLAM pose {first_bad[1]:.2f} m off the truth at "
                                                   f"t={first_bad[0]:.1f} s"))
    end = rec.truth[-1][1] if rec.truth else rec.start_world
    gx, gy, gth = rec.goal_world
    d = math.hypot(end[0] - gx, end[1] - gy)
    dth = abs(wrap(end[2] - gth)) if gth is not None else 0.0
    at_goal = d <= tolerance_xy and dth <= tolerance_theta
    cause, detail = "", ""
    if events:
        _, cause, detail = min(events)
    elif rec.end_time > time_limit or rec.mission_state in ("active", "queued", ""):
        cause, detail = "time_limit", f"not done within {time_limit:g} s"
    elif rec.mission_state != "succeeded":
        cause, detail = rec.mission_cause or "failed", rec.mission_reason
    elif not at_goal:
        cause, detail = "goal_missed", f"the executive said reached, the truth is {d:.2f} m / {dth:.2f} rad off"
    return {
        "success": cause == "",
        "failure_cause": cause or None,
        "failure_detail": detail or None,
        "path_length_m": round(path_length(rec.truth), 3),
        "time_s": round(rec.end_time, 2),
        "replans": rec.replans,
        "proximity_explorations": rec.proximity_explorations,
        "frames_lost": len(lost),
        "max_pose_error_m": round(max_err, 4),
        "final_goal_distance_m": round(d, 3),
        "collisions": len(rec.collisions),
        "executive": {"state": rec.mission_state, "cause": rec.mission_cause, "reason": rec.mission_reason},
    }


def wilson(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, mid - half), min(1.0, mid + half)


def summary(results: list[dict], route_length: float | None) -> dict:
    n = len(results)
    ok = [r for r in results if r["success"]]
    lo, hi = wilson(len(ok), n)
    causes: dict[str, int] = {}
    for r in results:
        if not r["success"]:
            causes[r["failure_cause"]] = causes.get(r["failure_cause"], 0) + 1
    mean_len = sum(r["path_length_m"] for r in ok) / len(ok) if ok else None
    return {
        "summary": True,
        "trials": n,
        "successes": len(ok),
        "success_rate": round(len(ok) / n, 4) if n else 0.0,
        "success_ci95": [round(lo, 4), round(hi, 4)],
        "mean_path_length_m": round(mean_len, 3) if mean_len is not None else None,
        "route_length_m": round(route_length, 3) if route_length else None,
        "path_ratio": round(mean_len / route_length, 3) if mean_len and route_length else None,
        "mean_time_s": round(sum(r["time_s"] for r in ok) / len(ok), 2) if ok else None,
        "failure_causes": dict(sorted(causes.items())),
        "frames_lost_total": sum(r["frames_lost"] for r in results),
    }
