"""Local bundle adjustment (ORB-SLAM's LocalBundleAdjustment) with scipy's sparse least squares.

The problem: the newest keyframe and its covisible keyframes (poses free, except the map's first
keyframe, the gauge), every good point they observe (free), and the other keyframes observing those
points (fixed). Edges are ORB-SLAM's RGB-D reprojection (u, v, u_r) weighed by 1/sigma^2 of the octave,
under a Huber loss; afterwards edges with chi-square above 7.815 (5.991 without depth) are outliers and
their observations are removed, as ORB-SLAM does.

Why scipy.optimize.least_squares (trust-region reflective with a sparse Jacobian and LSMR): it is
already a dependency, its sparse path handles a local window (tens of poses, thousands of points)
without a factor-graph build loop in Python, and the Jacobian is written out vectorized below. gtsam
and g2o bindings hold the GIL while they optimise (checked: a Python thread beside gtsam's
optimiser got 0.1 % of its time), and so does least_squares; so the solve runs in a worker process
of its own (`BundleAdjuster`), never stalling tracking; `inline` mode solves in the caller
(deterministic, for tests and lockstep runs).
"""

from __future__ import annotations

import math
import pickle
import select
import subprocess
import sys
import threading
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import csr_matrix

from vslam.geometry import so3_exp
from vslam.kernels import CHI2_MONO, CHI2_STEREO


@dataclass
class BaProblem:
    """Plain arrays: poses (K, 4, 4) T_cw with free (K,) bool; points (P, 3) with their map ids (P,);
    edges: pose index (E,), point index (E,), obs (E, 3) (u, v, u_r; u_r NaN without depth),
    info (E,) 1/sigma^2; camera (fx, fy, cx, cy) and bf; kf_ids (K,) and edge_kp (E,) to map results back."""

    kf_ids: np.ndarray
    poses: np.ndarray
    free: np.ndarray
    point_ids: np.ndarray
    points: np.ndarray
    e_pose: np.ndarray
    e_point: np.ndarray
    obs: np.ndarray
    info: np.ndarray
    camera: np.ndarray
    bf: float
    max_iterations: int = 10
    tag: int = 0
    plane: np.ndarray | None = None  # (h, info_z, info_tilt) of the planar-motion prior on free poses (None: off)
    up_c: np.ndarray | None = None  # (3,) base_link's z axis in the camera frame


@dataclass
class BaResult:
    kf_ids: np.ndarray
    poses: np.ndarray
    point_ids: np.ndarray
    points: np.ndarray
    outlier: np.ndarray  # (E,) bool
    e_kf: np.ndarray  # (E,) keyframe id of each edge
    e_pid: np.ndarray  # (E,) point id of each edge
    cost0: float
    cost1: float
    nfev: int
    tag: int = 0


def _unpack(x, prob, free_idx):
    K = len(prob.poses)
    R = prob.poses[:, :3, :3].copy()
    t = prob.poses[:, :3, 3].copy()
    nf = len(free_idx)
    xi = x[: 6 * nf].reshape(nf, 6)
    for j, k in enumerate(free_idx):
        R[k] = so3_exp(xi[j, 3:]) @ prob.poses[k, :3, :3]
        t[k] = prob.poses[k, :3, 3] + xi[j, :3]
    P = x[6 * nf:].reshape(-1, 3)
    return R, t, P, K


def _project(prob, R, t, P):
    Rk = R[prob.e_pose]
    Xc = np.einsum("eij,ej->ei", Rk, P[prob.e_point]) + t[prob.e_pose]
    z = np.maximum(Xc[:, 2], 1e-6)
    fx, fy, cx, cy = prob.camera
    u = fx * Xc[:, 0] / z + cx
    v = fy * Xc[:, 1] / z + cy
    return Xc, z, u, v


