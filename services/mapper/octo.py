"""3-D occupancy with OctoMap (`pyoctomap`), and its projection onto the floor grid.

The octree is OctoMap's own: `insertPointCloud` casts every ray (free voxels along it, occupied at its
end) with OctoMap's probabilistic update (hit / miss log-odds, clamping). What this module adds:

- the point budget: endpoints are reduced to one per voxel before insertion (OctoMap's own
  `discretize` option does the same, in a Python loop; here it is numpy) and, above a ray budget,
  thinned evenly; points above the robot's height band are dropped (their rays climb out of the band
  within centimetres of the lens, so they cannot tell the 2-D map anything);
- the read-back: pyoctomap reads nodes one Python call at a time, which is far too slow for a whole
  region, so the projection decodes OctoMap's serialisation (`OcTree.write()`, the `.ot` format:
  depth-first, per node a float32 log-odds and a byte of child flags) with a numba kernel, keeping
  the leaves that meet the height band inside a window of columns.

Keys: OctoMap's key of a coordinate c is floor(c / resolution) + 32768 on each axis, so voxel
columns line up with grid cells whose origin is a multiple of the resolution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
import pyoctomap

KEY_OFFSET = 32768  # OctoMap's tree_max_val for depth 16
_NODE = np.dtype([("v", "<f4"), ("m", "u1")])  # one .ot node: log-odds, child flags (5 bytes, packed)


@dataclass(frozen=True)
class OctoConfig:
    """OctoMap's parameters. resolution [m]; prob_* and clamp_* are probabilities (OctoMap's defaults);
    occupancy_threshold: a voxel is occupied above it. max_range [m]: rays are cut there (the cut ray
    marks free space only). ray_budget: at most this many rays per frame after the one-per-voxel
    reduction (0: no limit)."""

    resolution: float = 0.05
    prob_hit: float = 0.7
    prob_miss: float = 0.4
    clamp_min: float = 0.1192
    clamp_max: float = 0.971
    occupancy_threshold: float = 0.5
    max_range: float = 4.0
    ray_budget: int = 4000

    def __post_init__(self) -> None:
        if not (math.isfinite(self.resolution) and self.resolution > 0):
            raise ValueError(f"OctoConfig.resolution must be > 0 m, got {self.resolution!r}")
        for name in ("prob_hit", "prob_miss", "clamp_min", "clamp_max", "occupancy_threshold"):
            v = getattr(self, name)
            if not 0.0 < v < 1.0:
                raise ValueError(f"OctoConfig.{name} must be a probability in (0, 1), got {v!r}")
        if not self.prob_miss < 0.5 < self.prob_hit:
            raise ValueError("OctoConfig needs prob_miss < 0.5 < prob_hit")
        if not self.clamp_min < self.occupancy_threshold < self.clamp_max:
            raise ValueError("OctoConfig needs clamp_min < occupancy_threshold < clamp_max")
        if not self.max_range > 0:
            raise ValueError(f"OctoConfig.max_range must be > 0 m, got {self.max_range!r}")
        if self.ray_budget < 0:
            raise ValueError(f"OctoConfig.ray_budget must be >= 0, got {self.ray_budget!r}")


@dataclass(frozen=True)
class Projection:
    """Columns of a window: occupied (any occupied voxel in the band), free (a voxel of the band observed
    free: any of them, or with `floor_only` the band's lowest layer). Both (rows, cols) bool, row 0 at key
    ky0, column 0 at key kx0; a column can be both (the caller lets occupied win)."""

    occupied: np.ndarray
    free: np.ndarray


def logodds(p: float) -> float:
    return math.log(p / (1.0 - p))


class OctoMap3D:
    """An OctoMap OcTree with budgeted insertion and a fast projection onto floor columns."""

    def __init__(self, config: OctoConfig = OctoConfig()):
        self.config = config
        self.tree = pyoctomap.OcTree(config.resolution)
        self.tree.setProbHit(config.prob_hit)
        self.tree.setProbMiss(config.prob_miss)
        self.tree.setClampingThresMin(config.clamp_min)
        self.tree.setClampingThresMax(config.clamp_max)
        self.tree.setOccupancyThres(config.occupancy_threshold)
        self._thr = float(logodds(config.occupancy_threshold))
        self.rays_inserted = 0

    # ---- keys ---------------------------------------------------------------------------
    def key(self, coord: np.ndarray) -> np.ndarray:
        """OctoMap keys (int64) of coordinates [m] (..., 3) or a scalar axis value."""
        return np.floor(np.asarray(coord, dtype=np.float64) / self.config.resolution).astype(np.int64) + KEY_OFFSET

    # ---- insertion ------------------------------------------------------------------------
    def reduce(self, points: np.ndarray, z_keep_below: float, rng_stride_seed: int = 0) -> np.ndarray:
        """Endpoints to insert: finite, below `z_keep_below` [m], one per voxel, at most ray_budget (evenly)."""
        P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        P = P[P[:, 2] < z_keep_below]
        if len(P) == 0:
            return P
        k = np.floor(P / self.config.resolution).astype(np.int64)
        packed = ((k[:, 0] & 0x1FFFFF) << 42) | ((k[:, 1] & 0x1FFFFF) << 21) | (k[:, 2] & 0x1FFFFF)
        P = P[_first_per_key(packed)]
        budget = self.config.ray_budget
        if budget and len(P) > budget:
            idx = np.linspace(0, len(P) - 1, budget).round().astype(np.int64)
            P = P[idx]
        return P

    def insert(self, points_map: np.ndarray, origin_map: np.ndarray) -> int:
        """Insert a scan: rays from `origin_map` (3,) to each endpoint (N, 3) [m], frame map. Returns N."""
        P = np.ascontiguousarray(points_map, dtype=np.float64).reshape(-1, 3)
        if len(P) == 0:
            return 0
        o = np.ascontiguousarray(origin_map, dtype=np.float64).reshape(3)
        # lazy_eval: inner nodes are not needed (the projection reads leaves only)
        self.tree.insertPointCloud(P, o, max_range=self.config.max_range, lazy_eval=True)
        self.rays_inserted += len(P)
        return len(P)

    # ---- read-back -------------------------------------------------------------------------
    def serialise(self) -> bytes:
        """The tree in OctoMap's .ot format (header and nodes)."""
        return self.tree.write()

    def project(self, kx0: int, ky0: int, cols: int, rows: int, kz0: int, kz1: int,
                data: bytes | None = None, floor_only: bool = False) -> Projection:
        """Project the band of voxel layers kz0 <= kz < kz1 onto the columns kx0.., ky0.. of a window."""
        occ = np.zeros((rows, cols), np.bool_)
        free = np.zeros((rows, cols), np.bool_)
        if rows <= 0 or cols <= 0 or kz1 <= kz0:
            return Projection(occ, free)
        nodes = decode_nodes(self.serialise() if data is None else data)
        if len(nodes):
            _project(nodes["v"].astype(np.float32), nodes["m"].astype(np.uint8), np.float32(self._thr),
                     kx0, ky0, cols, rows, kz0, kz1, floor_only, occ, free)
        return Projection(occ, free)

    def write(self, path: str) -> None:
        """Save the full probabilistic tree (.ot)."""
        if not self.tree.write(str(path)):
            raise OSError(f"could not write the octree to {path}")

    @classmethod
    def read(cls, path: str, config: OctoConfig = OctoConfig()) -> OctoMap3D:
        """Load a tree saved with `write` (its resolution must equal config.resolution)."""
        m = cls(config)
        tree = m.tree.read(str(path))
        if tree is None:
            raise ValueError(f"{path} is not an OctoMap .ot file")
        if abs(tree.getResolution() - config.resolution) > 1e-9:
            raise ValueError(f"{path}: octree resolution {tree.getResolution()} m, the mapper uses {config.resolution} m")
        m.tree = tree
        for setter, v in ((tree.setProbHit, config.prob_hit), (tree.setProbMiss, config.prob_miss),
                          (tree.setClampingThresMin, config.clamp_min), (tree.setClampingThresMax, config.clamp_max),
                          (tree.setOccupancyThres, config.occupancy_threshold)):
            setter(v)
        return m

    def __len__(self) -> int:
        return int(self.tree.size())


def decode_nodes(data: bytes) -> np.ndarray:
    """The node records of an .ot stream (structured array with fields v: log-odds, m: child flags)."""
    i = data.find(b"\ndata\n")
    if not data.startswith(b"# Octomap OcTree") or i < 0:
        raise ValueError("not an OctoMap .ot stream")
    body = memoryview(data)[i + 6:]
    n = len(body) // _NODE.itemsize
    if n * _NODE.itemsize != len(body):
        raise ValueError(f".ot body of {len(body)} bytes is not a whole number of nodes")
    return np.frombuffer(body, dtype=_NODE, count=n)


@numba.njit(cache=True, nogil=True)
def _project(val, mask, thr, kx0, ky0, cols, rows, kz0, kz1, floor_only, occ, free):  # pragma: no cover - numba
    """Walk the depth-first node list; mark leaves that meet the band inside the window."""
    n = val.shape[0]
    # explicit stack: lower corner key and size of each open node, its child flags and next child
    lx = np.zeros(18, np.int64)
    ly = np.zeros(18, np.int64)
    lz = np.zeros(18, np.int64)
    sz = np.zeros(18, np.int64)
    mk = np.zeros(18, np.int64)
    nx = np.zeros(18, np.int64)
    kx1 = kx0 + cols
    ky1 = ky0 + rows
    pos = 0
    sp = 0
    if n == 0:
        return
    root_mask = mask[0]
    pos = 1
    if root_mask == 0:
        return
    lx[0] = 0
    ly[0] = 0
    lz[0] = 0
    sz[0] = 65536
    mk[0] = root_mask
    nx[0] = 0
    sp = 1
    while sp > 0 and pos < n:
        t = sp - 1
        c = nx[t]
        while c < 8 and ((mk[t] >> c) & 1) == 0:
            c += 1
        if c >= 8:
            sp -= 1
            continue
        nx[t] = c + 1
        half = sz[t] // 2
        cx = lx[t] + (c & 1) * half
        cy = ly[t] + ((c >> 1) & 1) * half
        cz = lz[t] + ((c >> 2) & 1) * half
        v = val[pos]
        m = mask[pos]
        pos += 1
        if m != 0:
            lx[sp] = cx
            ly[sp] = cy
            lz[sp] = cz
            sz[sp] = half
            mk[sp] = m
            nx[sp] = 0
            sp += 1
            continue
        # a leaf covering keys [c, c + half) on each axis
        if cz >= kz1 or cz + half <= kz0:
            continue
        x0 = max(cx, kx0)
        x1 = min(cx + half, kx1)
        y0 = max(cy, ky0)
        y1 = min(cy + half, ky1)
        if x0 >= x1 or y0 >= y1:
            continue
        if v > thr:
            for yy in range(y0 - ky0, y1 - ky0):
                for xx in range(x0 - kx0, x1 - kx0):
                    occ[yy, xx] = True
        elif not floor_only or cz <= kz0 < cz + half:
            for yy in range(y0 - ky0, y1 - ky0):
                for xx in range(x0 - kx0, x1 - kx0):
                    free[yy, xx] = True


@numba.njit(cache=True, nogil=True)
def _first_per_key(keys):  # pragma: no cover - numba
    """Indices of the first occurrence of each distinct key, in increasing order (what
    np.sort(np.unique(keys, return_index=True)[1]) gives, in one pass with an open-addressing hash set
    instead of a sort: ~5x faster on a depth frame's 70 000 voxel keys)."""
    n = len(keys)
    bits = 1
    while (1 << bits) < 2 * n:
        bits += 1
    size = 1 << bits
    mask = size - 1
    shift = np.uint64(64 - bits)
    golden = np.uint64(11400714819323198485)  # 2^64 / golden ratio
    table = np.empty(size, np.int64)
    used = np.zeros(size, np.bool_)
    out = np.empty(n, np.int64)
    m = 0
    for i in range(n):
        k = keys[i]
        h = np.int64((np.uint64(k) * golden) >> shift)  # Fibonacci hashing: the product's top bits
        while used[h] and table[h] != k:
            h = (h + 1) & mask
        if not used[h]:
            used[h] = True
            table[h] = k
            out[m] = i
            m += 1
    return out[:m]

