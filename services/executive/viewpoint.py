"""A place from which the optimistic route's entry into unexplored space can be seen (route_viewpoint).

Proximity exploration can only face what is in line of sight. Beside a wall, a doorway in that wall is hidden by its
near jamb, so a round there has nothing to face toward the way on, and the planner cannot extend a path there (the
MAM predicts ~0 for views never taken). `choose_viewpoint` picks the nearest known-free place, clear of walls, from
which the entry and a little either side of it are in line of sight: the navigator plans there (under the feature
constraint, as any plan), then faces the entry from there. Pure: a GridView and plain values in, a point out.
"""

from __future__ import annotations

import math

import numpy as np

from executive.gridview import FREE, GridView


def choose_viewpoint(grid: GridView, here: tuple[float, float], entry: tuple[float, float], reach: float,
                     clearance: float, near: float = 0.6, spread: float = 0.15, step: float = 0.1,
                     ) -> tuple[float, float] | None:
    """The nearest place to `here` (straight line) on a `step` lattice round `entry`, `near` .. `reach` [m] from it,
    on a known-free cell at least `clearance` [m] from every occupied cell, from which no occupied cell hides `entry`
    or the two points `spread` [m] either side of it (across the line of sight: the opening, not its edge; unexplored
    cells do not hide, the entry lies where the known ends); None when there is none."""
    if not (reach > near >= 0.0 and step > 0.0):
        raise ValueError(f"need reach > near >= 0 and step > 0, got reach={reach!r} near={near!r} step={step!r}")
    ex, ey = entry
    k = int(math.ceil(reach / step))
    offs = np.arange(-k, k + 1) * step
    gx, gy = np.meshgrid(ex + offs, ey + offs)
    gx, gy = gx.ravel(), gy.ravel()
    d = np.hypot(gx - ex, gy - ey)
    keep = (d >= near) & (d <= reach) & (grid.state_at(gx, gy) == FREE)
    gx, gy = gx[keep], gy[keep]
    order = np.argsort(np.hypot(gx - here[0], gy - here[1]), kind="stable")
    for i in order:
        c = (float(gx[i]), float(gy[i]))
        if grid.clearance(c[0], c[1], within=clearance + grid.resolution) < clearance:
            continue
        ux, uy = ex - c[0], ey - c[1]
        n = math.hypot(ux, uy)
        side = (-uy / n * spread, ux / n * spread)
        ends = (entry, (ex + side[0], ey + side[1]), (ex - side[0], ey - side[1]))
        if all(grid.line_of_sight(c, e, through_unknown=True) for e in ends):
            return c
    return None
