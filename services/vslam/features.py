"""ORB features over a scale pyramid, spread over the image (ORB-SLAM's extractor, on OpenCV's ORB).

OpenCV detects FAST corners on every pyramid level (with ORB-SLAM's low threshold, so weak texture
still yields corners) and scores them (Harris); we keep each level's share of the budget (ORB-SLAM's
geometric split over levels) spread over a grid of cells, the strongest corner of each cell first,
then compute the descriptors of the kept ones. Pure: numpy and OpenCV.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from vslam.config import VslamConfig
from vslam.kernels import select_grid


@dataclass(frozen=True, eq=False)
class Features:
    """Keypoints of one image: uv (N, 2) float64 level-0 pixels, octave (N,) int64, angle (N,) deg,
    desc (N, 32) uint8 ORB descriptors (desc64: the same as (N, 4) uint64), depth (N,) [m] (0 = none),
    and a grid of `cell` px for window searches (grid_start, grid_idx)."""

    uv: np.ndarray
    octave: np.ndarray
    angle: np.ndarray
    desc: np.ndarray
    depth: np.ndarray
    cell: float
    ncols: int
    nrows: int
    grid_start: np.ndarray
    grid_idx: np.ndarray

    def __len__(self) -> int:
        return int(self.uv.shape[0])

    @property
    def desc64(self) -> np.ndarray:
        return self.desc.view(np.uint64)


class OrbExtractor:
    """Extract distributed ORB features from grey images of one size (the detector is reused)."""

    def __init__(self, cfg: VslamConfig, width: int, height: int):
        self.cfg = cfg
        self.width, self.height = width, height
        n = cfg.n_features
        f = 1.0 / cfg.scale_factor
        share = n * (1 - f) / (1 - f ** cfg.n_levels)
        self.quota = [int(round(share * f**lvl)) for lvl in range(cfg.n_levels)]
        self.quota[0] += n - sum(self.quota)
        self.scales = cfg.scale_factor ** np.arange(cfg.n_levels)
        # detect twice the budget (every level's best corners, low FAST threshold), then distribute
        self._detector = cv2.ORB_create(nfeatures=2 * n, scaleFactor=cfg.scale_factor, nlevels=cfg.n_levels,
                                        edgeThreshold=19, firstLevel=0, WTA_K=2, scoreType=cv2.ORB_HARRIS_SCORE,
                                        patchSize=31, fastThreshold=cfg.fast_threshold_min)
        self.cell = float(cfg.grid_cell_px)
        self.search_cell = float(cfg.search_cell_px)
        self.ncols = int(np.ceil(width / self.search_cell))
        self.nrows = int(np.ceil(height / self.search_cell))

    def extract(self, grey: np.ndarray, depth_m: np.ndarray | None) -> Features:
        kps = self._detector.detect(grey, None)
        if kps:
            pts = cv2.KeyPoint_convert(kps).astype(np.float64)
            oct_ = np.fromiter((k.octave for k in kps), np.int64, len(kps))
            resp = np.fromiter((k.response for k in kps), np.float64, len(kps))
            keep: list[np.ndarray] = []
            carry = 0
            scratch = np.empty(len(kps), np.int64)
            for lvl, q in enumerate(self.quota):
                sel = np.flatnonzero(oct_ == lvl)
                want = q + carry
                if sel.size == 0:
                    carry = want
                    continue
                c = self.cell * self.scales[lvl]
                ncol = int(np.ceil(self.width / c)) + 1
                cid = (pts[sel, 1] // c).astype(np.int64) * ncol + (pts[sel, 0] // c).astype(np.int64)
                m = select_grid(cid, resp[sel], scratch, want)
                keep.append(sel[scratch[:m]])
                carry = want - m
            chosen = np.concatenate(keep) if keep else np.zeros(0, np.int64)
            kps = [kps[i] for i in chosen]
        if kps:
            kps, desc = self._detector.compute(grey, kps)
        if not kps or desc is None:
            return self._build(np.zeros((0, 2)), np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 32), np.uint8),
                               depth_m)
        uv = cv2.KeyPoint_convert(kps).astype(np.float64)
        octave = np.fromiter((k.octave for k in kps), np.int64, len(kps))
        # OpenCV scales a level's keypoint by s (x0 = s x); its pyramid keeps pixel centres, so the level-0
        # position is s (x + 0.5) - 0.5: without this, points at high levels sit up to 1.3 px up-left
        uv += (0.5 * (self.scales[octave] - 1.0))[:, None]
        return self._build(uv, octave,
                           np.fromiter((k.angle for k in kps), np.float64, len(kps)), np.ascontiguousarray(desc),
                           depth_m)

    def _build(self, uv, octave, angle, desc, depth_m) -> Features:
        n = uv.shape[0]
        depth = np.zeros(n)
        if depth_m is not None and n:
            ui = np.clip(np.rint(uv[:, 0]).astype(np.int64), 0, self.width - 1)
            vi = np.clip(np.rint(uv[:, 1]).astype(np.int64), 0, self.height - 1)
            d = depth_m[vi, ui].astype(np.float64)
            ok = np.isfinite(d) & (d >= self.cfg.depth_min) & (d <= self.cfg.depth_max)
            depth = np.where(ok, d, 0.0)
        cells = (np.clip((uv[:, 1] // self.search_cell).astype(np.int64), 0, self.nrows - 1) * self.ncols
                 + np.clip((uv[:, 0] // self.search_cell).astype(np.int64), 0, self.ncols - 1))
        order = np.argsort(cells, kind="stable")
        counts = np.bincount(cells, minlength=self.ncols * self.nrows)
        start = np.zeros(self.ncols * self.nrows + 1, np.int64)
        np.cumsum(counts, out=start[1:])
        return Features(uv, octave, angle, desc, depth, self.search_cell, self.ncols, self.nrows, start,
                        order.astype(np.int64))
