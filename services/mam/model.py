"""The Map-points Association Model (paper section IV, eq. 3), fast path.

`MapPointAssociationModel(points, camera, config, grid)` prepares a map once (per map version) and
then predicts, for any batch of robot poses (x, y, theta) of base_link in map, how many map points
the VSLAM would associate there: the points that project into the image in front of the camera
(condition 1), lie inside their scale-invariance region (condition 2), are seen within alpha_max of
their mean viewing direction (condition 3) and, optionally, are not hidden behind an occupied grid
cell; each weighted by its association ratio, summed and floored.

The result equals `mam.reference.predict_reference` exactly for every pose. To get there fast:
- points whose weight is 0 are dropped (they never add anything);
- points are grouped into clusters (a cube of `cluster_size` metres times one of 26 directions of the
  mean viewing direction), each bounded by a sphere, a viewing-direction cone and its scale range,
  and clusters into groups (cubes of `group_size` metres) bounded by a sphere and a scale range;
  a group or cluster whose every point surely fails a condition (by a margin far above float
  rounding) is skipped for that pose; the remaining points get exactly the reference's tests;
- occlusion walks the grid (see `_kernels.occluded`) but decides with the reference's exact
  segment-cell test;
- weights are integers (units of 2**-32), so skipping and order change nothing in the sum.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mam import _kernels
from mam.types import DEFAULT_CONFIG, CameraModel, MamConfig, MapPointSet, OccupancyGrid

#: 26 unit directions (the non-zero vectors of {-1, 0, 1}^3) that bin the mean viewing directions.
_DIRS = np.array(
    [(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1) if (i, j, k) != (0, 0, 0)], dtype=np.float64
)
_DIRS /= np.linalg.norm(_DIRS, axis=1)[:, None]


@dataclass(frozen=True)
class _Clusters:
    start: np.ndarray  # (K + 1,) int64: cluster k holds sorted points start[k]:start[k+1]
    center: np.ndarray  # (K, 3) [m] map
    radius: np.ndarray  # (K,) [m], inflated
    axis: np.ndarray  # (K, 3) unit viewing-direction cone axis
    cos_a: np.ndarray  # (K,) cos(alpha_max + cone half-angle + margin)
    sin_a: np.ndarray
    prunable: np.ndarray  # (K,) bool: alpha_max + half-angle < pi/2 (the angle bound is valid)
    lo: np.ndarray  # (K,) [m] smallest lower bound of condition 2
    hi: np.ndarray  # (K,) [m] largest upper bound of condition 2
    g_start: np.ndarray  # (G + 1,) int64: group g holds clusters g_start[g]:g_start[g+1]
    g_center: np.ndarray  # (G, 3) [m]
    g_radius: np.ndarray  # (G,) [m], inflated
    g_lo: np.ndarray  # (G,) [m]
    g_hi: np.ndarray  # (G,) [m]


def _frustum_planes(camera: CameraModel) -> np.ndarray:
    """Unit normals (camera frame) of the half-spaces whose intersection holds condition 1."""
    fx, fy, cx, cy, W, H = camera.fx, camera.fy, camera.cx, camera.cy, float(camera.width), float(camera.height)
    n = np.array([[0.0, 0.0, 1.0], [fx, 0.0, cx], [-fx, 0.0, W - cx], [0.0, fy, cy], [0.0, -fy, H - cy]])
    return np.ascontiguousarray(n / np.linalg.norm(n, axis=1)[:, None])


def _bounding_spheres(pos: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre (box middle) and radius, inflated above rounding, of each run pos[start[k]:start[k+1]]."""
    seg = start[:-1]
    center = 0.5 * (np.minimum.reduceat(pos, seg, axis=0) + np.maximum.reduceat(pos, seg, axis=0))
    dist = np.linalg.norm(pos - np.repeat(center, np.diff(start), axis=0), axis=1)
    return center, np.maximum.reduceat(dist, seg) * (1.0 + 1e-9) + 1e-9


def _chebyshev_clearance(occ: np.ndarray, cap: int = 16) -> np.ndarray:
    """Per cell, the Chebyshev distance in cells to the nearest occupied cell, capped at cap (uint8)."""
    out = np.full(occ.shape, cap, dtype=np.uint8)
    reached = occ.copy()
    out[reached] = 0
    for k in range(1, cap):
        if reached.all():
            break
        grown = _dilate3(reached)
        out[grown & ~reached] = k
        reached = grown
    return np.ascontiguousarray(out)


def _dilate3(occ: np.ndarray) -> np.ndarray:
    """3x3 dilation of a boolean grid: cells with an occupied cell among their 8 neighbours or themselves."""
    p = np.pad(occ, 1)
    out = np.zeros_like(occ)
    rows, cols = occ.shape
    for dj in range(3):
        for di in range(3):
            out |= p[dj : dj + rows, di : di + cols]
    return out


