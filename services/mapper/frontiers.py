"""Frontier cells and frontier clusters (the paper's section V-B, explore_lite's clustering).

A frontier cell is a free cell with at least one unexplored neighbour (4-neighbourhood by default,
as explore_lite; 8 on request); cells outside the grid count as unexplored. The mask is kept up to
date incrementally: only a window around what changed is re-examined (the paper: "unexplored cells
now marked as free are checked"). Clusters are the 8-connected components of the mask; each has its
centroid, its size and a target: the cell of the cluster (or a free cell next to it) nearest to the
centroid that the robot can reach through known traversable cells. Clusters near a point of the
executive's blacklist are left out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class FrontierConfig:
    connectivity: int = 4  # neighbourhood of the frontier test: 4 or 8
    min_size: int = 3  # clusters with fewer cells are left out

    def __post_init__(self) -> None:
        if self.connectivity not in (4, 8):
            raise ValueError(f"FrontierConfig.connectivity must be 4 or 8, got {self.connectivity!r}")
        if self.min_size < 1:
            raise ValueError(f"FrontierConfig.min_size must be >= 1, got {self.min_size!r}")


@dataclass(frozen=True, eq=False)
class Cluster:
    """A frontier cluster: cells (K, 2) int32 (row, col); centroid and target (x, y) [m] in map;
    target_cell (row, col); reachable: the target can be reached from the robot's cell."""

    cells: np.ndarray
    centroid: tuple[float, float]
    target: tuple[float, float]
    target_cell: tuple[int, int]
    reachable: bool

    @property
    def size(self) -> int:
        return int(len(self.cells))


def frontier_mask(free: np.ndarray, unexplored: np.ndarray, connectivity: int = 4) -> np.ndarray:
    """Free cells with an unexplored neighbour; outside the arrays counts as unexplored (bool)."""
    u = np.pad(unexplored, 1, constant_values=True)
    n = u[:-2, 1:-1] | u[2:, 1:-1] | u[1:-1, :-2] | u[1:-1, 2:]
    if connectivity == 8:
        n |= u[:-2, :-2] | u[:-2, 2:] | u[2:, :-2] | u[2:, 2:]
    return free & n


def frontier_window(free: np.ndarray, unexplored: np.ndarray, r0: int, r1: int, c0: int, c1: int,
                    connectivity: int = 4) -> np.ndarray:
    """The frontier mask of rows r0:r1, cols c0:c1 of the grid, with the true neighbours just outside
    the window (and outside the grid counting as unexplored), bool (r1 - r0, c1 - c0)."""
    H, W = free.shape
    u = np.ones((r1 - r0 + 2, c1 - c0 + 2), np.bool_)
    a0, a1, b0, b1 = max(r0 - 1, 0), min(r1 + 1, H), max(c0 - 1, 0), min(c1 + 1, W)
    u[a0 - (r0 - 1):a1 - (r0 - 1), b0 - (c0 - 1):b1 - (c0 - 1)] = unexplored[a0:a1, b0:b1]
    n = u[:-2, 1:-1] | u[2:, 1:-1] | u[1:-1, :-2] | u[1:-1, 2:]
    if connectivity == 8:
        n |= u[:-2, :-2] | u[:-2, 2:] | u[2:, :-2] | u[2:, 2:]
    return free[r0:r1, c0:c1] & n


