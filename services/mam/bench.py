"""Benchmark of the MAM: poses per second on a synthetic room map, as RRT* edge checking would query it.

Run: PYTHONPATH=services:proto/python python -m mam.bench [--poses 2000] [--sizes 1000,10000,50000]
Prints a table, then as its very last line one JSON object (the project's benchmark convention).

What is timed: `MapPointAssociationModel.predict(poses)` for a batch of random free poses, on one
core (the serial kernel; numba's threads are not used unless --parallel, reported apart). The map
preparation (clustering, once per map version) is timed and reported separately; numba's compile
time is never inside a figure: it is measured cold in a subprocess with an empty cache directory,
and the first call of this process (cache load) is reported too. Nothing is cached across poses.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROBOT_YAML = Path(__file__).resolve().parents[2] / "deploy" / "robot.yaml"

_COLD_COMPILE = """
import time, numpy as np
t0 = time.perf_counter()
import mam
from mam import synthetic
rng = np.random.default_rng(0)
grid = synthetic.wall_grid(0.05)
pts = synthetic.room_map(200, rng, grid)
cam = mam.camera_from_robot_yaml({robot!r})
m = mam.MapPointAssociationModel(pts, cam, mam.MamConfig(occlusion=True), grid)
poses = synthetic.free_poses(grid, 2, rng)
t1 = time.perf_counter()
m.predict(poses)
print(time.perf_counter() - t1)
"""


def cold_compile_seconds(robot: Path) -> float:
    """Seconds of the first predict() in a fresh interpreter with an empty numba cache (pure compile)."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, NUMBA_NUM_THREADS="1")
        src = Path(__file__).resolve().parents[1]
        env["PYTHONPATH"] = os.pathsep.join([str(src), str(src.parent / "proto" / "python"), env.get("PYTHONPATH", "")])
        out = subprocess.run(
            [sys.executable, "-c", _COLD_COMPILE.format(robot=str(robot))],
            env=env,
            capture_output=True,
            text=True,
            check=True,
        )
        return float(out.stdout.strip().splitlines()[-1])