class MapPointAssociationModel:
    """Predicts associated map points for poses of base_link in map (a prepared map; pure, no I/O).

    points: the map points; camera: intrinsics and T_base_camera; config: conditions and limits;
    grid: occupancy grid in map, required when config.occlusion is on. cluster_size, group_size [m]:
    edges of the fine cubes (split further by viewing direction) and of the coarse cubes that group
    points for pruning; any values give the same counts, only the speed changes.
    """

    def __init__(
        self,
        points: MapPointSet,
        camera: CameraModel,
        config: MamConfig = DEFAULT_CONFIG,
        grid: OccupancyGrid | None = None,
        cluster_size: float = 0.5,
        group_size: float = 1.0,
    ) -> None:
        if config.occlusion and grid is None:
            raise ValueError("MamConfig.occlusion needs an OccupancyGrid")
        if not (math.isfinite(cluster_size) and cluster_size > 0):
            raise ValueError(f"cluster_size must be finite and > 0 m, got {cluster_size!r}")
        if not (math.isfinite(group_size) and group_size > 0):
            raise ValueError(f"group_size must be finite and > 0 m, got {group_size!r}")
        self.points = points
        self.camera = camera
        self.config = config
        self.grid = grid
        self.cluster_size = float(cluster_size)
        self.group_size = float(group_size)
        self._planes = _frustum_planes(camera)
        self._T = np.ascontiguousarray(camera.T_base_camera, dtype=np.float64)
        b_scales, b_margins = config.border_table(camera.width)
        self._b_scales = np.array(b_scales, dtype=np.float64)
        self._b_margins = np.array(b_margins, dtype=np.float64)
        self._prepare_points()
        if config.occlusion:
            assert grid is not None
            self._occ = np.ascontiguousarray(grid.occupied, dtype=np.uint8)
            self._clear = _chebyshev_clearance(grid.occupied)
            self._grid_origin = grid.origin
            self._res = grid.resolution
        else:
            self._occ = np.zeros((1, 1), np.uint8)
            self._clear = np.zeros((1, 1), np.uint8)
            self._grid_origin = (0.0, 0.0)
            self._res = 1.0

    def _prepare_points(self) -> None:
        cfg = self.config
        pts = self.points
        w = pts.weights(cfg)
        keep = np.flatnonzero(w > 0)
        pos = pts.positions[keep]
        nrm = pts.normals[keep]
        lo = np.maximum(cfg.scale_near * pts.d_min[keep], cfg.distance_min)
        hi = np.minimum(cfg.scale_far * pts.d_max[keep], cfg.distance_max)
        dmax = pts.d_max[keep]
        w = w[keep]
        n = len(keep)
        if n == 0:
            self._pos = np.zeros((0, 3))
            self._nrm = np.zeros((0, 3))
            self._lo = self._hi = self._dmax = np.zeros(0)
            self._w = np.zeros(0, np.int64)
            z = np.zeros(0)
            e = np.zeros(1, np.int64)
            self._clusters = _Clusters(
                e, np.zeros((0, 3)), z, np.zeros((0, 3)), z, z, np.zeros(0, bool), z, z, e, np.zeros((0, 3)), z, z, z
            )
            return
        group = np.floor(pos / self.group_size).astype(np.int64)
        tile = np.floor(pos / self.cluster_size).astype(np.int64)
        nbin = np.argmax(nrm @ _DIRS.T, axis=1)
        order = np.lexsort((nbin, tile[:, 2], tile[:, 1], tile[:, 0], group[:, 2], group[:, 1], group[:, 0]))
        pos, nrm, lo, hi, w, dmax = pos[order], nrm[order], lo[order], hi[order], w[order], dmax[order]
        group, tile, nbin = group[order], tile[order], nbin[order]
        g_change = np.any(group[1:] != group[:-1], axis=1)
        change = g_change | np.any(tile[1:] != tile[:-1], axis=1) | (nbin[1:] != nbin[:-1])
        start = np.concatenate(([0], np.flatnonzero(change) + 1, [n])).astype(np.int64)
        seg = start[:-1]
        center, radius = _bounding_spheres(pos, start)
        counts = np.diff(start)
        # Groups: runs of clusters in the same coarse cube.
        p_start = np.concatenate(([0], np.flatnonzero(g_change) + 1, [n])).astype(np.int64)
        g_start = np.searchsorted(start, p_start).astype(np.int64)
        g_center, g_radius = _bounding_spheres(pos, p_start)
        axis = np.add.reduceat(nrm, seg, axis=0)
        norm = np.linalg.norm(axis, axis=1)
        fallback = _DIRS[nbin[seg]]
        axis = np.where(norm[:, None] > 1e-6, axis / np.where(norm > 1e-6, norm, 1.0)[:, None], fallback)
        cosang = np.einsum("ij,ij->i", nrm, np.repeat(axis, counts, axis=0))
        beta = np.maximum.reduceat(np.arccos(np.clip(cosang, -1.0, 1.0)), seg)
        A = cfg.alpha_max + beta + 1e-7
        prunable = A < 0.5 * math.pi - 1e-6
        self._pos = np.ascontiguousarray(pos)
        self._nrm = np.ascontiguousarray(nrm)
        self._lo = np.ascontiguousarray(lo)
        self._hi = np.ascontiguousarray(hi)
        self._w = np.ascontiguousarray(w)
        self._dmax = np.ascontiguousarray(dmax, dtype=np.float64)
        self._clusters = _Clusters(
            start=start,
            center=np.ascontiguousarray(center),
            radius=radius,
            axis=np.ascontiguousarray(axis),
            cos_a=np.cos(A),
            sin_a=np.sin(A),
            prunable=prunable,
            lo=np.minimum.reduceat(lo, seg),
            hi=np.maximum.reduceat(hi, seg),
            g_start=g_start,
            g_center=np.ascontiguousarray(g_center),
            g_radius=g_radius,
            g_lo=np.minimum.reduceat(lo, p_start[:-1]),
            g_hi=np.maximum.reduceat(hi, p_start[:-1]),
        )

    @property
    def n_clusters(self) -> int:
        return int(self._clusters.start.shape[0] - 1)

    @property
    def n_candidate_points(self) -> int:
        """Points with a non-zero weight (the others are dropped at preparation)."""
        return int(self._w.shape[0])

    def predict(self, poses_map_base, parallel: bool = False) -> np.ndarray:
        """Predicted associated map points (int64, (P,)) for poses (P, 3): x, y [m], theta [rad] in map.

        parallel: spread poses over numba's threads (same result); off by default.
        """
        poses = np.asarray(poses_map_base, dtype=np.float64)
        if poses.ndim == 1 and poses.shape == (3,):
            poses = poses[None, :]
        if poses.ndim != 2 or poses.shape[1] != 3:
            raise ValueError(f"poses must have shape (P, 3) (x, y, theta), got {poses.shape}")
        if not np.all(np.isfinite(poses)):
            raise ValueError("poses must be finite")
        P = poses.shape[0]
        out = np.zeros(P, dtype=np.int64)
        if P == 0 or self._w.shape[0] == 0:
            return out
        px = np.ascontiguousarray(poses[:, 0])
        py = np.ascontiguousarray(poses[:, 1])
        # libm's cos and sin, exactly as the reference computes them (numpy's SIMD ones may differ in the last bit).
        pc = np.fromiter(map(math.cos, poses[:, 2].tolist()), dtype=np.float64, count=P)
        ps = np.fromiter(map(math.sin, poses[:, 2].tolist()), dtype=np.float64, count=P)
        cam, cfg, k = self.camera, self.config, self._clusters
        kernel = _kernels.predict_batch_parallel if parallel else _kernels.predict_batch
        kernel(
            px,
            py,
            pc,
            ps,
            out,
            self._T,
            self._planes,
            (cam.fx, cam.fy, cam.cx, cam.cy, float(cam.width), float(cam.height)),
            (cfg.cos_alpha_max, cfg.occlusion_margin, self._b_scales, self._b_margins),
            (cfg.fov, cfg.scale, cfg.angle, cfg.occlusion, cfg.fov and cfg.border_px > 0.0),
            (k.g_start, k.g_center, k.g_radius, k.g_lo, k.g_hi),
            (k.start, k.center, k.radius, k.axis, k.cos_a, k.sin_a, k.prunable, k.lo, k.hi),
            (self._pos, self._nrm, self._lo, self._hi, self._w, self._dmax),
            (self._occ, self._clear, self._grid_origin[0], self._grid_origin[1], self._res),
        )
        return out

    def predict_one(self, x: float, y: float, theta: float) -> int:
        """Predicted associated map points at one pose x, y [m], theta [rad] of base_link in map."""
        return int(self.predict(np.array([[x, y, theta]], dtype=np.float64))[0])


def predict(
    points: MapPointSet,
    camera: CameraModel,
    poses_map_base,
    config: MamConfig = DEFAULT_CONFIG,
    grid: OccupancyGrid | None = None,
) -> np.ndarray:
    """One-shot: prepare the map and predict for poses (P, 3); int64 (P,). Keep a model to reuse the preparation."""
    return MapPointAssociationModel(points, camera, config, grid).predict(poses_map_base)
