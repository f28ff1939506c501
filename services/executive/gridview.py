"""The executive's view of the mapper's grid: line of sight to frontiers, and "is the path ahead blocked?".

Pure (numpy). The occupancy layer holds robot.map.v1 CellState values (0 unexplored, 1 free, 2 occupied,
3 frontier); cell (row j, col i) covers [ox + i*res, ox + (i+1)*res) x [oy + j*res, oy + (j+1)*res).

`GridState` keeps the layer up to date from the versioned messages: a full snapshot replaces it, a delta
(base_version = the version held) overwrites its patches (and may grow the grid: width, height and origin
describe the grid after the message); anything else is a gap, for which the caller asks the mapper's
snapshot queryable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

UNEXPLORED, FREE, OCCUPIED, FRONTIER = 0, 1, 2, 3


@dataclass(frozen=True, eq=False)
class GridView:
    occupancy: np.ndarray  # (H, W) uint8 CellState
    resolution: float  # [m]
    origin: tuple[float, float]  # (x, y) of cell (0, 0)'s corner in map [m]
    version: int = 0

    def cells(self, xs: np.ndarray, ys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rows, cols, inside) of points in map."""
        c = np.floor((np.asarray(xs) - self.origin[0]) / self.resolution).astype(np.int64)
        r = np.floor((np.asarray(ys) - self.origin[1]) / self.resolution).astype(np.int64)
        h, w = self.occupancy.shape
        inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        return r, c, inside

    def state_at(self, xs, ys) -> np.ndarray:
        r, c, inside = self.cells(xs, ys)
        out = np.full(np.shape(r), UNEXPLORED, np.uint8)
        out[inside] = self.occupancy[r[inside], c[inside]]
        return out

    def line_of_sight(self, a: tuple[float, float], b: tuple[float, float], through_unknown: bool = False) -> bool:
        """No occupied or unexplored cell on the segment a-b (sampled at a quarter cell); the end cell b itself
        may be anything (a frontier cluster's centre lies at the edge of what is known). through_unknown: only
        occupied cells block (nothing known to be in the way)."""
        d = math.hypot(b[0] - a[0], b[1] - a[1])
        n = max(2, int(math.ceil(d / (0.25 * self.resolution))) + 1)
        f = np.linspace(0.0, 1.0, n)
        xs, ys = a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])
        st = self.state_at(xs, ys)
        rb, cb, _ = self.cells(np.array([b[0]]), np.array([b[1]]))
        r, c, _ = self.cells(xs, ys)
        not_end = ~((r == rb[0]) & (c == cb[0]))
        blocks = (st == OCCUPIED) if through_unknown else ((st == OCCUPIED) | (st == UNEXPLORED))
        return not bool(np.any(blocks & not_end))

    def clearance(self, x: float, y: float, within: float = 1.0) -> float:
        """Distance [m] from (x, y) to the nearest occupied cell (its box), `within` at most (inf beyond)."""
        res = self.resolution
        r, c, _ = self.cells(np.array([x]), np.array([y]))
        k = int(math.ceil(within / res)) + 1
        h, w = self.occupancy.shape
        r0, r1, c0, c1 = max(0, r[0] - k), min(h, r[0] + k + 1), max(0, c[0] - k), min(w, c[0] + k + 1)
        if r0 >= r1 or c0 >= c1:
            return math.inf
        rr, cc = np.nonzero(self.occupancy[r0:r1, c0:c1] == OCCUPIED)
        if rr.size == 0:
            return math.inf
        cx = self.origin[0] + (cc + c0 + 0.5) * res
        cy = self.origin[1] + (rr + r0 + 0.5) * res
        dx = np.maximum(np.abs(x - cx) - 0.5 * res, 0.0)
        dy = np.maximum(np.abs(y - cy) - 0.5 * res, 0.0)
        d = float(np.sqrt(dx * dx + dy * dy).min())
        return d if d <= within else math.inf

    def blocked(self, xs: np.ndarray, ys: np.ndarray, radius: float) -> tuple[bool, tuple[float, float] | None]:
        """(True, where) if an occupied cell lies within `radius` of one of the points (the robot's disc)."""
        xs, ys = np.asarray(xs, float), np.asarray(ys, float)
        if xs.size == 0:
            return False, None
        occ_r, occ_c = np.nonzero(self.occupancy == OCCUPIED)
        if occ_r.size == 0:
            return False, None
        res = self.resolution
        # centres of occupied cells near the points' bounding box only
        cx = self.origin[0] + (occ_c + 0.5) * res
        cy = self.origin[1] + (occ_r + 0.5) * res
        pad = radius + res
        near = (cx > xs.min() - pad) & (cx < xs.max() + pad) & (cy > ys.min() - pad) & (cy < ys.max() + pad)
        cx, cy = cx[near], cy[near]
        if cx.size == 0:
            return False, None
        # distance from each point to each cell box (a cell is a box, not its centre)
        dx = np.maximum(np.abs(xs[:, None] - cx[None, :]) - 0.5 * res, 0.0)
        dy = np.maximum(np.abs(ys[:, None] - cy[None, :]) - 0.5 * res, 0.0)
        hit = (dx * dx + dy * dy) < radius * radius
        if not hit.any():
            return False, None
        i, j = np.argwhere(hit)[0]
        return True, (float(cx[j]), float(cy[j]))


