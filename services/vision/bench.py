"""Benchmark of the recognizer on simulator frames (make bench-vision).

Frames rendered by the simulator (`vision.scenes`, the `test` split: seeds, poses and lighting disjoint from
the training pictures of `vision.simdata`) of every colour and shape, at random robot poses with the target
0.35 to 1.0 m from the camera (and 1.0 to 1.5 m, reported apart), random headings and bearings, partial
views cut by the image border, clutter (other objects beside and behind, walls behind), on the yellow and
on the grey floor, under random lighting. Each frame runs through the whole recognizer (`Recognizer.process`:
checks, floor fit, colour, candidates, shape, MAP) at 320x240.

The target counts as recognised when a detection lies within `match_radius` of its true centre on the floor
and has the target's colour, shape and hollow flag; a frame with no detection there counts as wrong (for
the label and for hollow). Position error: distance on the floor between the matched detection and the
truth. Time per frame: wall clock and process CPU time (the machine may be shared).

Prints tables (per band, per floor, per shape, colour and shape confusion), then as the very last line one
JSON object with `accuracy`, `hollow_accuracy`, `position_error_m_median`, `frame_ms_median` (the 0.35-1.0 m
band) and the rest, with the parameters.

Run: python -m vision.bench [--per-label 10] [--far-per-label 4] [--seed 0] [--model FILE]
"""

from __future__ import annotations

from runtime.threads import single_threaded_math

single_threaded_math()  # before numpy loads

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import os  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from runtime.camera import CameraModel  # noqa: E402
from runtime.robot import load_robot  # noqa: E402
from vision.colour import COLOURS  # noqa: E402
from vision.core import Frame, Recognizer  # noqa: E402
from vision.scenes import SHAPES, random_scene, render  # noqa: E402
from vision.train import DEFAULT_MODEL, load_model  # noqa: E402

NEAR = (0.35, 1.0)
FAR = (1.0, 1.5)


def base_of(pose: tuple[float, float, float], x: float, y: float) -> np.ndarray:
    """World (x, y) in the base frame of the robot at `pose`."""
    bx, by, th = pose
    c, s = math.cos(th), math.sin(th)
    dx, dy = x - bx, y - by
    return np.array([c * dx + s * dy, -s * dx + c * dy])


def run(per_label: int, far_per_label: int, seed: int, model_path: Path, width: int = 320,
        match_radius: float = 0.1, progress=None) -> tuple[list[dict], dict]:
    robot = load_robot()
    cam = CameraModel.from_robot(robot.camera, width)
    model = load_model(model_path)
    rec = Recognizer(model, rng=np.random.default_rng(seed))
    rows = []
    total = len(COLOURS) * len(SHAPES) * (per_label + far_per_label)
    t_start = time.monotonic()
    for ci, colour in enumerate(COLOURS):
        for si, shape in enumerate(SHAPES):
            for band, n, dist in (("near", per_label, NEAR), ("far", far_per_label, FAR)):
                rng = np.random.default_rng([seed, ci, si, 0 if band == "near" else 1])
                for k in range(n):
                    floor = "floor_yellow" if (k + si + ci) % 2 == 0 else "floor_grey"
                    spec = random_scene(rng, colour, shape, split="test", distance=dist, floor=floor,
                                        cam_x=float(robot.camera.pose_base.x))
                    rgb, depth, _ = render(spec, cam, rng)
                    frame = Frame(rgb, depth, cam)
                    c0, w0 = time.process_time(), time.perf_counter()
                    res = rec.process(frame)
                    w1, c1 = time.perf_counter(), time.process_time()
                    truth = base_of(spec.pose, spec.target.x, spec.target.y)
                    others = [base_of(spec.pose, o.x, o.y) for o in spec.world.objects[1:]]
                    best, best_d = None, match_radius
                    fp = 0
                    for d in res.detections:
                        e = float(np.hypot(*(d.position_base[:2] - truth)))
                        if e < best_d:
                            best, best_d = d, e
                        if e >= match_radius and all(np.hypot(*(d.position_base[:2] - o)) >= match_radius
                                                     for o in others):
                            fp += 1
                    row = {"colour": colour, "shape": shape, "band": band, "floor": floor, "partial": spec.partial,
                           "distance": spec.distance, "ambient": spec.ambient, "status": res.status,
                           "frame_ms": (w1 - w0) * 1e3, "frame_cpu_ms": (c1 - c0) * 1e3, "false_positives": fp,
                           "detected": best is not None}
                    if best is not None:
                        row.update({"pred_colour": best.colour, "pred_shape": best.shape, "pred_hollow": best.hollow,
                                    "position_error_m": best_d, "probability": best.probability})
                    else:
                        row.update({"pred_colour": "none", "pred_shape": "none", "pred_hollow": None})
                    row["correct"] = best is not None and best.colour == colour and best.shape == shape
                    row["hollow_correct"] = best is not None and best.hollow == shape.startswith("hollow_")
                    rows.append(row)
                    if progress is not None and len(rows) % 100 == 0:
                        progress(len(rows), total, time.monotonic() - t_start)
    params = {"per_label": per_label, "far_per_label": far_per_label, "seed": seed, "width": width,
              "height": cam.height, "model": str(model_path), "match_radius_m": match_radius,
              "near_m": list(NEAR), "far_m": list(FAR), "split": "test", "partial_prob": 0.15, "clutter_max": 3,
              "colours": len(COLOURS), "shapes": list(SHAPES), "threads": 1, "opencv": cv2.__version__,
              "load_average_1min": round(os.getloadavg()[0], 2)}
    return rows, params


