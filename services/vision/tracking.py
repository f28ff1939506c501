"""Tracking across frames: repeated sightings of one object become one object in `map`.

Pure. Each frame's detections are placed in map from the robot's pose (`to_map`: the pose's own
uncertainty included), then assigned greedily, nearest first, to the existing track whose position they
fit (Mahalanobis gate on the two covariances plus a model term, a distance gate, and a compatible colour);
a sighting that fits none starts a track. A track fuses its sightings' (x, y) in information form (the
position is refined as views accumulate, its covariance shrinks, down to a floor for what all views share:
the pose's and the mount's errors), and keeps the label evidence: the sum of each sighting's log colour and
log shape probabilities, tempered so that many correlated views do not become certainty. It remembers
where the robot was when it first saw the object (the report's fetch mission returns there).

A track is confirmed after `min_sightings`; unconfirmed tracks not seen for `forget_after` seconds are
dropped (a single false candidate never becomes an object).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class TrackerConfig:
    gate_distance: float = 0.15  # [m] a sighting farther from a track never joins it
    gate_chi2: float = 13.8  # Mahalanobis^2 gate (2 dof, 99.9 %)
    model_sigma: float = 0.01  # [m] added to every sighting (errors the sensor model does not cover)
    floor_sigma: float = 0.004  # [m] a track's covariance never shrinks below this (shared errors)
    min_sightings: int = 3
    forget_after: float = 3.0  # [s] unconfirmed tracks unseen this long are dropped
    evidence_cap: float = 6.0  # label evidence counts at most this many independent views


@dataclass
class Sighting:
    """One detection placed in map: (x, y, z) [m] and its (x, y) covariance, with its label evidence."""

    position: np.ndarray
    covariance: np.ndarray
    colour_probabilities: dict[str, float]
    shape_probabilities: dict[str, float]
    pose: tuple[float, float, float]  # robot base in map when seen
    stamp: float


@dataclass
class Track:
    id: int
    info: np.ndarray  # (2, 2) information matrix of (x, y)
    info_vec: np.ndarray  # (2,)
    z_sum: float
    log_colour: dict[str, float]
    log_shape: dict[str, float]
    sightings: int
    first_seen_from: tuple[float, float, float]
    first_seen: float
    last_seen_from: tuple[float, float, float]
    last_seen: float
    confirmed: bool = False
    floor_sigma: float = 0.0

    @property
    def position(self) -> np.ndarray:
        xy = np.linalg.solve(self.info, self.info_vec)
        return np.array([xy[0], xy[1], self.z_sum / self.sightings])

    @property
    def covariance(self) -> np.ndarray:
        return np.linalg.inv(self.info) + self.floor_sigma ** 2 * np.eye(2)

    @property
    def sigma(self) -> float:
        return float(math.sqrt(max(np.linalg.eigvalsh(self.covariance))))

    def posterior(self, which: str, cap: float) -> dict[str, float]:
        logs = self.log_colour if which == "colour" else self.log_shape
        k = min(self.sightings, cap) / self.sightings
        names = list(logs)
        v = np.array([logs[n] for n in names]) * k
        v -= v.max()
        p = np.exp(v)
        p /= p.sum()
        return {n: float(x) for n, x in zip(names, p, strict=True)}


def to_map(position_base: np.ndarray, covariance_base: np.ndarray, pose: tuple[float, float, float],
           pose_covariance: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A base_link position (x, y, z) and its (x, y) covariance in map, for the robot at `pose` (x, y, theta)
    with a 3x3 covariance of (x, y, theta) (None: exact). The heading's uncertainty grows with the lever arm."""
    x, y, th = pose
    c, s = math.cos(th), math.sin(th)
    R = np.array([[c, -s], [s, c]])
    pb = np.asarray(position_base, float)
    xy = R @ pb[:2] + (x, y)
    cov = R @ np.asarray(covariance_base, float) @ R.T
    if pose_covariance is not None:
        P = np.asarray(pose_covariance, float)
        # d xy / d (x, y, theta) = [I, R' p] with R' = dR/dtheta
        dR = np.array([[-s, -c], [c, -s]]) @ pb[:2]
        J = np.column_stack([np.eye(2), dR])
        cov = cov + J @ P @ J.T
    return np.array([xy[0], xy[1], pb[2]]), cov