class GridGap(Exception):
    """A delta that does not apply to the version held: ask for a full snapshot."""


class GridState:
    """The occupancy layer kept current from snapshots and deltas (`apply`)."""

    LAYER = "occupancy"

    def __init__(self) -> None:
        self.map_id = ""
        self.version = 0
        self._occ: np.ndarray | None = None
        self.resolution = 0.0
        self.origin = (0.0, 0.0)
        self.applied = 0

    @property
    def view(self) -> GridView | None:
        if self._occ is None:
            return None
        return GridView(self._occ, self.resolution, self.origin, self.version)

    def apply(self, map_id: str, version: int, full: bool, base_version: int, resolution: float,
              width: int, height: int, origin: tuple[float, float], layers: dict[str, np.ndarray],
              patches: list[tuple[str, int, int, np.ndarray]]) -> None:
        """Apply one message; GridGap when it is a delta that does not follow what is held."""
        if full:
            occ = layers.get(self.LAYER)
            if occ is None or occ.shape != (height, width):
                raise ValueError(f"snapshot without an {self.LAYER!r} layer of shape ({height}, {width})")
            self._occ = np.array(occ, np.uint8, copy=True)
        else:
            if self._occ is None or map_id != self.map_id or base_version != self.version:
                raise GridGap(f"delta {base_version}->{version} of map {map_id!r}, holding {self.version} of "
                              f"{self.map_id!r}")
            self._occ = _regrid(self._occ, self.origin, origin, resolution, height, width)
            for layer, row, col, data in patches:
                if layer != self.LAYER:
                    continue
                h, w = data.shape
                if row + h > height or col + w > width:
                    raise ValueError(f"patch at ({row}, {col}) of {h}x{w} outside the {height}x{width} grid")
                self._occ[row:row + h, col:col + w] = data
        self.map_id, self.version, self.resolution, self.origin = map_id, version, resolution, origin
        self.applied += 1


def _regrid(occ: np.ndarray, old_origin, new_origin, res: float, height: int, width: int) -> np.ndarray:
    """The layer moved into a grid of the new size and origin (new cells unexplored)."""
    if occ.shape == (height, width) and old_origin == new_origin:
        return occ
    out = np.zeros((height, width), np.uint8)
    dc = int(round((old_origin[0] - new_origin[0]) / res))
    dr = int(round((old_origin[1] - new_origin[1]) / res))
    h, w = occ.shape
    r0, c0 = max(0, dr), max(0, dc)
    r1, c1 = min(height, dr + h), min(width, dc + w)
    if r1 > r0 and c1 > c0:
        out[r0:r1, c0:c1] = occ[r0 - dr:r1 - dr, c0 - dc:c1 - dc]
    return out
