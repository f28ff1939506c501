"""The bridge against the Arduino stand-in over a real pty, real Zenoh between real processes.

The stand-in runs the firmware's own core (libboardcore.so) against the simulator physics, paced at
115200 baud; the bridge is `python -m motor_bridge` with ROBOT_PORT at the stand-in's pty link.
Figures are printed (run with -s to see them).
"""

from __future__ import annotations

import argparse
import ast
import json
import math
import os
import signal
import time

import pytest
from bridge_rig import (
    OPEN_ROOM,
    WALL_AHEAD,
    buses,
    distance,
    pwm_zero_after,
    read_truth,
    start_bridge,
    start_standin,
    write_world,
)

import boardproto as bp
from boardproto.boardcore import DEFAULT_LIB
from robotctl import estop as robotctl_estop
from runtime.msgs import drive, sensors, system
from runtime.robot import REPO_ROOT
from support.wait import wait_for

pytestmark = [pytest.mark.integration]


@pytest.fixture(autouse=True)
def _need_lib():
    if not DEFAULT_LIB.exists():
        pytest.skip(f"{DEFAULT_LIB} missing: run `make -C firmware standin`")


def test_drive_timeout_and_estop(stack, tmp_path):
    world = write_world(tmp_path, OPEN_ROOM, "open_room")
    link, truth = tmp_path / "board", tmp_path / "truth.csv"
    start_standin(stack, world, link, "--seed", "3", truth=truth)
    start_bridge(stack, link)
    obs, ex, estop = buses(stack)
    wait_for(lambda: len(obs.samples()) > 5, what="odometry")

    # 1) forward 0.2 m/s for 1.5 s, then silence: the bridge keeps the command for cmd_timeout, then stops
    start = obs.last()
    t_last = ex.drive(0.2, 0.0, 1.5)
    wait_for(lambda: obs.last().t > t_last + 1.2, what="1.2 s more")
    stop_s = obs.stop_time_after(t_last)
    end = obs.last()
    d_odom = distance(start, end)
    # commanded: ramp to 0.2 at 0.5 m/s^2 (0.4 s), held until 0.5 s after the last command
    d_cmd = 0.2 * (1.5 + 0.5) - 0.5 * 0.2 * 0.4
    rows = read_truth(truth)
    pwm_s = pwm_zero_after(rows, t_last)
    x0, y0 = 1.0, 2.0
    d_true = math.hypot(rows[-1].x - x0, rows[-1].y - y0)
    print(f"\nstraight: odom {d_odom:.4f} m, truth {d_true:.4f} m (error {1000 * (d_odom - d_true):+.1f} mm), "
          f"commanded ~{d_cmd:.3f} m; heading odom {end.theta:+.4f} truth {rows[-1].theta:+.4f} rad; "
          f"timeout: PWM 0 {pwm_s:.3f} s, wheels still {stop_s:.3f} s after the last cmd_vel (timeout 0.5 s)")
    assert abs(d_odom - d_true) < 0.03 * d_true + 0.005
    assert abs(d_odom - d_cmd) < 0.15 * d_cmd
    assert 0.5 <= pwm_s <= 0.7  # timeout + one 50 ms send period + the line, with room for a loaded host
    assert stop_s < 1.0
    assert rows[-1].collisions == 0, "no collision"

    # 2) e-stop while driving: zero at once; motion refused while engaged; moves again once released
    t_before = ex.drive(0.2, 0.0, 0.8)
    t_e = time.time()
    estop.put(drive.EStop(engaged=True, source="test", reason="integration test"))
    ex.drive(0.2, 0.0, 0.8)  # the executive keeps commanding: refused
    estop_stop = obs.stop_time_after(t_e)
    estop_pwm = pwm_zero_after(read_truth(truth), t_e)
    held = [o for o in obs.samples() if o.t > t_e + estop_stop]
    moved_while_engaged = distance(held[0], held[-1])
    print(f"e-stop: PWM 0 {1000 * estop_pwm:.0f} ms, wheels still {estop_stop:.3f} s after it was published "
          f"(last cmd {t_e - t_before:.3f} s before); moved {1000 * moved_while_engaged:.1f} mm while engaged")
    assert estop_pwm < 0.2
    assert estop_stop < 0.5  # the wheels coast down (motor time constant 0.07 s)
    assert moved_while_engaged < 0.002
    # released by the operator tool, as a person would without a gateway: `robotctl estop --release --bus`
    args = argparse.Namespace(release=True, reason="", repeat=3, connect=stack.endpoint, bus=True, json=False)
    assert robotctl_estop.cmd_estop(args) == 0
    before = obs.last()
    ex.drive(0.0, 0.8, 1.0)  # turn in place after the release
    wait_for(lambda: abs(obs.last().theta - before.theta) > 0.5, what="turning after release")
    t_turn = obs.last().t
    wait_for(lambda: obs.last().t > t_turn + 1.2, what="the turn to end")  # the timeout stops it
    rows = read_truth(truth)
    th0 = min(rows, key=lambda r: abs(r.wall - before.t)).theta
    turn_odom = math.remainder(obs.last().theta - before.theta, 2 * math.pi)
    turn_true = math.remainder(rows[-1].theta - th0, 2 * math.pi)
    print(f"turn in place: odom {turn_odom:+.4f} rad, truth {turn_true:+.4f} rad "
          f"(error {turn_odom - turn_true:+.4f} rad); position drift {1000 * distance(before, obs.last()):.1f} mm")
    assert abs(turn_odom - turn_true) < 0.03 + 0.03 * abs(turn_true)
    assert distance(before, obs.last()) < 0.01
    c = obs.counters()
    assert c.get("estop_engaged") == 1 and c.get("cmd_timeouts", 0) >= 1
    assert sum(v for k, v in c.items() if k.startswith("rx_err_")) == 0


