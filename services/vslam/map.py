"""The map: keyframes and map points with every attribute the MAM needs (ORB-SLAM's bookkeeping).

Map points are a struct of arrays indexed by point id (ids are never reused): position, descriptor,
level, (d_min, d_max), mean viewing direction (from the camera to the point, ORB-SLAM's
mNormalVector), times predicted visible (n_visible) and found (n_found), the same two counts forgotten
exponentially (vis_decay, found_decay: each time the point is predicted visible both are multiplied by the
tracker's ratio_forget before the new sighting is added; the MAM's association ratio), observations
(keyframe id -> keypoint index). Pure: numpy only.
"""

from __future__ import annotations

import math
import uuid
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from vslam.features import Features
from vslam.geometry import inv
from vslam.kernels import hamming


@dataclass(eq=False)
class KeyFrame:
    """A keyframe: its pose (T_cw: map -> camera), features, and the map point of each feature (-1: none)."""

    id: int
    stamp: float
    T_cw: np.ndarray
    feats: Features
    points: np.ndarray
    odom: tuple[float, float, float] | None = None
    covis: dict[int, int] = field(default_factory=dict)

    @property
    def T_wc(self) -> np.ndarray:
        return inv(self.T_cw)

    @property
    def centre(self) -> np.ndarray:
        R, t = self.T_cw[:3, :3], self.T_cw[:3, 3]
        return -R.T @ t


