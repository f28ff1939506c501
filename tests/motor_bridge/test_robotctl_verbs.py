"""robotctl odom replay / drive / estop (the verbs' modules, on a parser of their own)."""

from __future__ import annotations

import argparse
import csv
import math

import pytest

from robotctl import drive, estop, odom


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="robotctl")
    sub = p.add_subparsers(dest="verb", required=True)
    for m in (odom, drive, estop):
        m.register(sub)
    return p


def run(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    return args.func(args)


def replay(tmp_path, text: str, *extra: str) -> list[dict[str, str]]:
    src, out = tmp_path / "ticks.csv", tmp_path / "poses.csv"
    src.write_text(text)
    rc = run(["odom", "replay", "--ticks", str(src), "--ticks-per-rev", "360", "--wheel-radius", "0.05",
              "--base-width", "0.2", "--out", str(out), *extra])
    assert rc == 0
    lines = out.read_text().splitlines()
    assert lines[0] == "t,x,y,theta"
    return list(csv.DictReader(lines))


def test_odom_replay_quarter_circle_exact(tmp_path):
    # wheels on radii 0.2 / 0.4 m of a 0.3 m circle: 360 / 720 ticks for a quarter turn (R 0.05, M 360)
    text = "t,left,right\n" + "".join(f"{0.1 * i:.1f},{4 * i},{8 * i}\n" for i in range(91))
    rows = replay(tmp_path, text)
    assert len(rows) == 91 and rows[0] == {"t": "0.0", "x": "0.0", "y": "0.0", "theta": "0.0"}
    last = rows[-1]
    assert (float(last["x"]), float(last["y"]), float(last["theta"])) == pytest.approx((0.3, 0.3, math.pi / 2),
                                                                                         abs=1e-9)


def test_odom_replay_without_header_with_start_and_wrap(tmp_path):
    # turn in place by +pi/2 twice from theta = pi/2: ends at -pi/2 (wrapped), position unchanged
    n = 90  # each wheel 90 ticks = 0.0785 m; dtheta = 2 * 0.0785 / 0.2 = pi/4 per 90 ticks
    text = f"0,0,0\n1,{-2 * n},{2 * n}\n2,{-4 * n},{4 * n}\n"
    rows = replay(tmp_path, text, "--start", "1.0,2.0,1.5707963267948966")
    assert [float(r["theta"]) for r in rows] == pytest.approx([math.pi / 2, math.pi, -math.pi / 2], abs=1e-9)
    assert all(float(r["x"]) == pytest.approx(1.0) and float(r["y"]) == pytest.approx(2.0) for r in rows)
    assert -math.pi < float(rows[1]["theta"]) <= math.pi


@pytest.mark.parametrize("text, msg", [("t,left,right\n0,1\n", "expected 3 fields"),
                                       ("0,0,0\n1,a,2\n", "ticks must be integers"),
                                       ("t,left,right\n", "no data rows"),
                                       ("0,0,0\nx,1,1\n", "t is not a number")])
def test_odom_replay_bad_input_names_the_line(tmp_path, capsys, text, msg):
    src = tmp_path / "bad.csv"
    src.write_text(text)
    rc = run(["odom", "replay", "--ticks", str(src), "--ticks-per-rev", "360", "--wheel-radius", "0.05",
              "--base-width", "0.2"])
    assert rc == 2 and msg in capsys.readouterr().err


def test_odom_replay_rejects_bad_parameters(tmp_path, capsys):
    src = tmp_path / "t.csv"
    src.write_text("0,0,0\n")
    assert run(["odom", "replay", "--ticks", str(src), "--ticks-per-rev", "0", "--wheel-radius", "0.05",
                "--base-width", "0.2"]) == 2
    assert "--ticks-per-rev must be > 0" in capsys.readouterr().err


def test_drive_keys_and_limits():
    v, w, q = 0.0, 0.0, False
    for k in "wwwwwwwwwwa":
        v, w, q = drive.apply_key(k, v, w, 0.05, 0.2, 0.3, 1.0)
    assert (v, w, q) == (0.3, 0.2, False)  # clamped to the description's 0.3 m/s
    assert drive.apply_key(" ", v, w, 0.05, 0.2, 0.3, 1.0) == (0.0, 0.0, False)
    assert drive.apply_key("q", v, w, 0.05, 0.2, 0.3, 1.0)[2]


def test_drive_outside_a_terminal_says_so(capsys):
    assert run(["drive"]) == 2  # pytest's stdin is not a tty
    assert "needs an interactive terminal" in capsys.readouterr().err


def test_drive_without_a_terminal_refuses_bad_commands(capsys):
    assert run(["drive", "--linear", "0.5", "--duration", "1"]) == 2  # the description allows 0.3 m/s
    assert "beyond the robot's limits" in capsys.readouterr().err
    assert run(["drive", "--linear", "0.1", "--duration", "0"]) == 2
    assert "--duration must be > 0" in capsys.readouterr().err


@pytest.mark.integration
def test_drive_without_a_terminal_sends_the_command_then_a_stop(stack):
    import subprocess
    import sys
    import threading
    import time

    from runtime.bus import Qos
    from runtime.msgs import drive as drive_msgs

    got: list[tuple[float, float]] = []
    lock = threading.Lock()
    bus = stack.bus("motor_bridge")

    def on_cmd(m) -> None:
        with lock:
            got.append((round(m.linear, 6), round(m.angular, 6)))

    bus.subscribe("robot/drive/cmd_vel", drive_msgs.VelocityCommand, on_cmd, qos=Qos.RELIABLE)
    r = subprocess.run([sys.executable, "-m", "robotctl", "drive", "--linear", "0.1", "--angular", "-0.2",
                        "--duration", "1", "--rate", "20", "--connect", stack.endpoint],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 0, r.stderr
    assert "then a stop" in r.stdout
    end = time.monotonic() + 5
    while time.monotonic() < end:
        with lock:
            if got and got[-1] == (0.0, 0.0):
                break
        time.sleep(0.02)
    with lock:
        assert got and got[-1] == (0.0, 0.0), got
        assert got.count((0.1, -0.2)) >= 5, got  # ~20 in 1 s at 20 Hz; the first may precede the match
        assert set(got) == {(0.1, -0.2), (0.0, 0.0)}
