"""2-D geometry for the simulator: obstacle edge sets, ray casting and footprint collision.

Everything is in the simulator's world frame on the floor: x, y [m], angles [rad] counter-clockwise.
Obstacles are closed polygons (walls as thick rectangles, objects by their floor outline); a polygon
is given by its K vertices (K, 2), with or without the first vertex repeated at the end. Concave
polygons are fine. The cores are pure numpy: plain arrays in, plain values out.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

_EPS = 1e-12


class Obstacles:
    """A static set of closed obstacle polygons, flattened into edge arrays for vectorised queries.

    `labels[i]` names polygon i (e.g. "wall:3", "object:cube_0"); every edge and vertex knows its
    polygon (`edge_owner`, `vertex_owner`).
    """

    def __init__(self, polygons: Sequence[np.ndarray], labels: Sequence[str] | None = None):
        polys: list[np.ndarray] = []
        for i, p in enumerate(polygons):
            q = np.asarray(p, dtype=float).reshape(-1, 2)
            if len(q) >= 2 and np.allclose(q[0], q[-1]):
                q = q[:-1]
            if len(q) < 3:
                raise ValueError(f"obstacle polygon {i} has {len(q)} distinct vertices; need >= 3")
            polys.append(q)
        self.polygons: list[np.ndarray] = polys
        self.labels: list[str] = list(labels) if labels is not None else [f"polygon:{i}" for i in range(len(polys))]
        if len(self.labels) != len(polys):
            raise ValueError(f"{len(self.labels)} labels for {len(polys)} polygons")
        if polys:
            self.edge_a = np.concatenate(polys)
            self.edge_b = np.concatenate([np.roll(q, -1, axis=0) for q in polys])
            self.edge_owner = np.concatenate([np.full(len(q), i) for i, q in enumerate(polys)])
        else:
            self.edge_a = np.zeros((0, 2))
            self.edge_b = np.zeros((0, 2))
            self.edge_owner = np.zeros(0, dtype=int)
        self.vertices = self.edge_a
        self.vertex_owner = self.edge_owner

    def __len__(self) -> int:
        return len(self.polygons)

    def distance(self, x: float, y: float) -> float:
        """Distance [m] from point (x, y) to the nearest obstacle boundary (inf if there is none)."""
        if len(self.edge_a) == 0:
            return math.inf
        return float(point_segment_distances(np.array([x, y]), self.edge_a, self.edge_b).min())

    def containing(self, x: float, y: float) -> int | None:
        """Index of a polygon that contains point (x, y), or None."""
        if len(self.edge_a) == 0:
            return None
        inside = points_in_polygons(np.array([[x, y]]), self.edge_a, self.edge_b, self.edge_owner, len(self))
        hits = np.flatnonzero(inside[0])
        return int(hits[0]) if len(hits) else None

    def near(self, x: float, y: float, radius: float) -> EdgeSet:
        """The edges (and their vertices) whose distance from (x, y) is below `radius` [m]."""
        if len(self.edge_a) == 0:
            return EdgeSet(self.edge_a, self.edge_b, self.edge_owner)
        d = point_segment_distances(np.array([x, y]), self.edge_a, self.edge_b)
        m = d < radius
        return EdgeSet(self.edge_a[m], self.edge_b[m], self.edge_owner[m])

    def cast(self, origins: np.ndarray, angles: np.ndarray, max_range: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Ray-cast from `origins` (N, 2) [m] along `angles` (N,) [rad], see `cast_rays`."""
        return cast_rays(origins, angles, self.edge_a, self.edge_b, self.edge_owner, max_range)


@dataclass(frozen=True)
class EdgeSet:
    """A subset of obstacle edges a -> b (E, 2) with their owning polygon index (E,)."""

    a: np.ndarray
    b: np.ndarray
    owner: np.ndarray


@dataclass(frozen=True)
class Contact:
    """A footprint overlap: a world point in the contact region [m] and the polygon index touched."""

    x: float
    y: float
    owner: int


