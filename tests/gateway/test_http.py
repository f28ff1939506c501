"""The gateway as a process over a real uvicorn and real Zenoh: durability after kill -9 (of the gateway and of
the executive), hand-over after the executive returns, /events over HTTP, and the latched e-stop across a motor
bridge restart (stand-in on a pty, the bridge as a process)."""

from __future__ import annotations

import signal
import sys
import threading
from pathlib import Path

import pytest
from gw_helpers import Api, start_executive, start_gateway

from gateway.store import Store
from support.wait import holds_for, wait_for

sys.path.append(str(Path(__file__).resolve().parents[1] / "motor_bridge"))
from bridge_rig import OPEN_ROOM, Executive, Observer, start_bridge, start_standin, write_world  # noqa: E402

pytestmark = [pytest.mark.integration, pytest.mark.slow]


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def state(api: Api, gid: str) -> str | None:
    code, body = api.request("GET", f"/goals/{gid}")
    return body["state"] if code == 200 else None


def kill9(proc) -> None:
    proc.popen.send_signal(signal.SIGKILL)
    proc.popen.wait(10)


def test_goals_survive_kill9_of_the_gateway_and_of_the_executive(stack, tmp_path):
    db, port = tmp_path / "gw.sqlite", free_port()
    gw, api = start_gateway(stack, db, port)
    # the executive is not there yet: the goal is kept and handed over when it comes
    code, early = api.request("POST", "/goals", {"x": 1.0, "y": 0.0, "id": "early"})
    assert code == 202 and early == {"id": "early", "state": "queued"}
    assert not api.request("GET", "/goals/early")[1]["handed_over"]
    ex = start_executive(stack, tmp_path / "executive")
    wait_for(lambda: state(api, "early") == "active", timeout=30, what="the hand-over and the start")
    code, second = api.request("POST", "/goals", {"x": 2.0, "y": 1.0, "theta": 0.5})
    assert code == 202 and second["state"] == "queued"
    n_requests = Store(db).request_count()

    kill9(gw)  # no clean shutdown
    gw, api = start_gateway(stack, db, port)
    goals = {g["id"]: g for g in api.request("GET", "/goals")[1]["goals"]}
    assert set(goals) == {"early", second["id"]}  # at once, from the database
    wait_for(lambda: api.request("GET", "/status")[1]["mission"]["executive_reachable"], timeout=20,
             what="the executive's status")
    wait_for(lambda: state(api, "early") == "active" and state(api, second["id"]) == "queued", timeout=20,
             what="the states as the executive has them")
    assert Store(db).request_count() == n_requests  # every request before the kill is there
    # nothing was submitted again: the executive's history has exactly the two
    code, body = api.request("GET", "/goals")
    assert [g["sequence"] for g in body["goals"]] == [1, 2]

    kill9(ex)  # the executive crashes: a restarted one fails the active mission and cancels the queued one
    start_executive(stack, tmp_path / "executive")
    wait_for(lambda: state(api, "early") == "failed" and state(api, second["id"]) == "canceled", timeout=30,
             what="the restarted executive's verdict, mirrored")
    g = api.request("GET", "/goals/early")[1]
    assert g["cause"] == "restarted" and "waiting_for_pose" in g["reason"]
    code, body = api.request("DELETE", "/goals/early")
    assert code == 409 and body["error"] == "finished"


def test_events_over_http(stack, tmp_path):
    start_executive(stack, tmp_path / "executive")
    _, api = start_gateway(stack, tmp_path / "gw.sqlite", free_port(), ROBOT_EVENTS_STATUS_PERIOD="0.5")
    wait_for(lambda: api.request("GET", "/status")[1]["mission"]["executive_reachable"], timeout=20,
             what="the executive's status")
    seen: list[tuple[str, dict]] = []
    opened = threading.Event()

    def listen():
        for kind, data in api.events("?duration=20&types=goal,estop,status"):
            seen.append((kind, data))
            opened.set()
            done = [i for i, (k, d) in enumerate(seen) if k == "goal" and d["id"] == "ev" and d["state"] == "canceled"]
            if done and any(k == "status" for k, _ in seen[done[0]:]):
                return  # the goal's end, then a periodic status

    t = threading.Thread(target=listen, daemon=True)
    t.start()
    assert opened.wait(20), "no first event"
    wait_for(lambda: len(seen) >= 2, what="the second event")  # each its own chunk: they may arrive apart
    assert seen[0][0] == "estop" and seen[1][0] == "status"  # the state now, then changes
    assert api.request("POST", "/goals", {"x": 1.0, "y": 0.0, "id": "ev"})[0] == 202
    wait_for(lambda: ("goal", "active") in [(k, d.get("state")) for k, d in seen if d.get("id") == "ev"], timeout=20,
             what="the goal's events")
    assert api.request("DELETE", "/goals/ev")[0] == 200
    t.join(20)
    states = [d["state"] for k, d in seen if k == "goal" and d["id"] == "ev"]
    assert states[0] == "queued" and "active" in states and states[-1] == "canceled"
    assert not t.is_alive(), "no periodic status event after the goal ended"


