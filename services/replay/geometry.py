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


def box_query(
    x: float, y: float, theta: float, half_length: float, half_width: float, edges: EdgeSet, clearance: bool = False
) -> tuple[Contact | None, float]:
    """Overlap of the footprint rectangle at pose (x, y, theta) with segments, and its clearance.

    Each segment is clipped against the rectangle in the footprint's own frame (Liang-Barsky), which
    sees crossing segments and segments wholly inside alike; touching is not overlapping. Returns
    (Contact at the mean of the clipped parts' midpoints, or None; when free and `clearance`, the
    distance [m] from the rectangle to the nearest segment, else nan). A rectangle wholly inside a
    polygon, touching none of its edges, is not seen here (see `FootprintChecker`).
    """
    if len(edges.a) == 0:
        return None, math.inf
    c, s = math.cos(theta), math.sin(theta)
    R = np.array([[c, -s], [s, c]])  # row vector @ R: world offset -> footprint frame
    xy = np.array([x, y])
    P = (edges.a - xy) @ R
    D = (edges.b - xy) @ R - P
    h = np.array([half_length, half_width])
    Ds = D + (D == 0.0) * 1e-300  # an axis-parallel segment: its slab test turns into +-huge
    T1 = (-h - P) / Ds
    T2 = (h - P) / Ds
    t_lo = np.maximum(np.minimum(T1, T2).max(axis=1), 0.0)
    t_hi = np.minimum(np.maximum(T1, T2).min(axis=1), 1.0)
    hit = t_lo < t_hi
    if hit.any():
        k = np.flatnonzero(hit)
        mid = P[k] + D[k] * (0.5 * (t_lo[k] + t_hi[k]))[:, None]
        mx, my = mid.mean(axis=0)
        return Contact(float(x + c * mx - s * my), float(y + s * mx + c * my), int(edges.owner[k[0]])), math.nan
    if not clearance:
        return None, math.nan
    # free: nearest of segment end points to the rectangle and rectangle corners to the segments
    Q = P + D
    dp = np.maximum(np.abs(P) - h, 0.0)
    dq = np.maximum(np.abs(Q) - h, 0.0)
    d_end = math.sqrt(min(float(np.einsum("ij,ij->i", dp, dp).min()), float(np.einsum("ij,ij->i", dq, dq).min())))
    K = np.array([[half_length, half_width], [half_length, -half_width], [-half_length, half_width], [-half_length, -half_width]])
    L2 = np.maximum(np.einsum("ij,ij->i", D, D), _EPS)
    KPx = K[:, 0:1] - P[:, 0]
    KPy = K[:, 1:2] - P[:, 1]
    t = np.clip((KPx * D[:, 0] + KPy * D[:, 1]) / L2, 0.0, 1.0)
    ex = KPx - t * D[:, 0]
    ey = KPy - t * D[:, 1]
    d_corner = math.sqrt(float((ex * ex + ey * ey).min()))
    return None, min(d_end, d_corner)


class FootprintChecker:
    """Collision test of a rotating rectangular footprint against static obstacles, made cheap.

    Two references. The window reference keeps the edges within `window` [m] of any footprint
    point there (moved when the centre gets `window` away); only these edges are ever tested. The
    clearance reference is the last pose tested exactly, with its clearance: a pose whose motion
    bound from it (translation + circumscribed radius * |rotation|) is below the clearance is free
    without any test. Containment of the whole footprint in a polygon is tested (centre in polygon)
    when the window moves; in between, the footprint can only enter an obstacle by crossing an edge,
    which the exact test sees as long as the caller moves in steps shorter than the thinnest
    obstacle.
    """

    def __init__(self, obstacles: Obstacles, length: float, width: float, window: float = 0.25):
        if length <= 0 or width <= 0 or window <= 0:
            raise ValueError("footprint length, width and window must be > 0")
        self.obstacles = obstacles
        self.half_length = 0.5 * length
        self.half_width = 0.5 * width
        self.radius = math.hypot(self.half_length, self.half_width)
        self.window = window
        self._w: tuple[float, float] | None = None
        self._local = EdgeSet(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, dtype=int))
        self._inside: int | None = None
        self._m_pose: tuple[float, float, float] | None = None
        self._m = 0.0
        self.full_tests = 0  # counters, for benchmarks
        self.recentres = 0

    def reset(self) -> None:
        """Forget both references (call before testing a pose not reached by continuous motion)."""
        self._w = None
        self._m_pose = None

    def _recentre(self, x: float, y: float) -> None:
        self._w = (x, y)
        self.recentres += 1
        self._local = self.obstacles.near(x, y, self.radius + self.window)
        self._inside = self.obstacles.containing(x, y)
        self._m_pose = None

    def check(self, x: float, y: float, theta: float) -> Contact | None:
        """Contact of the footprint at pose (x, y, theta) [m, m, rad] with any obstacle, or None."""
        w = self._w
        if w is None or math.hypot(x - w[0], y - w[1]) >= self.window:
            self._recentre(x, y)
        if self._inside is not None:
            # the window's centre was inside a polygon: test this centre against all polygons
            own = self.obstacles.containing(x, y)
            if own is not None:
                return Contact(x, y, own)
        m = self._m_pose
        if m is not None:
            bound = math.hypot(x - m[0], y - m[1]) + self.radius * abs(math.remainder(theta - m[2], 2 * math.pi))
            if bound < self._m:
                return None
        self.full_tests += 1
        contact, clear = box_query(x, y, theta, self.half_length, self.half_width, self._local, clearance=True)
        if contact is not None:
            return contact
        self._m_pose = (x, y, theta)
        self._m = clear
        return None

    def clearance(self, x: float, y: float, theta: float) -> float:
        """Distance [m] from the footprint at this pose to the nearest obstacle (0 when overlapping),
        looking no further than the window."""
        w = self._w
        if w is None or math.hypot(x - w[0], y - w[1]) >= self.window:
            self._recentre(x, y)
        if self._inside is not None and self.obstacles.containing(x, y) is not None:
            return 0.0
        contact, clear = box_query(x, y, theta, self.half_length, self.half_width, self._local, clearance=True)
        return 0.0 if contact is not None else min(clear, self.window)
