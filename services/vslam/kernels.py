"""Numba kernels of the tracker: Hamming distances, search by projection, robust pose optimisation.

Conventions: poses are (R, t) of T_camera_map (a map point X in map is R @ X + t in the optical
frame). Residuals follow ORB-SLAM's RGB-D (stereo-like) edges: (u, v, u_r) with the virtual right
coordinate u_r = u - bf / z, so depth noise is weighed in disparity, as a Kinect measures it; a
feature without depth contributes (u, v) only. Information is 1 / sigma^2 with sigma = scale^octave.
All kernels release the GIL (nogil) so a mapping thread can run beside them.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

#: chi-square 95 % thresholds for 2 and 3 degrees of freedom (ORB-SLAM's outlier tests)
CHI2_MONO = 5.991
CHI2_STEREO = 7.815


@nb.njit(cache=True, nogil=True, inline="always")
def _popcount64(x: np.uint64) -> int:
    x = x - ((x >> np.uint64(1)) & np.uint64(0x5555555555555555))
    x = (x & np.uint64(0x3333333333333333)) + ((x >> np.uint64(2)) & np.uint64(0x3333333333333333))
    x = (x + (x >> np.uint64(4))) & np.uint64(0x0F0F0F0F0F0F0F0F)
    return int((x * np.uint64(0x0101010101010101)) >> np.uint64(56))


@nb.njit(cache=True, nogil=True, inline="always")
def hamming(a: np.ndarray, i: int, b: np.ndarray, j: int) -> int:
    """Hamming distance between rows a[i] and b[j] of (N, 4) uint64 descriptor views."""
    d = 0
    for k in range(4):
        d += _popcount64(a[i, k] ^ b[j, k])
    return d


@nb.njit(cache=True, nogil=True)
def hamming_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(Na, Nb) int32 Hamming distances between (Na, 4) and (Nb, 4) uint64 descriptors."""
    out = np.empty((a.shape[0], b.shape[0]), np.int32)
    for i in range(a.shape[0]):
        for j in range(b.shape[0]):
            out[i, j] = hamming(a, i, b, j)
    return out


