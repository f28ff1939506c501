"""The bridge against the unmodified firmware ELF in simavr, over the harness's real pty, real Zenoh.

Needs `make -C firmware all harness` (firmware/build/fw_harness, firmware/build/robot_board.elf);
skipped, naming that command, when either is missing.
"""

from __future__ import annotations

import subprocess
import time

import numpy as np
import pytest
from bridge_rig import buses, distance, start_bridge

from runtime.msgs import drive
from runtime.robot import REPO_ROOT, load_robot
from support.wait import wait_for

HARNESS = REPO_ROOT / "firmware" / "build" / "fw_harness"
ELF = REPO_ROOT / "firmware" / "build" / "robot_board.elf"

pytestmark = [pytest.mark.integration]


@pytest.fixture
def simavr(tmp_path):
    if not HARNESS.exists() or not ELF.exists():
        pytest.skip(f"simavr harness or ELF missing ({HARNESS}, {ELF}): run `make -C firmware all harness`")
    pty_file = tmp_path / "pty"
    # front GP2D12 (ADC4) at 0.4 V: nothing within 80 cm, so the IR bumper stays out of the way
    p = subprocess.Popen([str(HARNESS), "--pty-file", str(pty_file), "--ir", "400,400,400,400,400,400", str(ELF)],
                         stdout=subprocess.PIPE, stderr=open(tmp_path / "harness.log", "w"), text=True)  # noqa: SIM115
    try:
        line = p.stdout.readline().strip()
        assert line.startswith("PTY /dev/"), f"harness said {line!r}: {(tmp_path / 'harness.log').read_text()}"
        yield line.split()[1]
    finally:
        p.terminate()
        try:
            p.wait(5)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
        p.stdout.close()


def test_bridge_drives_the_firmware_in_simavr(stack, simavr):
    start_bridge(stack, simavr)
    obs, ex, estop = buses(stack)
    wait_for(lambda: len(obs.samples()) > 5, timeout=10, what="odometry from the firmware")
    start = obs.last()
    # 0.2 m/s until 0.25 m are done: by distance, since the harness's clock lags the wall on a loaded host
    t_last = ex.drive_until(0.2, 0.0, lambda: distance(start, obs.last()) > 0.25)
    # the board's measured speed once past the ramp (0.04 m at 0.5 m/s^2): chosen by distance too, since on a
    # loaded host the bridge may read several telemetry frames at once (the same receipt time for all)
    cruise = [o.linear for o in obs.samples() if o.t <= t_last and 0.12 <= distance(start, o) <= 0.25]
    assert len(cruise) >= 5, f"{len(cruise)} odometry samples while cruising"
    # the bridge holds the last command for cmd_timeout, then ramps down at the description's acceleration
    robot = load_robot()
    timeout, accel, rate = 0.5, robot.limits.linear_acceleration, robot.serial.telemetry_rate
    nominal = timeout + 0.2 / accel  # 0.9 s: the bridge's timeout and ramp, on the host's (wall) clock
    # the stop is waited for (on a starved host the harness's board clock lags the wall by a second or more)
    wait_for(lambda: obs.last().t > t_last + timeout and obs.stop_after(t_last) is not None, timeout=15,
             what="the wheels to stop after the cmd_vel timeout")
    stop = obs.stop_after(t_last)
    stop_s = stop.t - t_last
    # the board's response after the host's ramp ended, in the board's own time (telemetry frames)
    response = obs.board_seconds(t_last + nominal, stop.t, rate)
    end = obs.last()
    v = float(np.median(cruise))
    print(f"\nsimavr straight: cruising at {v:.3f} m/s (commanded 0.2), odom {distance(start, end):.4f} m, "
          f"heading {end.theta:+.4f} rad, wheels still {stop_s:.3f} s (wall) after the last cmd_vel, "
          f"{response:.3f} s (board) after the ramp's end")
    assert abs(v - 0.2) < 0.02  # PID, the wheel model and the bridge's kinematics agree
    assert abs(end.theta) < 0.1
    # still driving until the timeout (it is the timeout that stops them), stopped by the end of the ramp plus
    # the board's response and a telemetry period or two (0.75-0.93 s measured idle, i.e. at most 0.03 s of
    # response); the response is judged in board time, since the harness's clock lags the wall under load
    assert stop_s >= timeout - 0.05
    assert response < 0.35
    # e-stop while turning in place: the bridge stops at once, so all of it is the board's response
    ex.drive(0.0, 1.0, 0.8)
    t_e = time.time()
    estop.put(drive.EStop(engaged=True, source="test"))
    ex.drive(0.0, 1.0, 0.6)
    wait_for(lambda: obs.stop_after(t_e) is not None, timeout=15, what="the wheels to stop on the e-stop")
    e_stop = obs.stop_after(t_e)
    estop_board = obs.board_seconds(t_e, e_stop.t, rate)
    print(f"simavr e-stop: wheels still {e_stop.t - t_e:.3f} s (wall), {estop_board:.3f} s (board) after it was "
          f"published")
    assert estop_board < 0.5
    c = obs.counters()
    assert sum(v for k, v in c.items() if k.startswith("rx_err_")) == 0
    assert c.get("board_rejected", 0) == 0  # the CONFIG from the robot description was accepted
