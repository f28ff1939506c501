"""Shape: a global shape descriptor of a candidate, the object's position, and the shape model.

Report 6.3.3: the 3D shape probability comes from matching a global descriptor against models of the
kinds, and the probability of a *hollow* object from its depth returns, eq. (25): p = 1 - N_d / N_T, with
N_d the mask's pixels with a valid depth and N_T all of them (hollow objects return little or no depth).
Here one descriptor (`FEATURES`) holds both parts:

- from depth, for objects that return it: the share of the mask with depth (eq. 25), the top's height,
  how flat the top is, a sphere fit constrained to rest on the floor (residual and radius against the
  height: balls), and how much of the floor shows through the outline (an open, hollow box);
- from the colour contour, for every object (and the only evidence for hollow ones): the outline's
  solidity and circularity, its convexity defects, the vertex count of a polygon approximation, and the
  same measured on the outline warped onto the plane of the object's top (a view from above, so that a
  star looks like a star whatever the viewing angle);
- from brightness: the lit top face (lights are above; the part of the mask brighter than the rest by
  Otsu's threshold that reaches the outline's top) warped onto the top's plane, and its outline's
  solidity and circularity: the whole top's outline without depth (within 1 m a hollow star's top has
  solidity ~0.55-0.69, a hollow cross's ~0.7-0.82); and the top's height from the few returns hollow
  objects give (`z_sparse`). Below `hollow_coverage` the depth-shape entries are left out: a few returns
  tell the height, not the shape.

`ShapeModel` holds one Gaussian per shape class over the descriptor (trained by `vision.train` from
labelled pictures, as the report's database of 50 views per object), with missing entries (no depth)
marginalised out; its likelihoods, tempered by a factor fitted on the training set, are p(z^s | shape).

Position (base_link, metres): solid objects from their points (the centre of the convex hull of the points
seen from above, which holds the whole top; a constrained sphere fit for balls); hollow objects from the
contour, its lower edge on the floor and its upper edge at the top's height.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

FEATURES: tuple[str, ...] = (
    # from depth (NaN when the object returns too little of it)
    "coverage", "floor_through", "z_top", "flat_top", "sphere_rms", "sphere_ratio",
    "top_solidity", "top_circularity", "top_defect", "top_vertices", "top_aspect",
    # from the colour contour (size entries NaN when the outline is cut by the image border)
    "width", "solidity", "circularity", "defect", "vertices", "aspect", "facets", "shade",
    # the outline's far edge on the top's plane (the top's outline seen from above), the top's brightness
    "far_rough", "far_span", "far_peaks", "top_bright",
    "elevation",
    # the lit top face (the bright part of the outline reaching its top) seen from above: the top's outline
    # for objects that return no depth (a hollow star's five points, a hollow cross's four arms)
    "btop_solidity", "btop_circularity",
    # the height of the top from whatever depth the outline has (hollow objects return a few points)
    "z_sparse",
)
N_FEATURES = len(FEATURES)
INDEX = {name: i for i, name in enumerate(FEATURES)}


def contour_features(mask: np.ndarray) -> tuple[float, float, float, float, float] | None:
    """(solidity, circularity, max convexity defect / sqrt(area), polygon vertices, aspect) of a mask's outer contour."""
    cs, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not cs:
        return None
    c = max(cs, key=cv2.contourArea)
    area = cv2.contourArea(c)
    if area < 4:
        return None
    hull = cv2.convexHull(c)
    hull_area = max(cv2.contourArea(hull), 1e-9)
    per = cv2.arcLength(c, True)
    defect = 0.0
    if len(c) > 4:
        hi = cv2.convexHull(c, returnPoints=False)
        if hi is not None and len(hi) > 3:
            try:
                d = cv2.convexityDefects(c, np.sort(hi, axis=0))
            except cv2.error:
                d = None
            if d is not None and d.size:
                defect = float(d.reshape(-1, 4)[:, 3].max()) / 256.0 / math.sqrt(area)
    approx = cv2.approxPolyDP(c, 0.035 * per, True)
    (_, _), (w, h), _ = cv2.minAreaRect(c)
    aspect = min(w, h) / max(w, h, 1e-9)
    return float(area / hull_area), float(4 * math.pi * area / max(per * per, 1e-9)), defect, float(len(approx)), aspect


