"""The planner's copies of the versioned maps: the mapper's grid layers and the VSLAM's map points.

Pure (numpy). Each store applies a full snapshot (replaces everything) or a delta whose base_version is
the version held and whose map id is the one held; anything else raises `VersionGap`, and the caller
asks the publisher's snapshot queryable (CONTRACTS.md: map-like data).

Grid: layers "occupancy" (uint8 CellState) and "cost" (uint8, optional); a delta overwrites patches and
may grow the grid (width, height and origin describe the grid after the message; new cells unexplored,
cost 0). Map points: a delta carries added or updated points and `removed_ids`.
"""

from __future__ import annotations

import numpy as np

from mam.types import MapPointSet
from planner.grid import PlanningGrid

LAYERS = ("occupancy", "cost")


class VersionGap(Exception):
    """A delta that does not follow the version held: ask for a full snapshot."""


class GridStore:
    def __init__(self) -> None:
        self.map_id = ""  # the grid's own id (a new one whenever the mapper starts a new grid)
        self.source_map_id = ""  # the VSLAM map the grid was built in ("" for an odometry-built grid)
        self.version = 0
        self.resolution = 0.0
        self.origin = (0.0, 0.0)
        self.layers: dict[str, np.ndarray] = {}
        self.updated_at = -1.0  # clock time of the last applied message [s]
        self._grid: PlanningGrid | None = None

    @property
    def empty(self) -> bool:
        return "occupancy" not in self.layers

    def apply(self, map_id: str, version: int, full: bool, base_version: int, resolution: float, width: int,
              height: int, origin: tuple[float, float], layers: dict[str, np.ndarray],
              patches: list[tuple[str, int, int, np.ndarray]], now: float = 0.0, source_map_id: str = "") -> None:
        if not (resolution > 0) or width <= 0 or height <= 0:
            raise ValueError(f"grid of {width}x{height} cells at {resolution} m is not a grid")
        if full:
            occ = layers.get("occupancy")
            if occ is None or occ.shape != (height, width):
                raise ValueError(f"snapshot without an 'occupancy' layer of shape ({height}, {width})")
            new = {k: np.array(v, np.uint8, copy=True) for k, v in layers.items() if k in LAYERS and v.shape == (height, width)}
        else:
            if self.empty or map_id != self.map_id or base_version != self.version:
                raise VersionGap(f"grid delta {base_version}->{version} of map {map_id!r}, holding {self.version} "
                                 f"of {self.map_id!r}")
            new = {k: _regrid(v, self.origin, origin, resolution, height, width) for k, v in self.layers.items()}
            for layer, row, col, data in patches:
                if layer not in LAYERS:
                    continue
                h, w = data.shape
                if row + h > height or col + w > width:
                    raise ValueError(f"patch at ({row}, {col}) of {h}x{w} outside the {height}x{width} grid")
                if layer not in new:
                    new[layer] = np.zeros((height, width), np.uint8)
                new[layer][row:row + h, col:col + w] = data
        self.layers = new
        self.map_id, self.version, self.resolution, self.origin = map_id, version, resolution, origin
        self.source_map_id = source_map_id
        self.updated_at = now
        self._grid = None

    def grid(self) -> PlanningGrid:
        """The current snapshot as a PlanningGrid (built once per version)."""
        if self.empty:
            raise LookupError("no grid received yet")
        if self._grid is None:
            self._grid = PlanningGrid(self.layers["occupancy"], self.resolution, self.origin,
                                      self.layers.get("cost"), self.map_id, self.version)
        return self._grid


def _regrid(a: np.ndarray, old_origin, new_origin, res: float, height: int, width: int) -> np.ndarray:
    if a.shape == (height, width) and tuple(old_origin) == tuple(new_origin):
        return a.copy()
    out = np.zeros((height, width), a.dtype)
    dc = int(round((old_origin[0] - new_origin[0]) / res))
    dr = int(round((old_origin[1] - new_origin[1]) / res))
    h, w = a.shape
    r0, c0 = max(0, dr), max(0, dc)
    r1, c1 = min(height, dr + h), min(width, dc + w)
    if r1 > r0 and c1 > c0:
        out[r0:r1, c0:c1] = a[r0 - dr:r1 - dr, c0 - dc:c1 - dc]
    return out


class MapPointStore:
    _FIELDS = ("positions", "normals", "d_min", "d_max", "n_visible", "n_found")
    _DECAYED = ("visible_decayed", "found_decayed")

    def __init__(self) -> None:
        self.map_id = ""
        self.version = 0
        self.received = False
        self._ids = np.zeros(0, np.uint64)
        self._cols: dict[str, np.ndarray] = {}
        self._dec: dict[str, np.ndarray] | None = None
        self._set: MapPointSet | None = MapPointSet.empty()

    def apply(self, map_id: str, version: int, full: bool, base_version: int, points: MapPointSet,
              removed: list[int]) -> None:
        if full:
            ids = points.ids.copy()
            cols = {f: np.array(getattr(points, f), copy=True) for f in self._FIELDS}
            dec = ({f: np.array(getattr(points, f), copy=True) for f in self._DECAYED} if points.has_decayed
                   else None)
        else:
            if not self.received or map_id != self.map_id or base_version != self.version:
                raise VersionGap(f"map-point delta {base_version}->{version} of map {map_id!r}, holding "
                                 f"{self.version} of {self.map_id!r}")
            keep = ~np.isin(self._ids, np.asarray(list(removed), np.uint64)) & ~np.isin(self._ids, points.ids)
            ids = np.concatenate([self._ids[keep], points.ids])
            cols = {f: np.concatenate([self._cols[f][keep], getattr(points, f)]) for f in self._FIELDS}
            # forgotten counts only if the held points and the delta both have them (else the cumulative ratio)
            dec = ({f: np.concatenate([self._dec[f][keep], getattr(points, f)]) for f in self._DECAYED}
                   if self._dec is not None and points.has_decayed else None)
        self._ids, self._cols, self._dec = ids, cols, dec
        self.map_id, self.version, self.received = map_id, version, True
        self._set = None

    def points(self) -> MapPointSet:
        if self._set is None:
            c = self._cols
            self._set = MapPointSet(self._ids, c["positions"], c["normals"], c["d_min"], c["d_max"],
                                    c["n_visible"], c["n_found"],
                                    *((self._dec["visible_decayed"], self._dec["found_decayed"])
                                      if self._dec is not None else ()))
        return self._set

    def __len__(self) -> int:
        return int(self._ids.shape[0])
