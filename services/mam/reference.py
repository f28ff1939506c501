"""Brute-force reference of the MAM: a plain loop over poses and points, kept deliberately simple.

It is the definition the fast path (`mam.model`) must equal exactly, integer for integer. Both
evaluate the same float64 expressions in the same order (the "canonical arithmetic" below), and the
ratio weights are exact integers, so ties (a point exactly on the image border, at d_max, at the
angle limit or grazing a grid cell) are decided identically by both.

Canonical arithmetic for a pose (x, y, theta) [m, m, rad] of base_link in map and a point p:
    c, s = math.cos(theta), math.sin(theta)              (libm, computed in Python by both)
    T_base_camera = [R | t]
    camera centre in map:  ox = x + (c*t0 - s*t1);  oy = y + (s*t0 + c*t1);  oz = t2
    R_map_camera[0][j] = c*R[0][j] - s*R[1][j];  [1][j] = s*R[0][j] + c*R[1][j];  [2][j] = R[2][j]
    d = p - o;   camera coordinates  Xj = (M0j*dx + M1j*dy) + M2j*dz
    condition 1: Z > 0, u = (fx*X)*(1/Z) + cx, v = (fy*Y)*(1/Z) + cy, 0 <= u < width, 0 <= v < height
    condition 1, detector border (border_px > 0): with (s_k, m_k) = config.border_table(width), k = the
                 first level with dist * s_k >= d_max (else the last): m_k <= u < width - m_k and
                 m_k <= v < height - m_k (the widths as floats)
    condition 2: dist = sqrt((dx*dx + dy*dy) + dz*dz);  lo <= dist <= hi with
                 lo = max(scale_near*d_min, distance_min), hi = min(scale_far*d_max, distance_max)
    condition 3: (nx*dx + ny*dy) + nz*dz > cos(alpha_max) * dist   (n unit; no arccos)
    weight: ceil(2**32 * (min(n_found, n_visible) + a_f) / (n_visible + a_v)) as an integer (0 if the
            denominator is 0; a_f, a_v the config's ratio_prior_found, ratio_prior_visible),
            or 2**32 with the ratio switched off; the count is (sum of weights) >> 32.
            With config.ratio_forget and forgotten counts f, s (found_decayed, visible_decayed) in the points:
            ceil(((min(f, s) + b_f) / (s + b_v)) * 2**32) in float64 (b_f, b_v: forget_prior_found,
            forget_prior_visible), 0 if s + b_v is 0.
    occlusion: see `occluded`.
"""

from __future__ import annotations

import math

import numpy as np

from mam.types import DEFAULT_CONFIG, RATIO_ONE, RATIO_SHIFT, CameraModel, MamConfig, MapPointSet, OccupancyGrid


