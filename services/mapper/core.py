"""The mapper's core: depth frames, IR ranges and the depth slice in; a layered 2-D grid and frontiers out.

Pure (numpy, OctoMap, no bus). Frames: everything in `map` (x forward, y left, z up at the first
VSLAM frame); poses are given by the caller (VSLAM, wheel odometry or, in tests, the simulator's truth).

The grid (`resolution`, 0.05 m) grows as the robot sees more; cell (row r, col c) covers
x in [(col0 + c) res, (col0 + c + 1) res), y likewise with row0 + r: its origin is always a multiple of
the resolution, so grid columns are OctoMap's voxel columns. Layers:

- `raw` (uint8 flags, `RawFlag`): the evidence per cell: OctoMap's projection of the robot's height band
  (occupied: any occupied voxel in the band; free: the band's lowest voxel layer seen free), IR beams
  (free along the beam, occupied at a hit; net hit counts kept per cell), depth-slice beams, the swept
  footprint, and a seeded map's cell where nothing live is known.
- `occupancy` (uint8 CellState): occupied when any evidence says occupied; free when something says
  free (the swept footprint included: the robot never starts in "unexplored"); frontier: a free cell
  with an unexplored neighbour; else unexplored.
- `thick` and `cost` (uint8 0..254): see `layers`.

Work is incremental: each input marks a window dirty; `update()` projects OctoMap only over the
windows inserted since the last update, recomputes states there and the thick, cost and frontier
layers in that window grown by their radii, and returns the rectangle that changed.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from enum import IntEnum, IntFlag
from typing import Literal

import numpy as np

from mapper import frontiers as fr
from mapper import layers as ly
from mapper.laser import Beams
from mapper.octo import KEY_OFFSET, OctoConfig, OctoMap3D
from runtime.camera import CameraModel


class CellState(IntEnum):
    """Values of the occupancy layer (robot.map.v1.CellState)."""

    UNEXPLORED = 0
    FREE = 1
    OCCUPIED = 2
    FRONTIER = 3


class RawFlag(IntFlag):
    """Bits of the raw layer (robot.map.v1.RawEvidence)."""

    DEPTH_OCCUPIED = 1
    IR_OCCUPIED = 2
    SLICE_OCCUPIED = 4
    DEPTH_FREE = 8
    IR_FREE = 16
    SLICE_FREE = 32
    SWEPT = 64
    PRIOR = 128  # the cell's state comes from a seeded map (nothing live known yet)


OCC_BITS = RawFlag.DEPTH_OCCUPIED | RawFlag.IR_OCCUPIED | RawFlag.SLICE_OCCUPIED
FREE_BITS = RawFlag.DEPTH_FREE | RawFlag.IR_FREE | RawFlag.SLICE_FREE | RawFlag.SWEPT
LAYERS = ("occupancy", "raw", "thick", "cost")


class BadInput(ValueError):
    """An input the mapper refuses; `reason` is a short counter name (no_valid_depth, bad_pose, ...)."""

    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason = reason


@dataclass(frozen=True)
class MapperConfig:
    """Everything that shapes the map; lengths [m]. band_min..band_max: the height band projected onto the
    grid (the robot's height; below band_min is the floor and its noise). free_rule: a column is free when
    no band voxel is occupied and "any" band voxel was seen free, or ("floor") the band's lowest layer was:
    "floor" is stricter behind low obstacles, but leaves the strip just ahead of the robot that the
    camera cannot see at floor level (about 0.1-0.37 m ahead) unexplored for ever. footprint_*: the robot's
    rectangle on the floor, its cells swept free when the robot stands there (cells whose centres lie at
    least `footprint_margin` inside it). ev_*: the IR and depth-slice net hit counters (a hit adds one,
    a miss takes one; occupied above 0, free below). grow_margin: the grid grows by at least this much."""

    octo: OctoConfig = field(default_factory=OctoConfig)
    band_min: float = 0.05
    band_max: float = 0.30
    free_rule: Literal["any", "floor"] = "any"
    thick: ly.ThickConfig = field(default_factory=ly.ThickConfig)
    cost: ly.CostConfig = field(default_factory=ly.CostConfig)
    frontier: fr.FrontierConfig = field(default_factory=fr.FrontierConfig)
    footprint_length: float = 0.23
    footprint_width: float = 0.23
    footprint_margin: float = 0.01
    ev_min: int = -2
    ev_max: int = 7
    grow_margin: float = 1.0
    initial_size: float = 4.0

    @property
    def resolution(self) -> float:
        return self.octo.resolution

    def __post_init__(self) -> None:
        if not 0.0 <= self.band_min < self.band_max:
            raise ValueError(f"MapperConfig needs 0 <= band_min < band_max, got {self.band_min}, {self.band_max}")
        if self.band_max - self.band_min < self.resolution - 1e-9:
            raise ValueError("MapperConfig: the height band must span at least one voxel")
        if self.footprint_length <= 0 or self.footprint_width <= 0 or self.footprint_margin < 0:
            raise ValueError("MapperConfig: footprint length and width must be > 0, margin >= 0")
        if not (-127 <= self.ev_min < 0 < self.ev_max <= 127):
            raise ValueError("MapperConfig needs -127 <= ev_min < 0 < ev_max <= 127")
        if self.free_rule not in ("any", "floor"):
            raise ValueError(f"MapperConfig.free_rule must be 'any' or 'floor', got {self.free_rule!r}")
        if self.grow_margin <= 0 or self.initial_size <= 0:
            raise ValueError("MapperConfig: grow_margin and initial_size must be > 0")


@dataclass(frozen=True)
class IrReading:
    """One IR beam: sensor pose in base_link (x, y [m], yaw [rad]); range [m] when `hit`; `max_range` [m]:
    with hit False the beam saw nothing up to there (free only)."""

    x: float
    y: float
    yaw: float
    range: float
    hit: bool
    max_range: float


@dataclass(frozen=True, eq=False)
class Scan:
    """A checked depth frame: valid points (N, 3) [m] and the sensor origin (3,) in map; pixels rejected."""

    points: np.ndarray
    origin: np.ndarray
    rejected: int


@dataclass
class Change:
    """What an update changed: the rectangle rows r0:r1, cols c0:c1 of the grid after the update
    (empty when r0 == r1), and whether the grid grew (origin or size changed) since the last update."""

    r0: int = 0
    r1: int = 0
    c0: int = 0
    c1: int = 0
    grown: bool = False

    @property
    def empty(self) -> bool:
        return self.r0 >= self.r1 or self.c0 >= self.c1

    def union(self, other: Change) -> Change:
        if other.empty:
            return Change(self.r0, self.r1, self.c0, self.c1, self.grown or other.grown)
        if self.empty:
            return Change(other.r0, other.r1, other.c0, other.c1, self.grown or other.grown)
        return Change(min(self.r0, other.r0), max(self.r1, other.r1), min(self.c0, other.c0),
                      max(self.c1, other.c1), self.grown or other.grown)


def pose_matrix(x: float, y: float, theta: float, z: float = 0.0) -> np.ndarray:
    """4x4 transform of a planar pose."""
    c, s = math.cos(theta), math.sin(theta)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = (x, y, z)
    return T


def level_camera_pose(T_map_camera: np.ndarray, T_base_camera: np.ndarray) -> np.ndarray:
    """The camera's pose with base_link put back on the floor: base_link's x, y and heading (the yaw of its
    x axis in the xy plane, as `pose2d_map_base`) kept, its height, roll and pitch zero, the camera mounted
    as T_base_camera says. For a robot on a flat floor whose pose source estimates all six degrees of
    freedom: a VSLAM map drifts in height and roll/pitch (docs/vslam.md: up to 0.45 m and 9 deg after the
    corners of the paper_env1 detour, while x, y and yaw stay within centimetres), and a floor tilted by a
    degree rises through the height band's floor (band_min, 0.05 m) about 3 m ahead: a wall that is not there."""
    T = check_transform(T_map_camera)
    Tb = T @ np.linalg.inv(np.asarray(T_base_camera, dtype=np.float64))
    return pose_matrix(float(Tb[0, 3]), float(Tb[1, 3]), math.atan2(Tb[1, 0], Tb[0, 0])) @ T_base_camera


def check_transform(T: np.ndarray) -> np.ndarray:
    """A finite rigid 4x4 transform, else BadInput('bad_pose')."""
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise BadInput("bad_pose", "pose is not a finite 4x4 transform")
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-4) or np.linalg.det(R) < 0 or not np.allclose(T[3], [0, 0, 0, 1]):
        raise BadInput("bad_pose", "pose rotation is not a rotation")
    return T