def test_ir_bumper_refuses_forward_motion_at_a_wall(stack, tmp_path):
    world = write_world(tmp_path, WALL_AHEAD, "wall_ahead")
    link, truth = tmp_path / "board", tmp_path / "truth.csv"
    start_standin(stack, world, link, "--seed", "4", truth=truth)
    start_bridge(stack, link, ROBOT_IR_STOP_DISTANCE="0.20")
    obs, ex, _ = buses(stack)
    wait_for(lambda: obs.front() is not None and len(obs.samples()) > 5, what="odometry and IR")
    wait_for(lambda: obs.front().status == sensors.RANGE_STATUS_OK and abs(obs.front().range - 0.455) < 0.04,
             what=f"the front IR sensor to read the wall 0.455 m ahead (reads {obs.front()})")
    start = obs.last()
    ex.drive(0.2, 0.0, 3.5)  # 0.7 m commanded; the wall face is 0.455 m ahead of the sensor
    wait_for(obs.stopped, what="the robot to stand still at the wall")
    f, end = obs.front(), obs.last()
    travelled = distance(start, end)
    rows = read_truth(truth)
    print(f"\nIR bumper: stopped after {travelled:.3f} m with the front range {f.range:.3f} m "
          f"(filtered {f.range_filtered:.3f}, limit 0.20 m); truth x {rows[-1].x:.3f}, collisions {rows[-1].collisions}")
    assert rows[-1].collisions == 0, "the robot touched the wall"
    assert 0.15 <= f.range <= 0.21
    assert 0.2 < travelled < 0.32
    assert obs.counters().get("bumper_refusals", 0) > 0
    # backing up is allowed
    back0 = obs.last()
    ex.drive(-0.1, 0.0, 0.6)
    wait_for(lambda: obs.last().x < back0.x - 0.02, what="backing up from the wall")


def test_missing_device_then_reconnect_after_restart(stack, tmp_path):
    world = write_world(tmp_path, OPEN_ROOM, "open_room")
    link = tmp_path / "board"
    start_bridge(stack, link, ROBOT_RECONNECT_PERIOD="0.2")
    obs, ex, _ = buses(stack)
    wait_for(lambda: obs.health is not None and obs.health.reason == f"no serial device at {link}",
             what="degraded: no serial device")
    assert obs.health.state == system.SERVICE_DEGRADED
    p = start_standin(stack, world, link, name="standin1")
    wait_for(lambda: obs.health.state == system.SERVICE_OK and len(obs.samples()) > 3, what="ok with odometry")
    ex.drive(0.2, 0.0, 0.6)
    x_before = obs.last().x
    assert x_before > 0.03
    p.stop()  # the device goes away (SIGTERM: the link is removed)
    wait_for(lambda: obs.health.state == system.SERVICE_DEGRADED, what="degraded after the port went away")
    n = len(obs.samples())
    x_lost = obs.last().x  # the last odometry before the loss (the robot may still have been coasting at x_before)
    start_standin(stack, world, link, name="standin2")
    wait_for(lambda: obs.health.state == system.SERVICE_OK and len(obs.samples()) > n + 3, what="reconnected")
    # the new board starts from zero counts: odometry continues from where it was, without a jump
    assert abs(obs.last().x - x_lost) < 0.01, (x_before, x_lost, obs.last().x)
    ex.drive(0.2, 0.0, 0.6)
    wait_for(lambda: obs.last().x > x_before + 0.03, what="driving after the reconnect")
    c = obs.counters()
    assert c["reconnects"] == 2 and c["port_lost"] >= 1