def time_predict(model, poses: np.ndarray, repeats: int, parallel: bool = False) -> list[float]:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        model.predict(poses, parallel=parallel)
        times.append(time.perf_counter() - t0)
    return times


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mam.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=2000, help="poses per batch (RRT* edge checks)")
    ap.add_argument("--sizes", default="1000,10000,50000", help="map sizes (points), comma separated")
    ap.add_argument("--resolution", type=float, default=0.05, help="grid resolution [m]")
    ap.add_argument("--repeats", type=int, default=7, help="timed batches per case (median reported)")
    ap.add_argument(
        "--check-poses", type=int, default=20, help="poses checked against the brute-force reference per case"
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--robot", type=Path, default=ROBOT_YAML, help="robot description YAML")
    ap.add_argument("--parallel", action="store_true", help="also time the multi-threaded kernel (reported apart)")
    ap.add_argument("--no-cold-compile", action="store_true", help="skip the cold-compile subprocess")
    args = ap.parse_args(argv)

    import numba

    import mam
    from mam import synthetic
    from mam.reference import predict_reference

    sizes = [int(s) for s in args.sizes.split(",") if s]
    camera = mam.camera_from_robot_yaml(args.robot)
    grid = synthetic.wall_grid(args.resolution)
    rng = np.random.default_rng(args.seed)
    poses = synthetic.free_poses(grid, args.poses, rng)
    cfg = mam.MamConfig()

    compile_s = None if args.no_cold_compile else cold_compile_seconds(args.robot)
    t0 = time.perf_counter()
    warm = synthetic.room_map(100, np.random.default_rng(1), grid)
    for occ in (False, True):
        mam.MapPointAssociationModel(warm, camera, mam.MamConfig(occlusion=occ), grid).predict(poses[:2])
    first_call_s = time.perf_counter() - t0

    rows = []
    all_equal = True
    checked = 0
    for n in sizes:
        points = synthetic.room_map(n, np.random.default_rng(args.seed + n), grid)
        for occ in (False, True):
            config = mam.MamConfig(occlusion=occ)
            t = time.perf_counter()
            model = mam.MapPointAssociationModel(points, camera, config, grid)
            prep_s = time.perf_counter() - t
            counts = model.predict(poses)
            times = time_predict(model, poses, args.repeats)
            sample = poses[: args.check_poses]
            t = time.perf_counter()
            ref = predict_reference(points, camera, sample, config, grid)
            ref_s = time.perf_counter() - t
            equal = bool(np.array_equal(ref, counts[: len(sample)]))
            all_equal &= equal
            checked += len(sample)
            row = dict(
                points=n,
                occlusion=occ,
                poses_per_s=len(poses) / statistics.median(times),
                poses_per_s_best=len(poses) / min(times),
                prep_s=prep_s,
                clusters=model.n_clusters,
                count_median=float(np.median(counts)),
                count_p95=float(np.percentile(counts, 95)),
                fraction_ge_60=float(np.mean(counts >= 60)),
                reference_poses_per_s=len(sample) / ref_s if ref_s > 0 else math.inf,
                reference_equal=equal,
            )
            if n == 10000 and not occ:
                # The paper's code loops over every point for every state: the same kernel without
                # pruning (one cluster per viewing-direction bin) shows what the clusters buy.
                brute = mam.MapPointAssociationModel(points, camera, config, grid, cluster_size=1e6, group_size=1e6)
                assert np.array_equal(brute.predict(poses), counts)
                row["bruteforce_poses_per_s"] = len(poses) / statistics.median(time_predict(brute, poses, 3))
            if args.parallel and n == 10000:
                model.predict(poses[:2], parallel=True)
                row["parallel_poses_per_s"] = len(poses) / statistics.median(
                    time_predict(model, poses, args.repeats, True)
                )
            rows.append(row)

    print(
        f"MAM benchmark: {len(poses)} random free poses per batch, grid {args.resolution} m, alpha_max 30 deg, "
        f"scale [{cfg.scale_near} d_min, {cfg.scale_far} d_max], occlusion margin {cfg.occlusion_margin} m, one core"
    )
    print(
        f"numba {numba.__version__}: cold compile {compile_s if compile_s is None else round(compile_s, 2)} s "
        f"(not in any figure), first calls this process {first_call_s:.2f} s (cache load or compile)"
    )
    hdr = f"{'points':>7} {'occl':>5} {'poses/s':>10} {'best':>10} {'prep ms':>8} {'clusters':>8} {'count p50':>9} {'p95':>6} {'>=60':>6} {'ref poses/s':>11} {'equal':>5}"
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        print(
            f"{r['points']:>7} {'yes' if r['occlusion'] else 'no':>5} {r['poses_per_s']:>10.0f} {r['poses_per_s_best']:>10.0f} "
            f"{1e3 * r['prep_s']:>8.1f} {r['clusters']:>8} {r['count_median']:>9.0f} {r['count_p95']:>6.0f} "
            f"{r['fraction_ge_60']:>6.2f} {r['reference_poses_per_s']:>11.1f} {str(r['reference_equal']):>5}"
        )
    head = {(r["points"], r["occlusion"]): r for r in rows}
    extra = head.get((10000, False), {})
    if "bruteforce_poses_per_s" in extra:
        print(
            f"same kernel without cluster pruning (every point at every pose), 10000 points: {extra['bruteforce_poses_per_s']:.0f} poses/s"
        )
    for occ in (False, True):
        r = head.get((10000, occ), {})
        if "parallel_poses_per_s" in r:
            print(
                f"parallel kernel ({numba.get_num_threads()} threads), 10000 points, occlusion {occ}: {r['parallel_poses_per_s']:.0f} poses/s"
            )

    def fig(n, occ, key="poses_per_s"):
        r = head.get((n, occ))
        return None if r is None or key not in r else round(r[key], 1)

    summary = {
        "mam_poses_per_s": fig(10000, False),
        "mam_poses_per_s_occlusion": fig(10000, True),
        "mam_poses_per_s_bruteforce": fig(10000, False, "bruteforce_poses_per_s"),
        "by_points": {
            str(r["points"]) + ("_occlusion" if r["occlusion"] else ""): round(r["poses_per_s"], 1) for r in rows
        },
        "prep_s_median": round(statistics.median(r["prep_s"] for r in rows), 4),
        "count_median": head.get((10000, False), {}).get("count_median"),
        "count_p95": head.get((10000, False), {}).get("count_p95"),
        "count_occlusion_median": head.get((10000, True), {}).get("count_median"),
        "points": 10000,
        "sizes": sizes,
        "poses": len(poses),
        "grid_resolution": args.resolution,
        "alpha_max_deg": round(math.degrees(cfg.alpha_max), 6),
        "scale_near": cfg.scale_near,
        "scale_far": cfg.scale_far,
        "occlusion_margin": cfg.occlusion_margin,
        "repeats": args.repeats,
        "seed": args.seed,
        "numba": True,
        "numba_version": numba.__version__,
        "threads": 1,
        "numba_compile_s": None if compile_s is None else round(compile_s, 3),
        "numba_first_call_s": round(first_call_s, 3),
        "reference_check_poses": checked,
        "reference_check_equal": all_equal,
    }
    if args.parallel:
        summary["mam_poses_per_s_parallel"] = fig(10000, False, "parallel_poses_per_s")
        summary["mam_poses_per_s_occlusion_parallel"] = fig(10000, True, "parallel_poses_per_s")
        summary["parallel_threads"] = numba.get_num_threads()
    print(json.dumps(summary))
    return 0 if all_equal else 1


if __name__ == "__main__":
    raise SystemExit(main())