def solve(prob: BaProblem) -> BaResult:
    """Optimise the free poses and all points of `prob`; returns them and the outlier edges."""
    free_idx = np.flatnonzero(prob.free)
    nf = len(free_idx)
    slot = np.full(len(prob.poses), -1, np.int64)
    slot[free_idx] = np.arange(nf)
    has = np.isfinite(prob.obs[:, 2])
    sq = np.sqrt(prob.info)
    E = len(prob.e_pose)
    fx, fy, cx, cy = prob.camera
    bf = prob.bf
    x0 = np.concatenate([np.zeros(6 * nf), prob.points.ravel()])
    # the planar-motion prior: 4 rows per free pose (camera height, the map's z axis in the camera frame)
    plane = prob.plane is not None and nf > 0 and (prob.plane[1] > 0 or prob.plane[2] > 0)
    sq_z = math.sqrt(prob.plane[1]) if plane else 0.0
    sq_t = math.sqrt(prob.plane[2]) if plane else 0.0

    def plane_res(R, t):
        g = R[free_idx, :, 2]  # (nf, 3): R e_z
        cz = -np.einsum("ki,ki->k", g, t[free_idx])
        return np.concatenate([(sq_z * (cz - prob.plane[0]))[:, None], sq_t * (g - prob.up_c)], 1).ravel()

    def fun(x):
        R, t, P, _ = _unpack(x, prob, free_idx)
        _, z, u, v = _project(prob, R, t, P)
        r = np.empty((E, 3))
        r[:, 0] = (u - prob.obs[:, 0]) * sq
        r[:, 1] = (v - prob.obs[:, 1]) * sq
        r[:, 2] = np.where(has, (u - bf / z - np.nan_to_num(prob.obs[:, 2])) * sq, 0.0)
        if plane:
            return np.concatenate([r.ravel(), plane_res(R, t)])
        return r.ravel()

    # sparsity: each edge's 3 rows touch 6 pose columns (if free) and 3 point columns
    rows_p = np.repeat(np.arange(3 * E).reshape(E, 3), 6, axis=1).reshape(E, 18)
    es = slot[prob.e_pose]
    pose_cols = (6 * np.maximum(es, 0))[:, None] + np.tile(np.arange(6), 3)[None, :]
    pt_cols = (6 * nf + 3 * prob.e_point)[:, None] + np.tile(np.arange(3), 3)[None, :]
    rows_x = np.repeat(np.arange(3 * E).reshape(E, 3), 3, axis=1).reshape(E, 9)
    shape = (3 * E + (4 * nf if plane else 0), 6 * nf + 3 * len(prob.points))

    def jac(x):
        R, t, P, _ = _unpack(x, prob, free_idx)
        Xc, z, _, _ = _project(prob, R, t, P)
        iz = 1.0 / z
        iz2 = iz * iz
        xc, yc, zc = Xc[:, 0], Xc[:, 1], Xc[:, 2]
        A = np.zeros((E, 3, 3))  # d(u, v, ur) / d Xc
        A[:, 0, 0] = fx * iz
        A[:, 0, 2] = -fx * xc * iz2
        A[:, 1, 1] = fy * iz
        A[:, 1, 2] = -fy * yc * iz2
        A[:, 2, 0] = fx * iz
        A[:, 2, 2] = -fx * xc * iz2 + bf * iz2
        A[~has, 2, :] = 0.0
        A *= sq[:, None, None]
        # pose: dXc/d(rho, phi) = [I | -[Xc]x]
        S = np.zeros((E, 3, 3))
        S[:, 0, 1], S[:, 0, 2] = zc, -yc
        S[:, 1, 0], S[:, 1, 2] = -zc, xc
        S[:, 2, 0], S[:, 2, 1] = yc, -xc
        Jp = np.concatenate([A, A @ S], axis=2)  # (E, 3, 6)
        Jx = A @ R[prob.e_pose]  # (E, 3, 3): dXc/dP = R
        free_e = es >= 0
        data = [Jp[free_e].reshape(-1), Jx.reshape(-1)]
        rr = [rows_p[free_e].reshape(-1), rows_x.reshape(-1)]
        cc = [pose_cols[free_e].reshape(-1), pt_cols.reshape(-1)]
        if plane:
            # R = exp(phi) R0, t = t0 + rho: c_z = -g.t with g = R e_z; dc_z/drho = -g, dc_z/dphi = -(g x t);
            # dg/dphi = -[g]x
            g = R[free_idx, :, 2]
            tf = t[free_idx]
            Jz = np.concatenate([-g, -np.cross(g, tf)], 1) * sq_z  # (nf, 6)
            Jg = np.zeros((nf, 3, 3))
            Jg[:, 0, 1], Jg[:, 0, 2] = g[:, 2], -g[:, 1]
            Jg[:, 1, 0], Jg[:, 1, 2] = -g[:, 2], g[:, 0]
            Jg[:, 2, 0], Jg[:, 2, 1] = g[:, 1], -g[:, 0]
            Jg *= sq_t
            row0 = 3 * E + 4 * np.arange(nf)
            data += [Jz.reshape(-1), Jg.reshape(-1)]
            rr += [np.repeat(row0, 6), (row0[:, None, None] + 1 + np.arange(3)[None, :, None]
                                        + np.zeros((1, 1, 3), np.int64)).reshape(-1)]
            cc += [(6 * np.arange(nf))[:, None].repeat(6, 1).reshape(-1) + np.tile(np.arange(6), nf),
                   (6 * np.arange(nf) + 3)[:, None, None].repeat(3, 1).repeat(3, 2).reshape(-1)
                   + np.tile(np.arange(3), 3 * nf)]
        return csr_matrix((np.concatenate(data), (np.concatenate(rr), np.concatenate(cc))), shape=shape)

    f0 = fun(x0)
    cost0 = 0.5 * float(f0 @ f0)
    res = least_squares(fun, x0, jac=jac, method="trf", loss="huber", f_scale=np.sqrt(CHI2_STEREO / 3.0),
                        x_scale="jac", tr_solver="lsmr", max_nfev=prob.max_iterations, xtol=1e-6, ftol=1e-5)
    R, t, P, K = _unpack(res.x, prob, free_idx)
    poses = prob.poses.copy()
    poses[:, :3, :3], poses[:, :3, 3] = R, t
    r = fun(res.x)[: 3 * E].reshape(E, 3)
    chi2 = (r**2).sum(1)
    outlier = np.where(has, chi2 > CHI2_STEREO, chi2 > CHI2_MONO)
    _, z, _, _ = _project(prob, R, t, P)
    outlier |= z <= 1e-6
    return BaResult(prob.kf_ids, poses, prob.point_ids, P, outlier, prob.kf_ids[prob.e_pose],
                    prob.point_ids[prob.e_point], cost0, float(res.cost), int(res.nfev), prob.tag)


