"""Plain value types of the Map-points Association Model: config, map points, grid.

The camera is the stack's one pinhole model, `runtime.camera.CameraModel` (re-exported here).

Units are SI (metres, radians). Frames: `map` (x forward, y left, z up at the first VSLAM frame),
`base_link` (robot centre on the floor), `camera` (optical frame: z forward, x right, y down).
Every array is stored as a read-only float64 / int64 copy, so a value cannot change under a model
built from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from runtime.camera import CameraModel

__all__ = ["CameraModel", "MamConfig", "MapPointSet", "OccupancyGrid", "DEFAULT_CONFIG", "PAPER_CODE", "RATIO_ONE",
           "RATIO_SHIFT"]

#: Fixed-point unit of the association-ratio weights: a weight of 1.0 is RATIO_ONE.
RATIO_SHIFT = 32
RATIO_ONE = 1 << RATIO_SHIFT


@dataclass(frozen=True)
class MamConfig:
    """What the model checks, and how strictly.

    alpha_max: viewing-angle limit [rad] between the current viewing ray and the point's mean
        viewing direction (condition 3); 30 deg as in the paper. Must be in (0, pi).
    scale_near, scale_far: slack on the scale-invariance region; a point counts when
        scale_near * d_min <= d <= scale_far * d_max (ORB-SLAM2's isInFrustum uses 0.8 and 1.2 and
        closed bounds; the paper writes the open interval (d_min, d_max): scale_near=1, scale_far=1).
    distance_min, distance_max: [m] a global range on top of the scale region (condition 2 then
        reads max(scale_near*d_min, distance_min) <= d <= min(scale_far*d_max, distance_max)); the
        paper's code uses 0.5 and 6 m; the default (0, inf) leaves only the per-point region.
    occlusion_margin: [m] an occupied cell hides a point only if the ray, in the floor plane, meets
        it more than this distance before the point (see `OccupancyGrid`); so a point on or just
        inside a wall surface still counts.
    border_px, border_scale, border_levels, feature_width: the detector's border (part of condition 1,
        beyond the paper): ORB finds no keypoint within its edge threshold (border_px, 19 px in the
        VSLAM's OpenCV ORB) of the border of each pyramid level, i.e. border_px * border_scale**k px
        at level k in the full image, and the tracker searches levels k-1..k+1 around a point's
        predicted level k. So a point counts only when its projection lies at least
        m_k = border_px * border_scale**max(k - 1, 0) * (camera.width / feature_width) px inside the
        image, k = the smallest level in 0..border_levels-1 with dist * border_scale**k >= d_max
        (ORB-SLAM's PredictScale, ceil(log(d_max / dist) / log(scale)), without logarithms), or the
        last. feature_width: the width of the images the VSLAM extracts features from (the stack:
        320); the margin scales to the camera model's width. border_px = 0 switches it off.
    ratio_prior_found, ratio_prior_visible: pseudo-counts added to each point's counts before the
        ratio, v = (min(n_found, n_visible) + ratio_prior_found) / (n_visible + ratio_prior_visible)
        (a Beta prior of mean found/visible; integers, so the weights stay exact). 0, 0 is the paper's
        n_a / n_s. 0 <= ratio_prior_found <= ratio_prior_visible.
    ratio_forget, forget_prior_found, forget_prior_visible: with ratio_forget (the default) and points that
        carry forgotten counts (MapPointSet.visible_decayed / found_decayed, the VSLAM's counts forgotten by its
        ratio_forget per sighting), v = (min(f, s) + forget_prior_found) / (s + forget_prior_visible) with f, s the
        forgotten found / visible counts, instead of the cumulative ratio above (which points without forgotten
        counts, from an older publisher, still use). The cumulative ratio is not stationary: points seen 100+
        times were found at 0.25 of their sightings but weighed 0.49, fresh ones found at 0.61-0.65 but weighed 0.5
        (services/mam/README.md). Floats, 0 <= forget_prior_found <= forget_prior_visible; (1, 2) measured best
        of (0,0), (0,1), (1,1), (0.6,1), (1,2) with forgetting 0.9-0.95 (bench-mam-validation).
    fov, scale, angle, ratio, occlusion: switch each term on or off (ablation). With ratio off
        every counted point weighs 1. occlusion needs a grid given to the model.
    """

    alpha_max: float = math.radians(30.0)
    scale_near: float = 1.0
    scale_far: float = 1.0
    distance_min: float = 0.0
    distance_max: float = math.inf
    occlusion_margin: float = 0.08
    border_px: float = 19.0
    border_scale: float = 1.2
    border_levels: int = 8
    feature_width: int = 320
    ratio_prior_found: int = 0
    ratio_prior_visible: int = 1
    ratio_forget: bool = True
    forget_prior_found: float = 1.0
    forget_prior_visible: float = 2.0
    fov: bool = True
    scale: bool = True
    angle: bool = True
    ratio: bool = True
    occlusion: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.alpha_max) and 0.0 < self.alpha_max < math.pi):
            raise ValueError(f"MamConfig.alpha_max must be in (0, pi) rad, got {self.alpha_max!r}")
        if not (math.isfinite(self.scale_near) and self.scale_near > 0.0):
            raise ValueError(f"MamConfig.scale_near must be finite and > 0, got {self.scale_near!r}")
        if not (math.isfinite(self.scale_far) and self.scale_far > 0.0):
            raise ValueError(f"MamConfig.scale_far must be finite and > 0, got {self.scale_far!r}")
        if not (math.isfinite(self.distance_min) and 0.0 <= self.distance_min < self.distance_max):
            raise ValueError(
                f"MamConfig.distance_min must be finite, >= 0 and < distance_max, got {self.distance_min!r}, {self.distance_max!r}"
            )
        if not (math.isfinite(self.occlusion_margin) and self.occlusion_margin >= 0.0):
            raise ValueError(f"MamConfig.occlusion_margin must be finite and >= 0 m, got {self.occlusion_margin!r}")
        if not (math.isfinite(self.border_px) and self.border_px >= 0.0):
            raise ValueError(f"MamConfig.border_px must be finite and >= 0, got {self.border_px!r}")
        if not (math.isfinite(self.border_scale) and self.border_scale >= 1.0):
            raise ValueError(f"MamConfig.border_scale must be finite and >= 1, got {self.border_scale!r}")
        for name in ("border_levels", "feature_width"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 100_000:
                raise ValueError(f"MamConfig.{name} must be a positive int, got {v!r}")
        for name in ("ratio_prior_found", "ratio_prior_visible"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < 2**31:
                raise ValueError(f"MamConfig.{name} must be an int in [0, 2**31), got {v!r}")
        if self.ratio_prior_found > self.ratio_prior_visible:
            raise ValueError("MamConfig.ratio_prior_found must not exceed ratio_prior_visible")
        for name in ("forget_prior_found", "forget_prior_visible"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not (math.isfinite(v) and 0.0 <= v < 2.0**31):
                raise ValueError(f"MamConfig.{name} must be a finite number in [0, 2**31), got {v!r}")
        if self.forget_prior_found > self.forget_prior_visible:
            raise ValueError("MamConfig.forget_prior_found must not exceed forget_prior_visible")
        for name in ("fov", "scale", "angle", "ratio", "ratio_forget", "occlusion"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"MamConfig.{name} must be a bool, got {getattr(self, name)!r}")

    def border_table(self, camera_width: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(level scales border_scale**k, margins m_k [px]) for k = 0..border_levels-1, as Python floats:
        the one definition both the reference and the fast path use."""
        f = self.border_px * (float(camera_width) / float(self.feature_width))
        scales = tuple(self.border_scale**k for k in range(self.border_levels))
        margins = tuple(f * scales[max(k - 1, 0)] for k in range(self.border_levels))
        return scales, margins

    @property
    def cos_alpha_max(self) -> float:
        """cos(alpha_max): condition 3 compares cosines, never angles."""
        return math.cos(self.alpha_max)


#: The default, calibrated against what our VSLAM associates (services/mam/README.md, "Calibration"):
#: alpha_max 30 deg, the paper's (d_min, d_max) without slack, the detector's border at the predicted
#: level, ratio (f + 1) / (s + 2) of the forgotten counts (n_found / (n_visible + 1) without them), no occlusion.
DEFAULT_CONFIG = MamConfig()
#: The paper's code's model (the default before calibration): ORB-SLAM2's [0.8 d_min, 1.2 d_max], no
#: detector border, ratio n_found / n_visible.
PAPER_CODE = MamConfig(scale_near=0.8, scale_far=1.2, border_px=0.0, ratio_prior_visible=0, ratio_forget=False)


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True, order="C")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class MapPointSet:
    """Map points as a struct of arrays (the MapPoints message), validated.

    ids (N,) uint64; positions (N, 3) [m] in map; normals (N, 3): the mean viewing direction,
    ORB-SLAM's convention: the mean over observing keyframes of the unit vector from the camera
    centre TO the point (so on a wall it points into the wall); stored normalised to unit length.
    d_min, d_max (N,) [m]: scale-invariance region, 0 <= d_min <= d_max. n_visible, n_found (N,)
    int64 >= 0: times the point was predicted visible and times it was associated. visible_decayed,
    found_decayed (N,) float64 >= 0 or both None: the same counts forgotten per sighting (the VSLAM's
    Map.vis_decay / found_decay); None (an older publisher): the model uses the cumulative ratio.
    """

    ids: np.ndarray
    positions: np.ndarray
    normals: np.ndarray
    d_min: np.ndarray
    d_max: np.ndarray
    n_visible: np.ndarray
    n_found: np.ndarray
    visible_decayed: np.ndarray | None = None
    found_decayed: np.ndarray | None = None

    def __post_init__(self) -> None:
        ids = np.asarray(self.ids)
        n = ids.shape[0] if ids.ndim == 1 else -1
        if ids.ndim != 1:
            raise ValueError(f"MapPointSet.ids must be 1-D, got shape {ids.shape}")
        if ids.size and (not np.issubdtype(ids.dtype, np.integer) or (ids.dtype.kind == "i" and ids.min() < 0)):
            raise ValueError("MapPointSet.ids must be non-negative integers")
        object.__setattr__(self, "ids", _frozen(ids.astype(np.uint64)))
        for name in ("positions", "normals"):
            a = np.asarray(getattr(self, name), dtype=np.float64)
            if a.shape != (n, 3):
                raise ValueError(f"MapPointSet.{name} must have shape ({n}, 3), got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError(
                    f"MapPointSet.{name} must be finite (first bad index {int(np.argmin(np.isfinite(a).all(axis=1)))})"
                )
            if name == "normals":
                norm = np.sqrt(np.einsum("ij,ij->i", a, a))
                bad = np.flatnonzero(~(norm > 1e-9))
                if bad.size:
                    raise ValueError(f"MapPointSet.normals must be non-zero (index {int(bad[0])})")
                a = a / norm[:, None]
            object.__setattr__(self, name, _frozen(a))
        for name in ("d_min", "d_max"):
            a = np.asarray(getattr(self, name), dtype=np.float64)
            if a.shape != (n,):
                raise ValueError(f"MapPointSet.{name} must have shape ({n},), got {a.shape}")
            if not np.all(np.isfinite(a)) or np.any(a < 0):
                raise ValueError(f"MapPointSet.{name} must be finite and >= 0")
            object.__setattr__(self, name, _frozen(a))
        if np.any(self.d_min > self.d_max):
            raise ValueError(
                f"MapPointSet.d_min must be <= d_max (index {int(np.flatnonzero(self.d_min > self.d_max)[0])})"
            )
        for name in ("n_visible", "n_found"):
            a = np.asarray(getattr(self, name))
            if a.shape != (n,):
                raise ValueError(f"MapPointSet.{name} must have shape ({n},), got {a.shape}")
            if a.size and (not np.issubdtype(a.dtype, np.integer) or a.min() < 0 or a.max() > 0xFFFFFFFF):
                raise ValueError(f"MapPointSet.{name} must be integers in [0, 2**32)")
            object.__setattr__(self, name, _frozen(a.astype(np.int64)))
        if (self.visible_decayed is None) != (self.found_decayed is None):
            raise ValueError("MapPointSet.visible_decayed and found_decayed must be given together")
        if self.visible_decayed is not None:
            for name in ("visible_decayed", "found_decayed"):
                a = np.asarray(getattr(self, name), dtype=np.float64)
                if a.shape != (n,):
                    raise ValueError(f"MapPointSet.{name} must have shape ({n},), got {a.shape}")
                if not np.all(np.isfinite(a)) or np.any(a < 0) or np.any(a >= 2.0**32):
                    raise ValueError(f"MapPointSet.{name} must be finite, in [0, 2**32)")
                object.__setattr__(self, name, _frozen(a))

    @property
    def has_decayed(self) -> bool:
        """Whether the points carry forgotten counts (visible_decayed, found_decayed)."""
        return self.visible_decayed is not None

    def __len__(self) -> int:
        return int(self.ids.shape[0])

    @classmethod
    def empty(cls) -> MapPointSet:
        z = np.zeros(0)
        return cls(
            np.zeros(0, np.uint64),
            np.zeros((0, 3)),
            np.zeros((0, 3)),
            z,
            z,
            np.zeros(0, np.int64),
            np.zeros(0, np.int64),
        )

    def ratio(self) -> np.ndarray:
        """Association ratio v = n_found / n_visible clipped to [0, 1], 0 where n_visible = 0 (float64)."""
        nv = self.n_visible.astype(np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            v = np.where(self.n_visible > 0, self.n_found / np.where(nv > 0, nv, 1.0), 0.0)
        return np.clip(v, 0.0, 1.0)

    def ratio_weights(self, prior_found: int = 0, prior_visible: int = 0) -> np.ndarray:
        """Ratios as exact fixed-point integers: ceil(v * 2**32), so that sums are exact (int64);
        v = (min(n_found, n_visible) + prior_found) / (n_visible + prior_visible), 0 if that is 0 / 0.

        The count of eq. (3) is sum(weights) >> 32. Rounding each ratio up to the 2**-32 grid makes
        the sum exact and independent of order; the count equals floor(sum of the exact rational
        ratios) except when that sum lies less than N * 2**-32 below an integer, where it is one more.
        """
        nv = self.n_visible.astype(np.uint64) + np.uint64(prior_visible)
        nf = np.minimum(self.n_found, self.n_visible).astype(np.uint64) + np.uint64(prior_found)
        safe = np.where(nv > 0, nv, np.uint64(1))
        # nf <= nv < 2**32 gives nf * 2**32 + nv - 1 < 2**64: no overflow in uint64. The priors can lift nv
        # past 2**32 (counts near the message's 2**32 - 1 clip): then exact Python ints.
        if nv.size and int(nv.max()) >= 1 << 32:
            pairs = zip(nf.tolist(), nv.tolist(), strict=True)
            return np.array([0 if b == 0 else -((-(a << RATIO_SHIFT)) // b) for a, b in pairs], dtype=np.int64)
        w = ((nf << np.uint64(RATIO_SHIFT)) + safe - np.uint64(1)) // safe
        w = np.where(nv > 0, w, np.uint64(0))
        return w.astype(np.int64)

    def decayed_ratio_weights(self, prior_found: float = 1.0, prior_visible: float = 2.0) -> np.ndarray:
        """The forgotten counts' ratios v = (min(f, s) + prior_found) / (s + prior_visible) (f, s: found_decayed,
        visible_decayed; 0 if that is 0 / 0) as fixed-point integers ceil(v * 2**32) in float64: the reference's
        `decayed_ratio_weight`, operation for operation (min, +, +, /, * 2**32 exact, ceil). int64 (N,)."""
        if self.visible_decayed is None:
            raise ValueError("MapPointSet has no forgotten counts (visible_decayed, found_decayed)")
        s = self.visible_decayed
        den = s + float(prior_visible)
        num = np.minimum(self.found_decayed, s) + float(prior_found)
        ok = den > 0.0
        w = np.ceil((num / np.where(ok, den, 1.0)) * float(RATIO_ONE))
        return np.where(ok, w, 0.0).astype(np.int64)

    def weights(self, config: MamConfig) -> np.ndarray:
        """Each point's weight under config (units of 2**-32, int64): 2**32 with the ratio off, the forgotten
        counts' ratio when config.ratio_forget and the points carry them, else the cumulative ratio."""
        if not config.ratio:
            return np.full(len(self), RATIO_ONE, dtype=np.int64)
        if config.ratio_forget and self.has_decayed:
            return self.decayed_ratio_weights(config.forget_prior_found, config.forget_prior_visible)
        return self.ratio_weights(config.ratio_prior_found, config.ratio_prior_visible)


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A 2D occupancy grid in map for the occlusion term.

    occupied (rows, cols): bool or uint8, non-zero = occupied (the caller decides what counts, e.g.
    grid == OCCUPIED). Cell (row j, col i) covers x in [origin_x + i*resolution, origin_x + (i+1)*resolution)
    and y likewise with j; origin = (x, y) [m] of the lower-left corner of cell (0, 0), no rotation
    (map_server's convention). resolution [m]. Outside the grid is free.
    """

    occupied: np.ndarray
    resolution: float
    origin: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        occ = np.asarray(self.occupied)
        if occ.ndim != 2:
            raise ValueError(f"OccupancyGrid.occupied must be 2-D (rows, cols), got shape {occ.shape}")
        if not (occ.dtype == np.bool_ or np.issubdtype(occ.dtype, np.integer)):
            raise ValueError(f"OccupancyGrid.occupied must be bool or integer, got {occ.dtype}")
        object.__setattr__(self, "occupied", _frozen(occ != 0))
        r = float(self.resolution)
        if not (math.isfinite(r) and r > 0.0):
            raise ValueError(f"OccupancyGrid.resolution must be finite and > 0 m, got {self.resolution!r}")
        object.__setattr__(self, "resolution", r)
        ox, oy = (float(v) for v in self.origin)
        if not (math.isfinite(ox) and math.isfinite(oy)):
            raise ValueError(f"OccupancyGrid.origin must be finite, got {self.origin!r}")
        object.__setattr__(self, "origin", (ox, oy))
