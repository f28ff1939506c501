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
def occluded(cx, cy, px, py, margin, occ, clear, gox, goy, res):
    """Occlusion rule of mam.reference.occluded, found by walking the grid instead of testing every cell.

    A DDA walk visits the cells along the ray; around each visited cell with an occupied cell in its
    3x3 neighbourhood, every occupied neighbour gets the exact segment-cell test. The walk's own
    rounding can only miss a cell next to one it visits, so the tested set covers every occupied
    cell the segment overlaps and the answer is the reference's. `clear` holds, per cell, the
    Chebyshev distance in cells to the nearest occupied cell (capped): from a cell with clear = c
    >= 3 no cell within c - 2 has an occupied neighbour, so the walk jumps to where the ray leaves
    that square (a hair before it, and restarts there) without missing any cell it must test.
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
    t = t_start
    for _ in range(rows + cols + 8):
        if -1 <= i <= cols and -1 <= j <= rows:
            inside = 0 <= i < cols and 0 <= j < rows
            cl = clear[j, i] if inside else 0
            if cl <= 1:
                for nj in range(max(j - 1, 0), min(j + 2, rows)):
                    for ni in range(max(i - 1, 0), min(i + 2, cols)):
                        if occ[nj, ni]:
                            x0 = gox + float(ni) * res
                            x1 = gox + float(ni + 1) * res
                            y0 = goy + float(nj) * res
                            y1 = goy + float(nj + 1) * res
                            if segment_overlaps_cell(cx, cy, dx, dy, t_end, x0, x1, y0, y1):
                                return True
            elif cl >= 3:
                R = cl - 2
                tx = np.inf
                ty = np.inf
                if dx > 0.0:
                    tx = ((gox + (i + R + 1) * res) - cx) / dx
                elif dx < 0.0:
                    tx = ((gox + (i - R) * res) - cx) / dx
                if dy > 0.0:
                    ty = ((goy + (j + R + 1) * res) - cy) / dy
                elif dy < 0.0:
                    ty = ((goy + (j - R) * res) - cy) / dy
                t_jump = min(tx, ty) - 1e-9
                if t_jump > t_stop:
                    return False
                if t_jump > t:
                    t = t_jump
                    i = int(math.floor(((cx + t * dx) - gox) / res))
                    j = int(math.floor(((cy + t * dy) - goy) / res))
                    if dx > 0.0:
                        tmax_x = ((gox + (i + 1) * res) - cx) / dx
                    elif dx < 0.0:
                        tmax_x = ((gox + i * res) - cx) / dx
                    if dy > 0.0:
                        tmax_y = ((goy + (j + 1) * res) - cy) / dy
                    elif dy < 0.0:
                        tmax_y = ((goy + j * res) - cy) / dy
                    continue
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


# Argument bundles (tuples, so that numba types them once):
#   cam      = (fx, fy, cx, cy, width, height)                      [px], floats
#   cond     = (cos_alpha_max, occlusion_margin, border scales s_k, border margins m_k)  [-], [m], arrays
#   flags    = (fov, scale, angle, occlusion, border)                bools
#   groups   = (start, center, radius, lo, hi)                       coarse cubes of clusters
#   clusters = (start, center, radius, axis, cos_a, sin_a, prunable, lo, hi)
#   pts      = (positions, normals, lo, hi, weights, d_max)          sorted by cluster
#   grid     = (occupied u8, clear u8, origin_x, origin_y, resolution)
#   M        = R_map_camera as 9 floats, row-major (m00, m01, ..., m22); o = camera centre in map


@numba.njit(**_JIT)
def camera_pose(x, y, c, s, T):
    """Camera centre o and R_map_camera M for base pose (x, y, theta) with c, s = cos, sin(theta)."""
    t0 = T[0, 3]
    t1 = T[1, 3]
    o = (x + (c * t0 - s * t1), y + (s * t0 + c * t1), T[2, 3])
    M = (
        c * T[0, 0] - s * T[1, 0],
        c * T[0, 1] - s * T[1, 1],
        c * T[0, 2] - s * T[1, 2],
        s * T[0, 0] + c * T[1, 0],
        s * T[0, 1] + c * T[1, 1],
        s * T[0, 2] + c * T[1, 2],
        T[2, 0],
        T[2, 1],
        T[2, 2],
    )
    return o, M


@numba.njit(**_JIT)
def _sphere_rejected(ex, ey, ez, D, r, lo, hi, flags, M, planes):
    """Whether every point within r of a centre at e = centre - o (|e| = D) surely fails condition 2
    (scale range [lo, hi]) or condition 1 (entirely outside one frustum half-space)."""
    slack = _EPS_LEN + _EPS_REL * D
    if flags[1]:
        if D - r > hi + slack or D + r < lo - slack:
            return True
    if flags[0]:
        X = (M[0] * ex + M[3] * ey) + M[6] * ez
        Y = (M[1] * ex + M[4] * ey) + M[7] * ez
        Z = (M[2] * ex + M[5] * ey) + M[8] * ez
        for q in range(planes.shape[0]):
            if (planes[q, 0] * X + planes[q, 1] * Y + planes[q, 2] * Z) < -(r + slack):
                return True
    return False


@numba.njit(**_JIT)
def _points_sum(i0, i1, o, M, cam, cond, flags, pts, grid):
    """Sum of the weights of points i0..i1-1 that pass every condition: the reference's exact tests."""
    fx, fy, ccx, ccy, width, height = cam
    cos_max, margin, b_scales, b_margins = cond
    use_fov, use_scale, use_angle, use_occ, use_border = flags
    pos, nrm, lo, hi, w, dmax = pts
    n_lv = b_scales.shape[0]
    occ, clear, gox, goy, res = grid
    ox, oy, oz = o
    total = 0
    for i in range(i0, i1):
        px = pos[i, 0]
        py = pos[i, 1]
        dx = px - ox
        dy = py - oy
        dz = pos[i, 2] - oz
        if use_fov:
            Z = (M[2] * dx + M[5] * dy) + M[8] * dz
            if not Z > 0.0:
                continue
            X = (M[0] * dx + M[3] * dy) + M[6] * dz
            Y = (M[1] * dx + M[4] * dy) + M[7] * dz
            invz = 1.0 / Z
            u = (fx * X) * invz + ccx
            v = (fy * Y) * invz + ccy
            if not (0.0 <= u and u < width and 0.0 <= v and v < height):
                continue
        dist = math.sqrt((dx * dx + dy * dy) + dz * dz)
        if use_fov and use_border:
            lv = 0
            while lv < n_lv - 1 and dist * b_scales[lv] < dmax[i]:
                lv += 1
            mk = b_margins[lv]
            if not (mk <= u and u < width - mk and mk <= v and v < height - mk):
                continue
        if use_scale:
            if not (lo[i] <= dist and dist <= hi[i]):
                continue
        if use_angle:
            if not ((nrm[i, 0] * dx + nrm[i, 1] * dy) + nrm[i, 2] * dz > cos_max * dist):
                continue
        if use_occ:
            if occluded(ox, oy, px, py, margin, occ, clear, gox, goy, res):
                continue
        total += w[i]
    return total


