"""Grid search on the mapper's layers (report 5.4.2): A*, greedy best-first, and the way to unexplored space.

The search runs over cells, 8-connected (a diagonal step only when both side cells are passable, so
a path never cuts a blocked corner). A cell is passable when the robot's disc (footprint radius +
clearance) centred there keeps clear of occupied cells (the report's thick map does this by growing
walls) and, unless `through_unknown`, the cell is not unexplored. A step costs its length [m] times
(1 + cost_weight * cost / 254) with `cost` the mapper's cost layer (0 without one): walls are kept
at a distance when there is room.

- `astar`: optimal for that step cost (heuristic: straight-line distance, admissible).
- `greedy`: the report's greedy best-first search (priority: straight-line distance to the goal only);
  fast, not optimal.
- `to_unexplored`: the report's two-stage search: a uniform-cost search from the cell in front of the
  robot until it reaches a passable cell next to unexplored space, then a search from the robot's centre
  to that cell.
- `travel_costs`: shortest passable path lengths [m] between places (Dijkstra, scipy), for the TSP.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from planner.grid import CELL_UNEXPLORED, DiscClearance, PlanningGrid

_NEIGHBOURS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


class RouteError(ValueError):
    """No route: `code` is "start_blocked", "goal_blocked", "no_path" or "no_unexplored"."""

    def __init__(self, code: str, message: str):
        super().__init__(message)
        self.code = code


@dataclass(frozen=True)
class Route:
    cells: list[tuple[int, int]]  # (row, col) from start to goal
    points: np.ndarray  # (K, 2) cell centres [m] in map
    length: float  # [m] geometric length of the polyline
    cost: float  # search cost
    expanded: int


class GridSearch:
    """Searches on one grid snapshot. radius [m]: footprint radius + clearance."""

    def __init__(self, grid: PlanningGrid, radius: float, cost_weight: float = 1.0, through_unknown: bool = False):
        self.grid = grid
        rows, cols = grid.shape
        r, c = np.mgrid[0:rows, 0:cols]
        xc, yc = grid.cell_center(r.ravel(), c.ravel())
        clear = DiscClearance(grid.occupied, grid.resolution, grid.origin, radius, False).clear(xc, yc)
        passable = clear.reshape(rows, cols)
        if not through_unknown:
            passable &= grid.occupancy != CELL_UNEXPLORED
        self.passable = passable
        self.unknown = grid.occupancy == CELL_UNEXPLORED
        cost = grid.cost.astype(np.float64) if grid.cost is not None else np.zeros((rows, cols))
        self.mult = 1.0 + cost_weight * cost / 254.0

    def cell(self, x: float, y: float) -> tuple[int, int]:
        r, c = self.grid.cell_of(x, y)
        return int(r), int(c)

    def _inside(self, r: int, c: int) -> bool:
        rows, cols = self.grid.shape
        return 0 <= r < rows and 0 <= c < cols

    def _steps(self, r: int, c: int, passable: np.ndarray):
        res = self.grid.resolution
        for dr, dc in _NEIGHBOURS:
            rr, cc = r + dr, c + dc
            if not self._inside(rr, cc) or not passable[rr, cc]:
                continue
            if dr and dc and not (passable[r + dr, c] and passable[r, c + dc]):
                continue
            yield rr, cc, res * (math.sqrt(2.0) if dr and dc else 1.0)

    def _route(self, prev: dict, goal: tuple[int, int], cost: float, expanded: int) -> Route:
        cells = [goal]
        while prev[cells[-1]] is not None:
            cells.append(prev[cells[-1]])
        cells.reverse()
        rr = np.array([p[0] for p in cells])
        cc = np.array([p[1] for p in cells])
        x, y = self.grid.cell_center(rr, cc)
        pts = np.stack([x, y], axis=1)
        length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T))) if len(pts) > 1 else 0.0
        return Route(cells, pts, length, cost, expanded)

    def _check_ends(self, s: tuple[int, int], g: tuple[int, int] | None) -> None:
        if not self._inside(*s) or not self.passable[s]:
            raise RouteError("start_blocked", f"start cell {s} is not passable (obstacle within the robot's radius)")
        if g is not None and (not self._inside(*g) or not self.passable[g]):
            raise RouteError("goal_blocked", f"goal cell {g} is not passable")

    def search(self, start_xy, goal_xy, greedy: bool = False) -> Route:
        """A* (or greedy best-first) from start to goal [m]; RouteError when there is none."""
        s, g = self.cell(*start_xy), self.cell(*goal_xy)
        self._check_ends(s, g)
        res = self.grid.resolution

        def h(p):
            return res * math.hypot(p[0] - g[0], p[1] - g[1])

        dist = {s: 0.0}
        prev: dict = {s: None}
        heap = [(h(s), 0.0, s)]
        done = set()
        while heap:
            _, d, p = heapq.heappop(heap)
            if p in done:
                continue
            done.add(p)
            if p == g:
                return self._route(prev, g, d, len(done))
            for rr, cc, step in self._steps(p[0], p[1], self.passable):
                q = (rr, cc)
                nd = d + step * self.mult[rr, cc]
                if q in done or (not greedy and nd >= dist.get(q, math.inf)) or (greedy and q in prev):
                    continue
                dist[q] = nd
                prev[q] = p
                heapq.heappush(heap, ((h(q) if greedy else nd + h(q)), nd, q))
        raise RouteError("no_path", f"no passable route from cell {s} to cell {g}")

    def to_unexplored(self, pose, front: float = 0.15, greedy: bool = True) -> Route:
        """The report's two-stage search to the nearest reachable unexplored space from pose (x, y, theta)."""
        x, y, th = pose
        centre = self.cell(x, y)
        self._check_ends(centre, None)
        f = self.cell(x + front * math.cos(th), y + front * math.sin(th))
        first = f if self._inside(*f) and self.passable[f] else centre
        target = self._nearest_frontier_cell(first)
        r = self.search(self.grid.cell_center(*centre), self.grid.cell_center(*target), greedy=greedy)
        return r

    def _nearest_frontier_cell(self, s: tuple[int, int]) -> tuple[int, int]:
        """Uniform-cost search from s to the first passable cell with an unexplored neighbour."""
        dist = {s: 0.0}
        heap = [(0.0, s)]
        done = set()
        while heap:
            d, p = heapq.heappop(heap)
            if p in done:
                continue
            done.add(p)
            r, c = p
            for dr, dc in _NEIGHBOURS:
                rr, cc = r + dr, c + dc
                if not self._inside(rr, cc) or self.unknown[rr, cc]:
                    return p
            for rr, cc, step in self._steps(r, c, self.passable):
                nd = d + step * self.mult[rr, cc]
                if nd < dist.get((rr, cc), math.inf):
                    dist[(rr, cc)] = nd
                    heapq.heappush(heap, (nd, (rr, cc)))
        raise RouteError("no_unexplored", "no reachable cell next to unexplored space")

    def distances_from(self, x: float, y: float, unknown_factor: float = 1.0) -> np.ndarray:
        """(rows, cols) shortest passable path lengths [m] from the cell of (x, y) to every cell (inf where none);
        steps into unexplored cells count `unknown_factor` times their length."""
        from scipy.sparse.csgraph import dijkstra

        c = self.cell(x, y)
        if not self._inside(*c) or not self.passable[c]:
            raise RouteError("start_blocked", f"cell {c} is not passable")
        rows, cols = self.grid.shape
        return dijkstra(self._graph(unknown_factor), indices=c[0] * cols + c[1]).reshape(rows, cols)

    def _graph(self, unknown_factor: float = 1.0):
        from scipy.sparse import coo_matrix

        rows, cols = self.grid.shape
        idx = np.arange(rows * cols).reshape(rows, cols)
        P = self.passable
        src, dst, w = [], [], []
        res = self.grid.resolution
        for dr, dc in _NEIGHBOURS:
            a = P[max(0, -dr): rows - max(0, dr), max(0, -dc): cols - max(0, dc)]
            b = P[max(0, dr): rows + min(0, dr) or None, max(0, dc): cols + min(0, dc) or None]
            ok = a & b
            if dr and dc:
                s1 = P[max(0, dr): rows + min(0, dr) or None, max(0, -dc): cols - max(0, dc)]
                s2 = P[max(0, -dr): rows - max(0, dr), max(0, dc): cols + min(0, dc) or None]
                ok &= s1 & s2
            ia = idx[max(0, -dr): rows - max(0, dr), max(0, -dc): cols - max(0, dc)][ok]
            ib = idx[max(0, dr): rows + min(0, dr) or None, max(0, dc): cols + min(0, dc) or None][ok]
            src.append(ia)
            dst.append(ib)
            wk = np.full(len(ia), res * (math.sqrt(2.0) if dr and dc else 1.0))
            if unknown_factor != 1.0:
                wk = np.where(self.unknown.ravel()[ib] | self.unknown.ravel()[ia], wk * unknown_factor, wk)
            w.append(wk)
        return coo_matrix((np.concatenate(w), (np.concatenate(src), np.concatenate(dst))), shape=(rows * cols,) * 2).tocsr()

    def travel_costs(self, points) -> np.ndarray:
        """(N, N) shortest passable path lengths [m] between points (inf where none), scipy's Dijkstra."""
        from scipy.sparse.csgraph import dijkstra

        rows, cols = self.grid.shape
        idx = np.arange(rows * cols).reshape(rows, cols)
        P = self.passable
        G = self._graph()
        cells = [self.cell(*p) for p in np.asarray(points, dtype=np.float64).reshape(-1, 2)]
        for k, cl in enumerate(cells):
            if not self._inside(*cl) or not P[cl]:
                raise RouteError("goal_blocked", f"place {k} at cell {cl} is not passable")
        D = dijkstra(G, indices=[idx[c] for c in cells])
        return D[:, [idx[c] for c in cells]]
