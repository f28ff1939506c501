"""The optimistic route to a goal: cost-to-go over free and unexplored cells (the assumption of navigation in
unknown space, as navfn / explore_lite make it), walls grown by the robot's radius.

`route_field(grid, radius, goal)` runs one Dijkstra from the goal over the 8-connected passable cells (the disc of
`radius` clear of occupied cells; unexplored cells passable, a step touching one weighs UNKNOWN_FACTOR times its
length: a wall not seen yet is probably there). A goal outside the grid, or on a cell that is not passable, is
reached from the grid's edge (or the cells round the goal) at UNKNOWN_FACTOR times the straight line from there.

`RouteField.info(x, y)` tells, for one place, the cost-to-go [m] and where the route from there first enters
unexplored space (the cell the next plan can only extend to once the robot has looked there): the navigator judges
progress by the first and aims its exploring turns at the second. Pure: plain arrays in, plain values out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner import gridsearch
from planner.grid import PlanningGrid

# A step through unexplored space counts this many times its length: a short cut through the unknown is worth a
# look only when it is much shorter.
UNKNOWN_FACTOR = 3.0
_SNAP_CELLS = 4  # a place whose own cell is not passable (within the radius of a wall) uses the best cell this near


@dataclass(frozen=True)
class RouteInfo:
    """distance: optimistic cost-to-go [m] from the place to the goal (inf: no route). entry: the first unexplored
    cell centre along that route (None: the route stays in explored space, or there is none). entry_distance: the
    cost-to-go there [m] (the route's remaining cost beyond it)."""

    distance: float
    entry: tuple[float, float] | None = None
    entry_distance: float = math.inf


class RouteField:
    """The cost-to-go of every cell of one grid toward one goal (see the module)."""

    def __init__(self, grid: PlanningGrid, togo: np.ndarray, unknown: np.ndarray):
        self.grid, self.togo, self.unknown = grid, togo, unknown

    def _cell(self, x: float, y: float) -> tuple[int, int] | None:
        """The passable cell with a route nearest (x, y) within _SNAP_CELLS: its own when it has one."""
        rows, cols = self.togo.shape
        r0, c0 = (int(v) for v in self.grid.cell_of(x, y))
        if 0 <= r0 < rows and 0 <= c0 < cols and math.isfinite(self.togo[r0, c0]):
            return r0, c0
        best, key = None, math.inf
        res = self.grid.resolution
        for r in range(max(0, r0 - _SNAP_CELLS), min(rows, r0 + _SNAP_CELLS + 1)):
            for c in range(max(0, c0 - _SNAP_CELLS), min(cols, c0 + _SNAP_CELLS + 1)):
                t = self.togo[r, c]
                if math.isfinite(t):
                    k = t + res * math.hypot(r - r0, c - c0)
                    if k < key:
                        best, key = (r, c), k
        return best

    def _distance(self, x: float, y: float, cell: tuple[int, int] | None) -> float:
        if cell is None:
            return math.inf
        r, c = cell
        r0, c0 = (int(v) for v in self.grid.cell_of(x, y))
        return float(self.togo[r, c] + self.grid.resolution * math.hypot(r - r0, c - c0))

    def distance(self, x: float, y: float) -> float:
        return self._distance(x, y, self._cell(x, y))

    def info(self, x: float, y: float) -> RouteInfo:
        cell = self._cell(x, y)
        if cell is None:
            return RouteInfo(math.inf)
        d = self._distance(x, y, cell)
        rows, cols = self.togo.shape
        r, c = cell
        for _ in range(rows * cols):
            if self.unknown[r, c]:
                ex, ey = self.grid.cell_center(r, c)
                return RouteInfo(d, (float(ex), float(ey)), float(self.togo[r, c]))
            t = self.togo[r, c]
            if t <= 0.0:
                break
            nxt, best = None, t
            for dr, dc in gridsearch._NEIGHBOURS:
                rr, cc = r + dr, c + dc
                if 0 <= rr < rows and 0 <= cc < cols and self.togo[rr, cc] < best:
                    nxt, best = (rr, cc), self.togo[rr, cc]
            if nxt is None:
                break
            r, c = nxt
        return RouteInfo(d)


def route_field(grid: PlanningGrid, radius: float, goal: tuple[float, float],
                unknown_factor: float = UNKNOWN_FACTOR) -> RouteField | None:
    """The field toward `goal` (x, y); None when no passable cell can take the goal's cost (nothing passable)."""
    from scipy.sparse import coo_matrix, vstack
    from scipy.sparse import hstack as sp_hstack
    from scipy.sparse.csgraph import dijkstra

    gs = gridsearch.GridSearch(grid, radius, 0.0, through_unknown=True)
    rows, cols = grid.shape
    n = rows * cols
    # a virtual source: the goal's cell when it lies in the grid, else every passable cell on the grid's edge at
    # the cost of a straight line through unexplored space from it to the goal (outside the grid nothing is known)
    gr, gc = (int(v) for v in grid.cell_of(goal[0], goal[1]))
    if 0 <= gr < rows and 0 <= gc < cols and gs.passable[gr, gc]:
        seeds, cost0 = np.array([gr * cols + gc]), np.zeros(1)
    else:
        edge = np.zeros((rows, cols), bool)
        edge[0, :] = edge[-1, :] = edge[:, 0] = edge[:, -1] = True
        if 0 <= gr < rows and 0 <= gc < cols:  # a goal cell within the robot's radius of a wall: the cells round it
            edge[max(0, gr - 4):gr + 5, max(0, gc - 4):gc + 5] = True
        seeds = np.flatnonzero((edge & gs.passable).ravel())
        if seeds.size == 0:
            return None
        r, c = np.divmod(seeds, cols)
        xc, yc = grid.cell_center(r, c)
        cost0 = unknown_factor * np.hypot(xc - goal[0], yc - goal[1])
    G = gs._graph(unknown_factor)
    src = coo_matrix((cost0 + 1e-9, (np.zeros(seeds.size, np.int64), seeds)), shape=(1, n + 1))
    G = vstack([sp_hstack([G, coo_matrix((n, 1))]), src]).tocsr()
    togo = dijkstra(G, indices=n)[:n].reshape(rows, cols)
    return RouteField(grid, togo, gs.unknown)
