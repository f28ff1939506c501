"""`robotctl vision train DIR` (the vision model from labelled pictures) and `robotctl vision debug OUT.png`."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from robotctl.connect import add_connect_arg, open_tool_bus

# vision.train.DEFAULT_MODEL, without importing OpenCV for every robotctl verb
DEFAULT_MODEL = Path(__file__).resolve().parents[1] / "vision" / "models" / "sim.json"


def register(sub) -> None:
    p = sub.add_parser("vision", help="the vision recognizer: train its model, fetch its debug image")
    vsub = p.add_subparsers(dest="vision_verb", metavar="VERB", required=True)
    t = vsub.add_parser("train", help="train the colour and shape model from DIR/<colour>_<shape>/NAME.png "
                        "(+ NAME_depth.png, NAME_mask.png)")
    t.add_argument("dir", type=Path, help="a folder per label: red_cube, orange_hollow_star, ... (or a colour)")
    t.add_argument("--out", type=Path, default=DEFAULT_MODEL, help=f"model file to write (default {DEFAULT_MODEL})")
    t.add_argument("--robot", type=Path, default=None, help="robot description of the camera (default deploy/robot.yaml)")
    t.add_argument("--holdout", type=float, default=0.2, help="share of pictures held out to report accuracy")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--json", action="store_true", help="print the training report as JSON")
    t.set_defaults(func=cmd_train)
    d = vsub.add_parser("debug", help="save the vision service's last frame with outlines and labels")
    d.add_argument("out", type=Path, help="PNG file to write")
    d.add_argument("--timeout", type=float, default=3.0)
    add_connect_arg(d)
    d.set_defaults(func=cmd_debug)


def cmd_train(args) -> int:
    from runtime.camera import CameraModel
    from runtime.robot import RobotDescriptionError, load_robot
    from vision.train import TrainingError, load_pictures, save_model, train

    try:
        robot = load_robot(args.robot)
    except RobotDescriptionError as e:
        print(f"robotctl vision train: {e}", file=sys.stderr)
        return 2
    if not 0 <= args.holdout < 1:
        print("robotctl vision train: --holdout must be in [0, 1)", file=sys.stderr)
        return 2
    try:
        pictures = load_pictures(args.dir)
        print(f"{len(pictures)} pictures in {len({p.label for p in pictures})} labels", file=sys.stderr)

        def progress(i, n):
            print(f"  measured {i}/{n}", file=sys.stderr, flush=True)

        model, report = train(pictures, CameraModel.from_robot(robot.camera), holdout=args.holdout, seed=args.seed,
                              progress=progress)
    except TrainingError as e:
        print(f"robotctl vision train: {e}", file=sys.stderr)
        return 2
    model.meta["trained_from"] = str(args.dir)
    save_model(model, args.out)
    rep = report.to_dict()
    rep["out"] = str(args.out)
    if args.json:
        print(json.dumps(rep))
    else:
        print(f"colours: {', '.join(f'{c} ({n} px)' for c, n in rep['colour_pixels'].items())}")
        print(f"shapes: {', '.join(f'{s} ({n})' for s, n in rep['shape_samples'].items())}")
        print(f"pictures without a matching candidate: {rep['unmatched']}")
        print(f"held-out shape accuracy {rep['shape_accuracy_holdout']}, label accuracy {rep['label_accuracy_holdout']}")
        print(f"model written to {args.out}")
    return 0


def cmd_debug(args) -> int:
    import cv2
    import numpy as np

    from runtime.bus import QueryError
    from runtime.msgs import vision

    bus = open_tool_bus(args)
    try:
        rep = bus.query("robot/vision/debug", vision.DebugImageRequest(), vision.DebugImage, timeout=args.timeout)
    except QueryError as e:
        print(f"robotctl vision debug: {e} (is the vision service running?)", file=sys.stderr)
        return 1
    finally:
        bus.close()
    if not rep.ok:
        print(f"robotctl vision debug: {rep.message}", file=sys.stderr)
        return 1
    img = np.frombuffer(rep.image.data, np.uint8).reshape(rep.image.height, rep.image.width, 3)
    cv2.imwrite(str(args.out), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    print(f"frame {rep.frame_seq} written to {args.out}")
    return 0
