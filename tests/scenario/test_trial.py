"""The scenario runner's frame end to end: the real camera ingest, VSLAM, motor bridge (in-memory serial line to the
firmware core) and executive in lockstep with the simulator, one process per trial; a stand-in planner
(straight_planner) drives a short goal. Deterministic per seed, and the same with ground truth on the bus."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from scenario.runner import run_configs
from scenario.trial import TrialConfig

pytestmark = [pytest.mark.slow, pytest.mark.integration]

REPO = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
SERVICES = ("camera_ingest", "vslam", "motor_bridge", "executive",
            "planner=straight_planner:StraightPlanner:StraightPlannerSettings")


@pytest.fixture(scope="module")
def near_world(tmp_path_factory) -> Path:
    """paper_env1 with one more goal, 1.2 m ahead of the start (a straight line is free)."""
    text = (REPO / "services/replay/worlds/paper_env1.yaml").read_text()
    p = tmp_path_factory.mktemp("world") / "near.yaml"
    p.write_text(text.replace("goals:\n", "goals:\n  near: {x: 2.0, y: 0.9, theta: 0.3}\n", 1))
    return p


def cfg(world: Path, seed: int, **kw) -> TrialConfig:
    return TrialConfig(world=str(world), goal="near", seed=seed, time_limit=25.0, services=SERVICES, **kw)


@pytest.fixture(scope="module")
def cli_run(near_world, tmp_path_factory):
    """`robotctl scenario run` as a user runs it (2 trials, 2 workers, JSON and plots); the stand-in planner is
    chosen through the same service spec the API takes."""
    out = tmp_path_factory.mktemp("plots")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]))
    p = subprocess.run([str(Path(sys.executable).with_name("robotctl")), "scenario", "run", "--world", str(near_world),
                        "--goal", "near", "--trials", "2", "--seed", "5", "--workers", "2", "--json",
                        "--time-limit", "25", "--services", ",".join(SERVICES), "--plot", str(out / "trial.png"),
                        "--trace", str(out / "trial.csv"), "--log-level", "info"],
                       capture_output=True, text=True, timeout=600, cwd=REPO, env=env)
    assert p.returncode == 0, p.stderr
    return p, out


def test_json_lines_one_per_trial_then_the_summary(cli_run):
    p, out = cli_run
    lines = [json.loads(s) for s in p.stdout.strip().splitlines()]
    assert len(lines) == 3 and [r["seed"] for r in lines[:2]] == [5, 6]
    for r in lines[:2]:
        for k in ("seed", "success", "failure_cause", "path_length_m", "time_s", "replans",
                  "proximity_explorations", "frames_lost", "max_pose_error_m"):
            assert k in r, k
        assert r["success"], r
        assert r["world"].endswith("near.yaml") and r["naive"] is False
        assert 1.0 < r["path_length_m"] < 1.6 and r["frames_lost"] == 0 and r["max_pose_error_m"] < 0.2
        assert Path(r["plot"]).stat().st_size > 10_000
    s = lines[2]
    assert s["summary"] is True and s["trials"] == 2 and s["success_rate"] == 1.0 and s["route_length_m"] > 1.0
    params = s["parameters"]
    for k in ("lambda", "alpha_max_deg", "lost_threshold", "proximity_floor", "exploration_radius", "tolerance_xy",
              "tolerance_theta", "frontier_as_obstacles", "resolution", "camera_width", "camera_height",
              "camera_rate", "mam", "level_pose", "goal_refine", "features_lead", "route_backtrack"):
        assert k in params, k
    assert params["level_pose"] is True  # the mapper's default
    assert params["goal_refine"] == 0.05  # the executive's default
    assert (params["camera_width"], params["camera_height"], params["camera_rate"]) == (320, 240, 10.0)
    assert "[2/2] near constrained seed" in p.stderr  # progress as it goes, saying which world and mode
    # --log-level info: the services' records, each with its trial's seed and simulated time
    started = re.search(r"^seed 6 t=(\d+\.\d\d) scenario\.executive INFO: mission \S+ started", p.stderr, re.M)
    assert started and 0.0 <= float(started.group(1)) < 5.0, p.stderr[-3000:]
    assert not re.search(r" DEBUG: ", p.stderr)


def test_a_per_frame_trace_per_trial(cli_run):
    """`--trace`: one CSV per trial, a row per tracked frame at the camera rate, the executive's phase on it, the
    true and the VSLAM pose in the world frame agreeing as the scorer found (max_pose_error_m)."""
    p, _ = cli_run
    for line in p.stdout.strip().splitlines()[:2]:
        r = json.loads(line)
        assert r["trace"].endswith(f"trial-{r['seed']}.csv")
        with open(r["trace"], newline="") as f:
            rows = list(csv.DictReader(f))
        assert len(rows) >= 10 * r["time_s"] * 0.9  # 10 Hz
        t = [float(x["t"]) for x in rows]
        assert t == sorted(t) and 0.08 < t[1] - t[0] < 0.12
        assert {x["state"] for x in rows} == {"ok"} and all(int(x["features"]) > 0 for x in rows)
        assert any(x["keyframe"] == "1" for x in rows) and "following" in {x["phase"] for x in rows}
        errs = [float(x["pose_error_m"]) for x in rows if x["pose_error_m"]]
        assert errs and max(errs) == pytest.approx(r["max_pose_error_m"], abs=0.002)
        last = rows[-1]
        assert math.hypot(float(last["true_x"]) - float(last["vslam_x"]), float(last["true_y"]) - float(last["vslam_y"])) < 0.2


def test_deterministic_per_seed_and_blind_to_ground_truth(cli_run, near_world):
    p, _ = cli_run
    first = json.loads(p.stdout.splitlines()[0])
    again, with_truth = run_configs([cfg(near_world, 5), cfg(near_world, 5, publish_truth=True)], workers=2)
    drop = ("wall_time_s", "plot", "trace")
    norm = [{k: v for k, v in r.items() if k not in drop} for r in (first, again, with_truth)]
    assert norm[0] == norm[1], "the same seed gave another run"
    assert norm[1] == norm[2], "ground truth on the bus changed the outcome"
    other = json.loads(p.stdout.splitlines()[1])
    assert other["path_length_m"] != first["path_length_m"]  # another seed: another jittered start


def test_a_missing_service_is_a_clear_failure_and_no_trial_starts_after_the_budget(near_world):
    bad = dataclasses.replace(cfg(near_world, 1), services=("camera_ingest", "nonexistent"))
    seen = []
    # the budget is over at once: the pool may already hold one or two beyond the first (crashing trials end
    # at once, so this costs one process start)
    rs = run_configs([dataclasses.replace(bad, seed=s) for s in range(5)], workers=1,
                     on_result=lambda r, done, total: seen.append((r["seed"], total)), start_before=time.monotonic())
    r = rs[0]
    assert not r["success"] and r["failure_cause"] == "crash" and "nonexistent" in r["failure_detail"]
    ran = [r for r in rs if r is not None]
    assert 1 <= len(ran) <= 3 and all(x is None for x in rs[len(ran):]), rs  # in order: the first ones ran
    assert sorted(seen) == [(r["seed"], 5) for r in ran]
