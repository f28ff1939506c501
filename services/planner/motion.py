"""The differential-drive motion the planner checks and the executive drives.

Between two planar states (x, y, theta) [m, m, rad] in map the robot turns in place toward the
other state's position, drives straight (forward, or backward with its back toward it), and turns in
place to the final heading. A path is a list of `PathState`s, each ending one of these parts:
MOTION_START (the first), MOTION_TURN (same x, y as the previous state; `turn` is the signed
rotation, counter-clockwise positive, |turn| <= pi), MOTION_FORWARD / MOTION_BACKWARD (heading =
the previous state's heading, along / against the direction of travel).

The discretisation that defines "checked at resolution (step, angle_step)" (`path_samples`):
a turn from heading th0 by `turn` is the poses (x, y, th0 + turn * (k / n)), n = max(1, ceil(|turn| /
angle_step)), k = 0..n; a straight part from (x0, y0) to (x1, y1) at heading th0 is the poses
(x0 + (x1 - x0) * (k / n), y0 + (y1 - y0) * (k / n), th0), n = max(1, ceil(L / step)), k = 0..n;
and every state's own pose. The independent re-check (`planner.recheck`) implements the same
definition with plain loops.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import IntEnum

import numba
import numpy as np

_EPS_D = 1e-9  # [m] shorter straight parts are none
_EPS_A = 1e-9  # [rad] smaller turns are none


class Motion(IntEnum):
    """Values of robot.planning.v1.Motion."""

    START = 1
    TURN = 2
    FORWARD = 3
    BACKWARD = 4


@dataclass(frozen=True)
class PathState:
    """One state of a returned path: the pose after `motion`, and the MAM there.

    mam: predicted associated map points at this pose (-1 if not evaluated); segment_min_mam: the
    smallest over the motion from the previous state (-1 if not evaluated).
    """

    x: float
    y: float
    theta: float
    motion: Motion
    turn: float = 0.0
    mam: int = -1
    segment_min_mam: int = -1

    @property
    def pose(self) -> tuple[float, float, float]:
        return (self.x, self.y, self.theta)


def wrap(a: float) -> float:
    """Angle wrapped to [-pi, pi] (math.remainder: pi stays pi, -pi stays -pi)."""
    return math.remainder(a, 2.0 * math.pi)


@dataclass(frozen=True)
class EdgeMotion:
    """One way of driving an edge: first turn [rad], straight part (backward or not), final turn."""

    turn1: float
    heading: float  # [rad] during the straight part (th0 + turn1, unwrapped)
    backward: bool
    turn2: float
    length: float  # [m]

    @property
    def rotation(self) -> float:
        return abs(self.turn1) + abs(self.turn2)


def edge_motions(s0, s1, allow_backward: bool = True, free_end_heading: bool = False) -> list[EdgeMotion]:
    """The ways to drive from pose s0 to pose s1, preferred first (least rotation; forward on a tie).

    free_end_heading: no final turn (s1's heading is whatever the straight part leaves).
    """
    x0, y0, th0 = s0
    x1, y1, th1 = s1
    dx, dy = x1 - x0, y1 - y0
    L = math.hypot(dx, dy)
    if L <= _EPS_D:
        t = 0.0 if free_end_heading else wrap(th1 - th0)
        return [EdgeMotion(0.0, th0, False, t, 0.0)]
    out = []
    h = math.atan2(dy, dx)
    for backward in ((False, True) if allow_backward else (False,)):
        hd = h + math.pi if backward else h
        t1 = wrap(hd - th0)
        head = th0 + t1
        t2 = 0.0 if free_end_heading else wrap(th1 - head)
        out.append(EdgeMotion(t1, head, backward, t2, L))
    out.sort(key=lambda m: (m.rotation, m.backward))
    return out


def _turn_poses(x: float, y: float, th0: float, turn: float, angle_step: float, include_start: bool) -> np.ndarray:
    n = max(1, math.ceil(abs(turn) / angle_step))
    k = np.arange(0 if include_start else 1, n + 1, dtype=np.float64)
    out = np.empty((len(k), 3))
    out[:, 0] = x
    out[:, 1] = y
    out[:, 2] = th0 + turn * (k / n)
    return out


def _straight_poses(x0: float, y0: float, x1: float, y1: float, th: float, step: float, include_start: bool) -> np.ndarray:
    L = math.hypot(x1 - x0, y1 - y0)
    n = max(1, math.ceil(L / step))
    t = np.arange(0 if include_start else 1, n + 1, dtype=np.float64) / n
    out = np.empty((len(t), 3))
    out[:, 0] = x0 + (x1 - x0) * t
    out[:, 1] = y0 + (y1 - y0) * t
    out[:, 2] = th
    return out


def edge_poses(s0, m: EdgeMotion, s1_xy, step: float, angle_step: float,
               straight_stride: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Poses (N, 3) along one way of driving an edge, s0 itself left out (the search's discretisation),
    and a mask of the poses to evaluate the MAM on: every turn pose, every straight_stride-th straight
    pose and the last one. (Compiled; equal bit for bit to `edge_poses_reference`.)"""
    return _edge_poses_kernel(float(s0[0]), float(s0[1]), float(s0[2]), float(m.turn1), float(m.heading),
                              float(m.length), float(s1_xy[0]), float(s1_xy[1]), float(m.turn2), float(step),
                              float(angle_step), int(straight_stride))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _edge_poses_kernel(x0, y0, th0, turn1, heading, length, x1, y1, turn2, step, angle_step, stride):
    n1 = max(1, math.ceil(abs(turn1) / angle_step)) if abs(turn1) > _EPS_A else 0
    n2 = max(1, math.ceil(length / step)) if length > _EPS_D else 0
    n3 = max(1, math.ceil(abs(turn2) / angle_step)) if abs(turn2) > _EPS_A else 0
    out = np.empty((n1 + n2 + n3, 3))
    mask = np.ones(n1 + n2 + n3, np.bool_)
    i = 0
    for k in range(1, n1 + 1):
        out[i, 0] = x0
        out[i, 1] = y0
        out[i, 2] = th0 + turn1 * (k / n1)
        i += 1
    for k in range(1, n2 + 1):
        t = k / n2
        out[i, 0] = x0 + (x1 - x0) * t
        out[i, 1] = y0 + (y1 - y0) * t
        out[i, 2] = heading
        mask[i] = (k - 1) % stride == stride - 1 or k == n2
        i += 1
    for k in range(1, n3 + 1):
        out[i, 0] = x1
        out[i, 1] = y1
        out[i, 2] = heading + turn2 * (k / n3)
        i += 1
    return out, mask


def edge_poses_reference(s0, m: EdgeMotion, s1_xy, step: float, angle_step: float,
               straight_stride: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """`edge_poses` in numpy (the definition the compiled kernel is tested equal to, bit for bit)."""
    x0, y0, th0 = s0
    x1, y1 = s1_xy
    parts, masks = [], []
    if abs(m.turn1) > _EPS_A:
        p = _turn_poses(x0, y0, th0, m.turn1, angle_step, False)
        parts.append(p)
        masks.append(np.ones(len(p), bool))
    if m.length > _EPS_D:
        p = _straight_poses(x0, y0, x1, y1, m.heading, step, False)
        mk = np.zeros(len(p), bool)
        mk[straight_stride - 1 :: straight_stride] = True
        mk[-1] = True
        parts.append(p)
        masks.append(mk)
    if abs(m.turn2) > _EPS_A:
        p = _turn_poses(x1, y1, m.heading, m.turn2, angle_step, False)
        parts.append(p)
        masks.append(np.ones(len(p), bool))
    if not parts:
        return np.zeros((0, 3)), np.zeros(0, bool)
    return np.concatenate(parts), np.concatenate(masks)


def edge_states(s0, m: EdgeMotion, s1_xy) -> list[PathState]:
    """The states that end each part of one way of driving an edge (s0 left out)."""
    x0, y0, th0 = s0
    x1, y1 = s1_xy
    out: list[PathState] = []
    head = th0
    if abs(m.turn1) > _EPS_A:
        head = wrap(th0 + m.turn1)
        out.append(PathState(x0, y0, head, Motion.TURN, m.turn1))
    if m.length > _EPS_D:
        out.append(PathState(x1, y1, head, Motion.BACKWARD if m.backward else Motion.FORWARD))
    else:
        x1, y1 = x0, y0
    if abs(m.turn2) > _EPS_A:
        out.append(PathState(x1, y1, wrap(head + m.turn2), Motion.TURN, m.turn2))
    return out


def path_samples(states: list[PathState], step: float, angle_step: float) -> tuple[np.ndarray, np.ndarray]:
    """Poses (N, 3) that check a path at (step [m], angle_step [rad]) and, per pose, its state index.

    Pose i belongs to the motion ending at state seg[i] (0 for the first state's own pose).
    """
    if not states:
        return np.zeros((0, 3)), np.zeros(0, np.int64)
    parts = [np.array([states[0].pose])]
    seg = [np.zeros(1, np.int64)]
    for i in range(1, len(states)):
        a, b = states[i - 1], states[i]
        if b.motion == Motion.TURN:
            p = _turn_poses(a.x, a.y, a.theta, b.turn, angle_step, True)
        else:
            p = _straight_poses(a.x, a.y, b.x, b.y, a.theta, step, True)
        p = np.concatenate([p, np.array([b.pose])])
        parts.append(p)
        seg.append(np.full(len(p), i, np.int64))
    return np.concatenate(parts), np.concatenate(seg)


def path_length(states: list[PathState]) -> float:
    """Translation [m] (rotation in place does not count)."""
    return float(sum(math.hypot(b.x - a.x, b.y - a.y) for a, b in zip(states, states[1:], strict=False)))


def path_rotation(states: list[PathState]) -> float:
    return float(sum(abs(s.turn) for s in states if s.motion == Motion.TURN))


def with_mam(states: list[PathState], mam: np.ndarray, seg_min: np.ndarray) -> list[PathState]:
    return [replace(s, mam=int(mam[i]), segment_min_mam=int(seg_min[i])) for i, s in enumerate(states)]