@nb.njit(cache=True, nogil=True)
def search_by_projection(pts, pdesc, dmin, dmax, normal, plevel_hint, R, t, cam, kp_uv, kp_oct, kp_depth, kp_desc,
                         grid_start, grid_idx, cell, ncols, nrows, scale, log_scale, n_levels, th, kp_taken,
                         check_frustum, th_high, nn_ratio, depth_tol_abs, depth_tol_rel):
    """Match map points to the frame's keypoints around their projections.

    pts (M, 3) map positions; pdesc (M, 4) uint64; dmin, dmax (M,) scale region; normal (M, 3) mean
    viewing direction; plevel_hint (M,) int: the octave to search around (-1: predict from distance).
    cam = (fx, fy, cx, cy, width, height). Keypoints: kp_uv (N, 2), kp_oct (N,), kp_depth (N,) (0 = none),
    kp_desc (N, 4) uint64, bucketed in a grid of `cell` px (grid_start (ncols*nrows+1,), grid_idx).
    th: window radius factor (ORB-SLAM's th); kp_taken (N,) bool: keypoints already matched.
    check_frustum: apply ORB-SLAM's isInFrustum (scale region [0.8 dmin, 1.2 dmax], viewing angle < 60 deg).

    Returns (match (M,) int64 keypoint index or -1, dist (M,) int32, in_frustum (M,) bool). A keypoint is
    given to at most one point (the closest descriptor wins).
    """
    M = pts.shape[0]
    fx, fy, cx, cy, W, H = cam[0], cam[1], cam[2], cam[3], cam[4], cam[5]
    match = np.full(M, -1, np.int64)
    mdist = np.full(M, 256, np.int32)
    infr = np.zeros(M, np.bool_)
    Nk = kp_uv.shape[0]
    owner = np.full(Nk, -1, np.int64)
    owner_d = np.full(Nk, 256, np.int32)
    # camera centre in map: -R^T t
    ox = -(R[0, 0] * t[0] + R[1, 0] * t[1] + R[2, 0] * t[2])
    oy = -(R[0, 1] * t[0] + R[1, 1] * t[1] + R[2, 1] * t[2])
    oz = -(R[0, 2] * t[0] + R[1, 2] * t[1] + R[2, 2] * t[2])
    for i in range(M):
        X0, X1, X2 = pts[i, 0], pts[i, 1], pts[i, 2]
        xc = R[0, 0] * X0 + R[0, 1] * X1 + R[0, 2] * X2 + t[0]
        yc = R[1, 0] * X0 + R[1, 1] * X1 + R[1, 2] * X2 + t[1]
        zc = R[2, 0] * X0 + R[2, 1] * X1 + R[2, 2] * X2 + t[2]
        if zc <= 1e-6:
            continue
        u = fx * xc / zc + cx
        v = fy * yc / zc + cy
        if u < 0 or u >= W or v < 0 or v >= H:
            continue
        px, py, pz = X0 - ox, X1 - oy, X2 - oz
        dist = math.sqrt(px * px + py * py + pz * pz)
        viewcos = (px * normal[i, 0] + py * normal[i, 1] + pz * normal[i, 2]) / max(dist, 1e-12)
        if check_frustum:
            if dist < 0.8 * dmin[i] or dist > 1.2 * dmax[i]:
                continue
            if viewcos < 0.5:
                continue
        infr[i] = True
        if plevel_hint[i] >= 0:
            level = plevel_hint[i]
        else:
            level = int(math.ceil(math.log(max(dmax[i], 1e-9) / dist) / log_scale))
            level = min(max(level, 0), n_levels - 1)
        r = th * (2.5 if viewcos > 0.998 else 4.0) * scale[level]
        c0 = int(max(0.0, (u - r) / cell))
        c1 = int(min(ncols - 1.0, (u + r) / cell))
        r0 = int(max(0.0, (v - r) / cell))
        r1 = int(min(nrows - 1.0, (v + r) / cell))
        best, best2, bestk, bestlvl, best2lvl = 256, 256, -1, -1, -1
        for gr in range(r0, r1 + 1):
            for gc in range(c0, c1 + 1):
                g = gr * ncols + gc
                for q in range(grid_start[g], grid_start[g + 1]):
                    k = grid_idx[q]
                    if kp_taken[k]:
                        continue
                    o = kp_oct[k]
                    if o < level - 1 or o > level + 1:
                        continue
                    du = kp_uv[k, 0] - u
                    dv = kp_uv[k, 1] - v
                    if du * du + dv * dv > r * r:
                        continue
                    zk = kp_depth[k]
                    if zk > 0 and abs(zk - zc) > depth_tol_abs + depth_tol_rel * zc:
                        continue
                    d = hamming(pdesc, i, kp_desc, k)
                    if d < best:
                        best2, best2lvl = best, bestlvl
                        best, bestk, bestlvl = d, k, o
                    elif d < best2:
                        best2, best2lvl = d, o
        if bestk < 0 or best > th_high:
            continue
        if bestlvl == best2lvl and best > nn_ratio * best2:
            continue
        if best < owner_d[bestk]:
            prev = owner[bestk]
            if prev >= 0:
                match[prev] = -1
                mdist[prev] = 256
            owner[bestk] = i
            owner_d[bestk] = best
            match[i] = bestk
            mdist[i] = best
    return match, mdist, infr


@nb.njit(cache=True, nogil=True, inline="always")
def _rodrigues(w0, w1, w2, out):
    th = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    if th < 1e-12:
        out[0, 0], out[0, 1], out[0, 2] = 1.0, -w2, w1
        out[1, 0], out[1, 1], out[1, 2] = w2, 1.0, -w0
        out[2, 0], out[2, 1], out[2, 2] = -w1, w0, 1.0
        return
    k0, k1, k2 = w0 / th, w1 / th, w2 / th
    c, s = math.cos(th), math.sin(th)
    C = 1.0 - c
    out[0, 0] = c + k0 * k0 * C
    out[0, 1] = k0 * k1 * C - k2 * s
    out[0, 2] = k0 * k2 * C + k1 * s
    out[1, 0] = k1 * k0 * C + k2 * s
    out[1, 1] = c + k1 * k1 * C
    out[1, 2] = k1 * k2 * C - k0 * s
    out[2, 0] = k2 * k0 * C - k1 * s
    out[2, 1] = k2 * k1 * C + k0 * s
    out[2, 2] = c + k2 * k2 * C


