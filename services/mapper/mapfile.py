"""Saved maps in the ROS map_server convention, plus the mapper's layers, and a PNG rendering.

`save(path.yaml, ...)` writes `path.yaml` (map_server's keys: image, mode trinary, resolution, origin
[x, y, yaw], negate 0, occupied_thresh 0.65, free_thresh 0.196 (map_saver: 205, unknown, is p = 0.196, not below it); plus ours: map_id, source_map_id,
version, layers, octree), `path.pgm` (0 occupied, 254 free, 205 unknown; the top row is the largest y,
as map_server reads it) and one PNG per layer (`path_thick.png`, ...; the same orientation, raw values).
`load(path.yaml)` reads map_server YAML + PGM/PNG (trinary thresholds applied as map_server does) and
the layers when present. Errors name the file.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import yaml

from mapper.core import CellState

PGM_OCCUPIED, PGM_FREE, PGM_UNKNOWN = 0, 254, 205


@dataclass
class SavedMap:
    state: np.ndarray  # (H, W) CellState, row 0 at origin y
    origin: tuple[float, float]
    resolution: float
    layers: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict = field(default_factory=dict)
    octree: Path | None = None


def _write(path: Path, img: np.ndarray) -> None:
    tmp = path.with_name(f".{path.name}.tmp{path.suffix}")
    if not cv2.imwrite(str(tmp), np.ascontiguousarray(img[::-1])):
        raise OSError(f"could not write {path}")
    os.replace(tmp, path)


def save(path: str | Path, state: np.ndarray, origin: tuple[float, float], resolution: float,
         layers: dict[str, np.ndarray] | None = None, meta: dict | None = None, octree: str | None = None) -> Path:
    """Write the map files next to `path` (a .yaml); returns the YAML path."""
    path = Path(path)
    if path.suffix not in (".yaml", ".yml"):
        raise ValueError(f"{path}: a saved map is a .yaml file")
    path.parent.mkdir(parents=True, exist_ok=True)
    stem = path.with_suffix("")
    st = np.asarray(state)
    pgm = np.full(st.shape, PGM_UNKNOWN, np.uint8)
    pgm[(st == CellState.FREE) | (st == CellState.FRONTIER)] = PGM_FREE
    pgm[st == CellState.OCCUPIED] = PGM_OCCUPIED
    _write(stem.with_suffix(".pgm"), pgm)
    names = {}
    for name, a in (layers or {}).items():
        if name == "occupancy":
            continue
        f = Path(f"{stem}_{name}.png")
        _write(f, np.asarray(a, np.uint8))
        names[name] = f.name
    doc = {"image": stem.with_suffix(".pgm").name, "mode": "trinary", "resolution": float(resolution),
           "origin": [float(origin[0]), float(origin[1]), 0.0], "negate": 0, "occupied_thresh": 0.65,
           "free_thresh": 0.196, "layers": names}
    if octree:
        doc["octree"] = Path(octree).name
    doc.update(meta or {})
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(yaml.safe_dump(doc, sort_keys=False))
    os.replace(tmp, path)
    return path


def load(path: str | Path) -> SavedMap:
    """Read a map_server YAML (+ image) and, when listed, the mapper's layers and octree."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as e:
        raise ValueError(f"{path}: cannot read the map: {e}") from None
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: not a map_server YAML")
    for k in ("image", "resolution", "origin"):
        if k not in doc:
            raise ValueError(f"{path}: missing {k!r}")
    res = float(doc["resolution"])
    if not res > 0:
        raise ValueError(f"{path}: resolution must be > 0")
    origin = doc["origin"]
    if not (isinstance(origin, list) and len(origin) >= 2):
        raise ValueError(f"{path}: origin must be [x, y, yaw]")
    if len(origin) > 2 and abs(float(origin[2])) > 1e-9:
        raise ValueError(f"{path}: a rotated origin (yaw {origin[2]}) is not supported")
    img = cv2.imread(str(path.parent / doc["image"]), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise ValueError(f"{path}: cannot read the image {doc['image']!r}")
    if img.ndim == 3:
        img = img[..., :3].mean(axis=2)
    img = img[::-1].astype(np.float64)
    p = img / 255.0 if int(doc.get("negate", 0)) else (255.0 - img) / 255.0
    occ_t, free_t = float(doc.get("occupied_thresh", 0.65)), float(doc.get("free_thresh", 0.196))
    state = np.full(img.shape, CellState.UNEXPLORED, np.uint8)
    state[p > occ_t] = CellState.OCCUPIED
    state[p < free_t] = CellState.FREE
    layers = {}
    for name, f in (doc.get("layers") or {}).items():
        a = cv2.imread(str(path.parent / f), cv2.IMREAD_UNCHANGED)
        if a is None or a.shape[:2] != state.shape:
            raise ValueError(f"{path}: layer {name!r} ({f}) is missing or not {state.shape[1]}x{state.shape[0]}")
        layers[name] = np.ascontiguousarray(a[::-1])
    meta = {k: v for k, v in doc.items() if k in ("map_id", "source_map_id", "version")}
    octree = path.parent / doc["octree"] if doc.get("octree") else None
    return SavedMap(state, (float(origin[0]), float(origin[1])), res, layers, meta, octree)


def render(state: np.ndarray, thick: np.ndarray | None = None, cost: np.ndarray | None = None,
           thick_at: int = 7, scale: int = 4, targets: list[tuple[int, int]] = ()) -> np.ndarray:
    """A colour picture (BGR, top row = largest y): unexplored grey, free white shaded by cost, thick
    obstacles light red, occupied black, frontier blue, frontier targets green."""
    st = np.asarray(state)
    img = np.full(st.shape + (3,), 128, np.uint8)
    free = (st == CellState.FREE) | (st == CellState.FRONTIER)
    if cost is not None:
        shade = 255 - (np.minimum(np.asarray(cost, np.float64), 252) * 0.5).astype(np.uint8)
        img[free] = np.stack([shade[free]] * 3, axis=1)
    else:
        img[free] = 255
    if thick is not None:
        th = (np.asarray(thick) >= thick_at) & free
        img[th] = (170, 170, 255)
    img[st == CellState.FRONTIER] = (255, 90, 0)
    img[st == CellState.OCCUPIED] = (0, 0, 0)
    for r, c in targets:
        if 0 <= r < st.shape[0] and 0 <= c < st.shape[1]:
            img[r, c] = (0, 200, 0)
    img = img[::-1]
    return cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST) if scale > 1 else img
