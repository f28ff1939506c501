"""Arduino stand-in: the firmware's own core (libboardcore.so) against the simulator physics, on a pty.

    python -m replay.standin --world W [--pty-link PATH] [--tcp HOST:PORT] [--rtf X] [--seed S]
                             [--fault-rate P] [--truth-out FILE.csv] [--ideal]

One implementation of PID, dead-band feed-forward, watchdog and protocol: the firmware's
hardware-independent core through `boardproto.boardcore`, stepped every 10 ms of simulated time
(BC_CONTROL_PERIOD_MS) with the encoder counts, IR ADC codes (50 Hz) and MPU-6050 codes (50 Hz) of
`replay.physics.Physics`, whose motors it drives with the core's PWM.

The serial side is a pty (os.openpty; raw mode at once; the slave is kept open so the line never
hangs up between clients). Both directions are paced like a 115200-baud 8N1 line: each byte takes
10 bit times (86.8 us, about 11.5 bytes per ms) of simulated time, queued behind the bytes before
it, so a host sees the same byte timing as from the simavr harness or a real board. Like the
harness, the stand-in prints exactly one line on stdout, ``PTY /dev/pts/N``; `--pty-link` also
points a symlink at it (replaced atomically, removed on exit; ``${USER}`` in it is expanded, falling
back to the login name). The stack's link is ``/tmp/robotstack-${USER}/arduino``. `--tcp HOST:PORT` also
serves the line on TCP (`replay.serial_tcp`; a host opens ``socket://HOST:PORT``), for another container.

Real time by default; `--rtf X` runs X simulated seconds per wall second (0: as fast as possible,
useful only without a host). `--fault-rate P` corrupts each board frame with probability P (a
flipped byte, random bytes inserted, or a frame cut short) to exercise the host's decoder; each
corrupted frame stays one frame (no delimiter is added or removed), so a host counts exactly one
error per fault. Faults start once the host has spoken (so none is lost in a buffer the host
discards when it opens the port), and SIGUSR1 stops them and prints ``standin: faults stopped;
injected {...}`` on stderr: from then on the host's error count must settle at exactly that total.
`--truth-out` appends, every control period (100 Hz), the true pose in the world frame and the PWM
the core applies: ``t,wall,x,y,theta,collisions,pwm_left,pwm_right`` (t simulated, wall Unix time).
"""

from __future__ import annotations

import argparse
import math
import os
import select
import signal
import sys
import time
import tty
from collections import deque
from pathlib import Path
from typing import Protocol

import numpy as np

from boardproto.boardcore import CONTROL_PERIOD_MS, DEFAULT_LIB, BoardCore, load
from replay.physics import Physics, PhysicsParams
from replay.world import load_world
from runtime.robot import load_robot

BAUD = 115200
BITS_PER_BYTE = 10  # 8N1: start + 8 data + stop
TICK = 0.001  # [s] of simulated time between looks at the line
CONTROL_DT = CONTROL_PERIOD_MS / 1000.0
SENSOR_PERIOD_STEPS = 2  # IR ADC and IMU at 50 Hz, as the firmware samples them
TRUTH_PERIOD = CONTROL_DT  # [s]


class Line:
    """One direction of a serial line: bytes queued at a sim time leave one byte time apart."""

    def __init__(self, baud: int = BAUD):
        self.byte_time = BITS_PER_BYTE / baud
        self._q: deque[list] = deque()  # [arrival time, bytes]
        self._free = 0.0  # when the last byte finished
        self.queued = 0

    def push(self, data: bytes, t: float) -> None:
        if data:
            self._q.append([t, bytes(data)])
            self.queued += len(data)

    def take(self, t: float) -> bytes:
        """Bytes whose last bit has arrived by time t."""
        out = bytearray()
        bt = self.byte_time
        while self._q:
            arrival, data = self._q[0]
            start = max(arrival, self._free)
            n = min(len(data), int((t - start) / bt + 1e-9)) if t >= start else 0
            if n <= 0:
                break
            out += data[:n]
            self._free = start + n * bt
            if n == len(data):
                self._q.popleft()
            else:
                self._q[0] = [self._free, data[n:]]
                break
        self.queued -= len(out)
        return bytes(out)


