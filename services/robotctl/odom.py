"""`robotctl odom replay`: wheel odometry from a tick log (docs/interfaces.md), offline.

Input CSV `t,left,right` (cumulative encoder ticks; a header row is optional). Output CSV with the
header `t,x,y,theta`, one row per input row: the first row is the start pose, each later step is
integrated as an exact arc (motor_bridge.core, the same code the motor bridge runs), theta counter-
clockwise positive, wrapped to (-pi, pi]. Values are printed at full precision (Python's repr), so they
read back exactly and a wrapped theta never rounds past pi.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from motor_bridge.core import Pose2D, replay_ticks


class TickLogError(ValueError):
    pass


def register(sub) -> None:
    p = sub.add_parser("odom", help="offline odometry tools")
    osub = p.add_subparsers(dest="odom_verb", metavar="VERB", required=True)
    r = osub.add_parser("replay", help="integrate a t,left,right tick log into t,x,y,theta poses")
    r.add_argument("--ticks", type=Path, required=True, metavar="FILE.csv", help="t,left,right cumulative ticks")
    r.add_argument("--ticks-per-rev", type=int, required=True, metavar="N", help="encoder ticks per wheel revolution")
    r.add_argument("--wheel-radius", type=float, required=True, metavar="R", help="wheel radius [m]")
    r.add_argument("--base-width", type=float, required=True, metavar="B", help="distance between the wheels [m]")
    r.add_argument("--start", default="0,0,0", metavar="x,y,theta", help="start pose [m, m, rad] (default 0,0,0)")
    r.add_argument("--out", type=Path, default=None, metavar="FILE", help="output CSV (default: stdout)")
    r.set_defaults(func=cmd_replay)


def read_ticks(path: Path) -> list[tuple[str, int, int]]:
    """(t as written, left, right) per data row; TickLogError naming the line otherwise."""
    try:
        lines = path.read_text().splitlines()
    except OSError as e:
        raise TickLogError(f"cannot read {path}: {e.strerror or e}") from None
    rows: list[tuple[str, int, int]] = []
    for i, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        parts = [p.strip() for p in line.split(",")]
        if len(parts) != 3:
            raise TickLogError(f"{path}:{i}: expected 3 fields t,left,right, got {len(parts)}: {line!r}")
        try:
            t = float(parts[0])
        except ValueError:
            if not rows and i == _first_nonblank(lines):
                continue  # a header row
            raise TickLogError(f"{path}:{i}: t is not a number: {parts[0]!r}") from None
        if not math.isfinite(t):
            raise TickLogError(f"{path}:{i}: t is not finite: {parts[0]!r}")
        try:
            left, right = int(parts[1]), int(parts[2])
        except ValueError:
            raise TickLogError(f"{path}:{i}: ticks must be integers, got {parts[1]!r}, {parts[2]!r}") from None
        rows.append((parts[0], left, right))
    if not rows:
        raise TickLogError(f"{path}: no data rows")
    return rows


def _first_nonblank(lines: list[str]) -> int:
    return next(i for i, line in enumerate(lines, start=1) if line.strip())


def parse_start(text: str) -> Pose2D:
    try:
        x, y, th = (float(v) for v in text.split(","))
    except ValueError:
        raise TickLogError(f"--start must be x,y,theta (three numbers), got {text!r}") from None
    if not all(math.isfinite(v) for v in (x, y, th)):
        raise TickLogError(f"--start must be finite, got {text!r}")
    return Pose2D(x, y, th)


def cmd_replay(args) -> int:
    try:
        for name in ("ticks_per_rev", "wheel_radius", "base_width"):
            v = getattr(args, name)
            if not (v > 0 and math.isfinite(v)):
                raise TickLogError(f"--{name.replace('_', '-')} must be > 0, got {v}")
        start = parse_start(args.start)
        rows = read_ticks(args.ticks)
    except TickLogError as e:
        print(f"robotctl odom replay: {e}", file=sys.stderr)
        return 2
    poses = replay_ticks([(0.0, left, right) for _, left, right in rows], args.ticks_per_rev, args.wheel_radius,
                         args.base_width, start)
    out_lines = ["t,x,y,theta"]
    out_lines += [f"{t},{p.x!r},{p.y!r},{p.theta!r}" for (t, _, _), (_, p) in zip(rows, poses, strict=True)]
    text = "\n".join(out_lines) + "\n"
    if args.out:
        args.out.write_text(text)
    else:
        sys.stdout.write(text)
    return 0