def test_latched_estop_across_a_motor_bridge_restart(stack, tmp_path):
    world = write_world(tmp_path, OPEN_ROOM, "open_room")
    link = tmp_path / "board"
    start_standin(stack, world, link, "--seed", "5")
    _, api = start_gateway(stack, tmp_path / "gw.sqlite", free_port())
    bridge = start_bridge(stack, link, ROBOT_ESTOP_LATCH="true")
    obs, ex = Observer(stack.bus("observer")), Executive(stack.bus("executive"))
    wait_for(lambda: len(obs.samples()) > 5, timeout=30, what="odometry")
    ex.drive_until(0.15, 0.0, lambda: (o := obs.last()) is not None and o.linear > 0.05, timeout=20)

    code, e = api.request("POST", "/estop", {"reason": "test"})
    assert code == 200 and e["engaged"]
    ex.drive_until(0.15, 0.0, lambda: obs.stopped(), timeout=10)

    kill9(bridge)  # the board's watchdog stops the motors; the new bridge must not start them
    n = len(obs.samples())
    bridge = start_bridge(stack, link, ROBOT_ESTOP_LATCH="true")
    ex.drive_until(0.15, 0.0, lambda: len(obs.samples()) > n + 10, timeout=30)  # the new bridge's odometry
    keep_driving = threading.Event()

    def drive():
        while not keep_driving.is_set():
            ex.drive(0.15, 0.0, 0.1)

    t = threading.Thread(target=drive, daemon=True)
    t.start()
    try:
        holds_for(lambda: obs.stopped(), 2.0, what="the wheels stopped after the restart (e-stop latched)")
        assert "ENGAGED: the wheels stay stopped" in bridge.output()
        code, e = api.request("DELETE", "/estop")
        assert code == 200 and not e["engaged"]
        wait_for(lambda: (o := obs.last()) is not None and o.linear > 0.05, timeout=10, what="moving after release")
    finally:
        keep_driving.set()
        t.join(5)


def test_robotctl_goal_goals_status_and_estop_through_the_gateway(stack, tmp_path, capsys, monkeypatch):
    import json

    from robotctl.__main__ import main

    port = free_port()
    gw, api = start_gateway(stack, tmp_path / "gw.sqlite", port)
    monkeypatch.setenv("ROBOT_API_URL", f"http://127.0.0.1:{port}")
    monkeypatch.setenv("ROBOT_BUS__CONNECT", json.dumps([stack.endpoint]))
    monkeypatch.setenv("ROBOT_API_TOKEN_FILE", str(tmp_path / "no-such-file"))
    monkeypatch.delenv("ROBOT_API_TOKEN", raising=False)

    def run(*argv):
        capsys.readouterr()
        rc = main(list(argv))
        out = capsys.readouterr()
        return rc, out.out, out.err

    rc, _, err = run("goal", "1", "2")
    assert rc == 2 and "no API token" in err
    monkeypatch.setenv("ROBOT_API_TOKEN", "wrong-token-wrong-token")
    rc, _, err = run("goal", "1", "2")
    assert rc == 2 and "wrong token" in err
    token_file = tmp_path / "token"
    token_file.write_text(api.token + "\n")
    monkeypatch.delenv("ROBOT_API_TOKEN")
    monkeypatch.setenv("ROBOT_API_TOKEN_FILE", str(token_file))  # as `make run` writes it
    rc, out, _ = run("goal", "1", "2", "0.5", "--id", "cli", "--json")
    assert rc == 0 and json.loads(out) == {"id": "cli", "state": "queued"}
    rc, out, _ = run("goal", "1", "99")
    assert rc == 2
    rc, out, _ = run("goals", "--json")
    g = json.loads(out)["goals"][0]
    assert rc == 0 and g["id"] == "cli" and g["theta"] == 0.5 and not g["handed_over"]
    rc, out, _ = run("goals")
    assert rc == 0 and "cli" in out and "queued" in out
    rc, out, _ = run("status", "--json")
    assert rc == 0 and json.loads(out)["mission"]["executive_reachable"] is False
    rc, out, _ = run("status")
    assert rc == 0 and "e-stop    released" in out

    rc, out, _ = run("estop", "--reason", "cli test")
    assert rc == 0 and "latched by the gateway" in out
    assert api.request("GET", "/estop")[1]["reason"] == "cli test"
    monkeypatch.setenv("ROBOT_API_TOKEN", "wrong-token-wrong-token")
    rc, _, err = run("estop", "--release")
    assert rc == 2 and "refused" in err and api.request("GET", "/estop")[1]["engaged"]
    monkeypatch.delenv("ROBOT_API_TOKEN")
    rc, out, _ = run("estop", "--release", "--json")
    assert rc == 0 and json.loads(out)["engaged"] is False

    gw.stop()  # no gateway: the bus, with a warning
    obs = stack.bus("observer")
    from runtime.bus import Qos
    from runtime.msgs import drive

    seen = []
    obs.subscribe("robot/safety/estop", drive.EStop, seen.append, qos=Qos.RELIABLE)
    rc, out, err = run("estop", "--repeat", "5")
    assert rc == 0 and "warning" in err and "on the bus" in out
    wait_for(lambda: any(m.engaged and m.source.startswith("robotctl") for m in seen), what="the bus e-stop")
    rc, _, err = run("goals")
    assert rc == 3 and "no gateway" in err
