"""Labelled training pictures from the simulator, in the layout `robotctl vision train` reads.

Writes DIR/<colour>_<shape>/NNNN.png with NNNN_depth.png (mm) and NNNN_mask.png (the target's visible
pixels) for every colour and shape of the simulator, from random scenes of the `train` split
(`vision.scenes`: poses, lighting levels and seeds disjoint from the benchmark's).

Run: python -m vision.simdata DIR [--per-label 25] [--seed 1000] [--width 320]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from runtime.camera import CameraModel
from runtime.robot import load_robot
from vision.colour import COLOURS
from vision.scenes import SHAPES, object_label, random_scene, render
from vision.train import save_picture

TRAIN_SEED = 1000  # the benchmark's seeds start at 0 and stay below this
TRAIN_DISTANCE = (0.35, 1.5)


def generate(out: Path, per_label: int = 25, seed: int = TRAIN_SEED, width: int = 320, robot=None,
             colours=COLOURS, shapes=SHAPES, progress=None) -> dict:
    """Render per_label pictures of every colour x shape into `out`; returns a summary."""
    robot = robot or load_robot()
    cam = CameraModel.from_robot(robot.camera, width)
    out = Path(out)
    n = 0
    t0 = time.monotonic()
    total = len(colours) * len(shapes) * per_label
    for ci, colour in enumerate(colours):
        for si, shape in enumerate(shapes):
            rng = np.random.default_rng([seed, ci, si])
            folder = out / object_label(colour, shape)
            for k in range(per_label):
                spec = random_scene(rng, colour, shape, split="train", distance=TRAIN_DISTANCE,
                                    cam_x=float(robot.camera.pose_base.x))
                rgb, depth, mask = render(spec, cam, rng, with_mask=True)
                if mask.sum() < 4:  # the target fell outside the image: draw again next time
                    continue
                save_picture(folder, f"{k:04d}", rgb, depth, mask)
                n += 1
                if progress is not None and n % 100 == 0:
                    progress(n, total, time.monotonic() - t0)
    summary = {"pictures": n, "labels": len(colours) * len(shapes), "per_label": per_label, "seed": seed,
               "width": width, "split": "train", "distance_m": list(TRAIN_DISTANCE)}
    (out / "dataset.json").write_text(json.dumps(summary, indent=1) + "\n")
    return summary


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Render labelled training pictures from the simulator")
    ap.add_argument("out", type=Path)
    ap.add_argument("--per-label", type=int, default=25)
    ap.add_argument("--seed", type=int, default=TRAIN_SEED)
    ap.add_argument("--width", type=int, default=320)
    a = ap.parse_args(argv)

    def progress(n, total, dt):
        print(f"  {n}/{total} pictures, {dt:.0f} s", file=sys.stderr, flush=True)

    s = generate(a.out, a.per_label, a.seed, a.width, progress=progress)
    print(json.dumps(s))
    return 0


if __name__ == "__main__":
    sys.exit(main())
