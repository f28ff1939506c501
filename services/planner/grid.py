"""The planner's view of the mapper's grid, and the exact footprint test against it.

A `PlanningGrid` holds the "occupancy" layer (uint8 CellState: 0 unexplored, 1 free, 2 occupied,
3 frontier, robot.map.v1), optionally the "cost" layer (uint8 0..254), the resolution [m] and the
origin (x, y) [m] of cell (0, 0)'s lower-left corner in map. Cell (row j, col i) is the half-open box
[ox + i*res, ox + (i+1)*res) x [oy + j*res, oy + (j+1)*res). Outside the grid is unexplored.

`DiscClearance` answers, for many points at once, whether a disc of radius r centred there keeps
clear of every cell of a mask: the distance from the centre to every masked cell (a closed box) is
at least r (touching is not overlapping). It is exact: each cell is first classified for all the
points it can hold (surely clear, surely blocked, or undecided, with a margin far above rounding),
and only points in undecided cells get the exact point-to-box test against the masked cells near
them. The robot's footprint is the disc that encloses it (it turns in place anywhere), plus the
clearance of the robot description.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np

CELL_UNEXPLORED = 0
CELL_FREE = 1
CELL_OCCUPIED = 2
CELL_FRONTIER = 3

_JIT = dict(cache=True, nogil=True, error_model="numpy")
_MARGIN = 1e-9  # [cells] classification margin, far above float rounding, far below anything that matters

SAFE, BLOCKED, UNDECIDED = 0, 1, 2


def _frozen(a: np.ndarray, dtype) -> np.ndarray:
    a = np.array(a, dtype=dtype, copy=True, order="C")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class PlanningGrid:
    """A snapshot of the mapper's grid: occupancy (CellState) and cost layers, in map."""

    occupancy: np.ndarray
    resolution: float
    origin: tuple[float, float]
    cost: np.ndarray | None = None
    map_id: str = ""
    version: int = 0

    def __post_init__(self) -> None:
        occ = np.asarray(self.occupancy)
        if occ.ndim != 2 or occ.size == 0:
            raise ValueError(f"PlanningGrid.occupancy must be a non-empty 2-D array, got shape {occ.shape}")
        if occ.size and (occ.min() < 0 or occ.max() > CELL_FRONTIER):
            raise ValueError(f"PlanningGrid.occupancy values must be CellState 0..3, got {int(occ.min())}..{int(occ.max())}")
        object.__setattr__(self, "occupancy", _frozen(occ, np.uint8))
        if not (isinstance(self.resolution, int | float) and math.isfinite(self.resolution) and self.resolution > 0):
            raise ValueError(f"PlanningGrid.resolution must be finite and > 0 m, got {self.resolution!r}")
        object.__setattr__(self, "resolution", float(self.resolution))
        ox, oy = (float(v) for v in self.origin)
        if not (math.isfinite(ox) and math.isfinite(oy)):
            raise ValueError(f"PlanningGrid.origin must be finite, got {self.origin!r}")
        object.__setattr__(self, "origin", (ox, oy))
        if self.cost is not None:
            c = np.asarray(self.cost)
            if c.shape != occ.shape:
                raise ValueError(f"PlanningGrid.cost must have the occupancy's shape {occ.shape}, got {c.shape}")
            object.__setattr__(self, "cost", _frozen(c, np.uint8))

    @property
    def shape(self) -> tuple[int, int]:
        return self.occupancy.shape  # type: ignore[return-value]

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """x0, y0, x1, y1 [m] of the grid in map."""
        rows, cols = self.shape
        ox, oy = self.origin
        return ox, oy, ox + cols * self.resolution, oy + rows * self.resolution

    def cell_of(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """(row, col) int64 arrays of the cells holding points x, y [m] (may lie outside the grid)."""
        ox, oy = self.origin
        col = np.floor((np.asarray(x, np.float64) - ox) / self.resolution).astype(np.int64)
        row = np.floor((np.asarray(y, np.float64) - oy) / self.resolution).astype(np.int64)
        return row, col

    def cell_center(self, row, col) -> tuple[np.ndarray, np.ndarray]:
        ox, oy = self.origin
        return ox + (np.asarray(col) + 0.5) * self.resolution, oy + (np.asarray(row) + 0.5) * self.resolution

    def inside(self, row, col) -> np.ndarray:
        rows, cols = self.shape
        row, col = np.asarray(row), np.asarray(col)
        return (row >= 0) & (row < rows) & (col >= 0) & (col < cols)

    def state_at(self, x, y) -> np.ndarray:
        """CellState (uint8) at points x, y [m]; unexplored outside the grid."""
        row, col = self.cell_of(x, y)
        ok = self.inside(row, col)
        out = np.full(row.shape, CELL_UNEXPLORED, np.uint8)
        out[ok] = self.occupancy[row[ok], col[ok]]
        return out

    @property
    def occupied(self) -> np.ndarray:
        return self.occupancy == CELL_OCCUPIED

    @property
    def unknown(self) -> np.ndarray:
        """Unexplored or frontier cells."""
        return (self.occupancy == CELL_UNEXPLORED) | (self.occupancy == CELL_FRONTIER)

    def mam_grid(self):
        """The occupied cells as the MAM's occlusion grid."""
        import mam

        return mam.OccupancyGrid(self.occupied, self.resolution, self.origin)


@numba.njit(**_JIT)
def _point_clear(px, py, ox, oy, res, pad, status, mask, off_r, off_c, r2, outside_blocked):
    rows, cols = status.shape
    c = math.floor((px - ox) / res) + pad
    r = math.floor((py - oy) / res) + pad
    if r < 0 or r >= rows or c < 0 or c >= cols:
        return not outside_blocked
    st = status[r, c]
    if st == 0:
        return True
    if st == 1:
        return False
    for m in range(off_r.shape[0]):
        rr = r + off_r[m]
        cc = c + off_c[m]
        if rr < 0 or rr >= rows or cc < 0 or cc >= cols:
            continue
        if not mask[rr, cc]:
            continue
        x0 = ox + (cc - pad) * res
        x1 = ox + (cc - pad + 1) * res
        y0 = oy + (rr - pad) * res
        y1 = oy + (rr - pad + 1) * res
        dx = max(x0 - px, 0.0, px - x1)
        dy = max(y0 - py, 0.0, py - y1)
        if dx * dx + dy * dy < r2:
            return False
    return True


@numba.njit(**_JIT)
def _clear_kernel(xs, ys, ox, oy, res, pad, status, mask, off_r, off_c, r2, outside_blocked, out):
    for k in range(xs.shape[0]):
        out[k] = _point_clear(xs[k], ys[k], ox, oy, res, pad, status, mask, off_r, off_c, r2, outside_blocked)


@numba.njit(**_JIT)
def _first_blocked_kernel(poses, ox, oy, res, pad, status, mask, off_r, off_c, r2, outside_blocked):
    for k in range(poses.shape[0]):
        if not _point_clear(poses[k, 0], poses[k, 1], ox, oy, res, pad, status, mask, off_r, off_c, r2,
                            outside_blocked):
            return k
    return -1


@dataclass(frozen=True, eq=False)
class DiscClearance:
    """Exact test: a disc of `radius` [m] at each point keeps clear of every cell of `mask`.

    mask (rows, cols) bool over the grid's cells; outside the grid counts as masked when
    `outside_masked` (unexplored space), else as clear. radius 0 means: the point's own cell
    (half-open) is not masked.
    """

    mask: np.ndarray
    resolution: float
    origin: tuple[float, float]
    radius: float
    outside_masked: bool = False
    _pad: int = field(init=False, repr=False)
    _status: np.ndarray = field(init=False, repr=False)
    _mask: np.ndarray = field(init=False, repr=False)
    _off: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius) and self.radius >= 0):
            raise ValueError(f"DiscClearance.radius must be finite and >= 0 m, got {self.radius!r}")
        m = np.asarray(self.mask, dtype=bool)
        rc = self.radius / self.resolution  # radius in cells
        K = int(math.ceil(rc)) + 2
        pad = K + 1
        padded = np.pad(m, pad, constant_values=self.outside_masked)
        di = np.arange(-K, K + 1)
        DR, DC = np.meshgrid(di, di, indexing="ij")
        ar, ac = np.abs(DR), np.abs(DC)
        # over every point of cell c, distance to masked box o = c + (dr, dc): min and max [cells]
        dmin = np.hypot(np.maximum(ar - 1, 0), np.maximum(ac - 1, 0))
        dmax = np.hypot(ar, ac) if rc > 0 else np.full(ar.shape, np.inf)
        if rc > 0:
            surely_blocked = dmax < rc - _MARGIN
            can_block = dmin < rc + _MARGIN
        else:  # own cell only
            surely_blocked = (ar == 0) & (ac == 0)
            can_block = surely_blocked
        blocked = _shift_any(padded, DR[surely_blocked], DC[surely_blocked])
        maybe = _shift_any(padded, DR[can_block & ~surely_blocked], DC[can_block & ~surely_blocked])
        status = np.where(blocked, BLOCKED, np.where(maybe, UNDECIDED, SAFE)).astype(np.uint8)
        und = can_block & ~surely_blocked
        object.__setattr__(self, "_pad", pad)
        object.__setattr__(self, "_status", np.ascontiguousarray(status))
        object.__setattr__(self, "_mask", np.ascontiguousarray(padded))
        object.__setattr__(self, "_off", (np.ascontiguousarray(DR[und].astype(np.int64)),
                                          np.ascontiguousarray(DC[und].astype(np.int64))))

    def clear(self, xs, ys) -> np.ndarray:
        """(N,) bool: the disc at (xs[k], ys[k]) [m] keeps clear of the mask."""
        xs = np.ascontiguousarray(xs, dtype=np.float64).reshape(-1)
        ys = np.ascontiguousarray(ys, dtype=np.float64).reshape(-1)
        out = np.empty(xs.shape[0], dtype=np.bool_)
        _clear_kernel(xs, ys, self.origin[0], self.origin[1], self.resolution, self._pad, self._status,
                      self._mask, self._off[0], self._off[1], self.radius * self.radius, self.outside_masked, out)
        return out

    def all_clear(self, poses: np.ndarray) -> bool:
        """Whether the disc at every row (x, y, ...) of poses (N, >= 2) float64 C-contiguous keeps clear
        (the same test as `clear`, stopping at the first blocked pose)."""
        return _first_blocked_kernel(poses, self.origin[0], self.origin[1], self.resolution, self._pad, self._status,
                                     self._mask, self._off[0], self._off[1], self.radius * self.radius,
                                     self.outside_masked) < 0


