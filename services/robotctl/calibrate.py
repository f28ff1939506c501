"""`robotctl calibrate camera`: the camera's height, pitch and roll from the floor, into the robot description.

Frames come from the running stack (robot/camera/rgbd, the robot standing still on a flat floor) or from
files (`--depth FILE.png`: 16-bit millimetres, with `--rgb FILE.png` for the sheet check). With `--sheet
W,L --sheet-at X,Y` (metres; a pale rectangle laid on the floor, its centre at X, Y in base_link) the
report's sheet method checks the result. The new z, pitch and roll are written into the robot description
(`--robot`, default deploy/robot.yaml) unless `--dry-run`; yaw, x and y are kept (the floor cannot see them).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from robotctl.connect import add_connect_arg, open_tool_bus


def register(sub) -> None:
    p = sub.add_parser("calibrate", help="calibrate a sensor: camera (height, pitch, roll from the floor)")
    csub = p.add_subparsers(dest="calibrate_verb", metavar="VERB", required=True)
    c = csub.add_parser("camera", help="camera height, pitch and roll from the floor plane (RANSAC), "
                        "checked with a calibration sheet; written into the robot description")
    c.add_argument("--robot", type=Path, default=None, help="robot description to read and update "
                   "(default deploy/robot.yaml)")
    c.add_argument("--frames", type=int, default=5, help="frames to take from robot/camera/rgbd (default 5)")
    c.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for the frames")
    c.add_argument("--depth", type=Path, nargs="*", default=[], metavar="FILE.png",
                   help="16-bit depth PNGs in mm instead of the bus")
    c.add_argument("--rgb", type=Path, default=None, metavar="FILE.png", help="colour image for the sheet (with --depth)")
    c.add_argument("--sheet", default="", metavar="W,L", help="calibration sheet size [m], e.g. 0.21,0.297")
    c.add_argument("--sheet-at", default="", metavar="X,Y", help="the sheet's centre in base_link [m], e.g. 0.7,0")
    c.add_argument("--dry-run", action="store_true", help="print the result, do not write the robot description")
    c.add_argument("--json", action="store_true", help="print the result as one JSON line")
    c.add_argument("--seed", type=int, default=0)
    add_connect_arg(c)
    c.set_defaults(func=cmd_camera)


def _pair(text: str, what: str) -> tuple[float, float] | None:
    if not text:
        return None
    try:
        a, b = (float(v) for v in text.split(","))
    except ValueError:
        raise SystemExit(f"robotctl calibrate camera: {what} must be two numbers A,B, got {text!r}") from None
    return a, b


def _frames_from_bus(args, camera_full):

    from runtime.camera import CameraModel
    from runtime.msgs import sensors
    from vision.convert import FrameError, frame_arrays

    bus = open_tool_bus(args)
    got: list = []
    try:
        bus.subscribe("robot/camera/rgbd", sensors.RgbdFrame, got.append, depth=max(args.frames, 1))
        end = time.monotonic() + args.timeout
        frames = []
        while time.monotonic() < end and len(frames) < args.frames:
            while got:
                try:
                    frames.append(frame_arrays(got.pop(0)))
                except FrameError as e:
                    print(f"robotctl calibrate camera: skipping a frame: {e}", file=sys.stderr)
            time.sleep(0.05)
    finally:
        bus.close()
    if not frames:
        raise SystemExit(f"robotctl calibrate camera: no frames on robot/camera/rgbd within {args.timeout:g} s "
                         "(is the stack running?)")
    h, w = frames[0][1].shape
    cam = CameraModel.from_robot(camera_full, w, h)
    return cam, [f[1] for f in frames if f[1].shape == (h, w)], frames[-1][0]


def cmd_camera(args) -> int:
    import cv2
    import numpy as np

    from runtime.camera import CameraModel
    from runtime.robot import DEFAULT_ROBOT_YAML, RobotDescriptionError, load_robot
    from vision.calibration import CalibrationError, calibrate, write_pose_base

    path = args.robot or DEFAULT_ROBOT_YAML
    try:
        robot = load_robot(path)
    except RobotDescriptionError as e:
        print(f"robotctl calibrate camera: {e}", file=sys.stderr)
        return 2
    sheet, sheet_at = _pair(args.sheet, "--sheet"), _pair(args.sheet_at, "--sheet-at")
    if (sheet is None) != (sheet_at is None):
        print("robotctl calibrate camera: --sheet and --sheet-at go together", file=sys.stderr)
        return 2
    if args.depth:
        depths = []
        for f in args.depth:
            raw = cv2.imread(str(f), cv2.IMREAD_UNCHANGED)
            if raw is None or raw.dtype != np.uint16 or raw.ndim != 2:
                print(f"robotctl calibrate camera: {f}: not a 16-bit depth PNG", file=sys.stderr)
                return 2
            depths.append(raw.astype(np.float32) / 1000.0)
        rgb = None
        if args.rgb is not None:
            bgr = cv2.imread(str(args.rgb), cv2.IMREAD_COLOR)
            if bgr is None:
                print(f"robotctl calibrate camera: {args.rgb}: not an image", file=sys.stderr)
                return 2
            rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        h, w = depths[0].shape
        cam = CameraModel.from_robot(robot.camera, w, h)
    else:
        cam, depths, rgb = _frames_from_bus(args, robot.camera)
    try:
        cal = calibrate(depths, cam, np.random.default_rng(args.seed), rgb, sheet, sheet_at)
    except CalibrationError as e:
        print(f"robotctl calibrate camera: {e}", file=sys.stderr)
        return 1
    out = cal.to_dict()
    out["robot_description"] = str(path)
    out["written"] = not args.dry_run
    if not args.dry_run:
        write_pose_base(Path(path), cal.pose_base)
        load_robot(path)  # still a valid description
    if args.json:
        print(json.dumps(out))
        return 0
    p, q = cal.pose_base, cal.previous
    print(f"floor: {cal.floor.inliers} points over {cal.frames} frames, rms {cal.floor.rms * 1000:.1f} mm")
    print(f"{'':8s} {'was':>10s} {'now':>10s}")
    print(f"{'height':8s} {q.z:10.4f} {p.z:10.4f}  m")
    print(f"{'pitch':8s} {np.degrees(q.pitch):10.3f} {np.degrees(p.pitch):10.3f}  deg")
    print(f"{'roll':8s} {np.degrees(q.roll):10.3f} {np.degrees(p.roll):10.3f}  deg")
    if cal.sheet is not None:
        s = cal.sheet
        if s.found:
            print(f"sheet check: camera at {np.round(s.t_base_camera, 4).tolist()} m (eq. 17): height differs by "
                  f"{s.height_error * 1000:.1f} mm, x-y by {s.xy_error * 1000:.1f} mm from the description; sheet "
                  f"measured {s.size_measured[0]:.3f} x {s.size_measured[1]:.3f} m")
        else:
            print(f"sheet check: {s.message}")
    print(f"written to {path}" if not args.dry_run else "dry run: the robot description is unchanged")
    return 0