def ratio_weight(n_found: int, n_visible: int, prior_found: int = 0, prior_visible: int = 0) -> int:
    """Association ratio (min(n_found, n_visible) + prior_found) / (n_visible + prior_visible) as an integer in
    units of 2**-32, rounded up (exact integer arithmetic); 0 when the denominator is 0."""
    nv = n_visible + prior_visible
    if nv <= 0:
        return 0
    nf = min(n_found, n_visible) + prior_found
    return -((-(nf << RATIO_SHIFT)) // nv)


def decayed_ratio_weight(found: float, visible: float, prior_found: float = 1.0, prior_visible: float = 2.0) -> int:
    """Ratio (min(found, visible) + prior_found) / (visible + prior_visible) of forgotten (float) counts as an
    integer in units of 2**-32: ceil(ratio * 2**32) in float64 (the scaling is exact); 0 when the denominator is 0."""
    den = visible + prior_visible
    if not den > 0.0:
        return 0
    return int(math.ceil(((min(found, visible) + prior_found) / den) * float(RATIO_ONE)))


def occupied_cell_bounds(grid: OccupancyGrid) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """x0, x1, y0, y1 [m] of every occupied cell: x0 = origin_x + i*res, x1 = origin_x + (i+1)*res."""
    rows, cols = np.nonzero(grid.occupied)
    ox, oy = grid.origin
    res = grid.resolution
    x0 = ox + cols.astype(np.float64) * res
    x1 = ox + (cols + 1).astype(np.float64) * res
    y0 = oy + rows.astype(np.float64) * res
    y1 = oy + (rows + 1).astype(np.float64) * res
    return x0, x1, y0, y1


def occluded(cx: float, cy: float, px: float, py: float, cells, margin: float) -> bool:
    """Whether an occupied cell hides point (px, py) from camera centre (cx, cy), in the floor plane [m].

    The rule: with dx = px - cx, dy = py - cy, L = sqrt(dx*dx + dy*dy), the ray is the segment
    c + t*(dx, dy), t in [0, t_end) with t_end = 1 - margin/L. The point is hidden iff that segment
    overlaps some occupied cell over a positive length (tlo < thi after clipping the cell's x and y
    slabs; a ray parallel to an axis is inside a slab iff x0 <= cx < x1). So an occupied cell that
    the ray enters less than `margin` before the point (the wall the point lies on) does not hide
    it, nor does a ray that only grazes a cell's corner or edge; no point within `margin` of the
    camera centre is hidden. A camera centre inside an occupied cell sees nothing farther than margin.
    Each occupied cell is tested (brute force): that is what makes this the reference.
    """
    dx = px - cx
    dy = py - cy
    L = math.sqrt(dx * dx + dy * dy)
    if not L > margin:
        return False
    t_end = 1.0 - margin / L
    x0, x1, y0, y1 = cells
    if x0.size == 0:
        return False
    with np.errstate(over="ignore"):  # a tiny dx gives t = +-inf, as in the fast path
        return _overlaps_any(cx, cy, dx, dy, t_end, x0, x1, y0, y1)


def _overlaps_any(cx, cy, dx, dy, t_end, x0, x1, y0, y1) -> bool:
    tlo = np.zeros_like(x0)
    thi = np.full_like(x0, t_end)
    inside = np.ones(x0.shape, dtype=bool)
    if dx != 0.0:
        ta = (x0 - cx) / dx
        tb = (x1 - cx) / dx
        tlo = np.maximum(tlo, np.minimum(ta, tb))
        thi = np.minimum(thi, np.maximum(ta, tb))
    else:
        inside &= (x0 <= cx) & (cx < x1)
    if dy != 0.0:
        ta = (y0 - cy) / dy
        tb = (y1 - cy) / dy
        tlo = np.maximum(tlo, np.minimum(ta, tb))
        thi = np.minimum(thi, np.maximum(ta, tb))
    else:
        inside &= (y0 <= cy) & (cy < y1)
    return bool(np.any(inside & (tlo < thi)))


def predict_reference(
    points: MapPointSet,
    camera: CameraModel,
    poses_map_base,
    config: MamConfig = DEFAULT_CONFIG,
    grid: OccupancyGrid | None = None,
) -> np.ndarray:
    """Predicted associated map points for each pose (x, y, theta) of base_link in map: int64 (P,)."""
    poses = np.asarray(poses_map_base, dtype=np.float64).reshape(-1, 3)
    if config.occlusion and grid is None:
        raise ValueError("MamConfig.occlusion needs an OccupancyGrid")
    cells = occupied_cell_bounds(grid) if config.occlusion else None
    T = camera.T_base_camera
    R = [[float(T[k, j]) for j in range(3)] for k in range(3)]
    t0, t1, t2 = float(T[0, 3]), float(T[1, 3]), float(T[2, 3])
    fx, fy, cx, cy = camera.fx, camera.fy, camera.cx, camera.cy
    width, height = float(camera.width), float(camera.height)
    cos_max = config.cos_alpha_max
    use_border = config.fov and config.border_px > 0.0
    b_scales, b_margins = config.border_table(camera.width)
    forget = config.ratio_forget and points.visible_decayed is not None
    out = np.zeros(len(poses), dtype=np.int64)
    for k in range(len(poses)):
        x, y, theta = (float(v) for v in poses[k])
        c = math.cos(theta)
        s = math.sin(theta)
        ox = x + (c * t0 - s * t1)
        oy = y + (s * t0 + c * t1)
        oz = t2
        M0 = [c * R[0][j] - s * R[1][j] for j in range(3)]
        M1 = [s * R[0][j] + c * R[1][j] for j in range(3)]
        M2 = [R[2][j] for j in range(3)]
        total = 0
        for i in range(len(points)):
            if config.ratio:
                if forget:
                    w = decayed_ratio_weight(float(points.found_decayed[i]), float(points.visible_decayed[i]),
                                             float(config.forget_prior_found), float(config.forget_prior_visible))
                else:
                    w = ratio_weight(int(points.n_found[i]), int(points.n_visible[i]), config.ratio_prior_found,
                                     config.ratio_prior_visible)
                if w == 0:
                    continue
            else:
                w = RATIO_ONE
            px, py, pz = (float(v) for v in points.positions[i])
            dx = px - ox
            dy = py - oy
            dz = pz - oz
            if config.fov:
                X = (M0[0] * dx + M1[0] * dy) + M2[0] * dz
                Y = (M0[1] * dx + M1[1] * dy) + M2[1] * dz
                Z = (M0[2] * dx + M1[2] * dy) + M2[2] * dz
                if not Z > 0.0:
                    continue
                invz = 1.0 / Z
                u = (fx * X) * invz + cx
                v = (fy * Y) * invz + cy
                if not (0.0 <= u < width and 0.0 <= v < height):
                    continue
            dist = math.sqrt((dx * dx + dy * dy) + dz * dz)
            if use_border:
                d_max = float(points.d_max[i])
                lv = 0
                while lv < len(b_scales) - 1 and dist * b_scales[lv] < d_max:
                    lv += 1
                mk = b_margins[lv]
                if not (mk <= u < width - mk and mk <= v < height - mk):
                    continue
            if config.scale:
                lo = max(config.scale_near * float(points.d_min[i]), config.distance_min)
                hi = min(config.scale_far * float(points.d_max[i]), config.distance_max)
                if not (lo <= dist <= hi):
                    continue
            if config.angle:
                nx, ny, nz = (float(v) for v in points.normals[i])
                if not ((nx * dx + ny * dy) + nz * dz > cos_max * dist):
                    continue
            if config.occlusion and occluded(ox, oy, px, py, cells, config.occlusion_margin):
                continue
            total += w
        out[k] = total >> RATIO_SHIFT
    return out
