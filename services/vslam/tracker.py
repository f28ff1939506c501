"""The tracker: RGB-D frames in, pose and tracking state out, the map built on the way (pure core).

Per frame (ORB-SLAM2's Tracking for RGB-D): ORB features; a predicted pose (wheel odometry when
given, else the constant-velocity motion model); the last frame's points searched around their
predicted positions and a robust pose optimisation; then the local map (points of the keyframes
covisible with the frame) searched by projection and the pose optimised again. The inliers of that
last optimisation are the frame's *associated map points* (ORB-SLAM's mnMatchesInliers): each gets
n_found + 1, every local point predicted in view n_visible + 1, and fewer than `lost_threshold` of
them is LOST. A keyframe is inserted when the frame sees less of the reference keyframe's map,
creating map points from depth. After a loss, relocalisation against the same map, checked against
the odometry and the covisible map. Frames: poses are T_map_camera (optical frame in map); `map` is
base_link at the first tracked frame (z up).
"""

from __future__ import annotations

import enum
import math
import time
from collections import Counter
from dataclasses import dataclass, field

import cv2
import numpy as np

from runtime.camera import CameraModel
from vslam import kernels
from vslam.ba import BaProblem, BaResult, BundleAdjuster
from vslam.config import VslamConfig
from vslam.features import Features, OrbExtractor
from vslam.geometry import inv, orthonormalize, planar, rotation_angle
from vslam.map import KeyFrame, Map


class State(enum.IntEnum):
    """Tracking states, numbered as robot.slam.v1.TrackingStateCode."""

    NOT_INITIALIZED = 1
    OK = 2
    LOST = 3
    RELOCALIZED = 4


#: reasons a frame is skipped before tracking (counted, never a pose)
SKIP_REASONS = ("size_mismatch", "timestamp_not_increasing", "bad_image_array", "bad_depth_array")
#: problems of a frame that is still tracked (counted; it may well end LOST)
FRAME_PROBLEMS = ("black_image", "saturated_image", "no_valid_depth", "time_gap")


@dataclass
class FrameInput:
    """One RGB-D frame. stamp [s]; image (H, W) grey or (H, W, 3) RGB uint8; depth_m (H, W) float [m], 0 or NaN
    = invalid (None: no depth); odom: (x, y, theta) of base_link in odom at the frame's time, if known."""

    stamp: float
    image: np.ndarray
    depth_m: np.ndarray | None
    odom: tuple[float, float, float] | None = None


@dataclass
class TrackResult:
    """What tracking one frame gave. T_map_camera is None unless the pose is trusted (OK or RELOCALIZED)."""

    stamp: float
    state: State
    T_map_camera: np.ndarray | None
    associated: int = 0
    matches: int = 0
    features: int = 0
    keyframes: int = 0
    map_points: int = 0
    frames_lost: int = 0
    track_time: float = 0.0
    skipped: str = ""
    problems: tuple[str, ...] = ()
    keyframe_inserted: bool = False
    in_view: int = 0  # local map points predicted in view (n_visible + 1)
    associated_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))


@dataclass
class _Frame:
    stamp: float
    feats: Features
    T_cw: np.ndarray
    pids: np.ndarray  # (N,) map point per keypoint (-1 none), inliers only
    odom: tuple[float, float, float] | None


