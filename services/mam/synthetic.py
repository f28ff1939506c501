"""A synthetic indoor map for benchmarks and tests: walls, their occupancy grid, ORB-SLAM-like map points.

The world (metres, map frame): a 8 x 5 m room with a 1.2 m wide, 6 m long corridor leaving its east
wall, a partition wall and a free-standing wall inside, all 0.1 m thick. Map points lie on the wall
faces that face free space, 0-1 m high (what a camera 0.29 m up and pitched down sees), with 1 cm
noise across the face. Each point gets 1-4 observing camera centres in free space in front of its
face (0.5-4 m away, within 40 deg of the face normal, line of sight clear); its mean viewing
direction is the mean unit vector from those centres TO the point (ORB-SLAM's normal, so it points
into the wall); d_max = d_ref * 1.2**level, d_min = d_max / 1.2**7 with d_ref the first observer's
distance and level in 0..7 (ORB-SLAM's 8 levels, scale 1.2); n_visible in 1..100 and n_found drawn
so the ratio lies in (0, 1].
"""

from __future__ import annotations

import numpy as np

from mam.types import MapPointSet, OccupancyGrid

#: Walls as axis-aligned rectangles (x0, y0, x1, y1) [m].
WALLS = np.array(
    [
        (-0.1, -0.1, 8.1, 0.0),  # room south
        (-0.1, 5.0, 8.1, 5.1),  # room north
        (-0.1, -0.1, 0.0, 5.1),  # room west
        (8.0, -0.1, 8.1, 2.0),  # room east, below the corridor
        (8.0, 3.2, 8.1, 5.1),  # room east, above the corridor
        (8.0, 1.9, 14.1, 2.0),  # corridor south
        (8.0, 3.2, 14.1, 3.3),  # corridor north
        (14.0, 1.9, 14.1, 3.3),  # corridor end
        (3.0, 0.0, 3.1, 3.0),  # partition from the south wall
        (5.5, 2.0, 5.6, 4.0),  # free-standing wall
    ]
)
BOUNDS = (-0.5, -0.5, 14.5, 5.5)  # x0, y0, x1, y1 [m] of the grid


def wall_grid(resolution: float = 0.05, walls: np.ndarray = WALLS, bounds=BOUNDS) -> OccupancyGrid:
    """Occupancy grid of the walls: a cell is occupied when its centre lies inside a wall rectangle."""
    x0, y0, x1, y1 = bounds
    cols = int(np.ceil((x1 - x0) / resolution))
    rows = int(np.ceil((y1 - y0) / resolution))
    xc = x0 + (np.arange(cols) + 0.5) * resolution
    yc = y0 + (np.arange(rows) + 0.5) * resolution
    occ = np.zeros((rows, cols), dtype=bool)
    for wx0, wy0, wx1, wy1 in walls:
        occ[np.ix_((yc > wy0) & (yc < wy1), (xc > wx0) & (xc < wx1))] = True
    return OccupancyGrid(occ, resolution, (x0, y0))


def _free(grid: OccupancyGrid, xy: np.ndarray) -> np.ndarray:
    ij = np.floor((xy - np.asarray(grid.origin)) / grid.resolution).astype(np.int64)
    rows, cols = grid.occupied.shape
    inside = (ij[:, 0] >= 0) & (ij[:, 0] < cols) & (ij[:, 1] >= 0) & (ij[:, 1] < rows)
    ok = np.zeros(len(xy), dtype=bool)
    ok[inside] = ~grid.occupied[ij[inside, 1], ij[inside, 0]]
    return ok


def _line_of_sight(grid: OccupancyGrid, a: np.ndarray, b: np.ndarray, stop_short: float = 0.08) -> np.ndarray:
    """Sampled 2D line-of-sight test (generation only): samples every half cell up to stop_short before b."""
    d = b - a
    L = np.linalg.norm(d, axis=1)
    n = int(np.ceil(L.max() / (0.5 * grid.resolution))) + 1 if len(L) else 1
    ok = np.ones(len(a), dtype=bool)
    for k in range(n):
        s = np.minimum(k * 0.5 * grid.resolution, np.maximum(L - stop_short, 0.0))
        q = a + d * (s / np.maximum(L, 1e-12))[:, None]
        ok &= _free(grid, q)
    return ok


