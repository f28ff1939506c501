"""`robotctl drive`: keyboard teleop publishing robot/drive/cmd_vel.

w / s: faster forward / backward, a / d: turn left / right (counter-clockwise positive), space: stop,
q: quit (sends a stop first). The command is re-sent at --rate Hz, so the motor bridge's command
timeout stops the robot if this tool dies. Needs an interactive terminal.

Without a terminal (scripts, `docker compose exec`): `robotctl drive --linear V --angular W --duration S`
sends that one command at --rate Hz for S seconds, then a stop; speeds beyond the robot description's
limits are refused.
"""

from __future__ import annotations

import os
import select
import sys
import termios
import time
import tty

from robotctl.connect import add_connect_arg, open_tool_bus
from runtime.bus import Role
from runtime.msgs import drive
from runtime.robot import load_robot

HELP = "w/s: forward/back  a/d: left/right  space: stop  q: quit"


def register(sub) -> None:
    p = sub.add_parser("drive", help="keyboard teleop on robot/drive/cmd_vel (w/s/a/d, space stops, q quits)")
    p.add_argument("--linear-step", type=float, default=0.05, help="m/s per key press")
    p.add_argument("--angular-step", type=float, default=0.2, help="rad/s per key press")
    p.add_argument("--rate", type=float, default=10.0, help="Hz at which the command is re-sent")
    p.add_argument("--linear", type=float, default=None, metavar="V",
                   help="no keyboard: send V m/s (with --angular, --duration) instead")
    p.add_argument("--angular", type=float, default=0.0, metavar="W", help="with --linear: rad/s, CCW positive")
    p.add_argument("--duration", type=float, default=1.0, metavar="S", help="with --linear: seconds, then stop")
    add_connect_arg(p)
    p.set_defaults(func=cmd_drive)


def apply_key(key: str, v: float, w: float, lin_step: float, ang_step: float, v_max: float,
              w_max: float) -> tuple[float, float, bool]:
    """New (v, w, quit) after a key press; speeds stay within the description's limits."""
    k = key.lower()
    if k == "w":
        v += lin_step
    elif k == "s":
        v -= lin_step
    elif k == "a":
        w += ang_step
    elif k == "d":
        w -= ang_step
    elif k == " ":
        v = w = 0.0
    elif k in ("q", "\x03", "\x04"):
        return 0.0, 0.0, True
    v = max(-v_max, min(v_max, round(v, 6)))
    w = max(-w_max, min(w_max, round(w, 6)))
    return v, w, False


def cmd_drive_for(args) -> int:
    """Non-interactive: one (v, w) at --rate Hz for --duration s, then a stop."""
    limits = load_robot().limits
    v, w = args.linear, args.angular
    if abs(v) > limits.linear_velocity or abs(w) > limits.angular_velocity:
        print(f"robotctl drive: ({v}, {w}) is beyond the robot's limits ({limits.linear_velocity} m/s, "
              f"{limits.angular_velocity} rad/s)", file=sys.stderr)
        return 2
    if not args.duration > 0:
        print("robotctl drive: --duration must be > 0", file=sys.stderr)
        return 2
    bus = open_tool_bus(args, Role.TOOL)
    pub = bus.publisher("robot/drive/cmd_vel", drive.VelocityCommand)
    n = 0
    try:
        end = time.monotonic() + args.duration
        while time.monotonic() < end:
            pub.put(drive.VelocityCommand(linear=v, angular=w, source="robotctl"))
            n += 1
            time.sleep(1.0 / args.rate)
    except KeyboardInterrupt:
        pass
    finally:
        pub.put(drive.VelocityCommand(linear=0.0, angular=0.0, source="robotctl"))
        time.sleep(0.1)
        bus.close()
    print(f"sent ({v:+.3f} m/s, {w:+.3f} rad/s) {n} times over {args.duration:.1f} s, then a stop")
    return 0


def cmd_drive(args) -> int:
    if not args.rate > 0:
        print("robotctl drive: --rate must be > 0", file=sys.stderr)
        return 2
    if args.linear is not None:
        return cmd_drive_for(args)
    if not (sys.stdin.isatty() and sys.stdout.isatty()):
        print("robotctl drive: needs an interactive terminal (stdin/stdout is not a tty); "
              "use `robotctl drive --linear V --angular W --duration S` instead", file=sys.stderr)
        return 2
    limits = load_robot().limits
    bus = open_tool_bus(args, Role.TOOL)
    pub = bus.publisher("robot/drive/cmd_vel", drive.VelocityCommand)
    fd = sys.stdin.fileno()
    saved = termios.tcgetattr(fd)
    v = w = 0.0
    print(HELP)
    try:
        tty.setcbreak(fd)
        next_send = 0.0
        while True:
            now = time.monotonic()
            r, _, _ = select.select([fd], [], [], max(0.0, next_send - now))
            if r:
                key = os.read(fd, 1).decode(errors="ignore")
                v, w, quit_ = apply_key(key, v, w, args.linear_step, args.angular_step, limits.linear_velocity,
                                        limits.angular_velocity)
                if quit_:
                    break
                sys.stdout.write(f"\rlinear {v:+.2f} m/s  angular {w:+.2f} rad/s   ")
                sys.stdout.flush()
                next_send = 0.0
            if time.monotonic() >= next_send:
                pub.put(drive.VelocityCommand(linear=v, angular=w, source="teleop"))
                next_send = time.monotonic() + 1.0 / args.rate
    except KeyboardInterrupt:
        pass
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)
        pub.put(drive.VelocityCommand(linear=0.0, angular=0.0, source="teleop"))
        time.sleep(0.1)
        bus.close()
        print("\nstopped")
    return 0
