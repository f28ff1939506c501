"""Numba kernels of the fast path. Same float64 expressions, in the same order, as mam.reference.

No fastmath: LLVM then neither reassociates nor fuses multiply-adds, so every comparison sees the
bits the reference sees. Pruning (clusters) only skips points that fail by a margin far above
rounding, and weights are integers, so the sum does not depend on which points were visited first.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_JIT = dict(cache=True, nogil=True, error_model="numpy")

# Margins of the conservative cluster tests [m, rad]: many orders above float64 rounding at the
# scale of a building, many below anything that matters for pruning.
_EPS_LEN = 1e-6
_EPS_REL = 1e-9


@numba.njit(**_JIT)
def segment_overlaps_cell(cx, cy, dx, dy, t_end, x0, x1, y0, y1):
    """Whether segment c + t*(dx, dy), t in [0, t_end), overlaps box [x0,x1]x[y0,y1] over a positive length."""
    tlo = 0.0
    thi = t_end
    if dx != 0.0:
        ta = (x0 - cx) / dx
        tb = (x1 - cx) / dx
        lo = min(ta, tb)
        hi = max(ta, tb)
        tlo = max(tlo, lo)
        thi = min(thi, hi)
    elif not (x0 <= cx and cx < x1):
        return False
    if dy != 0.0:
        ta = (y0 - cy) / dy
        tb = (y1 - cy) / dy
        lo = min(ta, tb)
        hi = max(ta, tb)
        tlo = max(tlo, lo)
        thi = min(thi, hi)
    elif not (y0 <= cy and cy < y1):
        return False
    return tlo < thi


@numba.njit(**_JIT)
def occluded(cx, cy, px, py, margin, occ, near, gox, goy, res):
    """Occlusion rule of mam.reference.occluded, found by walking the grid instead of testing every cell.

    A DDA walk visits the cells along the ray; around each visited cell whose 3x3 neighbourhood holds
    an occupied cell (`near`, precomputed), every occupied neighbour gets the exact segment-cell
    test. The walk's own rounding can only miss a cell next to one it visits, so the tested set is a
    superset of the cells the segment overlaps and the answer is the reference's.
    """
    dx = px - cx
    dy = py - cy
    L = math.sqrt(dx * dx + dy * dy)
    if not L > margin:
        return False
    t_end = 1.0 - margin / L
    rows = occ.shape[0]
    cols = occ.shape[1]
    fi = math.floor((cx - gox) / res)
    fj = math.floor((cy - goy) / res)
    # Far outside the grid on a line that never enters it: walk nothing (clip to the grid box).
    gx1 = gox + cols * res
    gy1 = goy + rows * res
    t0 = 0.0
    t1 = t_end
    if dx != 0.0:
        ta = (gox - cx) / dx
        tb = (gx1 - cx) / dx
        t0 = max(t0, min(ta, tb))
        t1 = min(t1, max(ta, tb))
    elif not (gox - res <= cx <= gx1 + res):
        return False
    if dy != 0.0:
        ta = (goy - cy) / dy
        tb = (gy1 - cy) / dy
        t0 = max(t0, min(ta, tb))
        t1 = min(t1, max(ta, tb))
    elif not (goy - res <= cy <= gy1 + res):
        return False
    if t0 > t1 + 1e-9:
        return False
    # Start the walk where the ray enters the grid (a cell before, for safety).
    t_start = max(0.0, t0 - 1e-9)
    sx = cx + t_start * dx
    sy = cy + t_start * dy
    i = int(math.floor((sx - gox) / res))
    j = int(math.floor((sy - goy) / res))
    if t_start == 0.0:
        i = int(fi)
        j = int(fj)
    if dx > 0.0:
        step_i = 1
        tmax_x = ((gox + (i + 1) * res) - cx) / dx
        tdelta_x = res / dx
    elif dx < 0.0:
        step_i = -1
        tmax_x = ((gox + i * res) - cx) / dx
        tdelta_x = -res / dx
    else:
        step_i = 0
        tmax_x = np.inf
        tdelta_x = np.inf
    if dy > 0.0:
        step_j = 1
        tmax_y = ((goy + (j + 1) * res) - cy) / dy
        tdelta_y = res / dy
    elif dy < 0.0:
        step_j = -1
        tmax_y = ((goy + j * res) - cy) / dy
        tdelta_y = -res / dy
    else:
        step_j = 0
        tmax_y = np.inf
        tdelta_y = np.inf
    t_stop = t1 + 1e-9
    # A walk inside the grid visits at most rows + cols + 2 cells; the cap only guards against a
    # degenerate ray whose steps vanish in rounding.
    for _ in range(rows + cols + 8):
        if 0 <= i < cols and 0 <= j < rows and near[j, i]:
            for nj in range(max(j - 1, 0), min(j + 2, rows)):
                for ni in range(max(i - 1, 0), min(i + 2, cols)):
                    if occ[nj, ni]:
                        x0 = gox + float(ni) * res
                        x1 = gox + float(ni + 1) * res
                        y0 = goy + float(nj) * res
                        y1 = goy + float(nj + 1) * res
                        if segment_overlaps_cell(cx, cy, dx, dy, t_end, x0, x1, y0, y1):
                            return True
        if tmax_x < tmax_y:
            t = tmax_x
            i += step_i
            tmax_x += tdelta_x
        else:
            t = tmax_y
            j += step_j
            tmax_y += tdelta_y
        if t > t_stop:
            return False
    return False


@numba.njit(**_JIT)
def _sphere_rejected(ex, ey, ez, D, r, lo, hi, use_scale, use_fov, m00, m01, m02, m10, m11, m12, m20, m21, m22, planes):
    """Whether every point within r of the centre (at e = centre - camera centre, |e| = D) surely fails
    condition 2 (scale range [lo, hi]) or condition 1 (outside a frustum half-space)."""
    slack = _EPS_LEN + _EPS_REL * D
    if use_scale:
        if D - r > hi + slack or D + r < lo - slack:
            return True
    if use_fov:
        X = (m00 * ex + m10 * ey) + m20 * ez
        Y = (m01 * ex + m11 * ey) + m21 * ez
        Z = (m02 * ex + m12 * ey) + m22 * ez
        for q in range(planes.shape[0]):
            if (planes[q, 0] * X + planes[q, 1] * Y + planes[q, 2] * Z) < -(r + slack):
                return True
    return False


@numba.njit(**_JIT)
def predict_pose(
    x, y, c, s, T, fx, fy, ccx, ccy, width, height,
    cos_max, use_fov, use_scale, use_angle, use_occ, margin,
    g_start, g_center, g_radius, g_lo, g_hi,
    k_start, k_center, k_radius, k_axis, k_cos_a, k_sin_a, k_prunable, k_lo, k_hi,
    planes,
    pos, nrm, lo, hi, w,
    occ, near, gox, goy, res,
):
    """Sum of the weights of the points counted at one pose (int64, units of 2**-32)."""
    t0 = T[0, 3]
    t1 = T[1, 3]
    ox = x + (c * t0 - s * t1)
    oy = y + (s * t0 + c * t1)
    oz = T[2, 3]
    m00 = c * T[0, 0] - s * T[1, 0]
    m01 = c * T[0, 1] - s * T[1, 1]
    m02 = c * T[0, 2] - s * T[1, 2]
    m10 = s * T[0, 0] + c * T[1, 0]
    m11 = s * T[0, 1] + c * T[1, 1]
    m12 = s * T[0, 2] + c * T[1, 2]
    m20 = T[2, 0]
    m21 = T[2, 1]
    m22 = T[2, 2]
    total = 0
    for g in range(g_start.shape[0] - 1):
        # Groups (coarse cubes) first, then their clusters: skip only what surely fails everywhere.
        ex = g_center[g, 0] - ox
        ey = g_center[g, 1] - oy
        ez = g_center[g, 2] - oz
        D = math.sqrt(ex * ex + ey * ey + ez * ez)
        if _sphere_rejected(ex, ey, ez, D, g_radius[g], g_lo[g], g_hi[g], use_scale, use_fov,
                            m00, m01, m02, m10, m11, m12, m20, m21, m22, planes):
            continue
        for k in range(g_start[g], g_start[g + 1]):
            ex = k_center[k, 0] - ox
            ey = k_center[k, 1] - oy
            ez = k_center[k, 2] - oz
            D = math.sqrt(ex * ex + ey * ey + ez * ez)
            r = k_radius[k]
            if _sphere_rejected(ex, ey, ez, D, r, k_lo[k], k_hi[k], use_scale, use_fov,
                                m00, m01, m02, m10, m11, m12, m20, m21, m22, planes):
                continue
            slack = _EPS_LEN + _EPS_REL * D
            if use_angle and k_prunable[k] and D > r + slack:
                sin_g = (r + slack) / D
                cos_g = math.sqrt(max(0.0, 1.0 - sin_g * sin_g))
                # angle(ray, n) >= angle(e, cone axis) - gamma - beta, and beyond alpha_max for all points
                cos_limit = k_cos_a[k] * cos_g - k_sin_a[k] * sin_g
                cos_am = (ex * k_axis[k, 0] + ey * k_axis[k, 1] + ez * k_axis[k, 2]) / D
                if cos_am < cos_limit - 1e-9:
                    continue
            total += _points_sum(k_start[k], k_start[k + 1], ox, oy, oz, m00, m01, m02, m10, m11, m12, m20, m21, m22,
                                 fx, fy, ccx, ccy, width, height, cos_max, use_fov, use_scale, use_angle, use_occ, margin,
                                 pos, nrm, lo, hi, w, occ, near, gox, goy, res)
    return total


@numba.njit(**_JIT)
def _points_sum(i0, i1, ox, oy, oz, m00, m01, m02, m10, m11, m12, m20, m21, m22,
                fx, fy, ccx, ccy, width, height, cos_max, use_fov, use_scale, use_angle, use_occ, margin,
                pos, nrm, lo, hi, w, occ, near, gox, goy, res):
    """Sum of the weights of points i0..i1-1 that pass every condition: the reference's exact tests."""
    total = 0
    for i in range(i0, i1):
        px = pos[i, 0]
        py = pos[i, 1]
        dx = px - ox
        dy = py - oy
        dz = pos[i, 2] - oz
        if use_fov:
            Z = (m02 * dx + m12 * dy) + m22 * dz
            if not Z > 0.0:
                continue
            X = (m00 * dx + m10 * dy) + m20 * dz
            Y = (m01 * dx + m11 * dy) + m21 * dz
            invz = 1.0 / Z
            u = (fx * X) * invz + ccx
            v = (fy * Y) * invz + ccy
            if not (0.0 <= u and u < width and 0.0 <= v and v < height):
                continue
        dist = math.sqrt((dx * dx + dy * dy) + dz * dz)
        if use_scale:
            if not (lo[i] <= dist and dist <= hi[i]):
                continue
        if use_angle:
            if not ((nrm[i, 0] * dx + nrm[i, 1] * dy) + nrm[i, 2] * dz > cos_max * dist):
                continue
        if use_occ:
            if occluded(ox, oy, px, py, margin, occ, near, gox, goy, res):
                continue
        total += w[i]
    return total