class Faults:
    """Seeded corruption of board-to-host frames, for decoder tests."""

    def __init__(self, rate: float, rng: np.random.Generator):
        self.rate, self.rng = rate, rng
        self.injected = {"flip": 0, "garbage": 0, "truncate": 0}
        self.armed = True
        self._pending = bytearray()

    def apply(self, data: bytes) -> bytes:
        if self.rate <= 0 or not data:
            return data
        self._pending += data
        out = bytearray()
        while (i := self._pending.find(0)) >= 0:
            frame = bytes(self._pending[: i + 1])
            del self._pending[: i + 1]
            if self.armed and len(frame) > 1 and self.rng.random() < self.rate:
                kind = ("flip", "garbage", "truncate")[int(self.rng.integers(3))]
                self.injected[kind] += 1
                body = bytearray(frame[:-1])
                if kind == "flip":
                    j = int(self.rng.integers(len(body)))
                    body[j] = (body[j] ^ int(self.rng.integers(1, 256))) or 0x55
                elif kind == "garbage":
                    junk = self.rng.integers(1, 256, size=int(self.rng.integers(1, 20))).astype(np.uint8).tobytes()
                    j = int(self.rng.integers(len(body) + 1))
                    body[j:j] = junk
                elif len(body) > 1:
                    del body[int(self.rng.integers(1, len(body))):]
                frame = bytes(body) + b"\x00"
            out += frame
        return bytes(out)


class HostLink(Protocol):
    """The board's end of a serial line that is not a pty (the lockstep scenario runner's in-memory line)."""

    def board_read(self) -> bytes: ...
    def board_write(self, data: bytes) -> int: ...


class StandIn:
    """The board core, the physics and the paced pty, advanced together in simulated time.

    With `link`, the host's bytes come from and go to that object instead of a pty (same pacing)."""

    def __init__(self, physics: Physics, core: BoardCore, *, faults: Faults | None = None, baud: int = BAUD,
                 link: HostLink | None = None):
        self.physics, self.core, self.faults = physics, core, faults
        self.link = link
        if link is None:
            self.master, self.slave = os.openpty()
            tty.setraw(self.slave)  # at once: no echo, no CR/LF mapping of binary frames
            tty.setraw(self.master)
            os.set_blocking(self.master, False)
            self.path = os.ttyname(self.slave)
        else:
            self.master = self.slave = -1
            self.path = "<in-memory line>"
        self.rx, self.tx = Line(baud), Line(baud)
        self.t = 0.0  # simulated time [s]
        self._next_control = CONTROL_DT
        self._steps = 0
        self._ir = np.zeros(6, dtype=np.int64)
        self._accel = self._gyro = np.zeros(3, dtype=np.int16)
        self.bytes_in = self.bytes_out = self.tx_dropped = 0
        self._sample_sensors()

    def _sample_sensors(self) -> None:
        self._ir = self.physics.adc_by_channel(6)
        self._accel, self._gyro, _ = self.physics.imu_raw()

    def close(self) -> None:
        for fd in (self.master, self.slave):
            if fd < 0:
                continue
            try:
                os.close(fd)
            except OSError:
                pass

    def advance(self, t_end: float) -> None:
        """Run ticks up to simulated time t_end."""
        while self.t + TICK <= t_end + 1e-12:
            self.t += TICK
            self._tick()

    def _read_host(self) -> bytes:
        if self.link is not None:
            return self.link.board_read()
        try:
            return os.read(self.master, 4096)
        except (BlockingIOError, InterruptedError):
            return b""
        except OSError:  # EIO: nobody on the other end right now (cannot happen while we hold the slave)
            return b""

    def _write_host(self, wire: bytes) -> int:
        if self.link is not None:
            return self.link.board_write(wire)
        try:
            return os.write(self.master, wire)
        except (BlockingIOError, InterruptedError):
            return 0
        except OSError:
            return 0

    def _tick(self) -> None:
        data = self._read_host()
        if data:
            self.bytes_in += len(data)
            self.rx.push(data, self.t)
        got = self.rx.take(self.t)
        if got:
            self.core.feed(got)  # the firmware answers PING from here, as from its RX loop
        if self.t + 1e-9 >= self._next_control:
            self._next_control += CONTROL_DT
            self._control()
        out = self.core.take_tx()
        if out:
            if self.faults is not None and self.bytes_in > 0:  # once the host has spoken
                out = self.faults.apply(out)
            self.tx.push(out, self.t)
        wire = self.tx.take(self.t)
        if wire:
            n = self._write_host(wire)
            self.bytes_out += n
            self.tx_dropped += len(wire) - n  # a host that does not read loses bytes, as on a real line

    def _control(self) -> None:
        pl, pr = self.core.pwm()
        self.physics.step(CONTROL_DT, pl, pr)  # the period that just ended ran at the last PWM
        self._steps += 1
        if self._steps % SENSOR_PERIOD_STEPS == 0:
            self._sample_sensors()
        el, er = self.physics.encoder_counts()
        self.core.step(CONTROL_PERIOD_MS, el, er, ir=[int(v) for v in self._ir],
                       accel=[int(v) for v in self._accel], gyro=[int(v) for v in self._gyro], imu_ok=True)

    def wait_readable(self, timeout: float) -> None:
        if timeout > 0:
            select.select([self.master], [], [], timeout)


