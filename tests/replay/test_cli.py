"""robotctl world route / world list / sim --snapshot / sim --tum, as a user runs them."""

from __future__ import annotations

import json
import subprocess
import sys

from support.paths import REPO


def robotctl(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "robotctl", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=REPO)


def test_world_route_gives_the_paper_lengths():
    for world, want in [("paper_env1", 9.23), ("paper_env2", 12.8)]:
        r = robotctl("world", "route", world, "--json")
        assert r.returncode == 0, r.stderr
        d = json.loads(r.stdout)
        assert abs(d["length_m"] - want) < 0.05, d["length_m"]
        assert d["polyline"][0] != d["polyline"][-1]


def test_world_errors_are_clear(tmp_path):
    r = robotctl("world", "route", "atlantis")
    assert r.returncode == 2 and "atlantis" in r.stderr
    bad = tmp_path / "bad.yaml"
    good = (REPO / "services/replay/worlds/maze.yaml").read_text()
    assert "thickness: 0.05, height: 0.4, texture: board}" in good
    lines = good.splitlines()
    i = next(n for n, ln in enumerate(lines) if "texture: board}" in ln)
    lines[i] = lines[i].replace("thickness: 0.05", "thickness: -1")
    bad.write_text("\n".join(lines) + "\n")
    r = robotctl("world", "route", str(bad))
    assert r.returncode == 2 and f"bad.yaml:{i + 1}" in r.stderr and "thickness" in r.stderr, r.stderr
    r = robotctl("world", "route", "maze", "--goal", "nowhere")
    assert r.returncode == 2 and "nowhere" in r.stderr


def test_snapshot_writes_images(tmp_path):
    r = robotctl("sim", "--world", "maze", "--snapshot", str(tmp_path / "snap"))
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    for f in d["files"]:
        assert (tmp_path / "snap" / f).stat().st_size > 1000
    assert d["start_depth_valid_fraction"] > 0.3


def test_tum_sequence_from_waypoints(tmp_path):
    out = tmp_path / "tum"
    r = robotctl("sim", "--world", "maze", "--tum", str(out), "--waypoints", "0.5,0.5,1.5708;0.5,0.9,1.5708",
                 "--camera-rate", "10")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["frames"] >= 10
    assert len((out / "groundtruth.txt").read_text().splitlines()) >= 10


def test_tum_sequence_from_a_named_world_path(tmp_path):
    out = tmp_path / "tum"
    r = robotctl("sim", "--world", "maze", "--tum", str(out), "--path", "west_corridor", "--camera-rate", "2",
                 "--speed", "0.6")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["frames"] >= 8
    r = robotctl("sim", "--world", "maze", "--tum", str(out), "--path", "nowhere")
    assert r.returncode == 2 and "west_corridor" in r.stderr


def test_world_waypoints_are_validated(tmp_path):
    from replay.world import WorldError, parse_world

    base = (REPO / "services/replay/worlds/maze.yaml").read_text()
    w = parse_world(base, "maze.yaml")
    assert w.waypoints["west_corridor"][1] == (0.5, 2.6, 1.5708)
    import pytest

    with pytest.raises(WorldError, match=r"waypoints.bad\[0\]: must be \[x, y, theta\]"):
        parse_world(base + "  bad: [[1, 2]]\n", "maze.yaml")