def free_poses(
    grid: OccupancyGrid, n: int, rng: np.random.Generator, clearance: float = 0.2, bounds=(0.0, 0.0, 14.0, 5.0)
) -> np.ndarray:
    """n poses (x, y, theta) [m, m, rad] uniformly at random in free space at >= clearance from occupied cells."""
    r = int(np.ceil(clearance / grid.resolution))
    occ = grid.occupied
    rows, cols = occ.shape
    p = np.pad(occ, r)
    grown = np.zeros_like(occ)
    for dj in range(-r, r + 1):
        for di in range(-r, r + 1):
            if di * di + dj * dj <= r * r:
                grown |= p[r + dj : r + dj + rows, r + di : r + di + cols]
    grown_grid = OccupancyGrid(grown, grid.resolution, grid.origin)
    out = np.zeros((0, 3))
    while len(out) < n:
        xy = rng.uniform((bounds[0], bounds[1]), (bounds[2], bounds[3]), size=(4 * n, 2))
        xy = xy[_free(grown_grid, xy)]
        th = rng.uniform(-np.pi, np.pi, size=len(xy))
        out = np.concatenate([out, np.c_[xy, th]])
    return out[:n]


def room_map(
    n_points: int, rng: np.random.Generator, grid: OccupancyGrid | None = None, walls: np.ndarray = WALLS
) -> MapPointSet:
    """n_points ORB-SLAM-like map points on the faces of the walls (see the module docstring)."""
    grid = grid if grid is not None else wall_grid()
    faces = []  # (ax, ay, bx, by, nx, ny): segment and outward normal in the floor plane
    for x0, y0, x1, y1 in walls:
        faces += [(x0, y0, x1, y0, 0, -1), (x0, y1, x1, y1, 0, 1), (x0, y0, x0, y1, -1, 0), (x1, y0, x1, y1, 1, 0)]
    faces = np.array(faces, dtype=np.float64)
    length = np.hypot(faces[:, 2] - faces[:, 0], faces[:, 3] - faces[:, 1])
    pos_l, nrm_l, dref_l = [], [], []
    have = 0
    while have < n_points:
        m = 2 * (n_points - have) + 64
        f = faces[rng.choice(len(faces), size=m, p=length / length.sum())]
        s = rng.uniform(0, 1, m)
        xy = f[:, 0:2] + s[:, None] * (f[:, 2:4] - f[:, 0:2])
        out = f[:, 4:6]
        ok = _free(grid, xy + 0.03 * out) & _free(grid, xy + 0.3 * out)  # a face toward open space
        xy, out = xy[ok], out[ok]
        m = len(xy)
        xy = xy + out * rng.normal(0.0, 0.01, size=(m, 1))
        z = rng.uniform(0.0, 1.0, m)
        k_obs = rng.integers(1, 5, m)
        view_sum = np.zeros((m, 3))
        dref = np.zeros(m)
        got = np.zeros(m, dtype=int)
        for j in range(4):
            ang = np.arctan2(out[:, 1], out[:, 0]) + rng.uniform(-np.radians(40), np.radians(40), m)
            dist = rng.uniform(0.5, 4.0, m)
            cam = np.c_[xy[:, 0] + dist * np.cos(ang), xy[:, 1] + dist * np.sin(ang)]
            seen = _free(grid, cam) & _line_of_sight(grid, cam, xy) & (j < k_obs)
            ray = np.c_[xy - cam, z - 0.29]
            L = np.linalg.norm(ray, axis=1)
            view_sum[seen] += ray[seen] / L[seen, None]
            first = seen & (got == 0)
            dref[first] = L[first]
            got += seen
        ok = got > 0
        pos_l.append(np.c_[xy, z][ok])
        nrm_l.append(view_sum[ok])
        dref_l.append(dref[ok])
        have += int(ok.sum())
    pos = np.concatenate(pos_l)[:n_points]
    nrm = np.concatenate(nrm_l)[:n_points]
    dref = np.concatenate(dref_l)[:n_points]
    level = np.minimum(rng.geometric(0.45, size=n_points) - 1, 7)
    d_max = dref * 1.2**level
    d_min = d_max / 1.2**7
    n_visible = rng.integers(1, 101, n_points)
    n_found = np.maximum(1, rng.binomial(n_visible, rng.beta(5.0, 2.0, n_points)))
    return MapPointSet(
        ids=np.arange(n_points, dtype=np.uint64),
        positions=pos,
        normals=nrm,
        d_min=d_min,
        d_max=d_max,
        n_visible=n_visible,
        n_found=n_found,
    )