def fill_holes(mask: np.ndarray) -> np.ndarray:
    """The mask with every enclosed hole filled (the outer contours drawn filled)."""
    cs, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    out = np.zeros(mask.shape, np.uint8)
    cv2.drawContours(out, cs, -1, 1, cv2.FILLED)
    return out.astype(bool)


def sphere_on_floor(P: np.ndarray, iters: int = 8) -> tuple[np.ndarray, float, float] | None:
    """Fit a sphere resting on the floor (centre z = radius) to base-frame points (N, 3).

    Gauss-Newton on (cx, cy, r) from the centroid; returns (centre, radius, rms residual) or None.
    """
    if len(P) < 8:
        return None
    c = np.array([P[:, 0].mean(), P[:, 1].mean(), max(float(np.percentile(P[:, 2], 90)) / 2, 0.005)])
    # start behind the visible surface: the centroid of a cap lies in front of the centre
    for _ in range(iters):
        d = P - np.array([c[0], c[1], c[2]])
        dist = np.linalg.norm(d, axis=1) + 1e-12
        res = dist - c[2]
        # d res / d cx = -dx/dist, / d cy = -dy/dist, / d r = -dz/dist - 1
        J = np.stack([-d[:, 0] / dist, -d[:, 1] / dist, -d[:, 2] / dist - 1.0], axis=1)
        step, *_ = np.linalg.lstsq(J, -res, rcond=None)
        c = c + step
        if not np.all(np.isfinite(c)) or c[2] <= 0 or c[2] > 0.5:
            return None
        if np.abs(step).max() < 1e-5:
            break
    d = P - c
    rms = float(np.sqrt(np.mean((np.linalg.norm(d, axis=1) - c[2]) ** 2)))
    return c, float(c[2]), rms


def hull_centre(xy: np.ndarray) -> np.ndarray | None:
    """Area centroid of the convex hull of (N, 2) points (the mean for degenerate hulls)."""
    if len(xy) < 3:
        return xy.mean(axis=0) if len(xy) else None
    pts = np.ascontiguousarray(xy, np.float32)
    hull = cv2.convexHull(pts)
    m = cv2.moments(hull)
    if m["m00"] <= 1e-12:
        return xy.mean(axis=0)
    return np.array([m["m10"] / m["m00"], m["m01"] / m["m00"]])


def plane_homography(K: np.ndarray, T_base_camera: np.ndarray, z: float) -> np.ndarray:
    """3x3 homography from base-frame plane coordinates (x, y, 1) at height z to pixels."""
    T_cb = np.linalg.inv(T_base_camera)
    R, t = T_cb[:3, :3], T_cb[:3, 3]
    # X_c = R (x, y, z) + t = [r1 r2 (z r3 + t)] (x, y, 1)
    return K @ np.column_stack([R[:, 0], R[:, 1], z * R[:, 2] + t])


def pixels_to_plane(uv: np.ndarray, K: np.ndarray, T_base_camera: np.ndarray, z: float) -> np.ndarray:
    """(N, 2) pixels -> (N, 2) base-frame (x, y) where their rays meet the horizontal plane at height z."""
    Hinv = np.linalg.inv(plane_homography(K, T_base_camera, z))
    p = np.column_stack([uv, np.ones(len(uv))]) @ Hinv.T
    return p[:, :2] / p[:, 2:3]


def silhouette_centre(mask: np.ndarray, x0: int, y0: int, K: np.ndarray, T_base_camera: np.ndarray,
                      z_top: float) -> np.ndarray | None:
    """Centre (x, y) of an upright object from its image mask alone: the lowest pixel of each column lies on
    the floor, the highest on the top's plane; both edges mapped to base and the hull's centroid taken."""
    cols = np.nonzero(mask.any(axis=0))[0]
    if len(cols) < 2:
        return None
    top = mask[:, cols].argmax(axis=0)
    bottom = mask.shape[0] - 1 - mask[::-1, cols].argmax(axis=0)
    u = cols + x0
    near = pixels_to_plane(np.column_stack([u, bottom + y0 + 0.5]), K, T_base_camera, 0.0)
    far = pixels_to_plane(np.column_stack([u, top + y0 - 0.5]), K, T_base_camera, z_top)
    pts = np.vstack([near, far])
    if not np.all(np.isfinite(pts)):
        return None
    return hull_centre(pts)