@nb.njit(cache=True, nogil=True)
def _plane_term(R, t, plane, up_c, H, g):
    """Adds the planar-motion prior's normal equations (upper triangle of H, and g) for the left perturbation
    R <- exp(phi) R, t <- exp(phi) t + rho: the camera centre c = -R^T t moves by -R^T rho (height: -ez^T R^T rho),
    R e_z by phi x (R e_z)."""
    g0, g1, g2 = R[0, 2], R[1, 2], R[2, 2]  # the map's z axis in the camera frame
    cz = -(g0 * t[0] + g1 * t[1] + g2 * t[2])
    if plane[1] > 0:
        rz = cz - plane[0]
        w = plane[1]
        e2 = rz * rz * w
        if e2 > 4.0:
            w *= math.sqrt(4.0 / e2)
        gv = (g0, g1, g2)
        for p in range(3):
            g[p] += w * (-gv[p]) * rz
            for q in range(p, 3):
                H[p, q] += w * gv[p] * gv[q]
    if plane[2] > 0:
        r = (g0 - up_c[0], g1 - up_c[1], g2 - up_c[2])
        w = plane[2]
        e2 = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]) * w
        if e2 > 4.0:
            w *= math.sqrt(4.0 / e2)
        # d(R e_z)/d phi = -[R e_z]x
        J = np.empty((3, 3))
        J[0, 0], J[0, 1], J[0, 2] = 0.0, g2, -g1
        J[1, 0], J[1, 1], J[1, 2] = -g2, 0.0, g0
        J[2, 0], J[2, 1], J[2, 2] = g1, -g0, 0.0
        for p in range(3):
            for a in range(3):
                g[3 + p] += w * J[a, p] * r[a]
            for q in range(p, 3):
                s = 0.0
                for a in range(3):
                    s += J[a, p] * J[a, q]
                H[3 + p, 3 + q] += w * s