@numba.njit(**_JIT)
def predict_batch(
    px, py, pc, ps, out, T, fx, fy, ccx, ccy, width, height,
    cos_max, use_fov, use_scale, use_angle, use_occ, margin,
    g_start, g_center, g_radius, g_lo, g_hi,
    k_start, k_center, k_radius, k_axis, k_cos_a, k_sin_a, k_prunable, k_lo, k_hi,
    planes, pos, nrm, lo, hi, w, occ, near, gox, goy, res,
):
    """Counts (sum of weights >> 32) for a batch of poses, written to out (int64, P)."""
    for p in range(px.shape[0]):
        tot = predict_pose(
            px[p], py[p], pc[p], ps[p], T, fx, fy, ccx, ccy, width, height,
            cos_max, use_fov, use_scale, use_angle, use_occ, margin,
            g_start, g_center, g_radius, g_lo, g_hi,
    k_start, k_center, k_radius, k_axis, k_cos_a, k_sin_a, k_prunable, k_lo, k_hi,
            planes, pos, nrm, lo, hi, w, occ, near, gox, goy, res,
        )
        out[p] = tot >> 32


@numba.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def predict_batch_parallel(
    px, py, pc, ps, out, T, fx, fy, ccx, ccy, width, height,
    cos_max, use_fov, use_scale, use_angle, use_occ, margin,
    g_start, g_center, g_radius, g_lo, g_hi,
    k_start, k_center, k_radius, k_axis, k_cos_a, k_sin_a, k_prunable, k_lo, k_hi,
    planes, pos, nrm, lo, hi, w, occ, near, gox, goy, res,
):
    """predict_batch with poses spread over numba's threads (same result)."""
    for p in numba.prange(px.shape[0]):
        tot = predict_pose(
            px[p], py[p], pc[p], ps[p], T, fx, fy, ccx, ccy, width, height,
            cos_max, use_fov, use_scale, use_angle, use_occ, margin,
            g_start, g_center, g_radius, g_lo, g_hi,
    k_start, k_center, k_radius, k_axis, k_cos_a, k_sin_a, k_prunable, k_lo, k_hi,
            planes, pos, nrm, lo, hi, w, occ, near, gox, goy, res,
        )
        out[p] = tot >> 32
