"""`robotctl drive` in a real terminal (a pty), publishing over real Zenoh to a router."""

from __future__ import annotations

import os
import subprocess
import sys
import threading

import pytest

from runtime.bus import Qos
from runtime.msgs import drive
from support.wait import wait_for

LAUNCH = ("import sys; from robotctl import drive; import argparse; p = argparse.ArgumentParser(); "
          "s = p.add_subparsers(dest='verb'); drive.register(s); a = p.parse_args(sys.argv[1:]); "
          "sys.exit(a.func(a))")


@pytest.mark.integration
def test_drive_teleop_in_a_tty(stack):
    got: list[tuple[float, float, str]] = []
    lock = threading.Lock()

    def on_cmd(m):
        with lock:
            got.append((round(m.linear, 6), round(m.angular, 6), m.source))

    stack.bus("observer").subscribe("robot/drive/cmd_vel", drive.VelocityCommand, on_cmd, qos=Qos.RELIABLE)
    master, slave = os.openpty()
    p = subprocess.Popen([sys.executable, "-c", LAUNCH, "drive", "--connect", stack.endpoint, "--rate", "20"],
                         stdin=slave, stdout=slave, stderr=subprocess.PIPE, start_new_session=True)
    os.close(slave)
    try:
        wait_for(lambda: len(got) > 2, timeout=10, what="teleop publishing zero at its rate")
        assert got[-1] == (0.0, 0.0, "teleop")
        os.write(master, b"ww")
        wait_for(lambda: got[-1][:2] == (0.1, 0.0), what="w w: 0.1 m/s")
        os.write(master, b"d")
        wait_for(lambda: got[-1][:2] == (0.1, -0.2), what="d: turning right")
        os.write(master, b" ")
        wait_for(lambda: got[-1][:2] == (0.0, 0.0), what="space: stop")
        os.write(master, b"wq")
        assert p.wait(5) == 0, p.stderr.read()
        wait_for(lambda: got[-1][:2] == (0.0, 0.0), what="quitting sends a stop")
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
        p.stderr.close()
        os.close(master)
