"""`robotctl vslam run --tum DIR` (offline VSLAM on a TUM RGB-D folder) and `robotctl vslam save DIR`."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from robotctl.connect import add_connect_arg, open_tool_bus
from runtime.bus import Role


def register(sub) -> None:
    p = sub.add_parser("vslam", help="offline VSLAM on a TUM RGB-D folder; save the running service's map")
    vsub = p.add_subparsers(dest="vslam_verb", metavar="VERB", required=True)
    r = vsub.add_parser("run", help="track a TUM RGB-D folder; the estimate in TUM format, last line JSON")
    r.add_argument("--tum", type=Path, required=True, metavar="DIR", help="folder with rgb.txt, depth.txt, rgb/, depth/")
    r.add_argument("--fx", type=float, default=525.0)
    r.add_argument("--fy", type=float, default=525.0)
    r.add_argument("--cx", type=float, default=319.5)
    r.add_argument("--cy", type=float, default=239.5)
    r.add_argument("--depth-scale", type=float, default=5000.0, help="depth units per metre (TUM: 5000)")
    r.add_argument("--depth-min", type=float, default=0.35, help="valid depth from [m]")
    r.add_argument("--depth-max", type=float, default=4.5, help="valid depth up to [m]")
    r.add_argument("--features", type=int, default=1000, help="ORB features per frame")
    r.add_argument("--out", type=Path, default=None, help="estimate file (default DIR/estimate.txt)")
    r.add_argument("--quiet", action="store_true", help="no progress on stderr")
    r.set_defaults(func=cmd_run)
    s = vsub.add_parser("save", help="ask the running VSLAM service to save its map into DIR (ROBOT_LOAD_MAP reads it)")
    s.add_argument("dir", help="folder on the VSLAM service's machine")
    s.add_argument("--timeout", type=float, default=30.0)
    add_connect_arg(s)
    s.set_defaults(func=cmd_save)


def cmd_run(args) -> int:
    import cv2
    import numpy as np

    from runtime.camera import CameraModel
    from vslam.config import VslamConfig
    from vslam.tum_run import TumFolder, ate, run_sequence, write_estimate

    try:
        folder = TumFolder.read(args.tum)
    except (FileNotFoundError, ValueError, IndexError) as e:
        print(f"robotctl vslam run: {e}", file=sys.stderr)
        return 2
    if not folder.frames:
        print(f"robotctl vslam run: no colour and depth images within 0.02 s of each other in {args.tum}",
              file=sys.stderr)
        return 2
    if args.depth_scale <= 0 or not math.isfinite(args.depth_scale):
        print("robotctl vslam run: --depth-scale must be > 0", file=sys.stderr)
        return 2
    first = cv2.imread(str(folder.frames[0][1]), cv2.IMREAD_UNCHANGED)
    if first is None:
        print(f"robotctl vslam run: cannot read {folder.frames[0][1]}", file=sys.stderr)
        return 2
    h, w = first.shape[:2]
    try:
        cam = CameraModel(args.fx, args.fy, args.cx, args.cy, w, h, depth_min=args.depth_min, depth_max=args.depth_max)
        cfg = VslamConfig(n_features=args.features, depth_min=args.depth_min, depth_max=args.depth_max)
    except ValueError as e:
        print(f"robotctl vslam run: {e}", file=sys.stderr)
        return 2
    if not (0 <= args.cx < w and 0 <= args.cy < h):
        print(f"robotctl vslam run: warning: the principal point ({args.cx}, {args.cy}) lies outside the "
              f"{w}x{h} images: are the intrinsics for this image size?", file=sys.stderr)

    def progress(i, n, res) -> None:
        if not args.quiet and (i % 100 == 0 or i == n - 1):
            print(f"frame {i + 1}/{n}: {res.state.name} {res.associated} associated, {res.keyframes} keyframes, "
                  f"{res.map_points} map points", file=sys.stderr)

    summary, tracker = run_sequence(folder, cam, cfg, args.depth_scale, progress)
    out = args.out or (args.tum / "estimate.txt")
    write_estimate(out, summary.estimate, summary.estimate_stamps)
    result = {"frames": summary.frames, "tracked_fraction": round(summary.tracked_fraction, 4),
              "track_ms_median": round(float(np.median(summary.track_ms)), 2) if summary.track_ms else None,
              "track_ms_p95": round(float(np.percentile(summary.track_ms, 95)), 2) if summary.track_ms else None,
              "frames_lost": len(summary.lost_stamps), "keyframes": len(tracker.map.keyframes),
              "map_points": tracker.map.n_points(), "estimate": str(out),
              "width": w, "height": h, "fx": args.fx, "fy": args.fy, "cx": args.cx, "cy": args.cy,
              "depth_scale": args.depth_scale, "features": args.features,
              "counters": {k: int(v) for k, v in sorted(tracker.counters.items())}}
    if folder.groundtruth is not None:
        e, n = ate(summary.estimate, folder.groundtruth)
        result["ate_rmse_m"] = round(e, 4) if math.isfinite(e) else None
        result["ate_frames"] = n
    print(json.dumps(result))
    return 0


def cmd_save(args) -> int:
    from runtime.bus import QueryError
    from runtime.msgs import slam

    bus = open_tool_bus(args, Role.TOOL)
    try:
        reply = bus.query("robot/vslam/save", slam.SaveMapRequest(path=str(args.dir)), slam.SaveMapReply,
                          timeout=args.timeout)
    except QueryError as e:
        print(f"robotctl vslam save: {e} (is the vslam service running?)", file=sys.stderr)
        return 1
    finally:
        bus.close()
    if not reply.ok:
        print(f"robotctl vslam save: {reply.message}", file=sys.stderr)
        return 1
    print(f"saved map {reply.map_id} ({reply.keyframes} keyframes, {reply.map_points} map points) to {reply.path}")
    print(f"continue in it: ROBOT_LOAD_MAP={reply.path}")
    return 0