def worker_main() -> int:
    """The worker process (`python -m vslam.ba`): problems in on stdin, results out on stdout (pickled)."""
    import pickle
    import sys

    from runtime.proc import die_with_parent

    die_with_parent()
    inp, out = sys.stdin.buffer, sys.stdout.buffer
    while True:
        try:
            prob = pickle.load(inp)
        except (EOFError, OSError, pickle.UnpicklingError):
            return 0
        if prob is None:
            return 0
        try:
            res = solve(prob)
        except Exception as e:  # a failed solve is reported, never kills the worker
            res = RuntimeError(f"{type(e).__name__}: {e}")
        pickle.dump(res, out, protocol=pickle.HIGHEST_PROTOCOL)
        out.flush()


class BundleAdjuster:
    """Runs `solve` beside the caller: in a worker process (mode "process"), or inline (deterministic).

    submit() hands over a problem if none is running (returns False otherwise: the caller goes on and
    tries with the next keyframe, as ORB-SLAM's local mapping does); poll() returns a finished result.
    """

    def __init__(self, mode: str = "process"):
        if mode not in ("process", "inline", "off"):
            raise ValueError(f"local BA mode must be process, inline or off, got {mode!r}")
        self.mode = mode
        self._busy = False
        self._result = None
        self._proc: subprocess.Popen | None = None
        self._lock = threading.Lock()
        self.solved = self.failed = 0
        self.last_error = ""

    def _start(self) -> None:
        from runtime.proc import die_with_parent

        self._proc = subprocess.Popen([sys.executable, "-m", "vslam.ba"], stdin=subprocess.PIPE,
                                      stdout=subprocess.PIPE, preexec_fn=die_with_parent)

    @property
    def busy(self) -> bool:
        return self._busy

    def submit(self, prob: BaProblem) -> bool:
        if self.mode == "off" or self._busy:
            return False
        if self.mode == "inline":
            try:
                self._result = solve(prob)
                self.solved += 1
            except Exception as e:
                self.failed += 1
                self.last_error = f"{type(e).__name__}: {e}"
            return True
        if self._proc is None or self._proc.poll() is not None:
            self._start()
        try:
            pickle.dump(prob, self._proc.stdin, protocol=pickle.HIGHEST_PROTOCOL)
            self._proc.stdin.flush()
        except (BrokenPipeError, OSError) as e:
            self.failed += 1
            self.last_error = f"worker gone: {e}"
            self._proc = None
            return False
        self._busy = True
        return True

    def poll(self, wait: float = 0.0) -> BaResult | None:
        if self.mode == "inline":
            r, self._result = self._result, None
            return r
        if not self._busy or self._proc is None:
            return None
        try:
            ready, _, _ = select.select([self._proc.stdout], [], [], wait)
            if not ready:
                return None
            r = pickle.load(self._proc.stdout)
        except (EOFError, OSError, pickle.UnpicklingError) as e:
            self._busy = False
            self.failed += 1
            self.last_error = f"worker gone: {e}"
            self._proc = None
            return None
        self._busy = False
        if isinstance(r, Exception):
            self.failed += 1
            self.last_error = f"{type(r).__name__}: {r}"
            return None
        self.solved += 1
        return r

    def close(self) -> None:
        p, self._proc = self._proc, None
        if p is None:
            return
        try:
            pickle.dump(None, p.stdin)
            p.stdin.close()
        except (OSError, BrokenPipeError):
            pass
        try:
            p.wait(2.0)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(2.0)
        p.stdout.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass


if __name__ == "__main__":
    from vslam.ba import worker_main as _main  # the classes must pickle as vslam.ba.*, not __main__.*

    raise SystemExit(_main())
