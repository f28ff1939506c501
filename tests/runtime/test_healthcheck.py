"""The container health check (runtime.healthcheck): a verdict that fails whenever the service is not ok."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from runtime.bus import Role
from runtime.healthcheck import judge, parse_accept, router_endpoint
from runtime.msgs import slam, system
from runtime.settings import DEFAULT_ROUTER
from support.paths import free_port

OK = frozenset({system.SERVICE_OK})


def status(state: int, reason: str = "") -> system.HealthStatus:
    return system.HealthStatus(service="mapper", state=state, reason=reason, pid=7, uptime=3.0, host="h")


def test_judge_needs_liveliness_a_status_and_an_accepted_state():
    assert judge("mapper", True, status(system.SERVICE_OK), OK, 1.0).ok
    v = judge("mapper", False, status(system.SERVICE_OK), OK, 1.0)
    assert not v.ok and "no liveliness token" in v.message and "last state ok" in v.message
    v = judge("mapper", True, None, OK, 4.0)
    assert not v.ok and "no health status from mapper on this host within 4.0 s" in v.message
    v = judge("mapper", True, status(system.SERVICE_DEGRADED, "no device"), OK, 1.0)
    assert not v.ok and v.message == "unhealthy: mapper is degraded: no device (pid 7, up 3 s)"
    for s in (system.SERVICE_STARTING, system.SERVICE_STOPPING, system.SERVICE_ERROR):
        assert not judge("mapper", True, status(s), OK, 1.0).ok
    both = parse_accept("ok, degraded")
    assert judge("mapper", True, status(system.SERVICE_DEGRADED, "x"), both, 1.0).ok


def test_parse_accept_rejects_unknown_states():
    assert parse_accept("OK") == OK
    with pytest.raises(ValueError, match="unknown state 'fine'"):
        parse_accept("ok,fine")
    with pytest.raises(ValueError, match="at least one"):
        parse_accept(" , ")


def test_router_endpoint_from_the_settings():
    router = {"ROBOT_BUS__MODE": "router"}
    assert router_endpoint({**router, "ROBOT_BUS__LISTEN": '["tcp/0.0.0.0:7447"]'}) == "tcp/127.0.0.1:7447"
    assert router_endpoint({**router, "ROBOT_BUS__LISTEN": '["tcp/10.0.0.2:7000"]'}) == "tcp/10.0.0.2:7000"
    assert router_endpoint(router) == "tcp/127.0.0.1:7447"
    assert router_endpoint({"ROBOT_BUS__CONNECT": '["tcp/router:7447"]'}) == "tcp/router:7447"
    assert router_endpoint({"ROBOT_BUS__CONNECT": "tcp/router:7447"}) == "tcp/router:7447"
    assert router_endpoint({}) == DEFAULT_ROUTER
    with pytest.raises(ValueError, match="ROBOT_BUS__CONNECT is empty"):
        router_endpoint({"ROBOT_BUS__CONNECT": "[]"})


def run_check(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "runtime.healthcheck", *args], capture_output=True, text=True,
                          timeout=30)


@pytest.mark.integration
def test_healthcheck_passes_only_while_the_service_is_ok(stack):
    proc = stack.start("mapper", ["tests/support/demo_node.py"], {"ROBOT_HEALTH_PERIOD": "0.2", "PYTHONPATH": "tests"})
    r = run_check("mapper", "--connect", stack.endpoint, "--timeout", "3")
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.startswith("ok: mapper alive, state ok"), r.stdout

    # degraded (the demo node degrades while tracking is LOST): fails unless degraded is accepted
    vslam = stack.bus("vslam", Role.SERVICE)
    pub = vslam.publisher("robot/vslam/tracking", slam.TrackingState)
    deadline = time.monotonic() + 20
    while True:
        pub.put(slam.TrackingState(state=slam.TRACKING_STATE_LOST))
        r = run_check("mapper", "--connect", stack.endpoint, "--timeout", "3")
        if r.returncode == 1 and "degraded: tracking lost" in r.stdout or time.monotonic() > deadline:
            break
    assert r.returncode == 1 and "unhealthy: mapper is degraded: tracking lost" in r.stdout, r.stdout + r.stderr
    r = run_check("mapper", "--connect", stack.endpoint, "--timeout", "3", "--accept", "ok,degraded")
    assert r.returncode == 0, r.stdout + r.stderr

    # another host's service of the same name does not count, unless --any-host: here every status is from
    # this machine, so only the service name decides; a name nobody has fails
    r = run_check("planner", "--connect", stack.endpoint, "--timeout", "1.5")
    assert r.returncode == 1 and "planner has no liveliness token" in r.stdout, r.stdout + r.stderr

    # stopped: no liveliness token, no status
    proc.stop()
    r = run_check("mapper", "--connect", stack.endpoint, "--timeout", "1.5")
    assert r.returncode == 1 and "unhealthy: mapper has no liveliness token" in r.stdout, r.stdout + r.stderr


@pytest.mark.integration
def test_healthcheck_fails_without_a_router_and_without_a_name(tmp_path):
    r = run_check("mapper", "--connect", f"tcp/127.0.0.1:{free_port()}", "--timeout", "1")
    assert r.returncode == 1 and "cannot reach the router" in r.stdout, r.stdout + r.stderr
    r = subprocess.run([sys.executable, "-m", "runtime.healthcheck"], capture_output=True, text=True, timeout=30,
                       env={"PATH": "/usr/bin:/bin"})
    assert r.returncode == 2 and "no service named" in r.stderr