def _frac(rows, key) -> float:
    return float(np.mean([bool(r[key]) for r in rows])) if rows else float("nan")


def _median(rows, key, q=50) -> float:
    v = [r[key] for r in rows if r.get(key) is not None]
    return float(np.percentile(v, q)) if v else float("nan")


def summarise(rows: list[dict], params: dict) -> dict:
    near = [r for r in rows if r["band"] == "near"]
    far = [r for r in rows if r["band"] == "far"]
    out = {
        "accuracy": _frac(near, "correct"),
        "hollow_accuracy": _frac(near, "hollow_correct"),
        "position_error_m_median": _median(near, "position_error_m"),
        "frame_ms_median": _median(near, "frame_ms"),
        "position_error_m_p95": _median(near, "position_error_m", 95),
        "frame_ms_p95": _median(near, "frame_ms", 95),
        "frame_cpu_ms_median": _median(near, "frame_cpu_ms"),
        "detection_rate": _frac(near, "detected"),
        "colour_accuracy": float(np.mean([r["pred_colour"] == r["colour"] for r in near])) if near else float("nan"),
        "shape_accuracy": float(np.mean([r["pred_shape"] == r["shape"] for r in near])) if near else float("nan"),
        "false_positives_per_frame": float(np.mean([r["false_positives"] for r in near])) if near else float("nan"),
        "accuracy_far": _frac(far, "correct"),
        "hollow_accuracy_far": _frac(far, "hollow_correct"),
        "position_error_m_median_far": _median(far, "position_error_m"),
        "frame_ms_median_far": _median(far, "frame_ms"),
        "accuracy_yellow_on_yellow": _frac([r for r in near if r["colour"] == "yellow" and r["floor"] == "floor_yellow"],
                                           "correct"),
        "accuracy_grey_floor": _frac([r for r in near if r["floor"] == "floor_grey"], "correct"),
        "accuracy_yellow_floor": _frac([r for r in near if r["floor"] == "floor_yellow"], "correct"),
        "accuracy_partial": _frac([r for r in near if r["partial"]], "correct"),
        "accuracy_whole": _frac([r for r in near if not r["partial"]], "correct"),
        "frames": len(rows), "frames_near": len(near), "frames_far": len(far),
    }
    out["shape_confusion"] = _confusion(near, "shape", "pred_shape", list(SHAPES))
    out["colour_confusion"] = _confusion(near, "colour", "pred_colour", list(COLOURS))
    out["params"] = params
    return out


def _confusion(rows, truth_key, pred_key, names) -> dict[str, dict[str, int]]:
    out: dict[str, dict[str, int]] = {}
    for r in rows:
        row = out.setdefault(r[truth_key], {})
        row[r[pred_key]] = row.get(r[pred_key], 0) + 1
    return {n: out.get(n, {}) for n in names}


