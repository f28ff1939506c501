"""Benchmark of the feature-constrained RRT*: time to first solution, path length, violations.

Run: `make bench-planner` (PYTHONPATH=services:proto/python python -m planner.bench [--budget 1.0]
[--solvable-budget 30] [--snapshots 3] [--goals 2] [--maps snapshots|true-world]).

Maps (default `--maps snapshots`): the map and map-point snapshots saved along simulated runs
(`planner.snapshots`, `make planner-snapshots`): MCAP recordings of `robot/map/grid`, `robot/vslam/map_points`
and `robot/vslam/pose` from lockstep scenario trials of the whole stack in paper_env1 and paper_env2 (one
constrained and one naive trial each; the naive robot gets further), committed in services/planner/snapshots/.
Each recording is replayed through the planner's own stores and `--snapshots` instants (evenly spread over
the recording) are taken: the grid, the map points and the robot's VSLAM pose at that instant, in `map`.
`--maps true-world` is the older synthetic set (the world's true geometry rasterised, `mam.synthetic`
points on the textured faces).

Queries per snapshot: start at the robot's VSLAM pose (if it predicts fewer than lambda map points, the heading
with the most at the same place, 10 degree steps: the robot turns to look around; none -> skipped and counted);
goals: the trial's own goal (in `map`; the paper's goal is in unexplored space at first, so such queries are
mostly not solvable) and `--goals` cells drawn (seeded) from the snapshot's explored free space, 1 to 5 m away
and reachable on the grid, any final heading. Each query runs the constrained planner (the node's settings,
lambda, `--budget` s), the naive one (same planner, constraint off, same budget), and an independent
constrained run with another seed, stopped at its first exact solution, of at most `--solvable-budget` s: the
query is solvable when that run reaches the goal (certified) or, if the first solution fails certification,
when a full-length rerun does. Figures over the solvable queries: time to the first exact solution (median,
p95; a query whose budget ends without one counts as the budget), the path length after the budget over the
denominator (the shortest collision-free path known for the same footprint on the same grid through explored
space: the shortest of grid A* shortened over points every 5 cm along it by line-of-sight tests at 1 cm with
the exact footprint test (`denominator`), the naive planner's path and the constrained one; an upper bound of
the true shortest, so ratios are slightly flattering), the same for
the naive planner, and violations: poses of the returned constrained paths that the independent re-check
(`planner.recheck`, 1 cm and 1 degree, the MAM library's exact kernel) finds below lambda, in collision or
in unexplored space. Prints a table, then as its very last line one JSON object.
"""

from __future__ import annotations

import argparse
import dataclasses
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