class Tracker:
    """RGB-D tracking and mapping against one map. Call `track(frame)` per frame, in time order."""

    def __init__(self, camera: CameraModel, config: VslamConfig | None = None, map_: Map | None = None,
                 local_ba: str = "process"):
        """local_ba: "process" (a worker process beside tracking), "inline" (deterministic: solved at each
        keyframe, in the caller) or "off"."""
        self.cam = camera
        self.cfg = config or VslamConfig()
        c = self.cfg
        self.extractor = OrbExtractor(c, camera.width, camera.height)
        self.map = map_ or Map(c.n_levels, c.scale_factor)
        self.scales = c.scale_factor ** np.arange(c.n_levels)
        self.inv_sigma2 = 1.0 / self.scales**2
        self.log_scale = math.log(c.scale_factor)
        self.bf = camera.fx * c.baseline
        self.camvec = np.array([camera.fx, camera.fy, camera.cx, camera.cy, camera.width, camera.height], np.float64)
        # pixel thresholds are ORB-SLAM's at 640 px wide; the window shrinks with the image, not below 3/4
        self.px = max(0.75, camera.width / 640.0)
        self.area = camera.width * camera.height / (640.0 * 480.0)
        self.T_bc = np.asarray(camera.T_base_camera, np.float64)
        self.T_cb = inv(self.T_bc)
        # the planar-motion prior: over a flat floor the camera's height in `map` and its tilt are the robot
        # description's (map = base_link at the first frame, z up); (h, info_z, info_tilt), info 0: off
        self.up_c = self.T_bc[2, :3].copy()  # base_link's z axis in the camera frame
        w = c.planar_prior_weight
        self.plane = np.array([self.T_bc[2, 3], w / c.planar_sigma_z**2 if w > 0 else 0.0,
                               w / c.planar_sigma_tilt**2 if w > 0 else 0.0])
        self.state = State.NOT_INITIALIZED
        self.counters: Counter[str] = Counter()
        self.frames_lost = 0
        self.last: _Frame | None = None  # last tracked frame
        self.velocity: np.ndarray | None = None  # T_cw(k) T_cw(k-1)^-1
        self.last_stamp: float | None = None
        self.last_kf: KeyFrame | None = None
        self.ref_kf: KeyFrame | None = None
        self.frames_since_kf = 0
        self.relocalized_at = -100
        self.frame_index = 0
        self.lost_since_odom: tuple[float, float, float] | None = None
        self.recent_points: list[np.ndarray] = []
        self._reloc_cursor = 0
        self._in_view = 0
        self.last_inliers = 0  # associated map points of the last tracked frame
        self.peak_inliers = 0  # the most associated map points of a frame since the last keyframe
        self.ba = BundleAdjuster(local_ba)
        if self.map.keyframes:  # a loaded map: relocalise into it
            self.state = State.LOST

    # ---- the frame ---------------------------------------------------------------------
    def close(self) -> None:
        """Stop the local-BA worker."""
        self.ba.close()

    def track(self, f: FrameInput) -> TrackResult:
        t0 = time.perf_counter()
        self.frame_index += 1
        r = self.ba.poll()
        if r is not None:
            self._apply_ba(r)
        skip = self._check(f)
        if skip:
            self.counters[skip] += 1
            return self._result(f.stamp, None, t0, skipped=skip)
        problems = []
        grey = f.image if f.image.ndim == 2 else cv2.cvtColor(f.image, cv2.COLOR_RGB2GRAY)
        m = float(grey.mean())
        if m < 8.0 and grey.std() < 4.0:
            problems.append("black_image")
        elif m > 247.0 and grey.std() < 4.0:
            problems.append("saturated_image")
        depth = f.depth_m
        if depth is not None:
            depth = np.asarray(depth, np.float32)
            valid = np.isfinite(depth) & (depth > 0)
            if not valid.any():
                depth = None
        if depth is None:
            problems.append("no_valid_depth")
        gap = self.last_stamp is not None and f.stamp - self.last_stamp > self.cfg.max_time_gap
        if gap:
            problems.append("time_gap")
            self.velocity = None
        for p in problems:
            self.counters[p] += 1
        prev_stamp, self.last_stamp = self.last_stamp, f.stamp
        feats = self.extractor.extract(grey, depth)
        if self.state == State.NOT_INITIALIZED:
            return self._initialize(f, feats, t0, problems)
        if self.state in (State.OK, State.RELOCALIZED):
            res = self._track_local(f, feats, t0, problems, prev_stamp)
        else:
            res = self._relocalize(f, feats, t0, problems)
        return res

    def _check(self, f: FrameInput) -> str:
        img = np.asarray(f.image)
        if img.dtype != np.uint8 or img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] != 3):
            return "bad_image_array"
        if img.shape[:2] != (self.cam.height, self.cam.width):
            return "size_mismatch"
        if f.depth_m is not None and np.asarray(f.depth_m).shape != img.shape[:2]:
            return "bad_depth_array"
        if not math.isfinite(f.stamp) or (self.last_stamp is not None and f.stamp <= self.last_stamp):
            return "timestamp_not_increasing"
        return ""

    # ---- start -------------------------------------------------------------------------
    def _initialize(self, f: FrameInput, feats: Features, t0: float, problems) -> TrackResult:
        with_depth = np.flatnonzero(feats.depth > 0)
        if len(with_depth) < self.cfg.init_min_points * self.area:
            self.counters["init_too_few_points"] += 1
            return self._result(f.stamp, None, t0, features=len(feats), problems=problems)
        T_wc = self.T_bc.copy()  # map = base_link at the first tracked frame
        T_cw = inv(T_wc)
        kf = self.map.new_keyframe(f.stamp, T_cw, feats, f.odom)
        Xw = self._backproject(feats, with_depth, T_wc)
        ids = self.map.add_points(kf, with_depth, Xw)
        self.map.update_points(ids)
        self.last_kf = self.ref_kf = kf
        self.frames_since_kf = 0
        pids = np.full(len(feats), -1, np.int64)
        pids[with_depth] = ids
        self.last = _Frame(f.stamp, feats, T_cw, pids, f.odom)
        self.state = State.OK
        self.velocity = None
        return self._result(f.stamp, T_wc, t0, associated=len(ids), features=len(feats), problems=problems,
                            kf=True, associated_ids=ids)

    def _backproject(self, feats: Features, kps: np.ndarray, T_wc: np.ndarray) -> np.ndarray:
        z = feats.depth[kps]
        uv = feats.uv[kps]
        Xc = np.stack([(uv[:, 0] - self.cam.cx) / self.cam.fx * z, (uv[:, 1] - self.cam.cy) / self.cam.fy * z, z], 1)
        return Xc @ T_wc[:3, :3].T + T_wc[:3, 3]

    # ---- prediction ----------------------------------------------------------------------
    def _odom_delta_cam(self, odom_from, odom_to) -> np.ndarray | None:
        """Camera motion T_c_from <- c_to... as T_cw(to) = delta @ T_cw(from), from wheel odometry."""
        if odom_from is None or odom_to is None:
            return None
        T_b = inv(planar(*odom_from)) @ planar(*odom_to)  # base(to) in base(from)
        # T_cw(to) = T_cb @ T_b^-1 @ T_bc @ T_cw(from)
        return self.T_cb @ inv(T_b) @ self.T_bc

    def _odom_prior_info(self, odom_from, odom_to) -> np.ndarray | None:
        """(6, 6) information of the wheel odometry's motion between two frames, as the pose optimisation's prior
        term wants it: (rho, phi) in the camera frame. The odometry's uncertainty is set in base_link (a floor
        of timing and interpolation error, a part of the distance driven and of the angle turned, the heading
        error slip makes per metre; pitch and roll loose: a braking robot tilts) and carried to the camera by
        the adjoint of T_camera_base. None without odometry or with the prior off."""
        c = self.cfg
        if odom_from is None or odom_to is None or c.odom_prior_weight <= 0:
            return None
        dist = math.hypot(odom_to[0] - odom_from[0], odom_to[1] - odom_from[1])
        turn = abs(math.remainder(odom_to[2] - odom_from[2], 2 * math.pi))
        s_xy = c.odom_sigma_xy + c.odom_sigma_xy_rel * dist
        s_yaw = c.odom_sigma_yaw + c.odom_sigma_yaw_rel * turn + c.odom_sigma_yaw_per_m * dist
        var_b = np.array([s_xy, s_xy, c.odom_sigma_z, c.odom_sigma_tilt, c.odom_sigma_tilt, s_yaw]) ** 2
        R, t = self.T_cb[:3, :3], self.T_cb[:3, 3]
        tx = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]])
        Ad = np.zeros((6, 6))
        Ad[:3, :3], Ad[:3, 3:], Ad[3:, 3:] = R, tx @ R, R
        cov_c = Ad @ np.diag(var_b) @ Ad.T
        return c.odom_prior_weight * np.linalg.inv(cov_c)

    def _predict(self, f: FrameInput, prev_stamp: float | None) -> tuple[np.ndarray, bool]:
        """Predicted T_cw and whether a prior (odometry or motion model) made it."""
        last = self.last
        d = self._odom_delta_cam(last.odom, f.odom)
        if d is not None:
            return orthonormalize(d @ last.T_cw), True
        if self.velocity is not None:
            return orthonormalize(self.velocity @ last.T_cw), True
        return last.T_cw.copy(), False

    # ---- tracking ------------------------------------------------------------------------
    def _search(self, pids: np.ndarray, feats: Features, T_cw: np.ndarray, th: float, taken: np.ndarray,
                frustum: bool, level_hint: np.ndarray | None = None):
        m = self.map
        hint = level_hint if level_hint is not None else np.full(len(pids), -1, np.int64)
        return kernels.search_by_projection(
            m.pos[pids], m.desc[pids].view(np.uint64), m.dmin[pids], m.dmax[pids], m.normal[pids], hint,
            T_cw[:3, :3].copy(), T_cw[:3, 3].copy(), self.camvec, feats.uv, feats.octave, feats.depth,
            feats.desc64, feats.grid_start, feats.grid_idx, feats.cell, feats.ncols, feats.nrows, self.scales,
            self.log_scale, self.cfg.n_levels, th, taken, frustum, self.cfg.th_high, self.cfg.nn_ratio,
            self.cfg.depth_tol_abs, self.cfg.depth_tol_rel)

    def _optimize(self, T_cw: np.ndarray, pids: np.ndarray, kps: np.ndarray, feats: Features,
                  prior: np.ndarray | None = None, prior_info: np.ndarray | None = None):
        m = self.map
        z = feats.depth[kps]
        has = z > 0
        obs = np.zeros((len(kps), 3))
        obs[:, :2] = feats.uv[kps]
        obs[has, 2] = feats.uv[kps[has], 0] - self.bf / z[has]
        if prior is None:
            prior, prior_info = np.eye(4), np.zeros((6, 6))
        R, t, inl, _ = kernels.pose_optimize(T_cw[:3, :3].copy(), T_cw[:3, 3].copy(), m.pos[pids], obs, has,
                                             self.inv_sigma2[feats.octave[kps]], self.camvec, self.bf, 4, 10,
                                             prior[:3, :3].copy(), prior[:3, 3].copy(), prior_info,
                                             self.plane, self.up_c)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, t
        return orthonormalize(T), inl

    def _local_keyframes(self, pids: np.ndarray) -> list[KeyFrame]:
        votes: Counter[int] = Counter()
        obs = self.map.obs
        for p in pids.tolist():
            votes.update(obs[p].keys())
        kfs = self.map.keyframes
        n = self.cfg.max_local_keyframes
        chosen = [k for k, _ in votes.most_common(n) if k in kfs]
        have = set(chosen)
        for k in list(chosen):
            if len(chosen) >= n:
                break
            for nb_, _w in sorted(kfs[k].covis.items(), key=lambda kv: -kv[1])[:10]:
                if nb_ not in have and nb_ in kfs:
                    have.add(nb_)
                    chosen.append(nb_)
                    break
        if self.ref_kf is not None and self.ref_kf.id not in have and self.ref_kf.id in kfs:
            chosen.append(self.ref_kf.id)
        if votes:
            self.ref_kf = kfs[votes.most_common(1)[0][0]]
        return [kfs[k] for k in chosen]

    def _local_points(self, kfs: list[KeyFrame]) -> np.ndarray:
        m = self.map
        mark = np.zeros(m.n, np.bool_)
        for kf in kfs:
            p = kf.points
            mark[p[p >= 0]] = True
        mark &= ~m.bad[: m.n]
        return np.flatnonzero(mark)

    def _track_against(self, feats: Features, T_pred: np.ndarray, seed_pids: np.ndarray, seed_hint: np.ndarray,
                       window: float, local_th: float, prior=None, prior_info=None):
        """Stage 1 (seed points around the prediction) and stage 2 (the local map). Returns
        (T_cw, kp -> pid of inliers, n in-frustum pids, matched count)."""
        N = len(feats)
        taken = np.zeros(N, np.bool_)
        T = T_pred
        pid_of_kp = np.full(N, -1, np.int64)
        seen_pids = np.zeros(0, np.int64)
        if len(seed_pids):
            match, _, _ = self._search(seed_pids, feats, T, window, taken, False, seed_hint)
            if np.count_nonzero(match >= 0) < 20:
                match, _, _ = self._search(seed_pids, feats, T, 2 * window, taken, False, seed_hint)
            ok = match >= 0
            if np.count_nonzero(ok) >= 10:
                T, inl = self._optimize(T, seed_pids[ok], match[ok], feats, prior, prior_info)
                kp_in = match[ok][inl]
                pid_of_kp[kp_in] = seed_pids[ok][inl]
                taken[kp_in] = True
                seen_pids = seed_pids[ok][inl]
        # stage 2: the local map
        matched = pid_of_kp[pid_of_kp >= 0]
        local_kfs = self._local_keyframes(matched if len(matched) else seed_pids)
        local = self._local_points(local_kfs)
        if len(matched):
            local = local[~np.isin(local, matched, assume_unique=False)]
        match2, _, infr = self._search(local, feats, T, local_th, taken, True)
        ok2 = match2 >= 0
        pid_of_kp[match2[ok2]] = local[ok2]
        kps = np.flatnonzero(pid_of_kp >= 0)
        n_match = len(kps)
        visible = np.concatenate([seen_pids, local[infr]])
        if n_match < 3:
            return T, np.full(N, -1, np.int64), visible, n_match
        T, inl = self._optimize(T, pid_of_kp[kps], kps, feats, prior, prior_info)
        out = np.full(N, -1, np.int64)
        out[kps[inl]] = pid_of_kp[kps[inl]]
        return T, out, visible, n_match

    def _track_local(self, f: FrameInput, feats: Features, t0: float, problems, prev_stamp) -> TrackResult:
        c = self.cfg
        last = self.last
        T_pred, had_prior = self._predict(f, prev_stamp)
        info = self._odom_prior_info(last.odom, f.odom)  # wheel odometry as the prior term, when there
        prior = T_pred if info is not None else None
        seed = np.flatnonzero(last.pids >= 0)
        seed_pids = last.pids[seed]
        good = ~self.map.bad[seed_pids]
        seed, seed_pids = seed[good], seed_pids[good]
        recently = self.frame_index - self.relocalized_at <= 2
        T, pids, visible, n_match = self._track_against(
            feats, T_pred, seed_pids, last.feats.octave[seed], c.motion_window_px * self.px,
            (3.0 if recently else c.local_window) * self.px, prior, info)
        n_inl = np.count_nonzero(pids >= 0)
        # ORB-SLAM tracks the reference keyframe when there is no motion model (after a relocalisation or a gap)
        if (not had_prior or n_inl < c.recover_below * c.lost_threshold
                or n_inl < c.recover_drop * self.last_inliers):
            ref = self.ref_kf  # the searches vote the reference keyframe: keep the one of the pose kept
            got = self._recover(f, feats, seed_pids, last.feats.octave[seed])
            # clearly better only: a retry that finds a few more points than a good prediction changes nothing
            # but the map's history (on paper_env1's second frame, 624 against 619, it sent the naive robot's
            # run down another path)
            if got is not None and np.count_nonzero(got[1] >= 0) >= 1.25 * n_inl + 10:
                self.counters["recovered"] += 1
                T, pids, visible, n_match = got
            else:
                self.ref_kf = ref
        return self._finish(f, feats, t0, problems, T, pids, visible, n_match, State.OK)

    def _recover(self, f: FrameInput, feats: Features, seed_pids: np.ndarray, seed_hint: np.ndarray):
        """The predicted pose found too few points (a turn started or stopped, a jolt): ORB-SLAM's
        TrackReferenceKeyFrame. The last frame's and the reference keyframe's points matched by descriptor
        alone, a PnP, then the local map from there; and the last pose itself with wide windows. The best that
        the robot could have reached since the last frame wins, if it has as many inliers as a relocalisation
        needs (with 30, near a featureless wall the naive robot in paper_env1 got a pose 0.28 m off, not LOST)."""
        c = self.cfg
        last = self.last
        dt = max(f.stamp - last.stamp, 0.0)
        tries = [self._track_against(feats, last.T_cw, seed_pids, seed_hint, 3.0 * c.motion_window_px * self.px,
                                     3.0 * self.px)]
        pids = seed_pids
        if self.ref_kf is not None and self.ref_kf.id in self.map.keyframes:
            p = self.ref_kf.points
            pids = np.unique(np.concatenate([seed_pids, p[p >= 0]]))
            pids = pids[~self.map.bad[pids]]
        T = self._pnp_points(feats, pids)
        if T is not None:
            tries.append(self._track_against(feats, T, pids, np.full(len(pids), -1), 2.0 * c.motion_window_px * self.px,
                                             3.0 * self.px))
        best = None
        for got in tries:
            n = int(np.count_nonzero(got[1] >= 0))
            if n >= c.reloc_min_inliers and self._reachable(got[0], last.T_cw, dt) and (
                    best is None or n > np.count_nonzero(best[1] >= 0)):
                best = got
        return best

    def _finish(self, f, feats, t0, problems, T, pids, visible, n_match, ok_state: State) -> TrackResult:
        m = self.map
        inl = pids >= 0
        n_inl = int(np.count_nonzero(inl))
        # bookkeeping for the MAM: predicted visible, and found (associated)
        visible = np.unique(visible)
        assoc = pids[inl]
        m.count_sightings(visible, assoc, self.cfg.ratio_forget)
        m.changed.update(visible.tolist())
        self._in_view = len(visible)
        if n_inl < self.cfg.lost_threshold:
            self._lose(f)
            return self._result(f.stamp, None, t0, associated=n_inl, matches=n_match, features=len(feats),
                                problems=problems, associated_ids=assoc)
        prev = self.last
        last_inliers, self.last_inliers = self.last_inliers, n_inl
        self.velocity = T @ inv(prev.T_cw) if prev is not None else None
        self.last = _Frame(f.stamp, feats, T, pids, f.odom)
        self.state = ok_state
        kf = False
        # the frame making a keyframe is not counted: the peak is what the keyframe's own points gave
        if "no_valid_depth" not in problems and self._need_keyframe(feats, pids, n_inl, last_inliers):
            self._insert_keyframe(f, feats, T, pids)
            self.peak_inliers = 0
            kf = True
        else:
            self.frames_since_kf += 1
            self.peak_inliers = max(self.peak_inliers, n_inl)
        return self._result(f.stamp, inv(T), t0, associated=n_inl, matches=n_match, features=len(feats),
                            problems=problems, kf=kf, associated_ids=assoc)

    def _lose(self, f: FrameInput) -> None:
        if self.state != State.LOST:
            self.counters["losses"] += 1
        self.state = State.LOST
        self.frames_lost += 1
        self.velocity = None
        self.peak_inliers = 0

    # ---- keyframes -------------------------------------------------------------------------
    def _need_keyframe(self, feats: Features, pids: np.ndarray, n_inl: int, last_inliers: int = 0) -> bool:
        c = self.cfg
        m = self.map
        n_kf = len(m.keyframes)
        ref = self.ref_kf or self.last_kf
        n_ref = m.tracked_points(ref, 3 if n_kf > 2 else 2)  # ORB-SLAM's nMinObs, in its weighted count
        # and what tracking has shown the map holds here: the most inliers of a frame since the last keyframe
        n_ref = max(n_ref, c.keyframe_peak * self.peak_inliers)
        close = (feats.depth > 0) & (feats.depth < c.th_depth)
        tracked_close = int(np.count_nonzero(close & (pids >= 0)))
        non_tracked_close = int(np.count_nonzero(close & (pids < 0)))
        s = c.n_features / 1000.0
        need_close = tracked_close < 100 * s and non_tracked_close > 70 * s
        th_ref = c.ref_ratio if n_kf >= 2 else 0.4
        c1a = self.frames_since_kf >= c.keyframe_max_frames
        c1b = self.frames_since_kf >= 1
        # not ORB-SLAM's: the inliers collapsed since the last frame (a turn onto a view the map does not hold): the
        # untracked features with depth become points now, while the next frame still overlaps this one
        drop = c.keyframe_drop > 0 and n_inl < c.keyframe_drop * last_inliers
        c1c = n_inl < 0.25 * n_ref or need_close or drop
        # ORB-SLAM: more than 15 inliers
        c2 = (n_inl < th_ref * n_ref or need_close or drop) and n_inl >= c.keyframe_min_inliers
        return (c1a or c1b or c1c) and c2

    def _insert_keyframe(self, f: FrameInput, feats: Features, T_cw: np.ndarray, pids: np.ndarray) -> KeyFrame:
        m = self.map
        kf = m.new_keyframe(f.stamp, T_cw, feats, f.odom)
        matched = np.flatnonzero(pids >= 0)
        for kp, pid in zip(matched.tolist(), pids[matched].tolist(), strict=True):
            m.add_observation(pid, kf, kp)
        new_kps = np.flatnonzero((pids < 0) & (feats.depth > 0))
        new_ids = m.add_points(kf, new_kps, self._backproject(feats, new_kps, inv(T_cw)))
        m.update_points(np.concatenate([pids[matched], new_ids]))
        m.update_covisibility(kf)
        self._cull(kf, new_ids)
        if self.ba.mode != "off" and not self.ba.busy:
            prob = self._ba_problem(kf)
            if prob is not None:
                self.ba.submit(prob)
                if self.ba.mode == "inline":
                    r = self.ba.poll()
                    if r is not None:
                        self._apply_ba(r)
        self.last_kf = kf
        self.ref_kf = kf
        self.frames_since_kf = 0
        self.last.pids = kf.points.copy()  # the new points seed the next frame's search too
        return kf

    def _cull(self, kf: KeyFrame, new_ids: np.ndarray) -> None:
        """ORB-SLAM's MapPointCulling over the points of the last keyframes."""
        m = self.map
        c = self.cfg
        keep = []
        for ids in self.recent_points:
            ids = ids[~m.bad[ids]]
            if len(ids) == 0:
                continue
            ratio = m.found_ratio(ids)
            age = kf.id - m.first_kf[ids]
            lone = (age >= 2) & (m.n_obs_w[ids] <= c.cull_min_obs)
            if c.cull_keep_found > 0:  # found by tracking often enough: confirmed without a second keyframe
                lone &= m.n_found[ids] < c.cull_keep_found
            bad = (ratio < c.cull_min_ratio) | lone
            for pid in ids[bad].tolist():
                m.erase_point(pid)
            rest = ids[~bad & (age < 3)]
            if len(rest):
                keep.append(rest)
        keep.append(new_ids)
        self.recent_points = keep

    # ---- local bundle adjustment ----------------------------------------------------------------
    def _ba_problem(self, kf: KeyFrame) -> BaProblem | None:
        m = self.map
        c = self.cfg
        local = [kf.id] + [k for k, _ in sorted(kf.covis.items(), key=lambda kv: -kv[1]) if k in m.keyframes]
        local = local[: c.ba_window]
        if len(local) < 2:
            return None
        mark = np.zeros(m.n, np.bool_)
        for k in local:
            p = m.keyframes[k].points
            mark[p[p >= 0]] = True
        # a point seen by one keyframe only is fixed by that observation and tells nothing about the poses
        mark &= ~m.bad[: m.n] & (m.n_obs_w[: m.n] >= 3)
        pids = np.flatnonzero(mark)
        if len(pids) < 10:
            return None
        local_set = set(local)
        kf_index = {k: i for i, k in enumerate(local)}
        e_pose, e_point, e_kp = [], [], []
        for j, pid in enumerate(pids.tolist()):
            for kfid, kp in m.obs[pid].items():
                i = kf_index.get(kfid)
                if i is None:
                    if len(kf_index) >= c.ba_window + c.ba_fixed_max:
                        continue
                    i = kf_index[kfid] = len(kf_index)
                e_pose.append(i)
                e_point.append(j)
                e_kp.append(kp)
        kf_ids = np.array(list(kf_index), np.int64)
        e_pose = np.array(e_pose, np.int64)
        e_kp = np.array(e_kp, np.int64)
        obs = np.full((len(e_pose), 3), np.nan)
        info = np.empty(len(e_pose))
        for i, k in enumerate(kf_ids.tolist()):
            sel = e_pose == i
            f = m.keyframes[k].feats
            kp = e_kp[sel]
            obs[sel, :2] = f.uv[kp]
            z = f.depth[kp]
            obs[sel, 2] = np.where(z > 0, f.uv[kp, 0] - self.bf / np.where(z > 0, z, 1.0), np.nan)
            info[sel] = self.inv_sigma2[f.octave[kp]]
        free = np.array([k in local_set and k != min(m.keyframes) for k in kf_ids.tolist()])
        self._ba_tag = getattr(self, "_ba_tag", 0) + 1
        return BaProblem(kf_ids, np.array([m.keyframes[k].T_cw for k in kf_ids.tolist()]), free, pids,
                         m.pos[pids].copy(), e_pose, np.array(e_point, np.int64), obs, info,
                         self.camvec[:4].copy(), self.bf, c.ba_iterations, self._ba_tag,
                         self.plane.copy() if c.planar_prior_weight > 0 else None, self.up_c.copy())

    def _apply_ba(self, r: BaResult) -> None:
        """Take a finished local BA into the map (keyframes and points that still exist; outlier observations go)."""
        m = self.map
        if r.cost1 > r.cost0:
            self.counters["ba_rejected"] += 1
            return
        moved = []
        for k, T in zip(r.kf_ids.tolist(), r.poses, strict=True):
            kf = m.keyframes.get(k)
            if kf is not None and not np.array_equal(kf.T_cw, T):
                kf.T_cw = orthonormalize(T)
                moved.append(kf)
        alive = ~m.bad[r.point_ids]
        m.pos[r.point_ids[alive]] = r.points[alive]
        for pid, kfid in zip(r.e_pid[r.outlier].tolist(), r.e_kf[r.outlier].tolist(), strict=True):
            m.erase_observation(pid, kfid)
        # the moved points, and every point a moved keyframe sees (its viewing direction changed)
        seen = [kf.points[kf.points >= 0] for kf in moved]
        m.update_geometry(np.unique(np.concatenate([r.point_ids, *seen])))
        self.counters["ba_runs"] += 1
        self.counters["ba_outliers"] += int(r.outlier.sum())

    # ---- relocalisation ----------------------------------------------------------------------
    def _relocalize(self, f: FrameInput, feats: Features, t0: float, problems) -> TrackResult:
        c = self.cfg
        m = self.map
        self.frames_lost += 1
        res_none = self._result(f.stamp, None, t0, features=len(feats), problems=problems)
        if len(feats) < c.lost_threshold or not m.keyframes:
            return res_none
        # 1. with odometry: the dead-reckoned pose, searched as a normal frame with wide windows
        T_dr = None
        if self.last is not None:
            d = self._odom_delta_cam(self.last.odom, f.odom)
            if d is not None:
                T_dr = d @ self.last.T_cw
        driven = 0.0
        if T_dr is not None:
            driven = math.hypot(f.odom[0] - self.last.odom[0], f.odom[1] - self.last.odom[1])
            kfs = self._candidates_near(T_dr)
            pids = self._local_points(kfs)
            # the odometry since the last tracked frame is the prior here too (its uncertainty grows with the
            # distance driven and the angle turned while lost)
            info = self._odom_prior_info(self.last.odom, f.odom)
            if len(pids):
                T, pid_of_kp, visible, n_match = self._track_against(feats, T_dr, pids, np.full(len(pids), -1),
                                                                     4.0 * c.motion_window_px * self.px,
                                                                     3.0 * self.px, T_dr if info is not None else None,
                                                                     info)
                n_inl = int(np.count_nonzero(pid_of_kp >= 0))
                if n_inl >= c.reloc_min_inliers and self._consistent(T, T_dr, driven):
                    return self._relocalized(f, feats, t0, problems, T, pid_of_kp, visible, n_match)
        # 2. appearance: descriptor matches against keyframes, PnP, then the covisible map must agree
        # without odometry, a pose the robot cannot have reached since its last tracked frame is refused (the
        # maze's walls repeat one texture tile: a wall seen from 90 or 180 degrees away matched as well)
        bound = None
        if T_dr is None and self.last is not None:
            bound = self.last.T_cw, max(f.stamp - self.last.stamp, 0.0)
        for kf in self._candidates_appearance(T_dr, bound[0] if bound else None):
            T = self._pnp_keyframe(feats, kf)
            if T is None:
                continue
            pids = self._local_points([kf, *[m.keyframes[k] for k in kf.covis if k in m.keyframes]])
            T2, pid_of_kp, visible, n_match = self._track_against(feats, T, pids, np.full(len(pids), -1),
                                                                  2.0 * c.motion_window_px * self.px, 3.0 * self.px)
            n_inl = int(np.count_nonzero(pid_of_kp >= 0))
            if n_inl < c.reloc_min_inliers:
                continue
            # the covisible map must agree, not only the matched picture: most points predicted in view are found
            if len(visible) and n_inl < c.reloc_min_found_ratio * len(np.unique(visible)):
                self.counters["reloc_rejected_covisible"] += 1
                continue
            if T_dr is not None and not self._consistent(T2, T_dr, driven):
                self.counters["reloc_rejected_odometry"] += 1
                continue
            if bound is not None and not self._reachable(T2, *bound):
                self.counters["reloc_rejected_motion"] += 1
                continue
            return self._relocalized(f, feats, t0, problems, T2, pid_of_kp, visible, n_match)
        return res_none

    def _consistent(self, T: np.ndarray, T_dr: np.ndarray, driven: float) -> bool:
        c = self.cfg
        dT = T @ inv(T_dr)
        dist = float(np.linalg.norm(inv(T)[:3, 3] - inv(T_dr)[:3, 3]))
        return dist <= c.reloc_max_dist + 0.05 * driven and rotation_angle(dT[:3, :3]) <= c.reloc_max_angle

    def _reachable(self, T: np.ndarray, T_last: np.ndarray, dt: float) -> bool:
        """Could the camera have moved from T_last to T in dt seconds (the platform's speed limits)?"""
        c = self.cfg
        dist = float(np.linalg.norm(inv(T)[:3, 3] - inv(T_last)[:3, 3]))
        ang = rotation_angle((T @ inv(T_last))[:3, :3])
        return dist <= c.reloc_max_dist + c.reloc_max_speed * dt and ang <= c.reloc_max_angle + c.reloc_max_turn_rate * dt

    def _relocalized(self, f, feats, t0, problems, T, pid_of_kp, visible, n_match) -> TrackResult:
        self.relocalized_at = self.frame_index
        self.counters["relocalizations"] += 1
        self.velocity = None
        self.last = _Frame(f.stamp, feats, T, pid_of_kp, f.odom)
        res = self._finish(f, feats, t0, problems, T, pid_of_kp, visible, n_match, State.RELOCALIZED)
        self.frames_lost -= 1 if res.state != State.LOST else 0
        return res

    def _candidates_near(self, T_cw: np.ndarray) -> list[KeyFrame]:
        ids, C = self.map.camera_centres()
        if len(ids) == 0:
            return []
        c = inv(T_cw)[:3, 3]
        z = T_cw[2, :3]  # viewing direction in map
        kfs = self.map.keyframes
        dirs = np.array([kfs[i].T_cw[2, :3] for i in ids.tolist()])
        score = np.linalg.norm(C - c, axis=1) + 0.5 * (1.0 - dirs @ z)
        order = np.argsort(score)
        order = order[dirs[order] @ z > 0.5][: self.cfg.max_local_keyframes]
        return [kfs[i] for i in ids[order].tolist()]

    def _candidates_appearance(self, T_dr: np.ndarray | None, T_last: np.ndarray | None = None) -> list[KeyFrame]:
        """Keyframes to match: near the dead-reckoned pose with odometry; else the ones near the last tracked
        pose first, then the map in turns (a few per frame)."""
        kfs = self.map.keyframes
        n = self.cfg.reloc_max_candidates
        if T_dr is not None:
            return self._candidates_near(T_dr)[:n]
        out = self._candidates_near(T_last)[:n] if T_last is not None else []
        have = {kf.id for kf in out}
        ids = [i for i in sorted(kfs) if i not in have]
        if len(ids) <= n:
            return out + [kfs[i] for i in ids]
        out += [kfs[ids[(self._reloc_cursor + k) % len(ids)]] for k in range(n)]
        self._reloc_cursor = (self._reloc_cursor + n) % len(ids)
        return out

    def _pnp_keyframe(self, feats: Features, kf: KeyFrame) -> np.ndarray | None:
        pids = kf.points[kf.points >= 0]
        return self._pnp_points(feats, pids[~self.map.bad[pids]])

    def _pnp_points(self, feats: Features, pids: np.ndarray) -> np.ndarray | None:
        """T_cw from the frame's features matched to map points pids by descriptor (ratio test) and PnP RANSAC."""
        m = self.map
        if len(pids) < 15 or len(feats) < 15:
            return None
        D = kernels.hamming_matrix(feats.desc64, m.desc[pids].view(np.uint64))
        best = np.argmin(D, axis=1)
        d1 = D[np.arange(len(D)), best]
        D[np.arange(len(D)), best] = 256
        d2 = D.min(axis=1)
        ok = (d1 <= 50) & (d1 < 0.75 * d2)
        if np.count_nonzero(ok) < 15:
            return None
        X = m.pos[pids[best[ok]]]
        uv = feats.uv[ok]
        cv2.setRNGSeed(len(pids))  # RANSAC's samples depend on this call only, not on the ones before it
        found, rvec, tvec, inl = cv2.solvePnPRansac(X, uv, self.cam.K(), None, iterationsCount=200,
                                                    reprojectionError=2.0 * self.px * 2, confidence=0.99,
                                                    flags=cv2.SOLVEPNP_EPNP)
        if not found or inl is None or len(inl) < 15:
            return None
        T = np.eye(4)
        T[:3, :3] = cv2.Rodrigues(rvec)[0]
        T[:3, 3] = tvec.ravel()
        return T

    # ---- results -----------------------------------------------------------------------------
    def _result(self, stamp, T_wc, t0, associated=0, matches=0, features=0, problems=(), skipped="", kf=False,
                associated_ids=None) -> TrackResult:
        trusted = self.state in (State.OK, State.RELOCALIZED) and T_wc is not None and not skipped
        in_view, self._in_view = self._in_view, 0
        return TrackResult(stamp, self.state if not skipped else self.state, T_wc if trusted else None, associated,
                           matches, features, len(self.map.keyframes), self.map.n_points(), self.frames_lost,
                           time.perf_counter() - t0, skipped, tuple(problems), kf,
                           in_view, associated_ids if associated_ids is not None else np.zeros(0, np.int64))

    @property
    def T_map_base(self) -> np.ndarray | None:
        if self.last is None or self.state not in (State.OK, State.RELOCALIZED):
            return None
        return inv(self.last.T_cw) @ self.T_cb
