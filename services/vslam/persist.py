"""Save and load a map (keyframes and map points) as a folder: `map.npz` plus `map.json`.

The same map id comes back, so a restarted service relocalises into the map it had and its
consumers keep their map-point ids.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from vslam.features import Features
from vslam.map import KeyFrame, Map

FORMAT = "robotstack-vslam-map/1"


def save_map(m: Map, path: str | Path, camera: dict | None = None) -> Path:
    out = Path(path)
    out.mkdir(parents=True, exist_ok=True)
    n = m.n
    kf_ids = sorted(m.keyframes)
    arrays: dict[str, np.ndarray] = {
        name: getattr(m, name)[:n] for name in ("pos", "desc", "normal", "dmin", "dmax", "level", "n_visible",
                                                 "n_found", "vis_decay", "found_decay", "n_obs_w", "bad", "ref_kf",
                                                 "first_kf")
    }
    ob = [(pid, kf, kp) for pid in range(n) for kf, kp in m.obs[pid].items()]
    arrays["obs"] = np.array(ob, np.int64).reshape(-1, 3)
    arrays["kf_ids"] = np.array(kf_ids, np.int64)
    arrays["kf_stamp"] = np.array([m.keyframes[k].stamp for k in kf_ids], np.float64)
    arrays["kf_T_cw"] = np.array([m.keyframes[k].T_cw for k in kf_ids]).reshape(-1, 4, 4)
    arrays["kf_odom"] = np.array([m.keyframes[k].odom or (np.nan,) * 3 for k in kf_ids], np.float64).reshape(-1, 3)
    sizes = np.array([len(m.keyframes[k].feats) for k in kf_ids], np.int64)
    arrays["kf_sizes"] = sizes
    def cat(name, shape, dt):
        return (np.concatenate([getattr(m.keyframes[k].feats, name) for k in kf_ids])
               if kf_ids else np.zeros(shape, dt))
    arrays["kf_uv"] = cat("uv", (0, 2), np.float64)
    arrays["kf_octave"] = cat("octave", (0,), np.int64)
    arrays["kf_angle"] = cat("angle", (0,), np.float64)
    arrays["kf_desc"] = cat("desc", (0, 32), np.uint8)
    arrays["kf_depth"] = cat("depth", (0,), np.float64)
    arrays["kf_points"] = (np.concatenate([m.keyframes[k].points for k in kf_ids]) if kf_ids else np.zeros(0, np.int64))
    np.savez_compressed(out / "map.npz", **arrays)
    meta = {"format": FORMAT, "map_id": m.map_id, "n_levels": m.n_levels, "scale_factor": m.scale_factor,
            "keyframes": len(kf_ids), "map_points": m.n_points(), "next_kf_id": m.next_kf_id,
            "covis": {str(k): {str(a): b for a, b in m.keyframes[k].covis.items()} for k in kf_ids},
            "camera": camera or {}}
    (out / "map.json").write_text(json.dumps(meta, indent=1) + "\n")
    return out


def load_map(path: str | Path, grid: tuple[float, int, int] | None = None) -> tuple[Map, dict]:
    """The map saved in folder `path` and its metadata. grid = (cell px, ncols, nrows) of the
    keyframes' feature grids (the tracker's search grid; default from the saved image size)."""
    p = Path(path)
    if not (p / "map.json").is_file() or not (p / "map.npz").is_file():
        raise FileNotFoundError(f"{p} has no saved map (map.json and map.npz)")
    meta = json.loads((p / "map.json").read_text())
    if meta.get("format") != FORMAT:
        raise ValueError(f"{p / 'map.json'}: unknown format {meta.get('format')!r}, expected {FORMAT}")
    a = np.load(p / "map.npz")
    m = Map(int(meta["n_levels"]), float(meta["scale_factor"]), meta["map_id"], capacity=max(4096, len(a["pos"])))
    n = len(a["pos"])
    m.n = n
    for name in ("pos", "desc", "normal", "dmin", "dmax", "level", "n_visible", "n_found", "n_obs_w", "bad",
                 "ref_kf", "first_kf"):
        getattr(m, name)[:n] = a[name]
    # maps saved before the forgotten counts existed: start them at the cumulative counts
    m.vis_decay[:n] = a["vis_decay"] if "vis_decay" in a.files else a["n_visible"]
    m.found_decay[:n] = a["found_decay"] if "found_decay" in a.files else a["n_found"]
    m.obs = [{} for _ in range(n)]
    for pid, kf, kp in a["obs"].tolist():
        m.obs[pid][kf] = kp
    cell, ncols, nrows = grid or (16.0, 0, 0)
    off = 0
    for i, kid in enumerate(a["kf_ids"].tolist()):
        k = int(a["kf_sizes"][i])
        sl = slice(off, off + k)
        off += k
        uv = a["kf_uv"][sl]
        feats = _features(uv, a["kf_octave"][sl], a["kf_angle"][sl], a["kf_desc"][sl], a["kf_depth"][sl], cell,
                          ncols, nrows)
        odom = a["kf_odom"][i]
        kf = KeyFrame(kid, float(a["kf_stamp"][i]), a["kf_T_cw"][i].copy(), feats, a["kf_points"][sl].copy(),
                      None if np.isnan(odom).any() else tuple(float(v) for v in odom))
        kf.covis = {int(x): int(w) for x, w in meta.get("covis", {}).get(str(kid), {}).items()}
        m.keyframes[kid] = kf
    m.next_kf_id = int(meta.get("next_kf_id", max(m.keyframes, default=-1) + 1))
    m.changed = set(m.good.tolist())
    return m, meta


def _features(uv, octave, angle, desc, depth, cell, ncols, nrows) -> Features:
    ncols = ncols or int(np.ceil((uv[:, 0].max() + 1 if len(uv) else 1) / cell))
    nrows = nrows or int(np.ceil((uv[:, 1].max() + 1 if len(uv) else 1) / cell))
    cells = (np.clip((uv[:, 1] // cell).astype(np.int64), 0, nrows - 1) * ncols
             + np.clip((uv[:, 0] // cell).astype(np.int64), 0, ncols - 1))
    order = np.argsort(cells, kind="stable")
    start = np.zeros(ncols * nrows + 1, np.int64)
    np.cumsum(np.bincount(cells, minlength=ncols * nrows), out=start[1:])
    return Features(uv.astype(np.float64), octave.astype(np.int64), angle.astype(np.float64),
                    np.ascontiguousarray(desc, np.uint8), depth.astype(np.float64), float(cell), ncols, nrows, start,
                    order.astype(np.int64))