@nb.njit(cache=True, nogil=True)
def _distinctive(desc64, offsets, out):
    """For each group offsets[g]:offsets[g+1] of descriptor rows, the row with the least median distance."""
    for g in range(offsets.shape[0] - 1):
        a, b = offsets[g], offsets[g + 1]
        n = b - a
        if n <= 2:
            out[g] = a
            continue
        best, bestrow = 1 << 30, a
        row = np.empty(n, np.int64)
        for i in range(n):
            for j in range(n):
                row[j] = hamming(desc64, a + i, desc64, a + j)
            row.sort()
            med = row[(n - 1) // 2]
            if med < best:
                best, bestrow = med, a + i
        out[g] = bestrow


class Map:
    """Keyframes and map points of one map (map_id). Not thread-safe: callers hold `lock` if sharing."""

    def __init__(self, n_levels: int, scale_factor: float, map_id: str | None = None, capacity: int = 4096):
        self.map_id = map_id or uuid.uuid4().hex[:12]
        self.n_levels, self.scale_factor = n_levels, scale_factor
        self.scales = scale_factor ** np.arange(n_levels)
        self.n = 0
        self._alloc(capacity)
        self.obs: list[dict[int, int]] = []
        self.keyframes: dict[int, KeyFrame] = {}
        self.next_kf_id = 0
        # what changed since the last export (map-point deltas)
        self.changed: set[int] = set()
        self.removed: list[int] = []

    def _alloc(self, cap: int) -> None:
        def grow(name, shape, dtype, fill=0):
            new = np.full((cap, *shape), fill, dtype)
            old = getattr(self, name, None)
            if old is not None:
                new[: self.n] = old[: self.n]
            setattr(self, name, new)

        grow("pos", (3,), np.float64)
        grow("desc", (32,), np.uint8)
        grow("normal", (3,), np.float64)
        grow("dmin", (), np.float64)
        grow("dmax", (), np.float64)
        grow("level", (), np.int64)
        grow("n_visible", (), np.int64)
        grow("n_found", (), np.int64)
        grow("vis_decay", (), np.float64)  # n_visible forgotten by ratio_forget per sighting (Tracker._finish)
        grow("found_decay", (), np.float64)  # n_found likewise
        grow("n_obs_w", (), np.int64)  # ORB-SLAM's Observations(): 2 per observation with depth, 1 without
        grow("bad", (), np.bool_, True)
        grow("ref_kf", (), np.int64, -1)
        grow("first_kf", (), np.int64, -1)
        self.capacity = cap

    # ---- points ------------------------------------------------------------------------
    @property
    def good(self) -> np.ndarray:
        return np.flatnonzero(~self.bad[: self.n])

    def n_points(self) -> int:
        return int(np.count_nonzero(~self.bad[: self.n]))

    def add_points(self, kf: KeyFrame, kps: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """New points at pos (k, 3) observed by kf's keypoints kps (k,); returns their ids."""
        k = len(kps)
        if self.n + k > self.capacity:
            self._alloc(max(2 * self.capacity, self.n + k))
        ids = np.arange(self.n, self.n + k)
        self.n += k
        self.pos[ids] = pos
        self.desc[ids] = kf.feats.desc[kps]
        self.level[ids] = kf.feats.octave[kps]
        self.n_visible[ids] = 1
        self.n_found[ids] = 1
        self.vis_decay[ids] = 1.0
        self.found_decay[ids] = 1.0
        self.bad[ids] = False
        self.ref_kf[ids] = kf.id
        self.first_kf[ids] = kf.id
        self.n_obs_w[ids] = np.where(kf.feats.depth[kps] > 0, 2, 1)
        for _pid, kp in zip(ids.tolist(), kps.tolist(), strict=True):
            self.obs.append({kf.id: kp})
        kf.points[kps] = ids
        self.changed.update(ids.tolist())
        return ids

    def count_sightings(self, visible: np.ndarray, found: np.ndarray, forget: float) -> None:
        """One frame's bookkeeping for the MAM: the points predicted visible (unique ids) and those found
        (associated). Cumulative counts n_visible += 1, n_found += 1 (ORB-SLAM's IncreaseVisible / IncreaseFound);
        forgotten counts of a visible point vis_decay <- forget * vis_decay + 1, found_decay <- forget *
        found_decay (+ 1 if found)."""
        self.n_visible[visible] += 1
        self.n_found[found] += 1
        self.vis_decay[visible] = forget * self.vis_decay[visible] + 1.0
        self.found_decay[visible] *= forget
        self.found_decay[found] += 1.0

    def add_observation(self, pid: int, kf: KeyFrame, kp: int) -> None:
        o = self.obs[pid]
        if kf.id in o:
            return
        o[kf.id] = kp
        self.n_obs_w[pid] += 2 if kf.feats.depth[kp] > 0 else 1
        kf.points[kp] = pid

    def erase_point(self, pid: int) -> None:
        if self.bad[pid]:
            return
        self.bad[pid] = True
        for kfid, kp in self.obs[pid].items():
            kf = self.keyframes.get(kfid)
            if kf is not None and kf.points[kp] == pid:
                kf.points[kp] = -1
        self.obs[pid] = {}
        self.changed.discard(pid)
        self.removed.append(pid)

    def erase_observation(self, pid: int, kfid: int) -> None:
        """Drop keyframe kfid's observation of point pid (a BA outlier); a point left with too few goes."""
        o = self.obs[pid]
        kp = o.pop(kfid, None)
        if kp is None:
            return
        kf = self.keyframes.get(kfid)
        if kf is not None:
            if kf.points[kp] == pid:
                kf.points[kp] = -1
            self.n_obs_w[pid] -= 2 if kf.feats.depth[kp] > 0 else 1
        if self.n_obs_w[pid] <= 2 or not o:  # ORB-SLAM: SetBadFlag when Observations() <= 2
            self.erase_point(pid)
        elif self.ref_kf[pid] == kfid:
            self.ref_kf[pid] = next(iter(o))

    def update_geometry(self, pids: np.ndarray) -> None:
        """Recompute normal and (d_min, d_max) of points that moved (after BA), vectorized."""
        pids = np.asarray([p for p in np.asarray(pids).tolist() if not self.bad[p] and self.obs[p]], np.int64)
        if len(pids) == 0:
            return
        e_pt, e_kf = [], []
        for j, pid in enumerate(pids.tolist()):
            for kfid in self.obs[pid]:
                e_pt.append(j)
                e_kf.append(kfid)
        kf_ids = np.unique(e_kf)
        centres = {k: self.keyframes[k].centre for k in kf_ids.tolist()}
        C = np.array([centres[k] for k in e_kf])
        d = self.pos[pids[e_pt]] - C
        d /= np.maximum(np.linalg.norm(d, axis=1), 1e-12)[:, None]
        acc = np.zeros((len(pids), 3))
        np.add.at(acc, np.asarray(e_pt), d)
        cnt = np.bincount(e_pt, minlength=len(pids))
        self.normal[pids] = acc / cnt[:, None]
        refs = self.ref_kf[pids]
        Cr = np.array([centres.get(int(r)) if int(r) in centres else self.keyframes[int(r)].centre for r in refs])
        dist = np.linalg.norm(self.pos[pids] - Cr, axis=1)
        self.dmax[pids] = dist * self.scales[self.level[pids]]
        self.dmin[pids] = self.dmax[pids] / self.scales[-1]
        self.changed.update(pids.tolist())

    def update_points(self, pids: np.ndarray) -> None:
        """Recompute normal, (d_min, d_max) and the distinctive descriptor of points (ORB-SLAM's
        UpdateNormalAndDepth and ComputeDistinctiveDescriptors) from their observations."""
        if len(pids) == 0:
            return
        rows, offsets = [], [0]
        centres = {}
        for pid in pids.tolist():
            o = self.obs[pid]
            if not o:
                offsets.append(offsets[-1])
                continue
            P = self.pos[pid]
            acc = np.zeros(3)
            for kfid, kp in o.items():
                kf = self.keyframes[kfid]
                c = centres.get(kfid)
                if c is None:
                    c = centres[kfid] = kf.centre
                d = P - c
                acc += d / max(np.linalg.norm(d), 1e-12)
                rows.append(kf.feats.desc[kp])
            offsets.append(offsets[-1] + len(o))
            self.normal[pid] = acc / len(o)
            ref = self.ref_kf[pid]
            if ref not in o:
                ref = next(iter(o))
                self.ref_kf[pid] = ref
            kfr = self.keyframes[ref]
            cr = centres.get(ref)
            if cr is None:
                cr = centres[ref] = kfr.centre
            dist = float(np.linalg.norm(P - cr))
            lvl = int(kfr.feats.octave[o[ref]])
            self.level[pid] = lvl
            self.dmax[pid] = dist * self.scales[lvl]
            self.dmin[pid] = self.dmax[pid] / self.scales[-1]
        if rows:
            D = np.ascontiguousarray(np.array(rows, np.uint8)).view(np.uint64)
            off = np.array(offsets, np.int64)
            best = np.empty(len(off) - 1, np.int64)
            _distinctive(D, off, best)
            has = np.diff(off) > 0
            sel = pids[has]
            self.desc[sel] = D[best[has]].view(np.uint8).reshape(-1, 32)
        self.changed.update(int(p) for p in pids if not self.bad[p])

    def found_ratio(self, pids: np.ndarray) -> np.ndarray:
        return self.n_found[pids] / np.maximum(self.n_visible[pids], 1)

    # ---- keyframes ---------------------------------------------------------------------
    def new_keyframe(self, stamp: float, T_cw: np.ndarray, feats: Features,
                     odom: tuple[float, float, float] | None = None) -> KeyFrame:
        kf = KeyFrame(self.next_kf_id, stamp, T_cw.copy(), feats, np.full(len(feats), -1, np.int64), odom)
        self.next_kf_id += 1
        self.keyframes[kf.id] = kf
        return kf

    def update_covisibility(self, kf: KeyFrame) -> None:
        """Covisibility weights (shared map points) between kf and every keyframe sharing >= 1 point."""
        counts: dict[int, int] = {}
        for pid in kf.points[kf.points >= 0].tolist():
            if self.bad[pid]:
                continue
            for other in self.obs[pid]:
                if other != kf.id:
                    counts[other] = counts.get(other, 0) + 1
        kf.covis = {k: v for k, v in counts.items() if v >= 15} or (
            {max(counts, key=counts.get): counts[max(counts, key=counts.get)]} if counts else {})
        for k, v in kf.covis.items():
            self.keyframes[k].covis[kf.id] = v

    def tracked_points(self, kf: KeyFrame, min_obs_w: int) -> int:
        """ORB-SLAM's TrackedMapPoints: the keyframe's good points with at least min_obs_w observations."""
        p = kf.points[kf.points >= 0]
        p = p[~self.bad[p]]
        return int(np.count_nonzero(self.n_obs_w[p] >= min_obs_w))

    def camera_centres(self) -> tuple[np.ndarray, np.ndarray]:
        ids = np.array(sorted(self.keyframes), np.int64)
        if len(ids) == 0:
            return ids, np.zeros((0, 3))
        return ids, np.array([self.keyframes[i].centre for i in ids.tolist()])


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    c = float(np.dot(a, b) / max(np.linalg.norm(a) * np.linalg.norm(b), 1e-12))
    return math.acos(max(-1.0, min(1.0, c)))
