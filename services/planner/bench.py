"""Benchmark of the feature-constrained RRT*: time to first solution, path length, violations.

Run: `make bench-planner` (PYTHONPATH=services:proto/python python -m planner.bench [--queries 4]
[--budget 1.0] [--solvable-budget 30]).

Maps. Until recorded VSLAM/mapper snapshots of simulated runs are used here, each world's map is built from
its true geometry: the grid is the simulator's true world rasterised at 0.05 m (`World.occupancy_grid`, every
other cell free), and the map points are `mam.synthetic.room_map` points on the textured wall faces and
posters only (plain-painted walls get none, as a VSLAM finds no features there), `--points` of them.
The map frame is the world frame.

Queries: from poses along the world's shortest route (`replay.route`, fractions 0, 1/q, ...) with the
heading of the route, to the world's goal; a start whose MAM is below lambda is skipped. Each query runs
the constrained planner (lambda, `--budget` s), the naive one (same planner, constraint off, same budget),
and an independent constrained run of `--solvable-budget` s with another seed: the query is solvable when
that run reaches the goal. Figures over solvable queries: time to the first exact solution (median, p95;
a query whose budget ends without one counts as the budget), the path length after the budget over the
denominator (the shortest collision-free path known for the same footprint on the same grid: the shorter of
grid A* shortened by line-of-sight tests at 1 cm with the exact footprint test, and the naive planner's path;
an upper bound of the true shortest, so ratios are slightly flattering), the same for
the naive planner, and violations: poses of the returned constrained paths that the independent re-check
(`planner.recheck`, 1 cm and 1 degree, the MAM library's exact kernel) finds below lambda or in collision.
Prints a table, then as its very last line one JSON object.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time

import numpy as np

import mam
from mam import synthetic
from planner.grid import CELL_FREE, CELL_OCCUPIED, DiscClearance, PlanningGrid
from planner.gridsearch import GridSearch
from planner.recheck import recheck
from planner.rrtstar import FeatureRrtStar, PlanFailure, PlanQuery, RrtConfig, search_margin_for
from planner.validity import StateChecker, ValidityConfig
from runtime.robot import DEFAULT_ROBOT_YAML, load_robot

WORLDS = ("paper_env1", "paper_env2")


def featureless(world, texture: str) -> bool:
    spec = world.textures.get(texture, {})
    return spec.get("kind") == "paint" or texture.startswith("paint")


def world_maps(name: str, n_points: int, seed: int, res: float = 0.05):
    """(PlanningGrid, MapPointSet, World) from a world's true geometry (see the module docstring)."""
    from replay.world import load_world

    w = load_world(name)
    occ, origin = w.occupancy_grid(res)
    grid = PlanningGrid(np.where(occ > 0, CELL_OCCUPIED, CELL_FREE).astype(np.uint8), res, origin, map_id=name, version=1)
    mgrid = mam.OccupancyGrid(occ > 0, res, origin)
    rects = []
    for wall in w.walls:
        if featureless(w, wall.texture):
            continue
        p = wall.polygon()
        rects.append((p[:, 0].min(), p[:, 1].min(), p[:, 0].max(), p[:, 1].max()))
    for ps in w.posters:
        c, s = math.cos(ps.theta), math.sin(ps.theta)
        ends = np.array([[ps.x - s * ps.width / 2, ps.y + c * ps.width / 2], [ps.x + s * ps.width / 2, ps.y - c * ps.width / 2]])
        back = np.array([ps.x - c * 0.03, ps.y - s * 0.03])
        pts = np.vstack([ends, ends + (back - [ps.x, ps.y])])
        rects.append((pts[:, 0].min(), pts[:, 1].min(), pts[:, 0].max(), pts[:, 1].max()))
    points = synthetic.room_map(n_points, np.random.default_rng(seed), mgrid, np.array(rects))
    return grid, points, w


