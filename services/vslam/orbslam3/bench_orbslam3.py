"""ORB-SLAM3 on a TUM RGB-D folder, one JSON line per frame (run by `make bench-vslam` in .venv-orbslam3).

Runs with ORB-SLAM3's own virtual environment (pyorbslam3, numpy, OpenCV), never the stack's: it imports
nothing of the stack. Per frame: the rgb.txt stamp, the time from decoded image in to pose out [ms], the
tracking state, the camera pose in ORB-SLAM3's world (when valid), the tracked points, and whether
ORB-SLAM3 reported a loop or map merge on its console while that frame was tracked.

    python bench_orbslam3.py --tum DIR --settings sim_camera_640.yaml --vocab small_voc.txt.gz --out frames.jsonl
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import shutil
import sys
import tempfile
import time


def read_list(path):
    rows = []
    with open(path) as f:
        for line in f:
            line = line.strip()
            if line and not line.startswith("#"):
                rows.append(line.split())
    return rows


def associate(a, b, max_dt=0.02):
    cand = sorted((abs(ta - tb), i, j) for i, (ta, _) in enumerate(a) for j, (tb, _) in enumerate(b)
                  if abs(ta - tb) <= max_dt)
    ua, ub, out = set(), set(), []
    for _, i, j in cand:
        if i not in ua and j not in ub:
            ua.add(i)
            ub.add(j)
            out.append((i, j))
    return sorted(out)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tum", required=True)
    ap.add_argument("--settings", required=True)
    ap.add_argument("--vocab", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    import cv2
    import numpy as np
    import pyorbslam3

    tmp = tempfile.mkdtemp(prefix="orbslam3-")
    voc = os.path.join(tmp, "voc.txt")
    with gzip.open(a.vocab, "rb") as src, open(voc, "wb") as dst:
        shutil.copyfileobj(src, dst)
    rgb = [(float(r[0]), r[1]) for r in read_list(os.path.join(a.tum, "rgb.txt"))]
    dep = [(float(r[0]), r[1]) for r in read_list(os.path.join(a.tum, "depth.txt"))]
    pairs = associate(rgb, dep)
    # ORB-SLAM3 prints its events (loops, merges, new maps) on stdout: send fd 1 to a file we can read
    console = os.path.join(tmp, "console.txt")
    sys.stdout.flush()
    saved = os.dup(1)
    fd = os.open(console, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
    os.dup2(fd, 1)
    slam = pyorbslam3.Slam(voc, a.settings, pyorbslam3.Sensor.RGBD)
    seen = 0
    with open(a.out, "w") as out, open(console, "rb") as con:
        con.seek(0, 2)
        seen = con.tell()
        for i, j in pairs:
            t = rgb[i][0]
            bgr = cv2.imread(os.path.join(a.tum, rgb[i][1]), cv2.IMREAD_COLOR)
            d = cv2.imread(os.path.join(a.tum, dep[j][1]), cv2.IMREAD_UNCHANGED)
            image = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
            depth = d.astype(np.float32)
            t0 = time.perf_counter()
            res = slam.track_rgbd(image, depth, t)
            ms = (time.perf_counter() - t0) * 1000.0
            con.seek(seen)
            text = con.read().decode(errors="replace")
            seen = con.tell()
            event = ""
            low = text.lower()
            if "loop detected" in low or "loop closed" in low:
                event = "loop"
            elif "merge detected" in low:
                event = "merge"
            elif "creation of new map" in low:
                event = "new_map"
            pose = np.asarray(res.pose_wc, float).reshape(4, 4) if res.pose_valid else None
            out.write(json.dumps({"t": t, "ms": round(ms, 3), "state": str(res.state).split(".")[-1],
                                  "valid": bool(res.pose_valid), "tracked": int(res.num_tracked_points),
                                  "pose_wc": pose[:3].ravel().tolist() if pose is not None else None,
                                  "event": event, "console": text.strip()[-300:] if event else ""}) + "\n")
    slam.shutdown()
    os.dup2(saved, 1)
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