def print_tables(rows: list[dict], s: dict) -> None:
    print(f"{'band':6s} {'floor':13s} {'frames':>6s} {'correct':>8s} {'hollow':>7s} {'detected':>9s} "
          f"{'pos med cm':>10s} {'pos p95 cm':>10s} {'ms med':>7s} {'cpu ms':>7s}")
    for band in ("near", "far"):
        for floor in ("floor_yellow", "floor_grey", "all"):
            sel = [r for r in rows if r["band"] == band and (floor == "all" or r["floor"] == floor)]
            if not sel:
                continue
            print(f"{band:6s} {floor:13s} {len(sel):6d} {_frac(sel, 'correct'):8.3f} {_frac(sel, 'hollow_correct'):7.3f} "
                  f"{_frac(sel, 'detected'):9.3f} {100 * _median(sel, 'position_error_m'):10.2f} "
                  f"{100 * _median(sel, 'position_error_m', 95):10.2f} {_median(sel, 'frame_ms'):7.2f} "
                  f"{_median(sel, 'frame_cpu_ms'):7.2f}")
    near = [r for r in rows if r["band"] == "near"]
    print("\nper shape (0.35-1.0 m): correct label / shape right / detected")
    for sh_ in SHAPES:
        sel = [r for r in near if r["shape"] == sh_]
        print(f"  {sh_:16s} {_frac(sel, 'correct'):6.3f} {np.mean([r['pred_shape'] == sh_ for r in sel]):6.3f} "
              f"{_frac(sel, 'detected'):6.3f}")
    print("\nper colour (0.35-1.0 m): correct label / colour right")
    for c in COLOURS:
        sel = [r for r in near if r["colour"] == c]
        print(f"  {c:12s} {_frac(sel, 'correct'):6.3f} {np.mean([r['pred_colour'] == c for r in sel]):6.3f}")
    names = list(SHAPES) + ["none"]
    short = {n: n.replace("hollow_", "h.")[:8] for n in names}
    print("\nshape confusion (rows truth, columns predicted), 0.35-1.0 m")
    print(" " * 17 + " ".join(f"{short[n]:>8s}" for n in names))
    for t in SHAPES:
        r = s["shape_confusion"].get(t, {})
        print(f"  {t:15s}" + " ".join(f"{r.get(n, 0):8d}" for n in names))
    cn = list(COLOURS) + ["none"]
    print("\ncolour confusion (rows truth, columns predicted), 0.35-1.0 m")
    print(" " * 15 + " ".join(f"{n[:7]:>7s}" for n in cn))
    for t in COLOURS:
        r = s["colour_confusion"].get(t, {})
        print(f"  {t:12s} " + " ".join(f"{r.get(n, 0):7d}" for n in cn))
    print(f"\nyellow objects on the yellow floor: {s['accuracy_yellow_on_yellow']:.3f} correct; partial views "
          f"{s['accuracy_partial']:.3f}, whole {s['accuracy_whole']:.3f}; false positives per frame "
          f"{s['false_positives_per_frame']:.3f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Recognizer accuracy, position error and time per frame on simulator frames")
    ap.add_argument("--per-label", type=int, default=10, help="frames per colour and shape at 0.35-1.0 m")
    ap.add_argument("--far-per-label", type=int, default=4, help="frames per colour and shape at 1.0-1.5 m")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--model", type=Path, default=DEFAULT_MODEL)
    ap.add_argument("--rows", type=Path, default=None, help="also write every frame's result as JSON lines")
    a = ap.parse_args(argv)
    cv2.setNumThreads(1)

    def progress(n, total, dt):
        print(f"  {n}/{total} frames, {dt:.0f} s", file=sys.stderr, flush=True)

    rows, params = run(a.per_label, a.far_per_label, a.seed, a.model, progress=progress)
    s = summarise(rows, params)
    print_tables(rows, s)
    if a.rows:
        a.rows.write_text("".join(json.dumps(r) + "\n" for r in rows))
    out = {k: (round(v, 4) if isinstance(v, float) else v) for k, v in s.items()}
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