def far_profile(mask: np.ndarray, x0: int, y0: int, K: np.ndarray, T_base_camera: np.ndarray, z_top: float,
                centre_xy: np.ndarray) -> tuple[float, float, float] | None:
    """The far edge of an upright object's outline, mapped onto the plane of its top: (roughness, span, peaks).

    The highest pixel of each column lies on the top's far edge; on the top's plane those points draw the
    far half of the top's outline, whatever the viewing angle. Lateral position l (across the view) and
    distance a (along it) from the centre; roughness is the mean gap under the profile's upper hull over the
    width (notches of a cross or a star), span the profile's extent along the view over the width (a corner
    or a spike pointing away), peaks the local maxima standing out by 8 % of the width."""
    cols = np.nonzero(mask.any(axis=0))[0]
    if len(cols) < 5:
        return None
    top = mask[:, cols].argmax(axis=0)
    xy = pixels_to_plane(np.column_stack([cols + x0, top + y0 - 0.5]), K, T_base_camera, z_top)
    if not np.all(np.isfinite(xy)):
        return None
    cam = T_base_camera[:2, 3]
    v = centre_xy - cam
    nv = float(np.hypot(*v))
    if nv < 1e-6:
        return None
    v = v / nv
    w = np.array([-v[1], v[0]])
    d = xy - centre_xy
    lat, along = d @ w, d @ v
    order = np.argsort(lat)
    lat, along = lat[order], along[order]
    width = float(lat[-1] - lat[0])
    if width < 1e-3:
        return None
    # upper hull of (lat, along) (monotone chain, keeping the upper side)
    hull: list[int] = []
    for i in range(len(lat)):
        while len(hull) >= 2:
            a, b = hull[-2], hull[-1]
            cross = (lat[b] - lat[a]) * (along[i] - along[a]) - (along[b] - along[a]) * (lat[i] - lat[a])
            if cross >= 0:
                hull.pop()
            else:
                break
        hull.append(i)
    hl = np.interp(lat, lat[hull], along[hull])
    rough = float(np.mean(hl - along)) / width
    span = float(along.max() - along.min()) / width
    prom = 0.08 * width
    peaks = 0
    n = len(along)
    for i in range(n):
        lo = max(0, i - max(2, n // 8))
        hi = min(n, i + max(2, n // 8) + 1)
        if along[i] >= along[lo:hi].max() and along[i] - min(along[lo:i + 1].min(), along[i:hi].min()) > prom:
            peaks += 1
    return rough, span, float(peaks)


def top_view(mask: np.ndarray, x0: int, y0: int, K: np.ndarray, T_base_camera: np.ndarray, z_top: float,
             centre_xy: np.ndarray, half: float = 0.08, cell: float = 0.002) -> np.ndarray | None:
    """The mask warped onto the horizontal plane of the object's top (a view from above), `cell` m per pixel,
    2 * half m across, centred on `centre_xy`; its far part is the top's outline (the sides smear toward
    the camera, so only what lies beyond the top's centre along the view is kept by the caller)."""
    n = int(round(2 * half / cell))
    # grid pixel (i, j) -> plane (x, y): x = cx - half + (j + .5) cell, y = cy - half + (i + .5) cell
    G = np.array([[cell, 0, centre_xy[0] - half + 0.5 * cell], [0, cell, centre_xy[1] - half + 0.5 * cell], [0, 0, 1]])
    Hroi = np.array([[1, 0, -x0], [0, 1, -y0], [0, 0, 1.0]]) @ plane_homography(K, T_base_camera, z_top) @ G
    # warpPerspective with WARP_INVERSE_MAP: dst(grid) = src(Hroi grid)
    out = cv2.warpPerspective(mask.astype(np.uint8), Hroi, (n, n), flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP,
                              borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return out.astype(bool)


def bright_top(v: np.ndarray, M: np.ndarray, min_ratio: float = 1.12) -> np.ndarray | None:
    """The lit top face of an upright object in its mask M (ROI bool) from the brightness v (ROI uint8): the
    pixels above Otsu's threshold of the mask's brightness, the largest component of them that reaches the
    mask's top row (within 2 px); None when the mask has no clearly brighter part (a dim, evenly lit object)."""
    vals = v[M]
    if len(vals) < 30:
        return None
    thr, _ = cv2.threshold(np.ascontiguousarray(vals.reshape(-1, 1), np.uint8), 0, 255,
                           cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    bright = M & (v > thr)
    rest = M & ~bright
    if bright.sum() < 8 or rest.sum() < 8 or v[bright].mean() < min_ratio * v[rest].mean():
        return None
    n, lab, st, _ = cv2.connectedComponentsWithStats(bright.astype(np.uint8), connectivity=8)
    r0 = int(np.argmax(M.any(axis=1)))
    cands = [i for i in range(1, n) if st[i, cv2.CC_STAT_TOP] <= r0 + 2]
    if not cands:
        return None
    return lab == max(cands, key=lambda i: st[i, cv2.CC_STAT_AREA])


def bright_top_features(v: np.ndarray, M: np.ndarray, x0: int, y0: int, K: np.ndarray, T_base_camera: np.ndarray,
                        z_top: float, half: float = 0.07, cell: float = 0.002) -> tuple | None:
    """contour_features of the lit top face (`bright_top`) warped onto the plane at z_top (a view from above,
    centred on the face's own centre), or None."""
    top = bright_top(v, M)
    if top is None:
        return None
    ys, xs = np.nonzero(top)
    c = pixels_to_plane(np.array([[xs.mean() + x0, ys.mean() + y0]]), K, T_base_camera, z_top)[0]
    if not np.all(np.isfinite(c)):
        return None
    n = int(round(2 * half / cell))
    G = np.array([[cell, 0, c[0] - half + 0.5 * cell], [0, cell, c[1] - half + 0.5 * cell], [0, 0, 1]])
    Hroi = np.array([[1, 0, -x0], [0, 1, -y0], [0, 0, 1.0]]) @ plane_homography(K, T_base_camera, z_top) @ G
    warped = cv2.warpPerspective(top.astype(np.float32), Hroi, (n, n), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                 borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    tv = warped > 0.5
    if tv.sum() < 20:
        return None
    return contour_features(tv)


@dataclass(frozen=True)
class ShapeClass:
    """One class of the shape model: a Gaussian over the descriptor (mean, covariance), the top's mean height."""

    name: str
    mean: np.ndarray
    cov: np.ndarray
    count: int
    z_top: float  # mean height of the top [m] (the hollow ones' position needs it)
    hollow: bool


class ShapeModel:
    """Gaussians per shape class over FEATURES; missing entries marginalised; likelihoods tempered."""

    def __init__(self, classes: list[ShapeClass], temperature: float = 1.0, features: tuple[str, ...] = FEATURES):
        if list(features) != list(FEATURES):
            raise ValueError(f"shape model features {list(features)} do not match this code's {list(FEATURES)}; "
                             "retrain with `robotctl vision train`")
        if not classes:
            raise ValueError("a shape model needs at least one class")
        self.classes = classes
        self.temperature = float(temperature)
        self.names = [c.name for c in classes]
        self._mu = np.stack([c.mean for c in classes])
        self._cov = np.stack([c.cov for c in classes])
        self._cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def _inv(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = obs.tobytes()
        if key not in self._cache:
            S = self._cov[:, obs][:, :, obs]
            inv = np.linalg.inv(S)
            _, logdet = np.linalg.slogdet(S)
            self._cache[key] = (inv, logdet)
        return self._cache[key]

    def log_likelihoods(self, x: np.ndarray) -> np.ndarray:
        """(K,) log N(x_obs; mu_k, Sigma_k) over the observed (finite) entries of x."""
        obs = np.isfinite(x)
        inv, logdet = self._inv(obs)
        d = x[obs][None, :] - self._mu[:, obs]
        m = np.einsum("ki,kij,kj->k", d, inv, d)
        return -0.5 * (m + logdet)

    def probabilities(self, x: np.ndarray) -> dict[str, float]:
        """p(shape | descriptor) with equal priors (tempered, normalised)."""
        ll = self.log_likelihoods(x) / self.temperature
        ll -= ll.max()
        p = np.exp(ll)
        p /= p.sum()
        return {n: float(v) for n, v in zip(self.names, p, strict=True)}

    def z_top(self, name: str) -> float:
        return next(c.z_top for c in self.classes if c.name == name)

    def is_hollow(self, name: str) -> bool:
        return next(c.hollow for c in self.classes if c.name == name)

    def to_dict(self) -> dict:
        return {"features": list(FEATURES), "temperature": self.temperature,
                "classes": [{"name": c.name, "hollow": c.hollow, "count": c.count, "z_top": round(c.z_top, 5),
                             "mean": [round(float(v), 6) for v in c.mean],
                             "cov": [[float(f"{v:.6g}") for v in row] for row in c.cov]} for c in self.classes]}

    @classmethod
    def from_dict(cls, d: dict) -> ShapeModel:
        classes = [ShapeClass(c["name"], np.array(c["mean"], float), np.array(c["cov"], float), int(c["count"]),
                              float(c["z_top"]), bool(c["hollow"])) for c in d["classes"]]
        return cls(classes, float(d.get("temperature", 1.0)), tuple(d.get("features", FEATURES)))


def fit_shape_model(X: np.ndarray, labels: list[str], hollow: dict[str, bool], z_top: dict[str, float],
                    shrink: float = 0.25, min_var: np.ndarray | None = None) -> ShapeModel:
    """One Gaussian per label from descriptors X (N, F) with NaN = missing, covariance shrunk toward its
    diagonal; entries a class never observes get the pooled (all-class) spread, so they do not decide."""
    X = np.asarray(X, float)
    labels_arr = np.array(labels)
    names = sorted(set(labels))
    pooled_mu = np.nanmean(X, axis=0)
    pooled_var = np.nanvar(X, axis=0) + 1e-9
    floor = min_var if min_var is not None else np.maximum(pooled_var * 1e-3, 1e-8)
    classes = []
    for name in names:
        Xi = X[labels_arr == name]
        F = X.shape[1]
        mu = np.empty(F)
        cov = np.zeros((F, F))
        seen = np.isfinite(Xi).sum(axis=0)
        for f in range(F):
            if seen[f] >= 8:
                mu[f] = np.nanmean(Xi[:, f])
            else:
                mu[f] = pooled_mu[f]
        Z = np.where(np.isfinite(Xi), Xi - mu, 0.0)
        W = np.isfinite(Xi).astype(float)
        n_pair = W.T @ W
        with np.errstate(invalid="ignore", divide="ignore"):
            cov = (Z.T @ Z) / np.maximum(n_pair - 1, 1)
        var = np.diag(cov).copy()
        for f in range(F):
            if seen[f] < 8:
                var[f] = 4 * pooled_var[f]
        var = np.maximum(var, floor)
        sd = np.sqrt(var)
        corr = cov / np.outer(np.sqrt(np.maximum(np.diag(cov), 1e-30)), np.sqrt(np.maximum(np.diag(cov), 1e-30)))
        corr = np.where(n_pair >= 8, np.clip(corr, -1, 1), 0.0)
        np.fill_diagonal(corr, 1.0)
        corr = (1 - shrink) * corr + shrink * np.eye(F)
        cov = corr * np.outer(sd, sd)
        classes.append(ShapeClass(name, mu, cov, int(len(Xi)), float(z_top.get(name, float("nan"))), hollow[name]))
    model = ShapeModel(classes, 1.0)
    model.temperature = _fit_temperature(model, X, labels)
    return model


def _fit_temperature(model: ShapeModel, X: np.ndarray, labels: list[str]) -> float:
    """The tempering factor that maximises the training labels' mean log posterior (calibration)."""
    LL = np.stack([model.log_likelihoods(x) for x in X])
    idx = np.array([model.names.index(n) for n in labels])
    best, best_t = -np.inf, 1.0
    for t in np.geomspace(0.5, 200.0, 60):
        z = LL / t
        z -= z.max(axis=1, keepdims=True)
        lp = z[np.arange(len(z)), idx] - np.log(np.exp(z).sum(axis=1))
        s = float(lp.mean())
        if s > best:
            best, best_t = s, float(t)
    return best_t
