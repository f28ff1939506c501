"""Shortest collision-free route for the robot's disc through a world's true geometry.

This is the denominator of every path ratio (docs/interfaces.md, `world route`). Method: every obstacle
footprint (thick walls; objects, concave ones by their convex hull) is inflated by the robot's radius
plus clearance as the Minkowski sum with a regular N-gon that *circumscribes* the disc, so the route
never comes closer than the radius. The exact shortest path among these convex polygons runs through
their vertices (visibility graph), found with A* expanding lazily (visibility is tested only from
expanded vertices). Pure geometry, no shapely.

Accuracy: with `n_arc` = 72 the circumscribed polygon lies at most r (1/cos(pi/72) - 1) outside the true
inflated boundary (0.2 mm for r = 0.213 m); the length over-estimates the true disc route by less than
that excess times the number of corners turned, plus the arcs' chord/tangent difference (< 0.1 % of
the arc length). `shortest_route(..., inscribed=True)` uses the inscribed N-gon instead: a lower bound.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from replay.world import World


class NoRoute(RuntimeError):
    """No collision-free route between start and goal."""


class StartOccupied(NoRoute):
    pass


class GoalOccupied(NoRoute):
    pass


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (K, 2) of points (N, 2) (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.round(np.asarray(points, float), 12))))
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def inflate_convex(poly: np.ndarray, radius: float, n_arc: int = 72, inscribed: bool = False) -> np.ndarray:
    """Minkowski sum of a convex polygon (K, 2) with a regular n_arc-gon around a disc of `radius` [m]."""
    k = np.arange(n_arc)
    ang = (k + 0.5) * 2 * math.pi / n_arc
    rr = radius if inscribed else radius / math.cos(math.pi / n_arc)
    disc = rr * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    s = (np.asarray(poly, float)[:, None, :] + disc[None, :, :]).reshape(-1, 2)
    return convex_hull(s)


class _Obstacles:
    """Convex polygons as padded half-plane arrays: inside strictly when n . x < h for all edges."""

    def __init__(self, polys: list[np.ndarray], eps: float = 1e-7):
        emax = max(len(p) for p in polys)
        N = np.zeros((len(polys), emax, 2))
        Hh = np.zeros((len(polys), emax))
        for i, p in enumerate(polys):
            d = np.roll(p, -1, axis=0) - p
            n = np.stack([d[:, 1], -d[:, 0]], axis=1)  # outward for CCW
            n /= np.linalg.norm(n, axis=1, keepdims=True)
            h = np.einsum("ij,ij->i", n, p) - eps
            N[i, : len(p)] = n
            Hh[i, : len(p)] = h
            N[i, len(p):] = n[-1]
            Hh[i, len(p):] = h[-1]
        self.N, self.H = N, Hh
        allp = np.concatenate(polys)
        self.lo = np.array([p.min(0) for p in polys]) - 1e-9
        self.hi = np.array([p.max(0) for p in polys]) + 1e-9
        del allp

    def inside(self, pts: np.ndarray) -> np.ndarray:
        """(M,) bool: point strictly inside any polygon."""
        s = np.einsum("pek,mk->mpe", self.N, pts) - self.H[None]
        return (s < 0).all(axis=2).any(axis=1)

    def visible(self, p: np.ndarray, qs: np.ndarray) -> np.ndarray:
        """(M,) bool: segment p -> q[m] misses every polygon's interior."""
        if len(qs) == 0:
            return np.zeros(0, bool)
        d = qs - p  # (M, 2)
        lo = np.minimum(qs, p)
        hi = np.maximum(qs, p)
        # only (segment, polygon) pairs whose bounding boxes overlap
        ov = ((self.lo[None, :, :] <= hi[:, None, :]) & (self.hi[None, :, :] >= lo[:, None, :])).all(2)
        mi, pi = np.nonzero(ov)
        ok = np.ones(len(qs), bool)
        if len(mi) == 0:
            return ok
        N = self.N[pi]  # (Q, E, 2)
        a = self.H[pi] - N @ p  # (Q, E)
        b = np.einsum("qek,qk->qe", N, d[mi])  # (Q, E)
        with np.errstate(divide="ignore", invalid="ignore"):
            tt = a / b
        t_in = np.where(b < 0, tt, -np.inf).max(axis=1)
        t_out = np.where(b > 0, tt, np.inf).min(axis=1)
        parallel_out = ((b == 0) & (a <= 0)).any(axis=1)
        t_in = np.maximum(t_in, 0.0)
        t_out = np.minimum(t_out, 1.0)
        hit = (t_out > t_in) & ~parallel_out
        ok[mi[hit]] = False
        return ok


