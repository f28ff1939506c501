"""The recognizer: one RGB-D frame in, the objects it shows out (report sections 6.2 and 6.3).

Pure: numpy and OpenCV on plain values, no bus. Per frame (all of it vectorised over the image):

1. Bad input first: a frame without depth, over- or under-exposed, is reported with its reason and gives
   no detections.
2. Floor removal (report 6.2 steps 2-4): the floor plane predicted from the camera's mount and the IMU's
   tilt is refined by RANSAC on the depth (`vision.floor`; the level mount is fitted too and the better
   supported plane kept, since braking reads as tilt; each frame's RANSAC seeded by its stamp, so a frame's
   result does not depend on the frames before it); no floor in view gives no detections. Points
   within a noise-dependent tolerance of it are floor; points above `max_height` or beyond `max_range`
   are not objects. Pixels without depth stay possible objects (hollow ones return none) as long as
   their ray meets the floor within range.
3. Colour candidates (`vision.colour`): the Bayes classifier's look-up table, with the floor's own colour
   (measured on this frame's floor pixels) as one more class so a yellow floor does not pass for yellow
   objects; candidates grown a few pixels into same-coloured pixels near the floor (an object's foot),
   closed, split into connected components, a component split again by colour when two colours share it.
4. Per candidate: the shape descriptor and the position (`vision.shape`), the colour vote (eq. 26) and
   the shape model's likelihoods; the label is their maximum a posteriori (eq. 21, equal priors, colour
   and shape independent given the object), with its probability.

Frames: the optical frame of the camera; positions are returned in base_link (x forward, y left, z up).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from runtime.camera import CameraModel
from vision import shape as sh
from vision.colour import NONE, ColourModel, PixelClassifier, fit_gaussian, to_hsv
from vision.floor import (
    FloorConfig,
    FloorFit,
    FloorPlane,
    fit_floor,
    mount_with_plane,
    plane_from_mount,
    ray_floor_range,
    tilted_mount,
)

# status codes of a frame (the node's health reasons)
OK = "ok"
NO_MODEL = "no_model"
BAD_FRAME = "bad_frame"
NO_DEPTH = "no_depth"
OVER_EXPOSED = "over_exposed"
UNDER_EXPOSED = "under_exposed"
NO_FLOOR = "no_floor"


@dataclass(frozen=True)
class VisionConfig:
    """Tunables of the recognizer (metres, pixels at 320 x 240; areas scale with the image)."""

    max_range: float = 2.0  # [m] along the optical axis; farther objects are not recognised
    max_height: float = 0.15  # [m] points higher are walls, not objects
    floor_tol: float = 0.006  # [m] at 0 m, plus floor_tol_per_m2 * z^2 (the sensor's noise)
    floor_tol_per_m2: float = 0.004
    min_area: int = 12  # [px] at 320 x 240
    max_aspect: float = 3.5  # bounding boxes longer than this are not objects (report: 2)
    grow_iterations: int = 4  # candidates grow this many pixels into same-coloured pixels (an object's foot)
    min_depth_points: int = 10  # fewer: the object is treated as returning no depth
    hollow_coverage: float = 0.3  # less of the outline with depth: no shape from depth (report eq. 25: hollow)
    min_colour_share: float = 0.2  # a second colour this share of a component splits it
    over_exposed: float = 0.5  # share of blown-out pixels (every channel >= 250)
    under_exposed: float = 0.6  # share of dark (V < 30) pixels
    min_depth_fraction: float = 0.03  # share of pixels with depth below which a frame "has no depth"
    floor_colour_min_pixels: int = 300
    floor: FloorConfig = field(default_factory=FloorConfig)


@dataclass(frozen=True)
class VisionModel:
    """What the service loads: the colour model and the shape model (trained together by vision.train)."""

    colour: ColourModel
    shape: sh.ShapeModel | None  # None only while training
    meta: dict = field(default_factory=dict)


@dataclass
class Frame:
    """One RGB-D frame: rgb (H, W, 3) uint8; depth (H, W) float32 [m], 0 = no return; the camera at this
    size with its mount; the body's forward tilt from the IMU [rad] (0 when unknown)."""

    rgb: np.ndarray
    depth: np.ndarray
    camera: CameraModel
    tilt: float = 0.0
    stamp: float = 0.0


