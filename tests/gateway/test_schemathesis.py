"""Property-based API testing: schemathesis against the OpenAPI schema of a live gateway (a process, real uvicorn,
the real executive, a grid published as the mapper would), with the token so that requests reach the handlers,
a bounded number of examples per operation, /events bounded in time (events_max_duration), loopback only.
Every check but `use_after_free` (DELETE /goals/{id} cancels: the goal stays, with state canceled, by design):
0 server errors, every response matching the schema."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from gw_helpers import TOKEN, start_executive, start_gateway

from runtime import codec
from runtime.bus import Qos, Role
from runtime.msgs import map, system
from support.wait import wait_for

pytestmark = [pytest.mark.integration, pytest.mark.slow]

EXAMPLES = 8  # per operation and phase
SEED = 20261214


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def publish_grid(stack) -> None:
    bus = stack.bus("mapper", Role.SERVICE)
    pub = bus.publisher("robot/map/grid", map.OccupancyGrid)
    h, w = 40, 30
    m = map.OccupancyGrid(resolution=0.05, width=w, height=h, thick_occupied_at=7)
    m.version.map_id, m.version.version, m.version.full_snapshot = "st", 1, True
    for name in ("occupancy", "thick", "cost"):
        m.layers.add(name=name).data.CopyFrom(codec.to_ndarray(np.ones((h, w), np.uint8)))
    wait_for(pub.matched, timeout=20, what="the gateway's grid subscription")
    pub.put(m)


@pytest.mark.timeout(400)
def test_schemathesis_against_the_live_gateway(stack, tmp_path):
    start_executive(stack, tmp_path / "executive")
    port = free_port()
    _, api = start_gateway(stack, tmp_path / "gw.sqlite", port, ROBOT_EVENTS_MAX_DURATION="0.2")
    publish_grid(stack)
    wait_for(lambda: api.request("GET", "/map")[0] == 200, timeout=20, what="the grid at the gateway")
    health = []
    stack.bus("observer").subscribe("robot/health/status/gateway", system.HealthStatus, health.append,
                                    qos=Qos.RELIABLE)
    report = tmp_path / "report.json"
    exe = Path(sys.executable).parent / "schemathesis"
    cmd = [str(exe), "run", f"http://127.0.0.1:{port}/openapi.json", "-H", f"Authorization: Bearer {TOKEN}",
           "-n", str(EXAMPLES), "--seed", str(SEED), "--checks", "all", "--exclude-checks", "use_after_free",
           "--request-timeout", "15", "--workers", "1", "--generation-database", "none", "--no-color",
           "--suppress-health-check", "all", "--report", "json", "--report-json-path", str(report)]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=360, cwd=tmp_path)
    print(out.stdout[-4000:])
    rep = json.loads(report.read_text())
    assert rep["operations"]["tested"] == rep["operations"]["total"] >= 12, rep["operations"]
    assert rep["errors"] == [] and rep["failures"] == [], json.dumps(rep["failures"], indent=1)
    assert out.returncode == 0, out.stdout[-3000:]
    # how many requests reached the handlers (the gateway's own counters)
    n0 = len(health)
    wait_for(lambda: len(health) > n0, timeout=10, what="a fresh health status of the gateway")
    c = health[-1].counters
    past = c["requests"] - c["auth_failures"]
    print(f"\nschemathesis: {rep['test_cases']['generated']} test cases, {c['requests']} requests at the gateway, "
          f"{past} past authentication ({c['auth_failures']} refused by it), {c.get('server_errors', 0)} server errors")
    assert c.get("server_errors", 0) == 0
    assert past > 0.8 * c["requests"]
