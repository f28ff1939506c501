"""Run the real firmware ELF in the simavr harness and talk to it over its pty."""

from __future__ import annotations

import subprocess
import threading
import time
from dataclasses import dataclass
from itertools import pairwise
from pathlib import Path

import pytest
import serial

import boardproto as bp
from firmware.fwpaths import ELF, HARNESS


def require_harness() -> None:
    if not HARNESS.exists() or not ELF.exists():
        pytest.skip(f"simavr harness or ELF missing ({HARNESS}, {ELF}): run `make -C firmware all harness`")


@dataclass
class TraceEvents:
    """Sim-time events the harness logged: PWM changes and host bytes entering the UART."""

    pwm: list[tuple[float, int, int]]  # (t_s, left, right)
    rx: list[tuple[float, int]]  # (t_s, bytes)


def command_gap_ms(tels: list[bp.Telemetry]) -> int:
    """The longest board time [ms] in the span of `tels` without a telemetry frame showing a new command
    (last_cmd_seq changed); the span's ends count as bounds."""
    if len(tels) < 2:
        return 0
    news = [b.time_ms for a, b in pairwise(tels) if b.last_cmd_seq != a.last_cmd_seq]
    return max(b - a for a, b in pairwise([tels[0].time_ms, *news, tels[-1].time_ms]))


class SimBoard:
    """Context manager: harness process + pyserial on its pty + a frame-collecting thread."""

    def __init__(self, tmp_path: Path, *args: str, speed: float = 1.0) -> None:
        require_harness()
        self.trace_path = tmp_path / "trace.csv"
        self._cmd = [str(HARNESS), "--trace", str(self.trace_path), "--speed", str(speed), *args, str(ELF)]
        self._frames: list[bp.Frame] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.reader = bp.FrameReader()
        self.seq = 0

    def __enter__(self) -> SimBoard:
        self.proc = subprocess.Popen(self._cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline().strip()
        assert line.startswith("PTY /dev/"), f"harness said {line!r}; stderr: {self.proc.stderr.read()}"
        self.port = serial.Serial(line.split()[1], 115200, timeout=0.01)
        self._thread = threading.Thread(target=self._pump, daemon=True)
        self._thread.start()
        # Like a host after opening the port: wait until the board is up and talking, since
        # bytes sent while the AVR is still in reset are lost (as they would be on hardware).
        self.wait_for(lambda f: isinstance(f, bp.Telemetry), timeout=5.0)
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(2)
        self.port.close()
        self.proc.terminate()
        try:
            self.proc.wait(5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.harness_log = self.proc.stderr.read()
        self.proc.stdout.close()
        self.proc.stderr.close()

    def _pump(self) -> None:
        while not self._stop.is_set():
            try:
                data = self.port.read(4096)
            except (serial.SerialException, OSError):
                return
            if data:
                frames = self.reader.feed_all(data)
                with self._lock:
                    self._frames.extend(frames)

    # ------------------------------------------------------------ host side

    def send(self, wire: bytes) -> None:
        self.port.write(wire)
        self.port.flush()

    def next_seq(self) -> int:
        self.seq = (self.seq + 1) & 0xFFFF
        return self.seq

    def command(self, left_rad_s: float, right_rad_s: float) -> int:
        seq = self.next_seq()
        self.send(bp.encode_wheel_command(seq, left_rad_s, right_rad_s))
        return seq

    def drive(self, left_rad_s: float, right_rad_s: float, seconds: float, rate_hz: float = 50.0) -> None:
        """Send wheel commands at rate_hz (wall) until the board's clock has advanced by `seconds`.

        Board time, not wall time: the harness runs at real time when it can, slower on a loaded
        host. 50 Hz leaves 130 ms of margin to the 150 ms watchdog when the test host is busy.
        """
        start = self.board_ms()
        deadline = time.monotonic() + 10 * seconds + 10
        while self.board_ms() < start + 1000 * seconds:
            if time.monotonic() > deadline:
                raise AssertionError(f"the board's clock did not advance {seconds} s (at {self.board_ms()} ms)")
            self.command(left_rad_s, right_rad_s)
            time.sleep(1.0 / rate_hz)

    def drive_steady(self, left_rad_s: float, right_rad_s: float, seconds: float, steady_ms: int = 2000,
                     max_gap_ms: int = 100, max_seconds: float = 15.0) -> int:
        """drive(), extended 0.5 s at a time until the last `steady_ms` of board time saw commands arrive at most
        `max_gap_ms` apart, with the motors enabled throughout. Returns the number of extensions.

        A starved test host (not the firmware) can leave the 150 ms watchdog without a command; the board then rightly
        stops and the PID starts again, so a window judged for the controller's steady state must not hold such a gap.
        AssertionError when `max_seconds` of board time pass without one steady window.
        """
        self.drive(left_rad_s, right_rad_s, seconds)
        extra = 0
        while True:
            tels = self.telemetry()
            window = [t for t in tels if t.time_ms >= tels[-1].time_ms - steady_ms]
            gap = command_gap_ms(window)
            if gap <= max_gap_ms and all(t.flag(bp.ST_MOTORS_ENABLED) for t in window):
                return extra
            if seconds + 0.5 * extra >= max_seconds:
                raise AssertionError(f"no steady {steady_ms} ms of commands within {max_seconds} s of board time "
                                     f"(largest gap {gap} ms): the test host is starved")
            extra += 1
            self.drive(left_rad_s, right_rad_s, 0.5)

    def board_ms(self) -> int:
        """The board's clock [ms] in its latest telemetry (0 before the first)."""
        tels = self.telemetry()
        return tels[-1].time_ms if tels else 0

    def wait_board_ms(self, t_ms: int, timeout: float = 30.0) -> bp.Telemetry:
        """The first telemetry stamped at or after board time t_ms [ms]."""
        return self.wait_for(lambda f: isinstance(f, bp.Telemetry) and f.time_ms >= t_ms, timeout=timeout)

    def frames(self) -> list[bp.Frame]:
        with self._lock:
            return list(self._frames)

    def telemetry(self) -> list[bp.Telemetry]:
        return [f for f in self.frames() if isinstance(f, bp.Telemetry)]

    def wait_for(self, pred, timeout: float = 3.0) -> bp.Frame:
        """First frame (already received or arriving within timeout) satisfying pred."""
        end = time.monotonic() + timeout
        seen = 0
        while True:
            frames = self.frames()
            for f in frames[seen:]:
                if pred(f):
                    return f
            seen = len(frames)
            if time.monotonic() > end:
                raise AssertionError(f"no matching frame within {timeout} s ({seen} frames seen)")
            time.sleep(0.01)

    def wait_telemetry(self, n: int = 1, timeout: float = 3.0) -> bp.Telemetry:
        """Telemetry generated after now (skips n-1 more frames)."""
        start = len(self.telemetry())
        end = time.monotonic() + timeout
        while len(self.telemetry()) < start + n:
            if time.monotonic() > end:
                raise AssertionError("telemetry stopped arriving")
            time.sleep(0.01)
        return self.telemetry()[-1]

    def trace(self) -> TraceEvents:
        pwm, rx = [], []
        for line in self.trace_path.read_text().splitlines():
            kind, *vals = line.split(",")
            if kind == "pwm":
                pwm.append((float(vals[0]) / 1e6, int(vals[1]), int(vals[2])))
            elif kind == "rx":
                rx.append((float(vals[0]) / 1e6, int(vals[1])))
        return TraceEvents(pwm, rx)