def _shift_any(padded: np.ndarray, dr: np.ndarray, dc: np.ndarray) -> np.ndarray:
    """out[r, c] = any(padded[r + dr[k], c + dc[k]]) (zero outside), for every cell."""
    rows, cols = padded.shape
    out = np.zeros_like(padded)
    for a, b in zip(dr.tolist(), dc.tolist(), strict=True):
        r0, r1 = max(0, -a), min(rows, rows - a)
        c0, c1 = max(0, -b), min(cols, cols - b)
        if r0 < r1 and c0 < c1:
            out[r0:r1, c0:c1] |= padded[r0 + a : r1 + a, c0 + b : c1 + b]
    return out


def disc_clear_reference(mask: np.ndarray, resolution: float, origin, radius: float, outside_masked: bool,
                         x: float, y: float) -> bool:
    """Brute force of `DiscClearance.clear` for one point (tests): every masked cell, point-to-box distance."""
    rows, cols = mask.shape
    ox, oy = origin
    col = math.floor((x - ox) / resolution)
    row = math.floor((y - oy) / resolution)
    if outside_masked and not (0 <= row < rows and 0 <= col < cols):
        return False
    if radius == 0:
        return not (0 <= row < rows and 0 <= col < cols and bool(mask[row, col]))
    if outside_masked:
        # the unexplored outside: the disc must stay inside the grid's box
        x0, y0, x1, y1 = ox, oy, ox + cols * resolution, oy + rows * resolution
        if min(x - x0, x1 - x, y - y0, y1 - y) < radius:
            return False
    for r, c in zip(*np.nonzero(mask), strict=True):
        bx0, bx1 = ox + c * resolution, ox + (c + 1) * resolution
        by0, by1 = oy + r * resolution, oy + (r + 1) * resolution
        dx = max(bx0 - x, 0.0, x - bx1)
        dy = max(by0 - y, 0.0, y - by1)
        if dx * dx + dy * dy < radius * radius:
            return False
    return True