@numba.njit(**_JIT)
def predict_pose(x, y, c, s, T, planes, cam, cond, flags, groups, clusters, pts, grid):
    """Sum of the weights of the points counted at one pose (int64, units of 2**-32)."""
    o, M = camera_pose(x, y, c, s, T)
    ox, oy, oz = o
    g_start, g_center, g_radius, g_lo, g_hi = groups
    k_start, k_center, k_radius, k_axis, k_cos_a, k_sin_a, k_prunable, k_lo, k_hi = clusters
    use_angle = flags[2]
    total = 0
    for g in range(g_start.shape[0] - 1):
        # Coarse cubes first, then their clusters: skip only what surely fails at every point.
        ex = g_center[g, 0] - ox
        ey = g_center[g, 1] - oy
        ez = g_center[g, 2] - oz
        D = math.sqrt(ex * ex + ey * ey + ez * ez)
        if _sphere_rejected(ex, ey, ez, D, g_radius[g], g_lo[g], g_hi[g], flags, M, planes):
            continue
        for k in range(g_start[g], g_start[g + 1]):
            ex = k_center[k, 0] - ox
            ey = k_center[k, 1] - oy
            ez = k_center[k, 2] - oz
            D = math.sqrt(ex * ex + ey * ey + ez * ez)
            r = k_radius[k]
            if _sphere_rejected(ex, ey, ez, D, r, k_lo[k], k_hi[k], flags, M, planes):
                continue
            slack = _EPS_LEN + _EPS_REL * D
            if use_angle and k_prunable[k] and D > r + slack:
                # Rays to the sphere lie within gamma = asin(r / D) of e, normals within beta of the
                # cone axis: angle(ray, n) >= angle(e, axis) - gamma - beta; skip if that exceeds
                # alpha_max everywhere (cos_a, sin_a hold alpha_max + beta + margin < pi/2).
                sin_g = (r + slack) / D
                cos_g = math.sqrt(max(0.0, 1.0 - sin_g * sin_g))
                cos_limit = k_cos_a[k] * cos_g - k_sin_a[k] * sin_g
                cos_am = (ex * k_axis[k, 0] + ey * k_axis[k, 1] + ez * k_axis[k, 2]) / D
                if cos_am < cos_limit - 1e-9:
                    continue
            total += _points_sum(k_start[k], k_start[k + 1], o, M, cam, cond, flags, pts, grid)
    return total


@numba.njit(**_JIT)
def predict_batch(px, py, pc, ps, out, T, planes, cam, cond, flags, groups, clusters, pts, grid):
    """Counts (sum of weights >> 32) for a batch of poses, written to out (int64, P)."""
    for p in range(px.shape[0]):
        out[p] = (
            predict_pose(px[p], py[p], pc[p], ps[p], T, planes, cam, cond, flags, groups, clusters, pts, grid) >> 32
        )


@numba.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def predict_batch_parallel(px, py, pc, ps, out, T, planes, cam, cond, flags, groups, clusters, pts, grid):
    """predict_batch with the poses spread over numba's threads (same result)."""
    for p in numba.prange(px.shape[0]):
        out[p] = (
            predict_pose(px[p], py[p], pc[p], ps[p], T, planes, cam, cond, flags, groups, clusters, pts, grid) >> 32
        )