def shortest_route(world: World, radius: float, start: tuple[float, float] | None = None,
                   goal: tuple[float, float] | None = None, n_arc: int = 72,
                   inscribed: bool = False, include_objects: bool = True) -> tuple[float, np.ndarray]:
    """Shortest route for a disc of `radius` [m] (footprint radius + clearance) from start to goal.

    start / goal default to the world's robot.start and goal "goal". Returns (length [m], polyline (K, 2)
    world frame). Raises StartOccupied, GoalOccupied or NoRoute.
    """
    s = np.array(start if start is not None else world.start[:2], float)[:2]
    g = np.array(goal if goal is not None else world.goal("goal")[:2], float)[:2]
    polys = world.obstacle_polygons() if include_objects else world.wall_polygons()
    infl = [inflate_convex(convex_hull(p), radius, n_arc, inscribed) for p in polys]
    obs = _Obstacles(infl)
    if obs.inside(s[None])[0]:
        raise StartOccupied(f"start ({s[0]:.3f}, {s[1]:.3f}) is within {radius:.3f} m of an obstacle")
    if obs.inside(g[None])[0]:
        raise GoalOccupied(f"goal ({g[0]:.3f}, {g[1]:.3f}) is within {radius:.3f} m of an obstacle")
    verts = np.concatenate(infl)
    xmin, ymin, xmax, ymax = world.bounds
    inb = (verts[:, 0] >= xmin) & (verts[:, 0] <= xmax) & (verts[:, 1] >= ymin) & (verts[:, 1] <= ymax)
    verts = verts[inb]
    verts = verts[~obs.inside(verts)]
    nodes = np.concatenate([s[None], g[None], verts])
    n = len(nodes)
    dist = np.full(n, np.inf)
    prev = np.full(n, -1)
    done = np.zeros(n, bool)
    dist[0] = 0.0
    hgoal = np.linalg.norm(nodes - g, axis=1)
    heap = [(hgoal[0], 0)]
    while heap:
        _, i = heapq.heappop(heap)
        if done[i]:
            continue
        done[i] = True
        if i == 1:
            break
        cand = np.nonzero(~done)[0]
        d = np.linalg.norm(nodes[cand] - nodes[i], axis=1)
        better = dist[i] + d < dist[cand] - 1e-12
        cand, d = cand[better], d[better]
        if len(cand) == 0:
            continue
        vis = obs.visible(nodes[i], nodes[cand])
        for j, dj in zip(cand[vis], d[vis], strict=True):
            nd = dist[i] + dj
            if nd < dist[j]:
                dist[j] = nd
                prev[j] = i
                heapq.heappush(heap, (nd + hgoal[j], j))
    if not np.isfinite(dist[1]):
        raise NoRoute(f"no collision-free route for radius {radius:.3f} m")
    path = [1]
    while path[-1] != 0:
        path.append(int(prev[path[-1]]))
    poly = nodes[path[::-1]]
    return float(dist[1]), poly


def robot_route_radius(robot=None) -> float:
    """Footprint radius plus clearance from the robot description [m]."""
    if robot is None:
        from runtime.robot import load_robot

        robot = load_robot()
    return float(robot.footprint.radius + robot.footprint.clearance)


def resample_polyline(poly: np.ndarray, step: float) -> np.ndarray:
    """Points every `step` metres along a polyline (K, 2), endpoints included."""
    seg = np.diff(poly, axis=0)
    L = np.linalg.norm(seg, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(L)])
    total = cum[-1]
    m = max(int(math.ceil(total / step)), 1)
    ss = np.linspace(0.0, total, m + 1)
    x = np.interp(ss, cum, poly[:, 0])
    y = np.interp(ss, cum, poly[:, 1])
    return np.stack([x, y], axis=1)


def main(argv: list[str] | None = None) -> int:
    """`python -m replay.route WORLD [--goal NAME] [--json]`: what `robotctl world route` prints."""
    import argparse
    import json

    from replay.world import load_world

    ap = argparse.ArgumentParser(description="Shortest collision-free route for the robot's disc")
    ap.add_argument("world", help="shipped world name or path")
    ap.add_argument("--goal", default="goal")
    ap.add_argument("--radius", type=float, default=None, help="default: footprint radius + clearance from robot.yaml")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    w = load_world(a.world)
    r = a.radius if a.radius is not None else robot_route_radius()
    g = w.goal(a.goal)
    try:
        length, poly = shortest_route(w, r, goal=g[:2])
        lo, _ = shortest_route(w, r, goal=g[:2], inscribed=True)
    except NoRoute as e:
        print(json.dumps({"world": w.name, "goal": a.goal, "error": type(e).__name__, "message": str(e)})
              if a.json else f"{type(e).__name__}: {e}")
        return 2
    rec = {"world": w.name, "goal": a.goal, "radius_m": round(r, 4), "length_m": round(length, 4),
           "length_lower_bound_m": round(lo, 4), "waypoints": [[round(x, 4), round(y, 4)] for x, y in poly]}
    if a.json:
        print(json.dumps(rec))
    else:
        print(f"{w.name} -> {a.goal}: {length:.3f} m (radius {r:.3f} m, lower bound {lo:.3f} m, {len(poly)} waypoints)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