@nb.njit(cache=True, nogil=True)
def pose_optimize(R0, t0, X, obs, has_depth, inv_sigma2, cam, bf, rounds, iters, prior_R, prior_t, prior_info,
                  plane, up_c):
    """Robust pose-only optimisation (ORB-SLAM's PoseOptimization for RGB-D) with an optional pose prior.

    X (n, 3) map points; obs (n, 3) = (u, v, u_r) measured (u_r = u - bf / depth, ignored without depth);
    has_depth (n,) bool; inv_sigma2 (n,) information per edge. Each round runs `iters` Gauss-Newton steps
    on the current inliers with a Huber kernel (none in the last rounds, as ORB-SLAM), then re-classifies
    every edge by its chi-square (5.991 without depth, 7.815 with). prior_info (6, 6) information of a
    prior on the pose: the error log(T T_prior^-1) as (rho, phi) in the camera frame (small-angle), about
    prior_R, prior_t (wheel odometry's motion since the last frame); all zero: no prior.
    plane (3,) = (h, info_z, info_tilt) and up_c (3,): an absolute planar-motion prior (a robot on a flat floor):
    the camera centre's height in the map is h, and the map's z axis seen from the camera, R e_z, is up_c (the
    base's up axis in the camera frame, from the robot description); info 0: none. Its residuals are weighed
    by a Huber kernel at 2 sigma (a braking robot tilts, and a map that drifted before must not be torn).

    Returns (R, t, inlier (n,) bool, chi2 (n,)).
    """
    n = X.shape[0]
    R = R0.copy()
    t = t0.copy()
    fx, fy, cx, cy = cam[0], cam[1], cam[2], cam[3]
    inlier = np.ones(n, np.bool_)
    chi2 = np.zeros(n)
    dR = np.empty((3, 3))
    use_prior = False
    for p in range(6):
        if prior_info[p, p] > 0:
            use_prior = True
    for rnd in range(rounds):
        robust = rnd < 2
        for _it in range(iters):
            H = np.zeros((6, 6))
            g = np.zeros(6)
            for i in range(n):
                if not inlier[i]:
                    continue
                xc = R[0, 0] * X[i, 0] + R[0, 1] * X[i, 1] + R[0, 2] * X[i, 2] + t[0]
                yc = R[1, 0] * X[i, 0] + R[1, 1] * X[i, 1] + R[1, 2] * X[i, 2] + t[1]
                zc = R[2, 0] * X[i, 0] + R[2, 1] * X[i, 1] + R[2, 2] * X[i, 2] + t[2]
                if zc <= 1e-6:
                    continue
                iz = 1.0 / zc
                iz2 = iz * iz
                u = fx * xc * iz + cx
                v = fy * yc * iz + cy
                r0 = u - obs[i, 0]
                r1 = v - obs[i, 1]
                nd = 3 if has_depth[i] else 2
                r2 = 0.0
                if nd == 3:
                    r2 = (u - bf * iz) - obs[i, 2]
                e2 = (r0 * r0 + r1 * r1 + r2 * r2) * inv_sigma2[i]
                w = inv_sigma2[i]
                if robust:
                    delta2 = CHI2_STEREO if nd == 3 else CHI2_MONO
                    if e2 > delta2:
                        w *= math.sqrt(delta2 / e2)
                # d(u,v,ur)/d(xc,yc,zc)
                a00, a02 = fx * iz, -fx * xc * iz2
                a11, a12 = fy * iz, -fy * yc * iz2
                a22 = a02 + bf * iz2
                # J = A [I | -[Xc]x]; rows for u, v, ur
                J = np.empty((3, 6))
                J[0, 0], J[0, 1], J[0, 2] = a00, 0.0, a02
                J[0, 3], J[0, 4], J[0, 5] = a02 * yc, a00 * zc - a02 * xc, -a00 * yc
                J[1, 0], J[1, 1], J[1, 2] = 0.0, a11, a12
                J[1, 3], J[1, 4], J[1, 5] = -a11 * zc + a12 * yc, -a12 * xc, a11 * xc
                J[2, 0], J[2, 1], J[2, 2] = a00, 0.0, a22
                J[2, 3], J[2, 4], J[2, 5] = a22 * yc, a00 * zc - a22 * xc, -a00 * yc
                rr = (r0, r1, r2)
                for a in range(nd):
                    for p in range(6):
                        g[p] += w * J[a, p] * rr[a]
                        for q in range(p, 6):
                            H[p, q] += w * J[a, p] * J[a, q]
            if use_prior:
                # residual of the pose against the prior: log of T * T_prior^-1 (small-angle, camera frame)
                Rp = R @ prior_R.T
                tp = t - Rp @ prior_t
                ph0 = 0.5 * (Rp[2, 1] - Rp[1, 2])
                ph1 = 0.5 * (Rp[0, 2] - Rp[2, 0])
                ph2 = 0.5 * (Rp[1, 0] - Rp[0, 1])
                pr = (tp[0], tp[1], tp[2], ph0, ph1, ph2)
                for p in range(6):
                    for q in range(6):
                        g[p] += prior_info[p, q] * pr[q]
                    for q in range(p, 6):
                        H[p, q] += prior_info[p, q]
            if plane[1] > 0 or plane[2] > 0:
                _plane_term(R, t, plane, up_c, H, g)
            for p in range(6):
                for q in range(p):
                    H[p, q] = H[q, p]
                H[p, p] += 1e-9 + 1e-6 * H[p, p]
            if H[0, 0] <= 1e-9:
                break
            dx = np.linalg.solve(H, -g)
            _rodrigues(dx[3], dx[4], dx[5], dR)
            R = dR @ R
            t = dR @ t + dx[:3]
            if dx[0] ** 2 + dx[1] ** 2 + dx[2] ** 2 < 1e-12 and dx[3] ** 2 + dx[4] ** 2 + dx[5] ** 2 < 1e-12:
                break
        # classify every edge with the new pose
        for i in range(n):
            xc = R[0, 0] * X[i, 0] + R[0, 1] * X[i, 1] + R[0, 2] * X[i, 2] + t[0]
            yc = R[1, 0] * X[i, 0] + R[1, 1] * X[i, 1] + R[1, 2] * X[i, 2] + t[1]
            zc = R[2, 0] * X[i, 0] + R[2, 1] * X[i, 1] + R[2, 2] * X[i, 2] + t[2]
            if zc <= 1e-6:
                inlier[i] = False
                chi2[i] = 1e9
                continue
            u = fx * xc / zc + cx
            v = fy * yc / zc + cy
            e = (u - obs[i, 0]) ** 2 + (v - obs[i, 1]) ** 2
            if has_depth[i]:
                e += (u - bf / zc - obs[i, 2]) ** 2
                chi2[i] = e * inv_sigma2[i]
                inlier[i] = chi2[i] <= CHI2_STEREO
            else:
                chi2[i] = e * inv_sigma2[i]
                inlier[i] = chi2[i] <= CHI2_MONO
    return R, t, inlier, chi2


@nb.njit(cache=True, nogil=True)
def select_grid(cell_id, response, order_out, quota):
    """Indices of up to `quota` keypoints spread over cells: the best of each cell first, then the
    second best, ... (response-sorted within each round). cell_id (n,) int64, response (n,) float.
    order_out (n,) int64 scratch; returns the number chosen (the first entries of order_out)."""
    n = cell_id.shape[0]
    if n == 0 or quota <= 0:
        return 0
    # rank within cell by response (descending)
    idx = np.argsort(-response)
    ncell = cell_id.max() + 1
    seen = np.zeros(ncell, np.int64)
    rank = np.empty(n, np.int64)
    for q in range(n):
        k = idx[q]
        rank[k] = seen[cell_id[k]]
        seen[cell_id[k]] += 1
    # sort by (rank, -response): stable over idx order
    key = np.empty(n)
    for k in range(n):
        key[k] = rank[k] * 1e12 - response[k]
    o = np.argsort(key)
    m = min(quota, n)
    for q in range(m):
        order_out[q] = o[q]
    return m