@dataclass
class Detection:
    """One object seen in one frame. Positions in base_link [m]; covariance of (x, y) [m^2]."""

    label: str
    colour: str
    shape: str
    hollow: bool
    probability: float
    colour_probabilities: dict[str, float]
    shape_probabilities: dict[str, float]
    hollow_probability: float
    bbox: tuple[int, int, int, int]  # x, y, width, height [px]
    contour: np.ndarray  # (K, 2) int image outline
    position_base: np.ndarray  # (3,) centre of the object
    covariance_base: np.ndarray  # (2, 2)
    range: float  # [m] from the camera
    depth_points: int
    coverage: float
    partial: bool  # cut by the image border
    features: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))


@dataclass
class FrameResult:
    status: str
    reason: str
    detections: list[Detection]
    floor: FloorFit | None = None
    T_base_camera: np.ndarray | None = None  # the mount after the floor fit
    timings: dict[str, float] = field(default_factory=dict)
    candidates: int = 0


@dataclass
class _Candidate:
    mask: np.ndarray  # ROI bool
    x0: int
    y0: int


def label_of(colour: str, shape_name: str) -> str:
    return f"{colour}_{shape_name}"


class Recognizer:
    """Frame -> FrameResult. Holds the model's look-up tables; `process` is the whole pipeline."""

    def __init__(self, model: VisionModel | None, config: VisionConfig | None = None,
                 rng: np.random.Generator | None = None):
        self.config = config or VisionConfig()
        rng = rng if rng is not None else np.random.default_rng(0)
        self._seed = int(rng.integers(0, 2 ** 63))
        self.model = model
        self.classifier = PixelClassifier(model.colour) if model is not None else None
        self._floor_key: tuple | None = None
        self._ray_cache: dict = {}

    # ---- the pipeline ---------------------------------------------------------------------------
    def process(self, frame: Frame) -> FrameResult:
        """The whole pipeline: detections of one frame, or the reason there are none."""
        t0 = time.perf_counter()
        if self.model is None or self.model.shape is None:
            return FrameResult(NO_MODEL, "no trained vision model (robotctl vision train DIR)", [])
        res, ctx, cands = self._candidates(frame)
        if ctx is None:
            return res
        t1 = time.perf_counter()
        for c in cands:
            d = self._describe(c, ctx)
            if d is not None:
                res.detections.append(d)
        t2 = time.perf_counter()
        res.timings["describe"] = t2 - t1
        res.timings["total"] = t2 - t0
        return res

    def measure(self, frame: Frame) -> tuple[FrameResult, list[Measured]]:
        """The candidates of a frame measured but not classified (training needs no shape model)."""
        res, ctx, cands = self._candidates(frame)
        if ctx is None:
            return res, []
        out = [m for m in (self._measure(c, ctx) for c in cands) if m is not None]
        return res, out

    def _candidates(self, frame: Frame) -> tuple[FrameResult, _Ctx | None, list[_Candidate]]:
        t0 = time.perf_counter()
        cfg = self.config
        if self.classifier is None:
            return FrameResult(NO_MODEL, "no trained vision model (robotctl vision train DIR)", []), None, []
        rgb, depth, cam = frame.rgb, frame.depth, frame.camera
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            return FrameResult(BAD_FRAME, f"colour must be (H, W, 3) uint8, got {rgb.shape} {rgb.dtype}", []), None, []
        if depth.shape != rgb.shape[:2] or depth.shape != (cam.height, cam.width):
            return FrameResult(BAD_FRAME, f"colour {rgb.shape[1]}x{rgb.shape[0]}, depth "
                               f"{depth.shape[1] if depth.ndim > 1 else '?'}x{depth.shape[0]} and camera "
                               f"{cam.width}x{cam.height} differ", []), None, []
        H, W = depth.shape
        hsv = to_hsv(rgb)
        V = hsv[..., 2]
        dark = float(np.count_nonzero(V < 30)) / V.size
        # blown out: every channel clipped (a bright yellow has V = 255 and is not over-exposed)
        bright = float(np.count_nonzero(rgb.min(axis=2) >= 250)) / V.size
        if bright > cfg.over_exposed:
            return FrameResult(OVER_EXPOSED, f"over-exposed: {bright:.0%} of the pixels saturated", []), None, []
        if dark > cfg.under_exposed:
            return FrameResult(UNDER_EXPOSED, f"under-exposed: {dark:.0%} of the pixels dark", []), None, []
        depth = np.where(np.isfinite(depth), depth, 0).astype(np.float32)
        valid = depth > 0
        frac = float(np.count_nonzero(valid)) / valid.size
        if frac < cfg.min_depth_fraction:
            return FrameResult(NO_DEPTH, f"no depth: {frac:.1%} of the pixels have a return", []), None, []
        t_checks = time.perf_counter()
        # ---- floor
        pts = cam.backproject(depth).astype(np.float32)
        rng = self._frame_rng(frame)
        T0 = cam.T_base_camera
        fit = fit_floor(pts, plane_from_mount(T0), rng, cfg.floor)
        if frame.tilt:
            # The IMU's tilt (eq. 18) is the accelerometer's forward reading: while braking the deceleration
            # reads as tilt too (2 m/s^2 is 0.2 rad), far more than the body pitches. So the tilted mount is
            # fitted beside the level one, and the plane with more floor behind it wins.
            Tt = tilted_mount(cam.T_base_camera, frame.tilt)
            tilted = fit_floor(pts, plane_from_mount(Tt), rng, cfg.floor)
            if tilted.refined and (not fit.refined or tilted.inliers > fit.inliers):
                fit, T0 = tilted, Tt
        if not fit.refined:
            return FrameResult(NO_FLOOR, f"floor not in view ({fit.candidates} points near the expected floor, "
                               f"{fit.inliers} on a plane)", [], fit, None), None, []
        plane = fit.plane
        T = mount_with_plane(T0, plane)
        n32 = plane.n.astype(np.float32)
        hgt = pts @ n32 + np.float32(plane.h)  # NaN where no depth
        tol = np.float32(cfg.floor_tol) + np.float32(cfg.floor_tol_per_m2) * depth * depth
        with np.errstate(invalid="ignore"):
            floor_px = np.abs(hgt) < tol
            low = hgt < np.float32(cfg.max_height)
            above = hgt > tol
        zf = self._ray_range(cam, plane)
        in_range = depth < cfg.max_range
        t_floor = time.perf_counter()
        # ---- colour
        self._update_floor_colour(hsv, floor_px)
        cls = self.classifier.classify(hsv)
        coloured = cls != NONE
        possible = np.where(valid, low & in_range, zf < cfg.max_range)
        seed = coloured & np.where(valid, above & low & in_range, zf < cfg.max_range)
        allowed = (coloured & possible).astype(np.uint8)
        seed = seed.astype(np.uint8)
        k3 = np.ones((3, 3), np.uint8)
        for _ in range(cfg.grow_iterations):
            seed = cv2.dilate(seed, k3) & allowed
        seed = cv2.morphologyEx(seed, cv2.MORPH_CLOSE, k3)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(seed, connectivity=8)
        scale = (W / 320.0) * (H / 240.0)
        min_area = max(4, int(round(cfg.min_area * scale)))
        cands: list[_Candidate] = []
        for i in range(1, n):
            x, y, w, h, area = (int(v) for v in stats[i])
            if area < min_area or max(w, h) > cfg.max_aspect * max(min(w, h), 1):
                continue
            roi = labels[y:y + h, x:x + w] == i
            cands.extend(self._split_by_colour(roi, x, y, hsv, min_area))
        t_cand = time.perf_counter()
        ctx = _Ctx(hsv, depth, valid, pts, hgt, floor_px, above, zf, cam.K(), T, cam, tol)
        timings = {"checks": t_checks - t0, "floor": t_floor - t_checks, "candidates": t_cand - t_floor}
        return FrameResult(OK, "", [], fit, T, timings, len(cands)), ctx, cands

    # ---- parts ------------------------------------------------------------------------------------
    def _frame_rng(self, frame: Frame) -> np.random.Generator:
        """RANSAC's generator for this frame: seeded by the recognizer's seed and the frame's stamp, so a frame
        gives the same floor whatever frames came (or were skipped) before it."""
        return np.random.default_rng([self._seed, int(round(frame.stamp * 1e6)) & 0xFFFFFFFFFFFF])

    def _ray_range(self, cam: CameraModel, plane: FloorPlane) -> np.ndarray:
        key = (cam, np.round(plane.n, 4).tobytes(), round(plane.h, 4))
        if key not in self._ray_cache:
            if len(self._ray_cache) > 8:
                self._ray_cache.clear()
            self._ray_cache[key] = ray_floor_range(cam, plane).astype(np.float32)
        return self._ray_cache[key]

    def _update_floor_colour(self, hsv: np.ndarray, floor_px: np.ndarray) -> None:
        """The floor's H, S Gaussians from this frame's floor pixels (robust: median and MAD, widened)."""
        px = hsv[floor_px]
        if len(px) < self.config.floor_colour_min_pixels:
            g = None
        else:
            px = px[:: max(1, len(px) // 4000)]
            px = px[px[:, 2] >= self.model.colour.v_min]
            if len(px) < 50:
                g = None
            else:
                g0 = fit_gaussian(px[:, 0], px[:, 1])
                # robust spread: 1.4826 MAD, widened 1.5x, floored
                from vision.colour import hue_diff

                mad_h = 1.4826 * float(np.median(np.abs(hue_diff(px[:, 0], g0.mu_h))))
                med_s = float(np.median(px[:, 1]))
                mad_s = 1.4826 * float(np.median(np.abs(px[:, 1].astype(float) - med_s)))
                g = type(g0)(g0.mu_h, max(1.5 * mad_h, 3.0), med_s, max(1.5 * mad_s, 6.0), len(px))
        key = None if g is None else (round(g.mu_h), round(g.sigma_h), round(g.mu_s), round(g.sigma_s))
        if key != self._floor_key:
            self._floor_key = key
            self.classifier.rebuild(g)

    def _split_by_colour(self, roi: np.ndarray, x0: int, y0: int, hsv: np.ndarray, min_area: int) -> list[_Candidate]:
        px = hsv[y0:y0 + roi.shape[0], x0:x0 + roi.shape[1]]
        best = self.classifier.best[px[..., 0], px[..., 1]]
        counts = np.bincount(best[roi].ravel(), minlength=len(self.classifier.names) + 1)[1:]
        total = counts.sum()
        major = [i + 1 for i, cnt in enumerate(counts) if cnt >= min_area and cnt >= self.config.min_colour_share * total]
        if len(major) <= 1:
            return [_Candidate(roi, x0, y0)]
        out = []
        k3 = np.ones((3, 3), np.uint8)
        for ci in major:
            sub = cv2.morphologyEx((roi & (best == ci)).astype(np.uint8), cv2.MORPH_CLOSE, k3) & roi
            n, lab, st, _ = cv2.connectedComponentsWithStats(sub.astype(np.uint8), connectivity=8)
            for j in range(1, n):
                x, y, w, h, a = (int(v) for v in st[j])
                if a >= min_area:
                    out.append(_Candidate(lab[y:y + h, x:x + w] == j, x0 + x, y0 + y))
        return out

    def _describe(self, c: _Candidate, ctx: _Ctx) -> Detection | None:
        m = self._measure(c, ctx)
        return None if m is None else self._classify(m, ctx)

    def _measure(self, c: _Candidate, ctx: _Ctx) -> Measured | None:
        """The shape descriptor, the colour vote and the position candidates of one candidate."""
        cfg = self.config
        M = c.mask
        h, w = M.shape
        ys, xs = slice(c.y0, c.y0 + h), slice(c.x0, c.x0 + w)
        n_total = int(M.sum())
        obj = M & ctx.valid[ys, xs] & ctx.above[ys, xs]
        n_d = int(obj.sum())
        cam = ctx.cam
        T = ctx.T
        partial = c.x0 <= 0 or c.y0 <= 0 or c.x0 + w >= cam.width or c.y0 + h >= cam.height
        f = np.full(sh.N_FEATURES, np.nan)
        F = sh.INDEX
        coverage = n_d / max(n_total, 1)
        f[F["coverage"]] = coverage
        filled = sh.fill_holes(M)
        holes = filled & ~M
        f[F["floor_through"]] = float((holes & ctx.floor_px[ys, xs]).sum()) / max(int(filled.sum()), 1)
        Pc = ctx.pts[ys, xs][obj].astype(np.float64)
        Pb = Pc @ T[:3, :3].T + T[:3, 3] if len(Pc) else np.zeros((0, 3))
        solid = n_d >= cfg.min_depth_points
        z_top = float("nan")
        sphere = None
        if solid:
            hz = ctx.hgt[ys, xs][obj].astype(np.float64)
            z_top = float(np.percentile(hz, 95))
            f[F["z_top"]] = z_top
            f[F["flat_top"]] = float(np.mean(hz > z_top - 0.006))
            sphere = sh.sphere_on_floor(Pb)
            if sphere is not None and z_top > 0:
                f[F["sphere_rms"]] = sphere[2] / max(sphere[1], 1e-3)
                f[F["sphere_ratio"]] = sphere[1] / (z_top / 2)
            # the top: pixels within 8 mm of the top's height, seen from above
            top = M & ctx.valid[ys, xs] & (ctx.hgt[ys, xs] > z_top - 0.008)
            if top.sum() >= 6:
                topc = cv2.morphologyEx(top.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8)) & M
                ctr = Pb[:, :2].mean(axis=0)
                tv = sh.top_view(topc, c.x0, c.y0, ctx.K, T, z_top, ctr, half=0.07, cell=0.0025)
                if tv is not None and tv.sum() >= 20:
                    tv = cv2.morphologyEx(tv.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8))
                    cf = sh.contour_features(tv)
                    if cf is not None:
                        (f[F["top_solidity"]], f[F["top_circularity"]], f[F["top_defect"]], f[F["top_vertices"]],
                         f[F["top_aspect"]]) = cf
        # range and scale
        if solid:
            rng_m = float(np.median(Pc[:, 2]))
        else:
            rows = np.nonzero(M.any(axis=1))[0]
            yb = rows[-1]
            xb = int(np.nonzero(M[yb])[0].mean())
            rng_m = float(ctx.zf[c.y0 + yb, c.x0 + xb])
            if not math.isfinite(rng_m):
                return None
        m_px = rng_m / cam.fx
        cf = sh.contour_features(M)
        if cf is None:
            return None
        f[F["solidity"]], f[F["circularity"]], f[F["defect"]], f[F["vertices"]], f[F["aspect"]] = cf
        if not partial:
            f[F["width"]] = w * m_px
        else:
            f[F["aspect"]] = np.nan
        f[F["facets"]], f[F["shade"]] = _shading(ctx.hsv[ys, xs, 2], M)
        # position candidates (base_link): from the points, and from the outline alone
        hull_xy = sh.hull_centre(Pb[:, :2]) if solid else None
        with_depth = M & ctx.valid[ys, xs]
        z_sparse = float(np.percentile(ctx.hgt[ys, xs][with_depth], 95)) if with_depth.sum() >= 5 else float("nan")
        f[F["z_sparse"]] = z_sparse
        zt = z_top if solid else z_sparse
        if not (math.isfinite(zt) and 0.01 < zt < cfg.max_height):
            zt = self._hollow_z_top()
        sil_xy = sh.silhouette_centre(M, c.x0, c.y0, ctx.K, T, zt)
        xy = hull_xy if hull_xy is not None else sil_xy
        if xy is None or not np.all(np.isfinite(xy)):
            return None
        fp = sh.far_profile(M, c.x0, c.y0, ctx.K, T, zt, xy)
        if fp is not None:
            f[F["far_rough"]], f[F["far_span"]], f[F["far_peaks"]] = fp
        f[F["top_bright"]] = _top_brightness(ctx.hsv[ys, xs, 2], M)
        # the top face needs the outline's top and sides inside the image (a cut foot does not matter)
        cut_top = c.x0 <= 0 or c.y0 <= 0 or c.x0 + w >= cam.width
        bt = sh.bright_top_features(ctx.hsv[ys, xs, 2], M, c.x0, c.y0, ctx.K, T, zt) if not cut_top else None
        if bt is not None:
            f[F["btop_solidity"]], f[F["btop_circularity"]] = bt[0], bt[1]
        cam_xy = T[:2, 3]
        dist = float(np.hypot(*(xy - cam_xy)))
        f[F["elevation"]] = math.atan2(T[2, 3] - zt / 2, max(dist, 1e-3))
        if coverage < cfg.hollow_coverage:
            # the few returns of a hollow object tell its height (z_sparse) but not its shape
            f[_DEPTH_SHAPE] = np.nan
        pc = self.classifier.vote(ctx.hsv[ys, xs][M])
        return Measured(c, f, pc, solid, n_d, n_total, coverage, partial, rng_m, m_px, zt, z_sparse,
                        hull_xy, sil_xy, sphere)

    def _classify(self, m: Measured, ctx: _Ctx) -> Detection:
        """MAP label of colour and shape (eq. 21) and the position for that shape."""
        model = self.model
        ps = model.shape.probabilities(m.features)
        pc = m.colour_probabilities
        colour = max(pc, key=pc.get)
        shape_name = max(ps, key=ps.get)
        p_hollow = float(sum(p for s, p in ps.items() if model.shape.is_hollow(s)))
        if shape_name == "ball" and m.sphere is not None:
            xy, z_c = m.sphere[0][:2], m.sphere[1]
        elif m.solid and m.hull_xy is not None:
            xy, z_c = m.hull_xy, m.z_top / 2
        else:
            zt = m.z_sparse if math.isfinite(m.z_sparse) and 0.01 < m.z_sparse < self.config.max_height \
                else model.shape.z_top(shape_name)
            xy = m.sil_xy if zt == m.z_top else sh.silhouette_centre(m.cand.mask, m.cand.x0, m.cand.y0, ctx.K, ctx.T, zt)
            if xy is None:
                xy = m.sil_xy
            z_c = zt / 2
        pos = np.array([xy[0], xy[1], z_c])
        cov = _position_covariance(pos, ctx.T[:2, 3], m.range, m.m_px, m.solid)
        M = m.cand.mask
        cs, _ = cv2.findContours(M.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        contour = (max(cs, key=cv2.contourArea).reshape(-1, 2) + [m.cand.x0, m.cand.y0]) if cs else np.zeros((0, 2), int)
        h, w = M.shape
        return Detection(label_of(colour, shape_name), colour, shape_name, model.shape.is_hollow(shape_name),
                         pc[colour] * ps[shape_name], pc, ps, p_hollow, (m.cand.x0, m.cand.y0, w, h), contour, pos,
                         cov, m.range, m.depth_points, m.coverage, m.partial, m.features)

    def _hollow_z_top(self) -> float:
        if self.model.shape is None:
            return 0.05
        zs = [c.z_top for c in self.model.shape.classes if c.hollow and math.isfinite(c.z_top)]
        return float(np.mean(zs)) if zs else 0.05


_DEPTH_SHAPE = [sh.INDEX[n] for n in ("z_top", "flat_top", "sphere_rms", "sphere_ratio", "top_solidity",
                                        "top_circularity", "top_defect", "top_vertices", "top_aspect")]


@dataclass
class Measured:
    """A candidate measured: descriptor, colour vote, position candidates (before the shape is decided)."""

    cand: _Candidate
    features: np.ndarray
    colour_probabilities: dict[str, float]
    solid: bool
    depth_points: int
    pixels: int
    coverage: float
    partial: bool
    range: float
    m_px: float
    z_top: float  # used for the outline's position (measured, or the hollow classes' mean)
    z_sparse: float  # 95th percentile height of whatever depth the mask has (NaN: fewer than 5 returns)
    hull_xy: np.ndarray | None
    sil_xy: np.ndarray | None
    sphere: tuple | None


@dataclass
class _Ctx:
    hsv: np.ndarray
    depth: np.ndarray
    valid: np.ndarray
    pts: np.ndarray
    hgt: np.ndarray
    floor_px: np.ndarray
    above: np.ndarray
    zf: np.ndarray
    K: np.ndarray
    T: np.ndarray
    cam: CameraModel
    tol: np.ndarray


def _shading(v: np.ndarray, M: np.ndarray) -> tuple[float, float]:
    """Facets and shading of an object: brightness steps across the columns of its lower half (the sides,
    where each face has its own brightness), and the spread of brightness relative to its mean."""
    rows = np.nonzero(M.any(axis=1))[0]
    if len(rows) < 3:
        return float("nan"), float("nan")
    lower = M.copy()
    lower[: rows[0] + (rows[-1] - rows[0]) // 2] = False
    cnt = lower.sum(axis=0)
    cols = cnt >= 2
    if cols.sum() < 4:
        return float("nan"), float("nan")
    prof = (np.where(lower, v, 0).sum(axis=0)[cols] / cnt[cols]).astype(np.float64)
    mean = float(prof.mean())
    if mean <= 1:
        return float("nan"), float("nan")
    steps = np.abs(np.diff(prof)) / mean
    facets = float(np.count_nonzero(steps > 0.04))
    vals = v[M].astype(np.float64)
    return facets, float(vals.std() / max(vals.mean(), 1.0))


def _top_brightness(v: np.ndarray, M: np.ndarray) -> float:
    """Mean brightness of the upper quarter of the object's rows over that of its lower half (a lit top, an
    open box's shaded inside)."""
    rows = np.nonzero(M.any(axis=1))[0]
    if len(rows) < 4:
        return float("nan")
    r0, r1 = rows[0], rows[-1] + 1
    q = max(1, (r1 - r0) // 4)
    up = v[r0:r0 + q][M[r0:r0 + q]]
    lo = v[(r0 + r1) // 2:r1][M[(r0 + r1) // 2:r1]]
    if len(up) == 0 or len(lo) == 0:
        return float("nan")
    return float(up.mean()) / max(float(lo.mean()), 1.0)


def _position_covariance(pos: np.ndarray, cam_xy: np.ndarray, rng_m: float, m_px: float, solid: bool) -> np.ndarray:
    """(x, y) covariance in base_link: along the view the sensor's axial noise (or, without depth, the floor
    contact's), across it a pixel or two, plus a model term for the centre of a partly seen object."""
    d = pos[:2] - cam_xy
    nd = float(np.hypot(*d))
    u = d / nd if nd > 1e-6 else np.array([1.0, 0.0])
    v = np.array([-u[1], u[0]])
    if solid:
        s_along = 0.0012 + 0.0019 * (rng_m - 0.4) ** 2 + rng_m * rng_m / 348.0 / math.sqrt(12) + 0.004
    else:
        s_along = 0.01 + 0.01 * rng_m * rng_m
    s_across = 1.5 * m_px + 0.003
    R = np.column_stack([u, v])
    return R @ np.diag([s_along ** 2, s_across ** 2]) @ R.T