def denominator(grid: PlanningGrid, radius: float, start, goal, tolerance: float = 0.15, spacing: float = 0.05) -> float:
    """Shortest collision-free path length [m] on the grid for the disc through explored space, as well as this
    finds it: grid A* (8-connected, through explored cells), then the shortest polyline over points every
    `spacing` along it whose straight parts pass the footprint and unexplored-space tests of the planner's
    states every 1 cm (dynamic programming over all visible pairs), ending at the first of those points within
    `tolerance` of the goal (as the planner's paths may: the goal region)."""
    gs = GridSearch(grid, radius, cost_weight=0.0)
    r = gs.search(start, goal)
    pts = np.vstack([start, r.points[1:-1], goal])
    occ = DiscClearance(grid.occupied, grid.resolution, grid.origin, radius, False)
    unk = DiscClearance(grid.unknown, grid.resolution, grid.origin, 0.0, True)
    samples = [pts[0]]
    for p0, p1 in zip(pts[:-1], pts[1:], strict=True):
        n = max(1, int(math.ceil(math.dist(p0, p1) / spacing)))
        samples.extend(p0 + (p1 - p0) * (k / n) for k in range(1, n + 1))
    S = np.array(samples)
    inside = np.flatnonzero(np.hypot(*(S - np.asarray(goal)).T) <= tolerance)
    S = S[: int(inside[0]) + 1] if len(inside) else S

    def visible(a, b) -> bool:
        n = max(2, int(math.ceil(math.dist(a, b) / 0.01)) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        q = np.ascontiguousarray(np.column_stack([a + (b - a) * t, np.zeros(n)]))
        return occ.all_clear(q) and unk.all_clear(q)

    best = np.full(len(S), math.inf)
    best[0] = 0.0
    for j in range(1, len(S)):
        for i in range(j):
            d = best[i] + math.dist(S[i], S[j])
            if d < best[j] and (i == j - 1 or visible(S[i], S[j])):
                best[j] = d
    return float(best[-1])


def node_config() -> tuple[RrtConfig, mam.MamConfig, float]:
    """The planner node's default RRT* and MAM settings (planner.node.PlannerSettings) and the disc radius."""
    from planner.node import PlannerSettings

    s = PlannerSettings()
    robot = load_robot()
    return s.rrt_config(), s.mam_config(), robot.footprint.radius + robot.footprint.clearance


def run_query(grid, model, radius, cfg, start, goal, lam, budget, seed, tol_theta=0.5):
    """One planner run; the PlanResult or the PlanFailure."""
    ch = StateChecker(grid, ValidityConfig(radius, 0.0, True, lam), model, search_margin=search_margin_for(cfg))
    q = PlanQuery(start, goal, 0.15, tol_theta, budget, 0, seed, True)
    try:
        return FeatureRrtStar(ch, cfg).plan(q)
    except PlanFailure as e:
        return e


def reached(r) -> bool:
    return not isinstance(r, PlanFailure) and r.reaches_goal


def best_heading(model, x: float, y: float, theta: float, lam: int) -> tuple[float, int, bool]:
    """theta if it predicts >= lam map points, else the heading (10 degree steps) that predicts the most."""
    m0 = int(model.predict(np.array([[x, y, theta]]))[0])
    if m0 >= lam:
        return theta, m0, False
    cands = np.array([[x, y, theta + d] for d in np.radians(np.arange(10, 360, 10))])
    m = model.predict(cands)
    k = int(np.argmax(m))
    return math.remainder(float(cands[k][2]), 2 * math.pi), int(m[k]), True


def snapshot_goals(grid: PlanningGrid, radius: float, start, n: int, rng, model=None, lam: int = 0
                   ) -> list[tuple[float, float]]:
    """n cells of explored free space 1 to 5 m from start that grid search reaches from it and where some
    heading (15 degree steps) predicts at least lam map points (seeded draw)."""
    gs = GridSearch(grid, radius, cost_weight=0.0)
    ch = StateChecker(grid, ValidityConfig(radius, 0.0, True, 0))
    rows, cols = np.nonzero(gs.passable & ~grid.unknown)
    xs, ys = grid.cell_center(rows, cols)
    d = np.hypot(xs - start[0], ys - start[1])
    cand = np.flatnonzero((d >= 1.0) & (d <= 5.0))
    rng.shuffle(cand)
    out = []
    for k in cand[: 50 * max(n, 1)]:
        p = (float(xs[k]), float(ys[k]))
        if not ch.grid_valid(np.array([[p[0], p[1], 0.0]]))[0]:
            continue
        if model is not None and lam > 0:
            hs = np.radians(np.arange(0, 360, 15))
            if model.predict(np.column_stack([np.full(len(hs), p[0]), np.full(len(hs), p[1]), hs])).max() < lam:
                continue
        try:
            gs.search(start[:2], p)
        except Exception:  # noqa: BLE001 - RouteError: not reachable on the grid
            continue
        out.append(p)
        if len(out) == n:
            break
    return out


def snapshot_queries(a, cfg, mcfg, radius, camera):
    """(world, label, grid, model, start, goal, tol_theta) for every query of the snapshot recordings."""
    from planner import snapshots

    files = sorted(snapshots.DIR.glob("*.mcap"))
    if not files:
        raise SystemExit(f"no snapshots in {snapshots.DIR}: run `make planner-snapshots`")
    skipped: list[str] = []
    for f in files:
        meta = snapshots.metadata(f)[snapshots.META]
        if meta["world"] not in a.worlds.split(","):
            continue
        snaps = snapshots.load(f, every=1.0)
        if not snaps:
            skipped.append(f"{f.name}: no snapshot")
            continue
        picks = np.unique(np.linspace(0, len(snaps) - 1, a.snapshots).round().astype(int))
        for k in picks:
            sn = snaps[int(k)]
            tag = f"{f.stem}@{sn.t:.0f}s"
            if sn.points_map_id != sn.source_map_id:
                skipped.append(f"{tag}: map points of {sn.points_map_id}, grid of {sn.source_map_id}")
                continue
            model = mam.MapPointAssociationModel(sn.points, camera, mcfg)
            x, y, th = sn.pose
            th, m, turned = best_heading(model, x, y, th, a.lam)
            if m < a.lam:
                skipped.append(f"{tag}: start predicts at most {m} < lambda map points at any heading")
                continue
            start = (float(x), float(y), float(th))
            ch = StateChecker(sn.grid, ValidityConfig(radius, 0.0, True, 0))
            if not ch.grid_valid(np.array([start]))[0]:
                skipped.append(f"{tag}: start in occupied or unexplored space")
                continue
            free = meta.get("goal_heading_free") == "True"
            gm = sn.goal_map
            goals = [("goal", (float(gm[0]), float(gm[1]), float(gm[2])), math.pi if free else 0.5)]
            rng = np.random.default_rng([a.seed, int(sn.t * 10), len(f.stem)])
            for i, p in enumerate(snapshot_goals(sn.grid, radius, start, a.goals, rng, model, a.lam)):
                goals.append((f"free{i}", (p[0], p[1], 0.0), math.pi))
            for gname, goal, tol in goals:
                yield meta["world"], f"{tag}{'*' if turned else ''}:{gname}", sn.grid, model, start, goal, tol
    for s in skipped:
        print(f"skipped {s}", flush=True)


def true_world_queries(a, cfg, mcfg, radius, camera):
    from replay.route import shortest_route

    for wname in a.worlds.split(","):
        grid, points, world = world_maps(wname, a.points, a.seed)
        _, poly = shortest_route(world, radius + 0.2)  # starts well inside free space
        model = mam.MapPointAssociationModel(points, camera, mcfg)
        goal = world.goal("goal")
        gth = goal[2] if goal[2] is not None else 0.0
        seg = np.diff(poly, axis=0)
        cum = np.concatenate([[0.0], np.cumsum(np.hypot(*seg.T))])
        for k in range(a.snapshots):
            s = cum[-1] * k / a.snapshots
            i = min(int(np.searchsorted(cum, s, side="right")) - 1, len(seg) - 1)
            f = (s - cum[i]) / max(cum[i + 1] - cum[i], 1e-12)
            sx, sy = poly[i] + f * seg[i]
            sth = math.atan2(seg[i][1], seg[i][0]) if k else world.start[2]
            if k == 0:
                sx, sy = world.start[:2]
            sth, m, _ = best_heading(model, float(sx), float(sy), sth, a.lam)
            if m < a.lam:
                print(f"skipped {wname} ({sx:.2f},{sy:.2f}): start below lambda", flush=True)
                continue
            yield wname, f"route{k}", grid, model, (float(sx), float(sy), sth), (goal[0], goal[1], gth), 0.5


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", default=",".join(WORLDS))
    ap.add_argument("--maps", choices=("snapshots", "true-world"), default="snapshots")
    ap.add_argument("--snapshots", type=int, default=3, help="snapshots per recording (true-world: starts per world)")
    ap.add_argument("--goals", type=int, default=2, help="goals in explored free space per snapshot, beside the trial's")
    ap.add_argument("--points", type=int, default=12000, help="true-world: synthetic map points per world")
    ap.add_argument("--lambda", dest="lam", type=int, default=60)
    ap.add_argument("--budget", type=float, default=1.0, help="planner budget per query [s]")
    ap.add_argument("--solvable-budget", type=float, default=30.0, help="the independent run that decides solvability [s]")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    cfg, mcfg, radius = node_config()
    camera = mam.camera_from_robot_yaml(DEFAULT_ROBOT_YAML)
    ind_cfg = dataclasses.replace(cfg, stop_at_first=True, simplify_time=0.0)
    rows = []
    print(f"{'world':<11} {'query':<28} {'solv':>4} {'ind [s]':>7} {'first [s]':>9} {'len':>6} {'naive':>6} {'denom':>6} "
          f"{'ratio':>6} {'naive r':>7} {'viol':>4} {'nv viol':>7} code", flush=True)
    gen = snapshot_queries if a.maps == "snapshots" else true_world_queries
    for wname, label, grid, model, start, goal, tol in gen(a, cfg, mcfg, radius, camera):
        mam_fn = model.predict

        def run(lam, budget, seed, c=cfg, _g=grid, _m=model, _s=start, _goal=goal, _t=tol):
            return run_query(_g, _m, radius, c, _s, _goal, lam, budget, seed, _t)

        con = run(a.lam, a.budget, a.seed + 1)
        naive = run(0, a.budget, a.seed + 1)
        t_ind = time.perf_counter()
        ind = run(a.lam, a.solvable_budget, a.seed + 1000, ind_cfg)
        if not reached(ind) and not isinstance(ind, PlanFailure) and ind.exact:
            ind = run(a.lam, a.solvable_budget, a.seed + 1000)  # the first solution failed certification
        t_ind = time.perf_counter() - t_ind
        solvable = reached(ind)
        rec = {"world": wname, "query": label, "start": start, "goal": goal, "solvable": solvable}
        try:
            denom = denominator(grid, radius, np.array(start[:2]), np.array(goal[:2]), 0.15)
        except Exception:  # noqa: BLE001 - RouteError: the goal is not in explored free space
            denom = math.nan
        grid_denom = denom
        for other in (naive, con):  # collision-free paths for the same footprint on the same grid too
            if reached(other):
                denom = other.length if not math.isfinite(denom) else min(denom, other.length)
        ok = not isinstance(con, PlanFailure)
        rec.update(denominator=denom, grid_denominator=grid_denom, code=con.code.name)
        if ok:
            rec["first"] = con.first_solution_time if con.first_solution_time >= 0 else math.inf
            rec["length"] = con.length if con.reaches_goal else math.nan
            viol = recheck(con.states, grid, radius, a.lam, mam_fn)
            rec["violations"] = len(viol)
            rec["violation_examples"] = viol[:3]
            rec["cut"] = con.certified_cut
            rec["mam_evaluated"] = con.stats.get("mam_evaluated", 0)
        else:
            rec.update(first=math.inf, length=math.nan, violations=0, cut=False)
        rec["naive_length"] = naive.length if reached(naive) else math.nan
        rec["naive_violations"] = len(recheck(naive.states, grid, radius, a.lam, mam_fn)) if reached(naive) else 0
        rows.append(rec)
        print(f"{wname:<11} {label:<28} {'yes' if solvable else 'no':>4} {t_ind:>7.2f} {rec['first']:>9.3f} "
              f"{rec['length']:>6.2f} {rec['naive_length']:>6.2f} {denom:>6.2f} {rec['length'] / denom:>6.3f} "
              f"{rec['naive_length'] / denom:>7.3f} {rec['violations']:>4} {rec['naive_violations']:>7} {rec['code']}",
              flush=True)
        for v in rec.get("violation_examples", []):
            print(f"    violation: {v}", flush=True)
    solv = [r for r in rows if r["solvable"]]
    firsts = sorted(min(r["first"], a.budget) if math.isfinite(r["first"]) else a.budget for r in solv)

    def pct(v, p):
        if not v:
            return None
        return round(float(np.percentile(v, p)), 4)

    ratios = [r["length"] / r["denominator"] for r in solv if math.isfinite(r["length"]) and math.isfinite(r["denominator"])]
    nratios = [r["naive_length"] / r["denominator"] for r in solv
               if math.isfinite(r["naive_length"]) and math.isfinite(r["denominator"])]
    out = {
        "first_solution_s_median": pct(firsts, 50),
        "first_solution_s_p95": pct(firsts, 95),
        "found_within_budget": (round(sum(1 for r in solv if math.isfinite(r["first"]) and r["first"] <= a.budget)
                                      / len(solv), 3)) if solv else None,
        "length_ratio": round(statistics.median(ratios), 4) if ratios else None,
        "length_ratio_naive": round(statistics.median(nratios), 4) if nratios else None,
        "violations": int(sum(r["violations"] for r in rows)),
        "naive_paths_violating_lambda": int(sum(1 for r in rows if r["naive_violations"] > 0)),
        "certification_cuts": int(sum(1 for r in rows if r.get("cut"))),
        "queries": len(rows), "solvable": len(solv), "lambda": a.lam, "budget_s": a.budget,
        "solvable_budget_s": a.solvable_budget, "radius_m": round(radius, 4),
        "check_step_m": cfg.check_step, "check_angle_step_deg": round(math.degrees(cfg.check_angle_step), 3),
        "certify_step_m": cfg.certify_step, "certify_angle_step_deg": round(math.degrees(cfg.certify_angle_step), 3),
        "recheck": "1 cm / 1 deg, exact MAM kernel",
        "maps": ("MCAP snapshots of robot/map/grid + robot/vslam/map_points along scenario trials"
                 if a.maps == "snapshots" else "true world grid + mam.synthetic points on textured faces"),
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