def test_corrupted_bytes_on_the_pty_are_counted_and_dropped(stack, tmp_path):
    world = write_world(tmp_path, OPEN_ROOM, "open_room")
    link = tmp_path / "board"
    sp = start_standin(stack, world, link, "--fault-rate", "0.2", "--seed", "5")
    start_bridge(stack, link)
    obs, ex, _ = buses(stack)
    wait_for(lambda: len(obs.samples()) > 5, what="odometry")
    # board -> host: the stand-in corrupts ~20 % of its frames; host -> board: we write bad frames
    # (the shared fixtures) onto the same pty the bridge writes to
    fixtures = REPO_ROOT / "firmware" / "fixtures"
    cases = json.loads((fixtures / "fixtures.json").read_text())["cases"]
    fd = os.open(os.readlink(link), os.O_WRONLY | os.O_NOCTTY)
    try:
        want = dict.fromkeys(bp.ERROR_KINDS, 0)
        for c in cases:
            if c["kind"] != "ok":
                os.write(fd, b"\x00" + (fixtures / f"{c['name']}.bin").read_bytes())
                want[c["kind"]] += 1
                time.sleep(0.01)
        os.write(fd, b"\x00" + os.urandom(300).replace(b"\x00", b"\x01") + b"\x00")
        want["length"] += 1
    finally:
        os.close(fd)
    start = obs.last()
    ex.drive(0.2, 0.0, 1.0)
    wait_for(lambda: distance(start, obs.last()) > 0.1, timeout=10, what="driving through the corruption")
    # Stop the faults (SIGUSR1); the frames already corrupted are still on the line. Every one of them
    # must be counted by the host, exactly once, and every forged frame by the board: exact totals,
    # whatever the machine's load.
    sp.popen.send_signal(signal.SIGUSR1)
    wait_for(lambda: "faults stopped" in sp.output(), timeout=10, what="the stand-in to stop its faults")
    line = next(ln for ln in sp.output().splitlines() if "faults stopped" in ln)
    injected = ast.literal_eval(line.split("injected ", 1)[1])

    def host_errors() -> dict[str, int]:
        c = obs.counters()
        return {k: c.get(f"rx_err_{k}", 0) for k in bp.ERROR_KINDS}

    def board_errors() -> dict[str, int]:
        c = obs.counters()
        return {k: c.get(f"board_err_{'type' if k == 'unknown_type' else k}", 0) for k in bp.ERROR_KINDS}

    total = sum(injected.values())
    assert total >= 5, f"too few faults to test anything: {injected}"
    wait_for(lambda: sum(host_errors().values()) >= total, timeout=10,
             what=f"the host to count the {total} corrupted frames {injected} (counted {host_errors()})")
    wait_for(lambda: all(board_errors()[k] >= n for k, n in want.items()), timeout=10,
             what=f"the board to count the forged frames {want} (counted {board_errors()})")
    moved = obs.last()
    wait_for(lambda: distance(moved, obs.last()) > 0.02 and obs.counters().get("rx_frames", 0) > 50, timeout=10,
             what="more good frames after the faults")
    rx, board, c = host_errors(), board_errors(), obs.counters()
    sp.popen.send_signal(signal.SIGTERM)
    sp.popen.wait(5)
    final = sp.output().splitlines()[-1]
    print(f"\nhost decoder dropped {rx} of {c.get('rx_frames')} good frames; board dropped {board} "
          f"(forged: {want}); stand-in: {final}")
    dropped = int(final.split("dropped ", 1)[1].split(";", 1)[0])
    if dropped == 0:  # a stalled host that let the line overflow loses bytes, which corrupt more frames
        assert sum(rx.values()) == total, (rx, injected)
    assert c["rx_frames"] > 50
    assert board == {k: want[k] for k in board}, (board, want)  # the bridge's own frames all arrived intact
    assert distance(start, obs.last()) > 0.1  # and the robot still drove