def _pixel_rays(camera: CameraModel) -> tuple[np.ndarray, np.ndarray]:
    """(u - cx) / fx and (v - cy) / fy of every pixel, row-major: a point is (rx z, ry z, z) in the optical frame."""
    return _rays(camera.fx, camera.fy, camera.cx, camera.cy, camera.width, camera.height)


@functools.lru_cache(maxsize=8)
def _rays(fx: float, fy: float, cx: float, cy: float, w: int, h: int) -> tuple[np.ndarray, np.ndarray]:
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    return ((u - cx) / fx).ravel(), ((v - cy) / fy).ravel()


class Mapper:
    """The map: an OctoMap, the layered grid over it, and the IR / slice evidence."""

    def __init__(self, config: MapperConfig = MapperConfig(), center: tuple[float, float] = (0.0, 0.0)):
        self.config = config
        self.res = config.resolution
        self.octo = OctoMap3D(config.octo)
        n = max(int(math.ceil(config.initial_size / self.res)), 8)
        cx, cy = int(math.floor(center[0] / self.res)), int(math.floor(center[1] / self.res))
        self.col0, self.row0 = cx - n // 2, cy - n // 2
        self._alloc(n, n)
        self.kz0 = int(self.octo.key(config.band_min + 1e-9))
        self.kz1 = int(self.octo.key(config.band_max - 1e-9)) + 1
        self._pending: list[tuple[int, int, int, int]] = []  # OctoMap windows (key space) to project
        self._dirty = Change()
        self._grown = False
        self.updates = 0
        self.counts = {"frames": 0, "rays": 0, "ir_beams": 0, "slice_hits": 0, "depth_pixels_rejected": 0}

    # ---- the grid ---------------------------------------------------------------------------
    def _alloc(self, rows: int, cols: int) -> None:
        self.raw = np.zeros((rows, cols), np.uint8)
        self.ev_ir = np.zeros((rows, cols), np.int8)
        self.ev_slice = np.zeros((rows, cols), np.int8)
        self.prior = np.zeros((rows, cols), np.uint8)  # CellState of a seeded map, 0 where none
        self.state = np.zeros((rows, cols), np.uint8)
        self.thick = np.zeros((rows, cols), np.uint8)
        self.cost = np.full((rows, cols), self.config.cost.base, np.uint8)

    @property
    def shape(self) -> tuple[int, int]:
        return self.state.shape

    @property
    def origin(self) -> tuple[float, float]:
        """Map coordinates [m] of cell (0, 0)'s lower-left corner."""
        return (self.col0 * self.res, self.row0 * self.res)

    def layer(self, name: str) -> np.ndarray:
        return {"occupancy": self.state, "raw": self.raw, "thick": self.thick, "cost": self.cost}[name]

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """(row, col) of the cell holding map point (x, y) (may lie outside the grid)."""
        return int(math.floor(y / self.res)) - self.row0, int(math.floor(x / self.res)) - self.col0

    def ensure(self, xmin: float, ymin: float, xmax: float, ymax: float) -> bool:
        """Grow the grid (by at least grow_margin) so that it holds the box; True if it grew."""
        r0, c0 = self.cell_of(xmin, ymin)
        r1, c1 = self.cell_of(xmax, ymax)
        H, W = self.shape
        if r0 >= 0 and c0 >= 0 and r1 < H and c1 < W:
            return False
        m = int(math.ceil(self.config.grow_margin / self.res))
        nr0 = min(0, r0 - m) if r0 < 0 else 0
        nc0 = min(0, c0 - m) if c0 < 0 else 0
        nr1 = max(H, r1 + 1 + m) if r1 >= H else H
        nc1 = max(W, c1 + 1 + m) if c1 >= W else W
        old = {k: getattr(self, k) for k in ("raw", "ev_ir", "ev_slice", "prior", "state", "thick", "cost")}
        self._alloc(nr1 - nr0, nc1 - nc0)
        for k, a in old.items():
            getattr(self, k)[-nr0:-nr0 + H, -nc0:-nc0 + W] = a
        self.row0 += nr0
        self.col0 += nc0
        if not self._dirty.empty:
            d = self._dirty
            self._dirty = Change(d.r0 - nr0, d.r1 - nr0, d.c0 - nc0, d.c1 - nc0, d.grown)
        self._grown = True
        return True

    def _mark(self, r0: int, r1: int, c0: int, c1: int) -> None:
        H, W = self.shape
        ch = Change(max(r0, 0), min(r1, H), max(c0, 0), min(c1, W))
        if not ch.empty:
            self._dirty = self._dirty.union(ch)

    # ---- inputs ---------------------------------------------------------------------------------
    def prepare_depth(self, depth_m: np.ndarray, camera: CameraModel, T_map_camera: np.ndarray) -> Scan:
        """Check one depth image [m] (0 / NaN / out of range = no return) seen from T_map_camera (optical frame
        in map) and make its points. Pixels without a valid return are left out (counted in the scan); a
        frame with none at all, or a bad pose, raises BadInput. Changes nothing."""
        T = check_transform(T_map_camera)
        d = np.asarray(depth_m, dtype=np.float64)
        if d.shape != (camera.height, camera.width):
            raise BadInput("bad_depth_size", f"depth image is {d.shape[1] if d.ndim > 1 else '?'}x{d.shape[0]}, "
                                             f"camera is {camera.width}x{camera.height}")
        flat = d.ravel()
        valid = (flat >= camera.depth_min) & (flat <= camera.depth_max)  # NaN compares False: not valid
        idx = np.flatnonzero(valid)
        rejected = flat.size - len(idx) - int(np.count_nonzero(flat == 0))  # no return (0) is not a rejection
        if len(idx) == 0:
            raise BadInput("no_valid_depth", f"no valid depth in the frame ({rejected} pixels NaN or out of range)")
        z = flat[idx]
        rx, ry = _pixel_rays(camera)
        P = np.empty((len(idx), 3))
        P[:, 0] = rx[idx] * z
        P[:, 1] = ry[idx] * z
        P[:, 2] = z
        return Scan(P @ T[:3, :3].T + T[:3, 3], T[:3, 3].copy(), rejected)

    def integrate_depth(self, depth_m: np.ndarray, camera: CameraModel, T_map_camera: np.ndarray) -> int:
        """`prepare_depth` and `insert_scan`: returns the number of rays inserted."""
        return self.insert_scan(self.prepare_depth(depth_m, camera, T_map_camera))

    def insert_scan(self, scan: Scan) -> int:
        """Insert a prepared scan into OctoMap (one ray per voxel, within the ray budget)."""
        self.counts["depth_pixels_rejected"] += scan.rejected
        o = scan.origin
        pts = self.octo.reduce(scan.points, self.config.band_max + self.res)
        # rays longer than max_range are cut there: the window covers what they can reach
        rng = self.config.octo.max_range
        if len(pts):
            d2 = pts[:, :2] - o[:2]
            nrm = np.maximum(np.linalg.norm(d2, axis=1), 1e-9)
            ends = o[:2] + d2 / nrm[:, None] * np.minimum(nrm, rng)[:, None]
        else:
            ends = np.zeros((0, 2))
        xs = np.concatenate([[o[0]], ends[:, 0]])
        ys = np.concatenate([[o[1]], ends[:, 1]])
        xmin, xmax, ymin, ymax = xs.min() - self.res, xs.max() + self.res, ys.min() - self.res, ys.max() + self.res
        self.ensure(xmin, ymin, xmax, ymax)
        n = self.octo.insert(pts, o)
        kx0, ky0 = int(self.octo.key(xmin)), int(self.octo.key(ymin))
        kx1, ky1 = int(self.octo.key(xmax)) + 1, int(self.octo.key(ymax)) + 1
        self._pending.append((kx0, ky0, kx1, ky1))
        self.counts["frames"] += 1
        self.counts["rays"] += n
        return n

    def sweep_footprint(self, x: float, y: float, theta: float) -> None:
        """Mark the robot's footprint at pose (x, y, theta) in map as swept (free)."""
        cfg = self.config
        hl, hw = cfg.footprint_length / 2 - cfg.footprint_margin, cfg.footprint_width / 2 - cfg.footprint_margin
        if hl <= 0 or hw <= 0:
            return
        rad = math.hypot(hl, hw)
        self.ensure(x - rad, y - rad, x + rad, y + rad)
        r0, c0 = self.cell_of(x - rad, y - rad)
        r1, c1 = self.cell_of(x + rad, y + rad)
        rr, cc = np.mgrid[r0:r1 + 1, c0:c1 + 1]
        px = (cc + self.col0 + 0.5) * self.res - x
        py = (rr + self.row0 + 0.5) * self.res - y
        c, s = math.cos(theta), math.sin(theta)
        lx, lyy = c * px + s * py, -s * px + c * py
        inside = (np.abs(lx) <= hl) & (np.abs(lyy) <= hw)
        self.raw[rr[inside], cc[inside]] |= np.uint8(RawFlag.SWEPT)
        self._mark(r0, r1 + 1, c0, c1 + 1)

    def _beams(self, which: str, sx: np.ndarray, sy: np.ndarray, ex: np.ndarray, ey: np.ndarray,
               hit: np.ndarray) -> None:
        """Misses along each beam (sx, sy) -> (ex, ey) [m, map], a hit in the end cell where `hit`."""
        cfg = self.config
        if len(sx) == 0:
            return
        self.ensure(min(sx.min(), ex.min()), min(sy.min(), ey.min()), max(sx.max(), ex.max()), max(sy.max(), ey.max()))
        ev = getattr(self, which)  # after ensure(): the grid may have been reallocated
        miss_r, miss_c, hit_r, hit_c = [], [], [], []
        for i in range(len(sx)):
            L = math.hypot(ex[i] - sx[i], ey[i] - sy[i])
            n = max(int(math.ceil(L / (0.25 * self.res))), 1)
            t = np.linspace(0.0, 1.0, n + 1)
            r = np.floor((sy[i] + t * (ey[i] - sy[i])) / self.res).astype(np.int64) - self.row0
            c = np.floor((sx[i] + t * (ex[i] - sx[i])) / self.res).astype(np.int64) - self.col0
            er, ec = r[-1], c[-1]
            keep = ~((r == er) & (c == ec)) if hit[i] else np.ones(len(r), bool)
            cells = np.unique(r[keep] * (1 << 32) + c[keep])
            miss_r.append(cells >> 32)
            miss_c.append(cells & 0xFFFFFFFF)
            if hit[i]:
                hit_r.append(er)
                hit_c.append(ec)
        mr, mc = np.concatenate(miss_r), np.concatenate(miss_c)
        if len(mr):
            np.subtract.at(ev, (mr, mc), 1)
        if hit_r:
            np.add.at(ev, (np.array(hit_r), np.array(hit_c)), 1)
        np.clip(ev, cfg.ev_min, cfg.ev_max, out=ev)
        allr = np.concatenate([mr, np.array(hit_r, np.int64)])
        allc = np.concatenate([mc, np.array(hit_c, np.int64)])
        self._mark(int(allr.min()), int(allr.max()) + 1, int(allc.min()), int(allc.max()) + 1)

    def integrate_ir(self, readings: list[IrReading], pose_map_base: tuple[float, float, float]) -> int:
        """IR beams from the robot at pose (x, y, theta) in map: free along each beam, occupied at a hit."""
        x, y, th = pose_map_base
        rs = [r for r in readings if math.isfinite(r.range if r.hit else r.max_range)]
        if not rs:
            return 0
        c, s = math.cos(th), math.sin(th)
        sx = np.array([x + c * r.x - s * r.y for r in rs])
        sy = np.array([y + s * r.x + c * r.y for r in rs])
        L = np.array([r.range if r.hit else r.max_range for r in rs])
        a = np.array([th + r.yaw for r in rs])
        self._beams("ev_ir", sx, sy, sx + L * np.cos(a), sy + L * np.sin(a), np.array([r.hit for r in rs]))
        self.counts["ir_beams"] += len(rs)
        return len(rs)

    def integrate_slice(self, beams: Beams, pose_map_base: tuple[float, float, float]) -> int:
        """Depth-slice beams (base_link) from the robot at pose (x, y, theta): a hit where a beam met
        something, misses from the slice's near limit up to it."""
        hit = np.isfinite(beams.x_hit)
        if not hit.any():
            return 0
        x, y, th = pose_map_base
        c, s = math.cos(th), math.sin(th)
        by, bx = beams.y[hit], beams.x_hit[hit]
        x0 = np.full(len(bx), beams.x_near)
        sx, sy = x + c * x0 - s * by, y + s * x0 + c * by
        ex, ey = x + c * bx - s * by, y + s * bx + c * by
        self._beams("ev_slice", sx, sy, ex, ey, np.ones(len(bx), bool))
        self.counts["slice_hits"] += int(hit.sum())
        return int(hit.sum())

    def seed(self, state: np.ndarray, origin: tuple[float, float]) -> None:
        """Seed from a saved map: CellState (rows, cols) whose cell (0, 0) corner is at `origin` [m] (a
        multiple of the resolution). Seeded cells count until live evidence covers them."""
        st = np.asarray(state, dtype=np.uint8)
        r0 = int(round(origin[1] / self.res))
        c0 = int(round(origin[0] / self.res))
        if abs(r0 * self.res - origin[1]) > 1e-6 or abs(c0 * self.res - origin[0]) > 1e-6:
            raise ValueError(f"seed origin {origin} is not a multiple of the resolution {self.res} m")
        H, W = st.shape
        self.ensure(c0 * self.res, r0 * self.res, (c0 + W) * self.res - self.res / 2, (r0 + H) * self.res - self.res / 2)
        rr, cc = r0 - self.row0, c0 - self.col0
        p = np.where(st == CellState.FRONTIER, CellState.FREE, st)
        self.prior[rr:rr + H, cc:cc + W] = np.where(p <= CellState.OCCUPIED, p, 0)
        self._mark(rr, rr + H, cc, cc + W)

    # ---- update ---------------------------------------------------------------------------------
    def update(self) -> Change:
        """Project what was inserted since the last update and recompute the layers where it matters."""
        cfg = self.config
        if self._pending:
            data = self.octo.serialise()
            kx0 = min(w[0] for w in self._pending)
            ky0 = min(w[1] for w in self._pending)
            kx1 = max(w[2] for w in self._pending)
            ky1 = max(w[3] for w in self._pending)
            self._pending.clear()
            gc0, gr0 = kx0 - KEY_OFFSET - self.col0, ky0 - KEY_OFFSET - self.row0
            H, W = self.shape
            c0, r0, c1, r1 = max(gc0, 0), max(gr0, 0), min(gc0 + kx1 - kx0, W), min(gr0 + ky1 - ky0, H)
            if c1 > c0 and r1 > r0:
                pr = self.octo.project(c0 + self.col0 + KEY_OFFSET, r0 + self.row0 + KEY_OFFSET, c1 - c0, r1 - r0,
                                       self.kz0, self.kz1, data, self.config.free_rule == "floor")
                sub = self.raw[r0:r1, c0:c1]
                sub &= np.uint8(~(RawFlag.DEPTH_OCCUPIED | RawFlag.DEPTH_FREE) & 0xFF)
                sub |= np.where(pr.occupied, np.uint8(RawFlag.DEPTH_OCCUPIED), np.uint8(0))
                sub |= np.where(pr.free & ~pr.occupied, np.uint8(RawFlag.DEPTH_FREE), np.uint8(0))
                self._mark(r0, r1, c0, c1)
        d = self._dirty
        self._dirty = Change()
        grown, self._grown = self._grown, False
        if d.empty:
            return Change(grown=grown)
        H, W = self.shape
        # evidence flags from the counters, then states in the dirty window
        self._flags(d.r0, d.r1, d.c0, d.c1)
        occ, free = self._occ_free(d.r0, d.r1, d.c0, d.c1)
        st = np.where(occ, CellState.OCCUPIED, np.where(free, CellState.FREE, CellState.UNEXPLORED)).astype(np.uint8)
        self.state[d.r0:d.r1, d.c0:d.c1] = st
        # frontiers one cell around the window (a neighbour's state changed), looking one more cell out
        fr0, fr1, fc0, fc1 = max(d.r0 - 1, 0), min(d.r1 + 1, H), max(d.c0 - 1, 0), min(d.c1 + 1, W)
        g0, g1, h0, h1 = max(fr0 - 1, 0), min(fr1 + 1, H), max(fc0 - 1, 0), min(fc1 + 1, W)
        sw = self.state[g0:g1, h0:h1]
        fm = fr.frontier_window((sw == CellState.FREE) | (sw == CellState.FRONTIER), sw == CellState.UNEXPLORED,
                                fr0 - g0, fr1 - g0, fc0 - h0, fc1 - h0, cfg.frontier.connectivity)
        cur = self.state[fr0:fr1, fc0:fc1]
        base = np.where(cur == CellState.FRONTIER, np.uint8(CellState.FREE), cur)
        self.state[fr0:fr1, fc0:fc1] = np.where(fm, np.uint8(CellState.FRONTIER), base)
        # thick in the window grown by its radius, cost grown again by the cost radius
        ht = ly.disc_offsets(cfg.thick.radius, self.res)
        hc = ly.disc_offsets(cfg.cost.radius, self.res)
        t0, t1, u0, u1 = max(d.r0 - ht, 0), min(d.r1 + ht, H), max(d.c0 - ht, 0), min(d.c1 + ht, W)
        a0, a1, b0, b1 = max(t0 - ht, 0), min(t1 + ht, H), max(u0 - ht, 0), min(u1 + ht, W)
        thick = ly.thick_layer(self._weights(a0, a1, b0, b1), cfg.thick, self.res)
        self.thick[t0:t1, u0:u1] = thick[t0 - a0:t1 - a0, u0 - b0:u1 - b0]
        k0, k1, l0, l1 = max(t0 - hc, 0), min(t1 + hc, H), max(u0 - hc, 0), min(u1 + hc, W)
        e0, e1, f0, f1 = max(k0 - hc, 0), min(k1 + hc, H), max(l0 - hc, 0), min(l1 + hc, W)
        th_obs = self.thick[e0:e1, f0:f1] >= cfg.thick.threshold
        raw_occ = self.state[e0:e1, f0:f1] == CellState.OCCUPIED
        cost = ly.cost_layer(th_obs, raw_occ, cfg.cost, self.res)
        self.cost[k0:k1, l0:l1] = cost[k0 - e0:k1 - e0, l0 - f0:l1 - f0]
        self.updates += 1
        return Change(min(k0, fr0), max(k1, fr1), min(l0, fc0), max(l1, fc1), grown)

    def _flags(self, r0: int, r1: int, c0: int, c1: int) -> None:
        raw = self.raw[r0:r1, c0:c1]
        keep = np.uint8(~(RawFlag.IR_OCCUPIED | RawFlag.IR_FREE | RawFlag.SLICE_OCCUPIED | RawFlag.SLICE_FREE
                          | RawFlag.PRIOR) & 0xFF)
        raw &= keep
        ei, es = self.ev_ir[r0:r1, c0:c1], self.ev_slice[r0:r1, c0:c1]
        raw |= np.where(ei > 0, np.uint8(RawFlag.IR_OCCUPIED), np.where(ei < 0, np.uint8(RawFlag.IR_FREE), np.uint8(0)))
        raw |= np.where(es > 0, np.uint8(RawFlag.SLICE_OCCUPIED),
                        np.where(es < 0, np.uint8(RawFlag.SLICE_FREE), np.uint8(0)))
        live = (raw & np.uint8(OCC_BITS | FREE_BITS)) != 0
        raw |= np.where(~live & (self.prior[r0:r1, c0:c1] != 0), np.uint8(RawFlag.PRIOR), np.uint8(0))

    def _occ_free(self, r0: int, r1: int, c0: int, c1: int) -> tuple[np.ndarray, np.ndarray]:
        raw = self.raw[r0:r1, c0:c1]
        prior = self.prior[r0:r1, c0:c1]
        pr = (raw & np.uint8(RawFlag.PRIOR)) != 0
        occ = ((raw & np.uint8(OCC_BITS)) != 0) | (pr & (prior == CellState.OCCUPIED))
        free = ~occ & (((raw & np.uint8(FREE_BITS)) != 0) | (pr & (prior == CellState.FREE)))
        return occ, free

    def _weights(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        """Thick-layer weight of each cell (0 where not raw-occupied), see `layers`."""
        cap = self.config.thick.cap
        raw = self.raw[r0:r1, c0:c1]
        prior_occ = ((raw & np.uint8(RawFlag.PRIOR)) != 0) & (self.prior[r0:r1, c0:c1] == CellState.OCCUPIED)
        solid = ((raw & np.uint8(RawFlag.DEPTH_OCCUPIED)) != 0) | prior_occ
        ev = np.maximum(self.ev_ir[r0:r1, c0:c1], 0).astype(np.int32) + np.maximum(self.ev_slice[r0:r1, c0:c1], 0)
        return np.where(solid, cap, np.minimum(ev, cap)).astype(np.float32)

    # ---- queries ----------------------------------------------------------------------------------
    def traversable(self) -> np.ndarray:
        """Cells the robot's centre may stand on: known free (or frontier) and not a thick obstacle."""
        free = (self.state == CellState.FREE) | (self.state == CellState.FRONTIER)
        return free & (self.thick < self.config.thick.threshold)

    def frontier_clusters(self, robot_xy: tuple[float, float] | None) -> list[fr.Cluster]:
        """The frontier clusters, largest first; targets reachable from the robot at robot_xy where possible."""
        robot_cell = self.cell_of(*robot_xy) if robot_xy is not None else None
        return fr.clusters(self.state == CellState.FRONTIER, self.traversable(), robot_cell, self.origin, self.res,
                           self.config.frontier)

    def refresh_all(self) -> Change:
        """Recompute every layer over the whole grid (after seeding or loading)."""
        H, W = self.shape
        self._mark(0, H, 0, W)
        if len(self.octo):
            k = KEY_OFFSET
            self._pending.append((self.col0 + k, self.row0 + k, self.col0 + k + W, self.row0 + k + H))
        return self.update()