def _link(path: Path, target: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.unlink()
    except FileNotFoundError:
        pass
    path.parent.mkdir(parents=True, exist_ok=True)
    os.symlink(target, tmp)
    os.replace(tmp, path)


def _expand_user(path: str) -> str:
    """$USER / ${USER} (and other variables) expanded, $USER falling back to the login name."""
    import getpass
    import string

    env = dict(os.environ)
    env.setdefault("USER", getpass.getuser())
    return string.Template(path).safe_substitute(env)


def _unlink_if_ours(path: Path, target: str) -> None:
    try:
        if os.readlink(path) == target:
            path.unlink()
    except OSError:
        pass


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m replay.standin", description=__doc__.split("\n\n")[0])
    p.add_argument("--world", required=True, help="shipped world name or path to a world YAML")
    p.add_argument("--pty-link", type=Path, default=None, help="also make PATH a symlink to the pty")
    p.add_argument("--tcp", default="", metavar="HOST:PORT", help="also serve the serial line on TCP (socket://)")
    p.add_argument("--rtf", type=float, default=1.0, help="real-time factor (sim s per wall s; 0: unthrottled)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--robot", type=Path, default=None, help="robot description (default deploy/robot.yaml)")
    p.add_argument("--ideal", action="store_true", help="no slip noise and no tilt in the physics")
    p.add_argument("--fault-rate", type=float, default=0.0, help="probability to corrupt each board frame")
    p.add_argument("--truth-out", type=Path, default=None, help="append t,wall,x,y,theta,collisions,pwm_left,pwm_right at 100 Hz")
    p.add_argument("--seconds", type=float, default=0.0, help="stop after S simulated seconds (0: run until SIGTERM)")
    p.add_argument("--lib", type=Path, default=None, help=f"libboardcore.so (default {DEFAULT_LIB})")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.rtf < 0 or not math.isfinite(args.rtf):
        print("standin: --rtf must be >= 0", file=sys.stderr)
        return 2
    if not 0.0 <= args.fault_rate <= 1.0:
        print("standin: --fault-rate must be in [0, 1]", file=sys.stderr)
        return 2
    tcp_at = None
    if args.tcp:
        from replay.serial_tcp import parse_hostport

        try:
            tcp_at = parse_hostport(args.tcp)
        except ValueError as e:
            print(f"standin: --tcp: {e}", file=sys.stderr)
            return 2
    lib_path = args.lib or Path(os.environ.get("BOARDCORE_LIB", DEFAULT_LIB))
    if not lib_path.exists():
        print(f"standin: {lib_path} missing: run `make -C firmware standin`", file=sys.stderr)
        return 2
    try:
        world = load_world(args.world)
        robot = load_robot(args.robot)
    except (OSError, ValueError) as e:
        print(f"standin: {e}", file=sys.stderr)
        return 2
    rng = np.random.default_rng(args.seed)
    phys_rng, fault_rng = rng.spawn(2)
    params = PhysicsParams.ideal() if args.ideal else PhysicsParams()
    physics = Physics.from_world(world, robot, rng=phys_rng, params=params)
    core = BoardCore(load(lib_path))
    faults = Faults(args.fault_rate, fault_rng) if args.fault_rate > 0 else None
    sim = StandIn(physics, core, faults=faults, baud=robot.serial.baud)

    stop = False

    def on_signal(_signum, _frame) -> None:
        nonlocal stop
        stop = True

    def on_usr1(_signum, _frame) -> None:
        if faults is not None:
            faults.armed = False  # frames already corrupted are still queued on the line, then only good ones
            print(f"standin: faults stopped; injected {faults.injected}", file=sys.stderr, flush=True)

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGUSR1, on_usr1)
    tcp = None
    if tcp_at is not None:
        import logging

        from replay.serial_tcp import SerialTcpServer

        logging.basicConfig(level=logging.INFO, format="standin: %(message)s", stream=sys.stderr)
        try:
            tcp = SerialTcpServer(sim.path, *tcp_at)
        except OSError as e:
            print(f"standin: --tcp {args.tcp}: {e}", file=sys.stderr)
            sim.close()
            core.close()
            return 1
    if args.pty_link:
        args.pty_link = Path(_expand_user(str(args.pty_link)))
        _link(args.pty_link, sim.path)
    print(f"PTY {sim.path}", flush=True)
    print(f"standin: world {world.name}, start {tuple(round(v, 3) for v in world.start)}, rtf {args.rtf}, "
          f"{robot.serial.baud} baud paced" + (f", link {args.pty_link}" if args.pty_link else ""),
          file=sys.stderr, flush=True)
    truth = open(args.truth_out, "a", buffering=1) if args.truth_out else None  # noqa: SIM115
    if truth is not None and truth.tell() == 0:
        truth.write("t,wall,x,y,theta,collisions,pwm_left,pwm_right\n")
    collisions = 0
    next_truth = 0.0
    t0 = time.monotonic()
    try:
        while not stop:
            if args.seconds and sim.t >= args.seconds:
                break
            if args.rtf > 0:
                target = (time.monotonic() - t0) * args.rtf
                if target < sim.t + TICK:
                    sim.wait_readable((sim.t + TICK - target) / args.rtf)
                    target = (time.monotonic() - t0) * args.rtf
                # if we fell far behind (a stalled host machine), skip ahead rather than burst
                if target - sim.t > 0.2:
                    t0 += (target - sim.t - 0.2) / args.rtf
                    target = sim.t + 0.2
                sim.advance(target)
            else:
                sim.advance(sim.t + CONTROL_DT)
            for c in physics.collisions():
                collisions += 1
                print(f"standin: collision at t={c.t:.3f} s with {c.what}", file=sys.stderr, flush=True)
            if truth is not None and sim.t + 1e-9 >= next_truth:
                next_truth = sim.t + TRUTH_PERIOD
                x, y, th = physics.true_pose()
                pl, pr = core.pwm()
                truth.write(f"{sim.t:.3f},{time.time():.4f},{x:.6f},{y:.6f},{th:.6f},{collisions},{pl},{pr}\n")
    finally:
        if tcp is not None:
            tcp.close()
        if args.pty_link:
            _unlink_if_ours(args.pty_link, sim.path)
        x, y, th = physics.true_pose()
        print(f"standin: stopped at t={sim.t:.3f} s ({time.monotonic() - t0:.3f} s wall); pose ({x:.3f}, {y:.3f}, {th:.3f}); bytes in {sim.bytes_in}, "
              f"out {sim.bytes_out}, dropped {sim.tx_dropped}"
              + (f"; faults injected {faults.injected}" if faults else ""), file=sys.stderr, flush=True)
        if truth is not None:
            truth.close()
        sim.close()
        core.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
