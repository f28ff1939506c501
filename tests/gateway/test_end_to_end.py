"""End to end: the whole stack as separate processes (simulator with its Arduino stand-in on a pty, camera ingest,
motor bridge with the latched e-stop, VSLAM, mapper, planner, executive, gateway), a short goal in paper_env1 sent
over HTTP, its state followed through /events until it has succeeded. The simulator runs in lockstep with VSLAM
(it renders the next frame once VSLAM has tracked the last), so a loaded machine gives the same run, slower."""

from __future__ import annotations

import threading

import pytest
from gw_helpers import start_gateway

from support.wait import wait_for

pytestmark = [pytest.mark.integration, pytest.mark.slow]


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start(stack, name, module, env, timeout=90):
    p = stack.start(name, ["-m", module], env, wait_alive=False)
    return p, timeout


@pytest.mark.timeout(600)
def test_a_goal_sent_over_http_is_reached_and_followed_through_events(stack, tmp_path):
    link = str(tmp_path / "arduino")
    bus = {"ROBOT_CLOCK": "bus"}
    procs = [
        start(stack, "replay", "replay", {"ROBOT_WORLD": "paper_env1", "ROBOT_PTY_LINK": link, "ROBOT_CAMERA_RATE": "10",
                                          "ROBOT_LOCKSTEP_KEYS": '["robot/vslam/tracking"]',
                                          "ROBOT_LOCKSTEP_TIMEOUT": "10"}),
        start(stack, "camera_ingest", "camera_ingest", {**bus, "ROBOT_DRIVER": "replay", "ROBOT_DOWNSAMPLE": "2"}),
        start(stack, "motor_bridge", "motor_bridge", {**bus, "ROBOT_PORT": link, "ROBOT_ESTOP_LATCH": "true"}),
        start(stack, "vslam", "vslam", {**bus, "ROBOT_WIDTH": "320"}),
        start(stack, "mapper", "mapper", {**bus, "ROBOT_POSE_SOURCE": "vslam"}),
        start(stack, "planner", "planner", bus),
        start(stack, "executive", "executive", {**bus, "ROBOT_STATE_DIR": str(tmp_path / "executive"),
                                                "ROBOT_TIME_LIMIT": "300"}),
    ]
    _, api = start_gateway(stack, tmp_path / "gw.sqlite", free_port())
    for p, t in procs:
        stack.wait_alive(p.name, p, timeout=t)
    wait_for(lambda: (s := api.request("GET", "/status")[1])["tracking"] and s["tracking"]["state"] == "ok"
             and s["mission"]["executive_reachable"], timeout=180, what="VSLAM tracking and the executive")
    wait_for(lambda: api.request("GET", "/map")[0] == 200, timeout=120, what="the mapper's grid")

    events: list[tuple[str, dict]] = []
    done = threading.Event()

    def listen():
        for kind, data in api.events("?types=goal&duration=400", timeout=420):
            events.append((kind, data))
            if kind == "goal" and data.get("id") == "e2e" and data["state"] in ("succeeded", "failed", "canceled"):
                done.set()
                return

    t = threading.Thread(target=listen, daemon=True)
    t.start()
    wait_for(lambda: api.request("GET", "/events?duration=0.1")[0] == 200, what="the events endpoint")
    code, body = api.request("POST", "/goals", {"x": 0.6, "y": 0.0, "id": "e2e"})
    assert code == 202, body
    assert done.wait(420), f"no end state through /events; goal: {api.request('GET', '/goals/e2e')[1]}"
    states = [d["state"] for k, d in events if d.get("id") == "e2e"]
    final = api.request("GET", "/goals/e2e")[1]
    print(f"\ne2e: states through /events {states}; final {final}")
    assert states[-1] == "succeeded", final
    assert "active" in states and final["cause"] == "reached"