def point_segment_distances(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances [m] from point p (2,) to segments a -> b (E, 2) -> (E,)."""
    ab = b - a
    ap = p - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    t = np.clip(np.einsum("ij,ij->i", ap, ab) / np.maximum(L2, _EPS), 0.0, 1.0)
    c = a + ab * t[:, None]
    return np.hypot(p[0] - c[:, 0], p[1] - c[:, 1])


def points_in_polygons(pts: np.ndarray, a: np.ndarray, b: np.ndarray, owner: np.ndarray, n_polygons: int) -> np.ndarray:
    """Crossing-number test: (N, n_polygons) bool, True where point i lies inside polygon j."""
    px = pts[:, 0:1]
    py = pts[:, 1:2]
    ay, by = a[None, :, 1], b[None, :, 1]
    straddle = (ay > py) != (by > py)
    dy = np.where(straddle, by - ay, 1.0)
    x_cross = a[None, :, 0] + (py - ay) * (b[None, :, 0] - a[None, :, 0]) / dy
    crosses = straddle & (px < x_cross)
    counts = np.zeros((len(pts), n_polygons), dtype=int)
    for i in range(len(pts)):
        counts[i] = np.bincount(owner, weights=crosses[i], minlength=n_polygons).astype(int)
    return (counts % 2) == 1


def ray_distances(
    origins: np.ndarray,
    angles: np.ndarray,
    ax: np.ndarray,
    ay: np.ndarray,
    ex: np.ndarray,
    ey: np.ndarray,
    max_range: float | np.ndarray,
    visible: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Distance [m] along each ray to the first segment it crosses (the lean core of `cast_rays`).

    origins (N, 2) [m], angles (N,) [rad]; segments start at (ax, ay) (E,) with extent (ex, ey) (E,);
    max_range [m] scalar or (N,); visible optional (N, E) bool. Returns (distance (N,), inf where
    nothing is hit within max_range; t (N, E) hit distances, inf where an edge is missed).
    """
    C = np.cos(angles)[:, None]
    S = np.sin(angles)[:, None]
    wx = ax - origins[:, 0:1]
    wy = ay - origins[:, 1:2]
    denom = C * ey - S * ex
    denom[np.abs(denom) <= _EPS] = np.nan  # parallel: NaN fails every test below, without a warning
    t = (wx * ey - wy * ex) / denom
    u = (wx * S - wy * C) / denom
    miss = ~((t >= 0.0) & (u >= 0.0) & (u <= 1.0))
    if visible is not None:
        miss |= ~visible
    t[miss] = np.inf
    d = t.min(axis=1)
    d[d > max_range] = np.inf
    return d, t


def cast_rays(
    origins: np.ndarray,
    angles: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    owner: np.ndarray,
    max_range: float | np.ndarray,
    visible: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """First hit of each ray against segments a -> b (E, 2) owned by polygons `owner` (E,).

    origins (N, 2) [m], angles (N,) [rad] in the world frame; max_range [m], scalar or (N,);
    visible: optional (N, E) bool, which edges each ray can hit (e.g. by beam height).
    Returns (distance (N,) [m], inf where nothing is hit within max_range; owner (N,) polygon
    index of the hit edge, -1 where nothing is hit).
    """
    origins = np.asarray(origins, dtype=float).reshape(-1, 2)
    angles = np.asarray(angles, dtype=float).reshape(-1)
    n = len(origins)
    if len(a) == 0:
        return np.full(n, np.inf), np.full(n, -1)
    e = b - a
    d, t = ray_distances(origins, angles, a[:, 0], a[:, 1], e[:, 0], e[:, 1], max_range, visible)
    j = np.argmin(t, axis=1)
    return d, np.where(np.isfinite(d), owner[j], -1)


def footprint_corners(x: float, y: float, theta: float, half_length: float, half_width: float) -> np.ndarray:
    """Corners (4, 2) [m] of a rectangle centred at (x, y), heading theta, counter-clockwise."""
    c, s = math.cos(theta), math.sin(theta)
    local = ((half_length, -half_width), (half_length, half_width), (-half_length, half_width), (-half_length, -half_width))
    return np.array([(x + c * lx - s * ly, y + s * lx + c * ly) for lx, ly in local])


def footprint_overlap(
    x: float, y: float, theta: float, half_length: float, half_width: float, edges: EdgeSet
) -> Contact | None:
    """Exact overlap test of the footprint rectangle at pose (x, y, theta) against `edges`.

    Detects crossing edges and obstacle vertices inside the footprint. A footprint lying wholly
    inside a polygon without touching its edges is not seen here (see `FootprintChecker`).
    Returns a Contact (mean of the crossing points, else of the vertices inside) or None.
    """
    a, b = edges.a, edges.b
    if len(a) == 0:
        return None
    P = footprint_corners(x, y, theta, half_length, half_width)
    Q = np.roll(P, -1, axis=0)
    r = Q - P  # (4, 2)
    e = b - a  # (E, 2)
    rx, ry = r[:, 0:1], r[:, 1:2]
    ex, ey = e[None, :, 0], e[None, :, 1]
    wx = a[None, :, 0] - P[:, 0:1]
    wy = a[None, :, 1] - P[:, 1:2]
    denom = rx * ey - ry * ex
    ok = np.abs(denom) > _EPS
    inv = np.where(ok, 1.0 / np.where(ok, denom, 1.0), 0.0)
    s = (wx * ey - wy * ex) * inv
    t = (wx * ry - wy * rx) * inv
    cross = ok & (s >= 0.0) & (s <= 1.0) & (t >= 0.0) & (t <= 1.0)
    if cross.any():
        fi, ej = np.nonzero(cross)
        pts = P[fi] + r[fi] * s[fi, ej][:, None]
        cx, cy = pts.mean(axis=0)
        return Contact(float(cx), float(cy), int(edges.owner[ej[0]]))
    # obstacle vertices strictly inside the rectangle (a small object under the footprint)
    c, sn = math.cos(theta), math.sin(theta)
    lx = (a[:, 0] - x) * c + (a[:, 1] - y) * sn
    ly = -(a[:, 0] - x) * sn + (a[:, 1] - y) * c
    inside = (np.abs(lx) < half_length) & (np.abs(ly) < half_width)
    if inside.any():
        k = np.flatnonzero(inside)
        return Contact(float(a[k, 0].mean()), float(a[k, 1].mean()), int(edges.owner[k[0]]))
    return None


class FootprintChecker:
    """Collision test of a rotating rectangular footprint against static obstacles, made cheap.

    Keeps a reference pose with (i) the edges within `window` [m] of any footprint point there and
    (ii) a free margin: the distance from the reference centre to the nearest boundary minus the
    footprint's circumscribed radius. A pose whose motion bound from the reference (translation +
    radius * |rotation|) is below the margin is free without any test; below `window` only the
    local edges are tested; beyond, the reference is moved. Containment of the whole footprint in
    a polygon is tested (centre in polygon) whenever the reference moves; between references the
    footprint can only enter an obstacle by crossing an edge, which the exact test sees as long as
    the caller moves in steps shorter than the thinnest obstacle.
    """

    def __init__(self, obstacles: Obstacles, length: float, width: float, window: float = 0.25):
        if length <= 0 or width <= 0 or window <= 0:
            raise ValueError("footprint length, width and window must be > 0")
        self.obstacles = obstacles
        self.half_length = 0.5 * length
        self.half_width = 0.5 * width
        self.radius = math.hypot(self.half_length, self.half_width)
        self.window = window
        self._ref: tuple[float, float, float] | None = None
        self._local = EdgeSet(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, dtype=int))
        self._margin = -1.0
        self._inside: int | None = None
        self.full_tests = 0  # counters, for benchmarks
        self.recentres = 0

    def _recentre(self, x: float, y: float, theta: float) -> None:
        self._ref = (x, y, theta)
        self.recentres += 1
        self._local = self.obstacles.near(x, y, self.radius + self.window)
        self._inside = self.obstacles.containing(x, y)
        d = self.obstacles.distance(x, y)
        self._margin = -1.0 if self._inside is not None else d - self.radius

    def check(self, x: float, y: float, theta: float) -> Contact | None:
        """Contact of the footprint at pose (x, y, theta) [m, m, rad] with any obstacle, or None."""
        ref = self._ref
        if ref is None:
            self._recentre(x, y, theta)
            ref = self._ref
            assert ref is not None
        dth = abs(math.remainder(theta - ref[2], 2 * math.pi))
        bound = math.hypot(x - ref[0], y - ref[1]) + self.radius * dth
        if bound >= self.window:
            self._recentre(x, y, theta)
            bound = 0.0
        if bound < self._margin:
            return None
        if self._inside is not None:
            # the reference centre is inside a polygon: a pose reached from there without a
            # free step in between (the physics accepts only free poses) still overlaps it
            return Contact(x, y, self._inside)
        self.full_tests += 1
        return footprint_overlap(x, y, theta, self.half_length, self.half_width, self._local)