def denominator(grid: PlanningGrid, radius: float, start, goal) -> float:
    """Shortest collision-free path length [m] on the grid for the disc: A*, then line-of-sight shortening."""
    gs = GridSearch(grid, radius, cost_weight=0.0)
    r = gs.search(start, goal)
    pts = np.vstack([start, r.points[1:-1], goal])
    dc = DiscClearance(grid.occupied, grid.resolution, grid.origin, radius)

    def visible(a, b) -> bool:
        n = max(2, int(math.ceil(math.dist(a, b) / 0.01)) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        q = a + (b - a) * t
        return bool(dc.clear(q[:, 0], q[:, 1]).all())

    out = [pts[0]]
    i = 0
    while i < len(pts) - 1:
        j = len(pts) - 1
        while j > i + 1 and not visible(pts[i], pts[j]):
            j -= 1
        out.append(pts[j])
        i = j
    return float(sum(math.dist(a, b) for a, b in zip(out, out[1:], strict=False)))


def run_query(grid, model, radius, cfg, start, goal, lam, budget, seed):
    """One planner run; the PlanResult or the PlanFailure."""
    ch = StateChecker(grid, ValidityConfig(radius, 0.0, True, lam), model, search_margin=search_margin_for(cfg))
    q = PlanQuery(start, goal, 0.15, 0.5, budget, 0, seed, True)
    try:
        return FeatureRrtStar(ch, cfg).plan(q)
    except PlanFailure as e:
        return e


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", default=",".join(WORLDS))
    ap.add_argument("--queries", type=int, default=4, help="queries per world")
    ap.add_argument("--points", type=int, default=12000, help="synthetic map points per world")
    ap.add_argument("--lambda", dest="lam", type=int, default=60)
    ap.add_argument("--budget", type=float, default=1.0, help="planner budget per query [s]")
    ap.add_argument("--solvable-budget", type=float, default=30.0, help="the independent run that decides solvability [s]")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    robot = load_robot()
    radius = robot.footprint.radius + robot.footprint.clearance
    camera = mam.camera_from_robot_yaml(DEFAULT_ROBOT_YAML)
    cfg = RrtConfig()
    rows = []
    print(f"{'world':<11} {'query':<22} {'solv':>4} {'first [s]':>9} {'len':>6} {'naive':>6} {'denom':>6} "
          f"{'ratio':>6} {'naive r':>7} {'viol':>4} {'naive viol':>10} code", flush=True)
    for wname in a.worlds.split(","):
        grid, points, world = world_maps(wname, a.points, a.seed)
        from replay.route import shortest_route

        route_len, _ = shortest_route(world, radius)
        _, poly = shortest_route(world, radius + 0.2)  # starts well inside free space
        model = mam.MapPointAssociationModel(points, camera, mam.MamConfig())
        mam_fn = model.predict
        goal = world.goal("goal")
        gth = goal[2] if goal[2] is not None else 0.0
        # starts along the shortest route
        seg = np.diff(poly, axis=0)
        cum = np.concatenate([[0.0], np.cumsum(np.hypot(*seg.T))])
        for k in range(a.queries):
            s = cum[-1] * k / a.queries
            i = min(int(np.searchsorted(cum, s, side="right")) - 1, len(seg) - 1)
            f = (s - cum[i]) / max(cum[i + 1] - cum[i], 1e-12)
            sx, sy = poly[i] + f * seg[i]
            sth = math.atan2(seg[i][1], seg[i][0]) if k else world.start[2]
            if k == 0:
                sx, sy = world.start[:2]
            # the heading with the most map points near the route's heading (a robot that got there looked around)
            cands = np.array([[sx, sy, sth + d] for d in np.radians(np.arange(-180, 180, 10))])
            sth = float(cands[int(np.argmax(mam_fn(cands)))][2])
            start = (float(sx), float(sy), math.remainder(sth, 2 * math.pi))
            label = f"({start[0]:.2f},{start[1]:.2f},{start[2]:.2f})"
            rec = {"world": wname, "start": start, "goal": (goal[0], goal[1], gth)}

            def run(lam, budget, seed, _g=grid, _m=model, _s=start, _goal=(goal[0], goal[1], gth)):
                return run_query(_g, _m, radius, cfg, _s, _goal, lam, budget, seed)

            con = run(a.lam, a.budget, a.seed + 1)
            if isinstance(con, PlanFailure) and con.code.name == "START_LOW_FEATURES":
                print(f"{wname:<11} {label:<22} skipped: {con}", flush=True)
                continue
            naive = run(0, a.budget, a.seed + 1)
            ind = run(a.lam, a.solvable_budget, a.seed + 1000)
            solvable = not isinstance(ind, PlanFailure) and ind.reaches_goal
            denom = denominator(grid, radius, np.array(start[:2]), np.array(goal[:2]))
            if not isinstance(naive, PlanFailure) and naive.reaches_goal:
                denom = min(denom, naive.length)  # the shortest collision-free path known for this grid
            ok = not isinstance(con, PlanFailure)
            rec.update(solvable=solvable, denominator=denom, world_route=route_len,
                       code=(con.code.name if ok else con.code.name))
            if ok:
                rec["first"] = con.first_solution_time if con.first_solution_time >= 0 else math.inf
                rec["length"] = con.length if con.reaches_goal else math.nan
                viol = recheck(con.states, grid, radius, a.lam, mam_fn)
                rec["violations"] = len(viol)
                rec["cut"] = con.certified_cut
            else:
                rec.update(first=math.inf, length=math.nan, violations=0, cut=False)
            n_ok = not isinstance(naive, PlanFailure) and naive.reaches_goal
            rec["naive_length"] = naive.length if n_ok else math.nan
            rec["naive_violations"] = len(recheck(naive.states, grid, radius, a.lam, mam_fn)) if n_ok else 0
            rows.append(rec)
            print(f"{wname:<11} {label:<22} {'yes' if solvable else 'no':>4} {rec['first']:>9.3f} {rec['length']:>6.2f} "
                  f"{rec['naive_length']:>6.2f} {denom:>6.2f} {rec['length'] / denom:>6.3f} {rec['naive_length'] / denom:>7.3f} "
                  f"{rec['violations']:>4} {rec['naive_violations']:>10} {rec['code']}", flush=True)
    solv = [r for r in rows if r["solvable"]]
    firsts = sorted(min(r["first"], a.budget) if math.isfinite(r["first"]) else a.budget for r in solv)

    def pct(v, p):
        if not v:
            return None
        return float(np.percentile(v, p))

    ratios = [r["length"] / r["denominator"] for r in solv if math.isfinite(r["length"])]
    nratios = [r["naive_length"] / r["denominator"] for r in rows if math.isfinite(r["naive_length"])]
    out = {
        "first_solution_s_median": pct(firsts, 50),
        "first_solution_s_p95": pct(firsts, 95),
        "found_within_budget": (sum(1 for r in solv if math.isfinite(r["first"]) and r["first"] <= a.budget) / len(solv)) if solv else None,
        "length_ratio": statistics.median(ratios) if ratios else None,
        "length_ratio_naive": statistics.median(nratios) if nratios else None,
        "violations": int(sum(r["violations"] for r in rows)),
        "naive_paths_violating_lambda": int(sum(1 for r in rows if r["naive_violations"] > 0)),
        "certification_cuts": int(sum(1 for r in rows if r.get("cut"))),
        "queries": len(rows), "solvable": len(solv), "lambda": a.lam, "budget_s": a.budget,
        "solvable_budget_s": a.solvable_budget, "points": a.points, "grid_resolution": 0.05, "radius_m": round(radius, 4),
        "check_step_m": cfg.check_step, "check_angle_step_deg": round(math.degrees(cfg.check_angle_step), 3),
        "certify_step_m": cfg.certify_step, "certify_angle_step_deg": round(math.degrees(cfg.certify_angle_step), 3),
        "recheck": "1 cm / 1 deg, exact MAM kernel", "maps": "true world grid + mam.synthetic points on textured faces",
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    t0 = time.perf_counter()
    raise SystemExit(main())