def clusters(mask: np.ndarray, traversable: np.ndarray, robot_cell: tuple[int, int] | None,
             origin_xy: tuple[float, float], resolution: float, config: FrontierConfig = FrontierConfig(),
             reach_radius: float = 0.3) -> list[Cluster]:
    """Frontier clusters of `mask`, largest first, with targets reachable from `robot_cell` where possible.

    traversable: cells the robot centre may occupy (known free, not a thick obstacle). origin_xy: map
    coordinates of cell (0, 0)'s corner.
    """
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    if n <= 1:
        return []
    reach = _reachable(traversable, robot_cell, reach_radius, resolution)
    H, W = mask.shape
    ox, oy = origin_xy
    out: list[Cluster] = []
    rr, cc = np.nonzero(labels)
    lab = labels[rr, cc]
    order = np.argsort(lab, kind="stable")
    rr, cc, lab = rr[order], cc[order], lab[order]
    bounds = np.searchsorted(lab, np.arange(1, n + 1))
    for k in range(1, n):
        if stats[k, cv2.CC_STAT_AREA] < config.min_size:
            continue
        r = rr[bounds[k - 1]:bounds[k]]
        c = cc[bounds[k - 1]:bounds[k]]
        cy = oy + (float(r.mean()) + 0.5) * resolution
        cx = ox + (float(c.mean()) + 0.5) * resolution
        # candidates: the cluster's cells and their free neighbours
        cand_r = np.concatenate([r + dr for dr in (-1, 0, 1) for _ in (-1, 0, 1)])
        cand_c = np.concatenate([c + dc for _ in (-1, 0, 1) for dc in (-1, 0, 1)])
        ok = (cand_r >= 0) & (cand_r < H) & (cand_c >= 0) & (cand_c < W)
        cand_r, cand_c = cand_r[ok], cand_c[ok]
        good = reach[cand_r, cand_c] if reach is not None else np.zeros(len(cand_r), bool)
        if good.any():
            cand_r, cand_c = cand_r[good], cand_c[good]
            reachable = True
        else:
            cand_r, cand_c = r, c
            reachable = False
        px = ox + (cand_c + 0.5) * resolution
        py = oy + (cand_r + 0.5) * resolution
        i = int(np.argmin((px - cx) ** 2 + (py - cy) ** 2))
        target = (float(px[i]), float(py[i]))
        out.append(Cluster(np.stack([r, c], axis=1).astype(np.int32), (cx, cy), target,
                           (int(cand_r[i]), int(cand_c[i])), reachable))
    out.sort(key=lambda cl: -cl.size)
    return out


def apply_blacklist(found: list[Cluster], points: tuple[tuple[float, float], ...],
                    radius: float) -> tuple[list[Cluster], int]:
    """Leave out the clusters whose centroid or target lies within `radius` [m] of a blacklist point
    (explore_lite's rule); returns (kept, number left out)."""
    bl = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if not len(bl) or radius <= 0:
        return list(found), 0
    kept = []
    for c in found:
        d = min(np.hypot(bl[:, 0] - c.centroid[0], bl[:, 1] - c.centroid[1]).min(),
                np.hypot(bl[:, 0] - c.target[0], bl[:, 1] - c.target[1]).min())
        if d > radius:
            kept.append(c)
    return kept, len(found) - len(kept)


def _reachable(traversable: np.ndarray, robot_cell: tuple[int, int] | None, reach_radius: float,
               resolution: float) -> np.ndarray | None:
    """Cells connected (4-neighbourhood) to the robot's cell through traversable cells; if the robot's own
    cell is not traversable (say, inside the thick band near a wall), the nearest traversable cell within
    `reach_radius` [m] stands in for it. None when the robot's position is unknown or nothing is near."""
    if robot_cell is None:
        return None
    H, W = traversable.shape
    r, c = robot_cell
    if not (0 <= r < H and 0 <= c < W):
        return None
    n, labels = cv2.connectedComponents(traversable.astype(np.uint8), connectivity=4)
    lab = labels[r, c] if traversable[r, c] else 0
    if lab == 0:
        h = int(math.ceil(reach_radius / resolution))
        a0, a1, b0, b1 = max(r - h, 0), min(r + h + 1, H), max(c - h, 0), min(c + h + 1, W)
        sub = traversable[a0:a1, b0:b1]
        if not sub.any():
            return None
        sr, sc = np.nonzero(sub)
        i = int(np.argmin((sr + a0 - r) ** 2 + (sc + b0 - c) ** 2))
        lab = labels[sr[i] + a0, sc[i] + b0]
    return labels == lab
