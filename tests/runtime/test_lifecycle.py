"""Processes: settings errors, clean shutdown, `robotctl run`, `health`, `echo`, `hz`, `topics`."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from robotctl.stack import wait_port
from runtime.msgs import slam
from support.paths import REPO, free_port

pytestmark = pytest.mark.integration


def robotctl(*args, timeout=20.0, env=None):
    return subprocess.run([sys.executable, "-m", "robotctl", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=REPO, env=env)


def test_bad_setting_is_named_and_exits_2():
    env = dict(os.environ, ROBOT_BUS__MODE="carrier-pigeon", ROBOT_HEALTH_PERIOD="-1", PYTHONPATH="tests")
    r = subprocess.run([sys.executable, "tests/support/demo_node.py"], env=env, capture_output=True, text=True,
                       timeout=20, cwd=REPO)
    assert r.returncode == 2
    assert "bus.mode" in r.stderr and "ROBOT_BUS__MODE" in r.stderr and "carrier-pigeon" in r.stderr
    assert "health_period" in r.stderr


def test_bad_robot_description_is_named(tmp_path):
    bad = tmp_path / "robot.yaml"
    bad.write_text("drive:\n  wheel_radius: -0.05\n")
    env = dict(os.environ, ROBOT_ROBOT_DESCRIPTION=str(bad), PYTHONPATH="tests")
    r = subprocess.run([sys.executable, "tests/support/demo_node.py"], env=env, capture_output=True, text=True,
                       timeout=20, cwd=REPO)
    assert r.returncode == 2
    assert "drive.wheel_radius" in r.stderr


def test_yaml_config_file_sets_service_parameters(stack, tmp_path):
    cfg = tmp_path / "mapper.yaml"
    cfg.write_text("mapper:\n  echo_scale: 3\nlog_level: DEBUG\n")
    stack.start("mapper", ["tests/support/demo_node.py"], {"ROBOT_CONFIG": str(cfg), "PYTHONPATH": "tests"})
    from runtime.bus import Role
    from runtime.msgs import map

    vs, obs = stack.bus("vslam", Role.SERVICE), stack.bus("obs")
    got = []
    obs.subscribe("robot/map/grid", map.OccupancyGrid, lambda m: got.append(m.version.version))
    pub = vs.publisher("robot/vslam/map_points", slam.MapPoints)
    time.sleep(0.5)
    m = slam.MapPoints()
    m.version.version = 7
    pub.put(m)
    end = time.monotonic() + 5
    while not got and time.monotonic() < end:
        time.sleep(0.02)
    assert got == [21]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_service_stops_within_2s(stack, sig):
    p = stack.start("mapper", ["tests/support/demo_node.py"], {"PYTHONPATH": "tests"})
    t0 = time.monotonic()
    p.popen.send_signal(sig)
    p.popen.wait(5)
    assert time.monotonic() - t0 < 2.0
    assert p.popen.returncode == 0
    assert "stopped in" in p.output()


def test_robotctl_run_health_and_ctrl_c(tmp_path):
    port = free_port()
    stack_file = tmp_path / "stack.yaml"
    stack_file.write_text(
        f"router: {{port: {port}}}\nservices:\n"
        "  - {name: mapper, module: support.demo_node, env: {PYTHONPATH: tests, ROBOT_HEALTH_PERIOD: '0.3'}}\n"
    )
    run = subprocess.Popen([sys.executable, "-m", "robotctl", "run", "--stack", str(stack_file)], cwd=REPO,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        assert wait_port(port, 15)
        ep = f"tcp/127.0.0.1:{port}"
        rows = []
        for _ in range(30):
            r = robotctl("health", "--json", "--connect", ep)
            rows = json.loads(r.stdout)["services"] if r.returncode == 0 else []
            if {x["service"] for x in rows if x["alive"]} >= {"router", "mapper"}:
                break
            time.sleep(0.3)
        states = {x["service"]: x["state"] for x in rows}
        assert states == {"router": "ok", "mapper": "ok"}, rows
        pids = [x["pid"] for x in rows]

        # echo and hz see the health stream; topics shows its rate
        e = robotctl("echo", "robot/health/status/mapper", "-n", "1", "--json", "--connect", ep)
        assert e.returncode == 0, e.stderr
        assert json.loads(e.stdout.splitlines()[0])["msg"]["service"] == "mapper"
        h = robotctl("hz", "robot/health/status/mapper", "--duration", "2.2", "--json", "--connect", ep)
        hz = json.loads(h.stdout.splitlines()[-1])["hz"]
        assert 2.0 < hz < 5.0, h.stdout
        t = robotctl("topics", "--json", "--live", "1.5", "--connect", ep)
        rows_t = {r["key"]: r for r in json.loads(t.stdout)["keys"]}
        assert rows_t["robot/health/status/{service}"]["hz"] > 2.0

        t0 = time.monotonic()
        os.killpg(run.pid, signal.SIGINT)  # what Ctrl-C in a terminal does
        out, _ = run.communicate(timeout=10)
        assert time.monotonic() - t0 < 2.5
    finally:
        if run.poll() is None:
            os.killpg(run.pid, signal.SIGKILL)
    assert "router | " in out and "mapper | " in out and "all stopped" in out, out
    for pid in pids:
        assert not os.path.exists(f"/proc/{pid}") or open(f"/proc/{pid}/stat").read().split()[2] == "Z", pid


def test_robotctl_without_router_says_what_to_do():
    r = robotctl("health", "--connect", f"tcp/127.0.0.1:{free_port()}")
    assert r.returncode == 3
    assert "cannot reach the router" in r.stderr and "make run" in r.stderr


def test_robotctl_run_rejects_unknown_service():
    r = robotctl("run", "--only", "nonexistent")
    assert r.returncode == 2 and "unknown service" in r.stderr


def test_services_die_with_a_killed_supervisor(tmp_path):
    """SIGKILL of `robotctl run` (no chance to clean up) still takes every service with it."""
    port = free_port()
    stack_file = tmp_path / "stack.yaml"
    stack_file.write_text(f"router: {{port: {port}}}\nservices:\n"
                          "  - {name: mapper, module: support.demo_node, env: {PYTHONPATH: tests}}\n")
    run = subprocess.Popen([sys.executable, "-m", "robotctl", "run", "--stack", str(stack_file)], cwd=REPO,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ep = f"tcp/127.0.0.1:{port}"
    pids = []
    try:
        assert wait_port(port, 15)
        for _ in range(30):
            r = robotctl("health", "--json", "--connect", ep)
            rows = json.loads(r.stdout)["services"] if r.returncode == 0 else []
            pids = [x["pid"] for x in rows if x["pid"]]
            if len(pids) == 2:
                break
            time.sleep(0.3)
        assert len(pids) == 2
    finally:
        run.kill()
        run.wait(5)
    end = time.monotonic() + 5
    alive = pids
    while alive and time.monotonic() < end:
        alive = [p for p in pids if os.path.exists(f"/proc/{p}") and open(f"/proc/{p}/stat").read().split()[2] != "Z"]
        time.sleep(0.1)
    assert not alive, f"orphans left: {alive}"
