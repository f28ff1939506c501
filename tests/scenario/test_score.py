"""Scoring from ground truth: success, the first failure in time, pose error in the map frame, Wilson bounds."""

from __future__ import annotations

import math

import pytest

from scenario.score import TrialRecord, frame_key, map_to_world, score, summary, wilson, world_to_map

START = (0.8, 0.8, 0.3)


def rec(**kw) -> TrialRecord:
    r = TrialRecord(start_world=START, goal_world=(2.0, 0.8, None))
    r.truth = [(0.0, START), (5.0, (1.4, 0.8, 0.0)), (10.0, (2.0, 0.85, 0.0))]
    for t, p in [(0.1, START), (5.0, (1.4, 0.8, 0.0)), (10.0, (2.0, 0.85, 0.0))]:
        r.frame_truth[frame_key(t)] = p
        r.vslam.append((t, world_to_map(START, p)))
        r.tracking.append((t, "ok", 300))
    r.mission_state, r.end_time = "succeeded", 10.0
    for k, v in kw.items():
        setattr(r, k, v)
    return r


def sc(r):
    return score(r, 0.15, 0.5, 0.2, 240.0)


def test_frames_round_trip():
    p = (3.0, -1.0, 2.5)
    assert map_to_world(START, world_to_map(START, p)) == pytest.approx(p)
    assert world_to_map(START, START) == pytest.approx((0, 0, 0))


def test_a_clean_trial_succeeds():
    s = sc(rec())
    assert s["success"] and s["failure_cause"] is None and s["frames_lost"] == 0
    assert s["path_length_m"] == pytest.approx(0.6 + math.hypot(0.6, 0.05), abs=1e-3)
    assert s["max_pose_error_m"] == pytest.approx(0.0, abs=1e-9)


def test_lost_frames_fail_even_when_the_goal_is_reached():
    r = rec()
    r.tracking.insert(1, (3.0, "lost", 10))
    s = sc(r)
    assert not s["success"] and s["failure_cause"] == "tracking_lost" and s["frames_lost"] == 1


def test_a_vslam_that_is_lost_without_saying_so_fails():
    r = rec()
    t, p = r.vslam[1]
    r.vslam[1] = (t, (p[0] + 0.3, p[1], p[2]))
    s = sc(r)
    assert s["failure_cause"] == "pose_error" and s["max_pose_error_m"] == pytest.approx(0.3, abs=1e-6)


def test_the_first_failure_in_time_is_the_cause():
    r = rec(collisions=[(8.0, "wall 3")])
    r.tracking.insert(1, (3.0, "lost", 10))
    assert sc(r)["failure_cause"] == "tracking_lost"
    r2 = rec(collisions=[(1.0, "wall 3")])
    r2.tracking.insert(1, (3.0, "lost", 10))
    assert sc(r2)["failure_cause"] == "collision"


def test_executive_causes_and_the_truth_disagreeing():
    assert sc(rec(mission_state="failed", mission_cause="no_progress"))["failure_cause"] == "no_progress"
    assert sc(rec(mission_state="active", end_time=242.0))["failure_cause"] == "time_limit"
    r = rec()
    r.truth[-1] = (10.0, (2.4, 0.8, 0.0))
    assert sc(r)["failure_cause"] == "goal_missed"


def test_wilson_interval():
    lo, hi = wilson(19, 20)
    assert lo == pytest.approx(0.7639, abs=1e-3) and hi == pytest.approx(0.9911, abs=1e-3)
    assert wilson(0, 10)[0] == 0.0 and wilson(10, 10)[1] == pytest.approx(1.0)
    assert wilson(0, 10)[1] == pytest.approx(0.2775, abs=1e-3)  # 0 of 10: the rate may still be 28 %


def test_summary():
    a, b = sc(rec()), sc(rec(mission_state="failed", mission_cause="no_progress"))
    s = summary([a, b, a], route_length=1.0)
    assert s["summary"] and s["trials"] == 3 and s["successes"] == 2 and s["success_rate"] == pytest.approx(0.6667)
    assert s["failure_causes"] == {"no_progress": 1} and s["path_ratio"] == pytest.approx(a["path_length_m"], abs=1e-3)
