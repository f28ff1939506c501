"""Which robot poses are valid: footprint clear of obstacles, not in unexplored space, enough map points.

A pose (x, y, theta) [m, m, rad] of base_link in map is valid when
1. the disc enclosing the footprint plus the clearance (radius `occupied_radius`) keeps clear of
   every occupied cell;
2. (when `unknown_blocked`) the disc of radius `unknown_radius` (0: the centre's own cell) keeps
   clear of every unexplored or frontier cell, outside the grid included;
3. the MAM predicts at least `min_map_points` (lambda) associated map points (0 = constraint off).

`StateChecker.valid(poses)` decides a batch: the cheap grid tests for all poses first, then the MAM
only for the poses that passed, in a coarse-to-fine order (`mam_strides`: every 32nd pose, then every 8th, then the rest) so
that a failing motion is usually found after a few MAM evaluations; the MAM itself prunes exactly
(mam.model). An optional cache keeps exact MAM values of poses seen before (keyed by their exact
floats); it belongs to one map version.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planner.grid import DiscClearance, PlanningGrid


@dataclass(frozen=True)
class ValidityConfig:
    """occupied_radius [m]: footprint radius + clearance; unknown_radius [m]: see the module docstring."""

    occupied_radius: float
    unknown_radius: float = 0.0
    unknown_blocked: bool = True
    min_map_points: int = 60

    def __post_init__(self) -> None:
        for name in ("occupied_radius", "unknown_radius"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"ValidityConfig.{name} must be finite and >= 0 m, got {v!r}")
        if self.min_map_points < 0:
            raise ValueError(f"ValidityConfig.min_map_points must be >= 0, got {self.min_map_points!r}")


@dataclass
class CheckStats:
    poses: int = 0  # poses asked about
    grid_rejected: int = 0
    mam_evaluated: int = 0  # MAM evaluations (cache misses)
    mam_cached: int = 0
    mam_rejected: int = 0


@dataclass(eq=False)
class StateChecker:
    """Validity of poses on one grid and one map-point model (see the module docstring).

    model: a mam.MapPointAssociationModel (or anything with predict(poses) -> int64), required when
    config.min_map_points > 0. cache: keep exact MAM values per pose (bounded by cache_size).
    """

    grid: PlanningGrid
    config: ValidityConfig
    model: object | None = None
    cache: bool = False
    cache_size: int = 200_000
    search_margin: float = 0.0
    stats: CheckStats = field(default_factory=CheckStats)
    mam_strides: tuple[int, ...] = (32, 8, 1)  # the coarse-to-fine order of the MAM tests (ends with 1)

    def __post_init__(self) -> None:
        if self.config.min_map_points > 0 and self.model is None:
            raise ValueError("a feature constraint (min_map_points > 0) needs a map-point model")
        g = self.grid
        self._occ = DiscClearance(g.occupied, g.resolution, g.origin, self.config.occupied_radius, False)
        self._unk = (DiscClearance(g.unknown, g.resolution, g.origin, self.config.unknown_radius, True)
                     if self.config.unknown_blocked else None)
        m = self.search_margin
        if not (math.isfinite(m) and m >= 0):
            raise ValueError(f"StateChecker.search_margin must be finite and >= 0 m, got {m!r}")
        if m > 0:
            self._occ_s = DiscClearance(g.occupied, g.resolution, g.origin, self.config.occupied_radius + m, False)
            self._unk_s = (DiscClearance(g.unknown, g.resolution, g.origin, self.config.unknown_radius + m, True)
                           if self.config.unknown_blocked else None)
        else:
            self._occ_s, self._unk_s = self._occ, self._unk
        self._cache: dict[bytes, int] = {}

    @property
    def constrained(self) -> bool:
        return self.config.min_map_points > 0

    def grid_valid(self, poses: np.ndarray, search: bool = False) -> np.ndarray:
        """(N,) bool: conditions 1 and 2 (search: with radii grown by search_margin)."""
        poses = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
        occ, unk = (self._occ_s, self._unk_s) if search else (self._occ, self._unk)
        ok = occ.clear(poses[:, 0], poses[:, 1])
        if unk is not None:
            ok &= unk.clear(poses[:, 0], poses[:, 1])
        return ok

    def unknown_clear(self, poses: np.ndarray) -> np.ndarray:
        """(N,) bool: condition 2 alone (all True when unexplored space is not blocked)."""
        poses = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
        if self._unk is None:
            return np.ones(len(poses), bool)
        return self._unk.clear(poses[:, 0], poses[:, 1])

    def occupied_clear(self, poses: np.ndarray) -> np.ndarray:
        poses = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
        return self._occ.clear(poses[:, 0], poses[:, 1])

    def mam(self, poses: np.ndarray) -> np.ndarray:
        """MAM values (int64) for poses (N, 3); -1 everywhere without a model."""
        poses = np.ascontiguousarray(poses, dtype=np.float64).reshape(-1, 3)
        if self.model is None:
            return np.full(len(poses), -1, np.int64)
        if not self.cache:
            self.stats.mam_evaluated += len(poses)
            return self.model.predict(poses)
        out = np.empty(len(poses), np.int64)
        keys = [poses[i].tobytes() for i in range(len(poses))]
        miss = [i for i, k in enumerate(keys) if k not in self._cache]
        hit = len(poses) - len(miss)
        self.stats.mam_cached += hit
        for i, k in enumerate(keys):
            v = self._cache.get(k)
            if v is not None:
                out[i] = v
        if miss:
            vals = self.model.predict(poses[miss])
            self.stats.mam_evaluated += len(miss)
            if len(self._cache) + len(miss) > self.cache_size:
                self._cache.clear()
            for i, v in zip(miss, vals.tolist(), strict=True):
                out[i] = v
                self._cache[keys[i]] = v
        return out

    def valid(self, poses: np.ndarray, mam_mask: np.ndarray | None = None, margin: int = 0,
              exempt: tuple[float, float] | None = None) -> bool:
        """Whether every pose of the batch is valid (stops at the first failure found).

        The search's test: the grid conditions with radii grown by `search_margin`, so that poses
        sampled at most 2 * search_margin apart on a straight line certify the whole line.
        exempt: poses at this position (the robot's own, turning in place there) need not keep lambda.
        """
        poses = np.ascontiguousarray(poses, dtype=np.float64).reshape(-1, 3)
        if exempt is not None:
            away = ~_at(poses, exempt)
            mam_mask = away if mam_mask is None else (np.asarray(mam_mask, bool) & away)
        n = len(poses)
        self.stats.poses += n
        if n == 0:
            return True
        if not (self._occ_s.all_clear(poses) and (self._unk_s is None or self._unk_s.all_clear(poses))):
            self.stats.grid_rejected += 1
            return False
        if not self.constrained:
            return True
        lam = self.config.min_map_points + margin
        if mam_mask is not None:
            poses = poses[mam_mask]
            n = len(poses)
        done = np.zeros(n, bool)
        for stride in self.mam_strides:
            idx = np.flatnonzero(~done[::stride]) * stride if stride > 1 else np.flatnonzero(~done)
            if len(idx):
                if (self.mam(poses[idx]) < lam).any():
                    self.stats.mam_rejected += 1
                    return False
                done[idx] = True
        return True

    def valid_each(self, poses: np.ndarray, exempt: tuple[float, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(valid (N,) bool, mam (N,) int64 or -1 where not evaluated): every pose decided.

        exempt: poses at this position need not keep lambda (see `valid`)."""
        poses = np.ascontiguousarray(poses, dtype=np.float64).reshape(-1, 3)
        ok = self.grid_valid(poses)
        m = np.full(len(poses), -1, np.int64)
        if self.model is not None and ok.any():
            m[ok] = self.mam(poses[ok])
            if self.constrained:
                keeps = m >= self.config.min_map_points
                if exempt is not None:
                    keeps |= _at(poses, exempt)
                ok &= keeps
        return ok, m


def _at(poses: np.ndarray, xy: tuple[float, float], eps: float = 1e-6) -> np.ndarray:
    """(N,) bool: the poses at position xy (turning in place there)."""
    return (np.abs(poses[:, 0] - xy[0]) <= eps) & (np.abs(poses[:, 1] - xy[1]) <= eps)