class Tracker:
    def __init__(self, config: TrackerConfig | None = None):
        self.config = config or TrackerConfig()
        self.tracks: list[Track] = []
        self._next_id = 1

    def reset(self) -> None:
        self.tracks.clear()

    def update(self, sightings: list[Sighting], stamp: float) -> list[int]:
        """Assign this frame's sightings (track id per sighting), start tracks, forget stale candidates."""
        cfg = self.config
        pairs = []
        for i, s in enumerate(sightings):
            for j, t in enumerate(self.tracks):
                d = s.position[:2] - t.position[:2]
                if float(np.hypot(*d)) > cfg.gate_distance or not _colour_compatible(s, t, cfg.evidence_cap):
                    continue
                S = s.covariance + t.covariance + cfg.model_sigma ** 2 * np.eye(2)
                m2 = float(d @ np.linalg.solve(S, d))
                if m2 <= cfg.gate_chi2:
                    pairs.append((m2, i, j))
        pairs.sort()
        ids = [0] * len(sightings)
        used_t: set[int] = set()
        for _, i, j in pairs:
            if ids[i] or j in used_t:
                continue
            self._fuse(self.tracks[j], sightings[i])
            ids[i] = self.tracks[j].id
            used_t.add(j)
        for i, s in enumerate(sightings):
            if not ids[i]:
                ids[i] = self._start(s).id
        self.tracks = [t for t in self.tracks if t.confirmed or stamp - t.last_seen <= cfg.forget_after]
        return ids

    def _start(self, s: Sighting) -> Track:
        cfg = self.config
        t = Track(self._next_id, np.zeros((2, 2)), np.zeros(2), 0.0, {c: 0.0 for c in s.colour_probabilities},
                  {k: 0.0 for k in s.shape_probabilities}, 0, s.pose, s.stamp, s.pose, s.stamp,
                  floor_sigma=cfg.floor_sigma)
        self._next_id += 1
        self._fuse(t, s)
        self.tracks.append(t)
        return t

    def _fuse(self, t: Track, s: Sighting) -> None:
        cfg = self.config
        C = s.covariance + cfg.model_sigma ** 2 * np.eye(2)
        W = np.linalg.inv(C)
        t.info = t.info + W
        t.info_vec = t.info_vec + W @ s.position[:2]
        t.z_sum += float(s.position[2])
        for c, p in s.colour_probabilities.items():
            t.log_colour[c] = t.log_colour.get(c, 0.0) + math.log(max(p, 1e-3))
        for k, p in s.shape_probabilities.items():
            t.log_shape[k] = t.log_shape.get(k, 0.0) + math.log(max(p, 1e-3))
        t.sightings += 1
        t.last_seen, t.last_seen_from = s.stamp, s.pose
        if t.sightings >= cfg.min_sightings:
            t.confirmed = True

    def summary(self, t: Track) -> TrackSummary:
        cap = self.config.evidence_cap
        pc, ps = t.posterior("colour", cap), t.posterior("shape", cap)
        colour, shape = max(pc, key=pc.get), max(ps, key=ps.get)
        p_hollow = float(sum(p for k, p in ps.items() if k.startswith("hollow_")))
        return TrackSummary(t.id, f"{colour}_{shape}", colour, shape, shape.startswith("hollow_"), pc[colour] * ps[shape],
                            pc, ps, p_hollow, t.position, t.covariance, t.sigma, t.first_seen_from, t.first_seen,
                            t.last_seen_from, t.last_seen, t.sightings, t.confirmed)

    def objects(self, confirmed_only: bool = False) -> list[TrackSummary]:
        return [self.summary(t) for t in self.tracks if t.confirmed or not confirmed_only]


@dataclass
class TrackSummary:
    id: int
    label: str
    colour: str
    shape: str
    hollow: bool
    probability: float
    colour_probabilities: dict[str, float]
    shape_probabilities: dict[str, float]
    hollow_probability: float
    position: np.ndarray
    covariance: np.ndarray
    sigma: float
    first_seen_from: tuple[float, float, float]
    first_seen: float
    last_seen_from: tuple[float, float, float]
    last_seen: float
    sightings: int
    confirmed: bool
    extra: dict = field(default_factory=dict)


def _colour_compatible(s: Sighting, t: Track, cap: float) -> bool:
    """The sighting's colour is not ruled out by the track's evidence (nor the track's by the sighting)."""
    pt = t.posterior("colour", cap)
    ps = s.colour_probabilities
    ct, cs = max(pt, key=pt.get), max(ps, key=ps.get)
    return ct == cs or ps.get(ct, 0.0) > 0.2 or pt.get(cs, 0.0) > 0.2


class PoseBuffer:
    """The robot's recent poses in map by stamp; `at(t)` interpolates between the two around t."""

    def __init__(self, keep: float = 5.0):
        self.keep = keep
        self._t: list[float] = []
        self._p: list[tuple[float, float, float]] = []
        self._c: list[np.ndarray | None] = []

    def add(self, stamp: float, pose: tuple[float, float, float], cov: np.ndarray | None = None) -> None:
        if self._t and stamp < self._t[-1]:  # time went back (a new run, a replayed log): start over
            self.clear()
        self._t.append(stamp)
        self._p.append(pose)
        self._c.append(cov)
        while self._t and self._t[0] < stamp - self.keep:
            self._t.pop(0)
            self._p.pop(0)
            self._c.pop(0)

    def clear(self) -> None:
        self._t.clear()
        self._p.clear()
        self._c.clear()

    @property
    def newest(self) -> float | None:
        return self._t[-1] if self._t else None

    def at(self, stamp: float, max_gap: float, edge: float = 0.0) -> tuple[tuple[float, float, float], np.ndarray | None] | None:
        """Pose at `stamp`: interpolated between neighbours at most max_gap apart, or the nearest one when
        stamp lies outside the buffer by at most `edge` [s]; None when no pose covers it."""
        import bisect

        if not self._t:
            return None
        i = bisect.bisect_left(self._t, stamp)
        if i < len(self._t) and abs(self._t[i] - stamp) < 1e-9:
            return self._p[i], self._c[i]
        if 0 < i < len(self._t):
            t0, t1 = self._t[i - 1], self._t[i]
            if t1 - t0 <= max_gap:
                a = (stamp - t0) / (t1 - t0)
                p0, p1 = self._p[i - 1], self._p[i]
                dth = math.remainder(p1[2] - p0[2], 2 * math.pi)
                pose = (p0[0] + a * (p1[0] - p0[0]), p0[1] + a * (p1[1] - p0[1]),
                        math.remainder(p0[2] + a * dth, 2 * math.pi))
                return pose, self._c[i] if self._c[i] is not None else self._c[i - 1]
            return None
        j = 0 if i == 0 else len(self._t) - 1
        if abs(self._t[j] - stamp) <= edge:
            return self._p[j], self._c[j]
        return None
