"""The planner service's pure core: the three queries on the maps it holds, with typed failures.

`PlannerCore` keeps the MAM model and the validity checker built for the current map versions (rebuilt
when either changes: the checker's cache belongs to one version) and answers:
- `plan(query, lam, planner_name)`: "rrtstar_feature" (the constraint, lambda from the request or the
  default), "rrtstar" (the naive baseline: the same planner, constraint off), "astar" (grid A* turned
  into the same motion: straight parts between cells, turns in place);
- `route(start, goal, to_unknown, greedy)`: grid search on the cost layer;
- `tsp(points or matrix, start, closed, solver, use_grid)`: the visiting order, travel cost = grid path length.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

import mam
from planner import gridsearch, optroute, tsp
from planner.grid import CELL_FREE, CELL_OCCUPIED, CELL_UNEXPLORED, PlanningGrid
from planner.motion import Motion, PathState, path_length, path_rotation, wrap
from planner.rrtstar import (
    FeatureRrtStar,
    InvalidRequest,
    NoMap,
    NoValidPath,
    PlanCode,
    PlanFailure,
    PlanQuery,
    PlanResult,
    RrtConfig,
    search_margin_for,
)
from planner.validity import StateChecker, ValidityConfig

PLANNERS = ("rrtstar_feature", "rrtstar", "astar")
# Optimistic routes count a step through unexplored space this many times its length: a wall not seen yet is
# probably there, so a short cut through the unknown is worth a look only when it is much shorter.
UNKNOWN_FACTOR = optroute.UNKNOWN_FACTOR


@dataclass(frozen=True)
class CoreConfig:
    """occupied_radius [m] = footprint radius + clearance; lambda_default: the paper's 60."""

    occupied_radius: float
    lambda_default: int = 60
    unknown_blocked: bool = True
    unknown_radius: float = 0.0
    rrt: RrtConfig = RrtConfig()
    mam: mam.MamConfig = mam.MamConfig()
    cache: bool = False
    cost_weight: float = 1.0
    workspace: tuple[float, float, float, float] | None = None
    optimistic: bool = True  # goal in unexplored space and no way nearer it: toward the place nearest it optimistically
    report_route: bool = True  # a plan short of the goal reports the optimistic route (PlannerCore.plan)
    # walls are grown by this much [m] for the optimistic route (None: occupied_radius); the route only picks
    # the way, every state of a path keeps occupied_radius. In a paper_env2 run with the executive's route_first the
    # doorway (0.9 m) closed on the route field as the jambs' cells were seen, and the subgoal went back west to an
    # unexplored corner by the start, 5 m away, and back again. 0.163 (the footprint's radius) measured with
    # route_first and the rest: no success either way (issue 12), so the default stays.
    route_radius: float | None = None


class PlannerCore:
    def __init__(self, config: CoreConfig, camera: mam.CameraModel):
        self.config = config
        self.camera = camera
        self._model_key = None
        self._model = None
        self._checker_key = None
        self._checker: StateChecker | None = None
        self._field_key = None  # the optimistic route field of the request being answered
        self._field_cache: optroute.RouteField | None = None

    # ---- maps -----------------------------------------------------------------------------------
    def _model_for(self, points: mam.MapPointSet, points_key, grid: PlanningGrid):
        occl = self.config.mam.occlusion
        key = (points_key, grid.version if occl else None)
        if key != self._model_key:
            self._model = mam.MapPointAssociationModel(points, self.camera, self.config.mam,
                                                       grid.mam_grid() if occl else None)
            self._model_key = key
        return self._model

    def checker(self, grid: PlanningGrid, points: mam.MapPointSet | None, points_key, lam: int,
                unknown_radius: float | None = None) -> StateChecker:
        unknown_radius = self.config.unknown_radius if unknown_radius is None else unknown_radius
        key = (grid.map_id, grid.version, points_key, lam, unknown_radius)
        if key != self._checker_key:
            model = self._model_for(points, points_key, grid) if points is not None else None
            vc = ValidityConfig(self.config.occupied_radius, unknown_radius, self.config.unknown_blocked, lam)
            self._checker = StateChecker(grid, vc, model, cache=self.config.cache,
                                         search_margin=search_margin_for(self.config.rrt))
            self._checker_key = key
        return self._checker

    # ---- plan -----------------------------------------------------------------------------------
    def plan(self, q: PlanQuery, grid: PlanningGrid | None, points: mam.MapPointSet | None, points_key,
             lam: int | None = None, planner: str = "") -> PlanResult:
        """The path (OK or PARTIAL) or a PlanFailure raised. A path that does not reach the goal, and a NoValidPath,
        carry the optimistic route from the start (`route_start`) and, a path, from its last state (`route_end`), and
        the route distance of each of q.route_places (`route_places`):
        the cost-to-go along routes through free and unexplored space and where they enter the unexplored
        (planner.optroute), for the executive's progress test and exploring turns."""
        self._field_key = self._field_cache = None
        try:
            res = self._plan(q, grid, points, points_key, lam, planner)
        except NoValidPath as e:
            if grid is not None and self.config.report_route:
                field = self._field(grid, q)
                if field is not None:
                    e.route_start = field.info(q.start[0], q.start[1])
                    e.route_places = tuple(field.distance(x, y) for x, y in q.route_places)
            raise
        if not res.reaches_goal and self.config.report_route and res.states:
            field = self._field(grid, q)
            if field is not None:
                last = res.states[-1]
                res.route_start = field.info(q.start[0], q.start[1])
                res.route_end = field.info(last.x, last.y)
                res.route_places = tuple(field.distance(x, y) for x, y in q.route_places)
        self._field_key = self._field_cache = None
        return res

    def _plan(self, q: PlanQuery, grid: PlanningGrid | None, points: mam.MapPointSet | None, points_key,
              lam: int | None = None, planner: str = "") -> PlanResult:
        planner = planner or "rrtstar_feature"
        if planner not in PLANNERS:
            raise InvalidRequest(f"unknown planner {planner!r} ({', '.join(PLANNERS)})")
        if grid is None:
            raise NoMap("no grid received yet")
        lam = self.config.lambda_default if lam is None else int(lam)
        if planner in ("rrtstar", "astar"):
            lam = 0
        if lam > 0 and (points is None or len(points) == 0):
            raise NoMap("the feature constraint needs map points and none were received")
        pts = points if points is not None and len(points) else None
        ch = self.checker(grid, pts, points_key, lam)
        if ch.config.unknown_blocked and ch.config.unknown_radius > 0 and not ch.unknown_clear(np.array([q.start]))[0]:
            # the robot stands within unknown_radius of unexplored space (its own cell explored): it must be able to
            # leave, so this request keeps only the centre out of unexplored cells (the rule of unknown_radius 0)
            ch = self.checker(grid, pts, points_key, lam, 0.0)
        rrt = FeatureRrtStar(ch, self.config.rrt, self.config.workspace)
        if planner == "astar":
            return self._plan_astar(rrt, q)
        # a goal not in valid space but with valid positions within its tolerance is planned to them (not optimistic)
        optimistic = (self.config.optimistic and q.allow_partial and not ch.grid_valid(np.array([q.goal], np.float64))[0]
                      and not rrt.goal_region_valid(q))
        sub = self._subgoal(grid, q) if optimistic and q.prefer_optimistic else None
        if sub is None:
            try:
                return rrt.plan(q)
            except NoValidPath:
                # nothing valid leads nearer the goal in straight line (a goal behind a wall: the dead end below it)
                if not optimistic:
                    raise
                sub = self._subgoal(grid, q)
                if sub is None:
                    raise
        res = rrt.plan(replace(q, goal=sub, tolerance_theta=math.pi, allow_partial=True))
        last = res.states[-1]
        dist = math.hypot(last.x - q.goal[0], last.y - q.goal[1])
        res.code, res.reaches_goal, res.distance_to_goal = PlanCode.PARTIAL, False, dist
        why = "asked for" if q.prefer_optimistic else "and nothing valid leads nearer it in straight line"
        res.message = (f"goal not reached (it is not in valid space, {why}): path toward the known place nearest it along optimistic routes, ({sub[0]:.2f}, "
                       f"{sub[1]:.2f}); ends {dist:.2f} m from the goal")
        return res

    def _field(self, grid: PlanningGrid, q: PlanQuery) -> optroute.RouteField | None:
        """The optimistic route field toward q's goal on this grid (one per request: cached on the query)."""
        key = (grid.map_id, grid.version, q.goal[0], q.goal[1])
        if self._field_key != key:
            radius = self.config.occupied_radius if self.config.route_radius is None else self.config.route_radius
            self._field_cache = optroute.route_field(grid, radius, q.goal[:2], UNKNOWN_FACTOR)
            self._field_key = key
        return self._field_cache

    def _subgoal(self, grid: PlanningGrid, q: PlanQuery) -> tuple[float, float, float] | None:
        """The known, valid place reachable from the start (in known space) that is nearest to the goal along
        routes that may cross unexplored space (the optimistic assumption of navigation in unknown space); None
        when that is no nearer than the start or there is no such route. So a goal behind a wall is approached
        the way round it, not by the state nearest to it in straight line (env2's dead end below the goal)."""
        from scipy import ndimage

        field = self._field(grid, q)
        if field is None:
            return None
        togo = field.togo
        rows, cols = grid.shape
        r, c = np.mgrid[0:rows, 0:cols]
        xc, yc = grid.cell_center(r.ravel(), c.ravel())
        known = self._checker.grid_valid(np.column_stack([xc, yc, np.zeros(xc.size)]), search=True).reshape(rows, cols)
        sr, sc = (int(v) for v in grid.cell_of(q.start[0], q.start[1]))
        known[sr, sc] = True
        labels, _ = ndimage.label(known, structure=np.ones((3, 3)))
        reach = labels == labels[sr, sc]
        cost = np.where(reach, togo, np.inf)
        k = int(np.argmin(cost))
        if not np.isfinite(cost.flat[k]) or cost.flat[k] > togo[sr, sc] - 0.1:
            return None
        x, y = float(xc[k]), float(yc[k])
        if math.hypot(x - q.start[0], y - q.start[1]) < 0.1:
            return None
        return x, y, math.atan2(y - q.start[1], x - q.start[0])

    def _plan_astar(self, rrt: FeatureRrtStar, q: PlanQuery) -> PlanResult:
        """Grid A* from start to goal, as the motion the robot drives (turn, straight, ..., final turn)."""
        import time

        rrt.validate(q)
        t0 = time.perf_counter()
        gs = gridsearch.GridSearch(rrt.checker.grid, self.config.occupied_radius, self.config.cost_weight)
        target = rrt.goal_target(q)  # the goal, or the valid position within tolerance_xy nearest it
        try:
            r = gs.search(q.start[:2], target[:2])
        except gridsearch.RouteError as e:
            raise NoValidPath(str(e)) from None
        pts = r.points.copy()
        pts[0] = q.start[:2]
        pts[-1] = target[:2]
        nodes = [(q.start[0], q.start[1], q.start[2])] + [(x, y, 0.0) for x, y in pts[1:]]
        nodes[-1] = target
        states, cut = rrt._build_path(nodes, q)
        last = states[-1]
        dist = math.hypot(last.x - q.goal[0], last.y - q.goal[1])
        reaches = dist <= q.tolerance_xy and (q.goal_heading_free or abs(wrap(last.theta - q.goal[2])) <= q.tolerance_theta)
        return PlanResult(PlanCode.OK if reaches else PlanCode.PARTIAL, states, path_length(states),
                          path_rotation(states), reaches, dist, time.perf_counter() - t0, time.perf_counter() - t0,
                          r.expanded, 0, rrt.config.certify_step, rrt.config.certify_angle_step, exact=True,
                          certified_cut=cut)

    # ---- route ----------------------------------------------------------------------------------
    def route(self, grid: PlanningGrid | None, start, goal, to_unknown: bool, greedy: bool = True) -> list[PathState]:
        if grid is None:
            raise NoMap("no grid received yet")
        if not all(math.isfinite(float(v)) for v in (*start, *(goal or ()))):
            raise InvalidRequest("start and goal must be finite")
        gs = gridsearch.GridSearch(grid, self.config.occupied_radius, self.config.cost_weight)
        r = gs.to_unexplored(start) if to_unknown else gs.search(start[:2], goal[:2], greedy=greedy)
        out = [PathState(float(start[0]), float(start[1]), float(start[2]), Motion.START)]
        for (x0, y0), (x1, y1) in zip(r.points[:-1], r.points[1:], strict=True):
            out.append(PathState(float(x1), float(y1), math.atan2(y1 - y0, x1 - x0), Motion.FORWARD))
        return out

    # ---- start-up -------------------------------------------------------------------------------
    def warm_up(self) -> float:
        """Plan once in a small made-up room (a partial wall, map points on the walls, part unexplored), with
        and without the constraint, and a route: the first call of each numba kernel compiles it (about 14 s
        of CPU with an empty cache on a loaded 2-core machine, far over a client's plan timeout), so a service
        pays it at start-up, while it reports `starting`, not in its first mission. Returns the seconds taken.
        The core's cached model and checker are left as they were."""
        from mam import synthetic

        t0 = time.perf_counter()
        walls = np.array([(-0.1, -0.1, 3.1, 0.0), (-0.1, 2.0, 3.1, 2.1), (-0.1, -0.1, 0.0, 2.1),
                          (3.0, -0.1, 3.1, 2.1), (1.4, 0.0, 1.5, 1.2)])
        g = synthetic.wall_grid(0.05, walls, (-0.3, -0.3, 3.3, 2.3))
        pts = synthetic.room_map(300, np.random.default_rng(0), g, walls)
        occ = np.where(g.occupied, CELL_OCCUPIED, CELL_FREE).astype(np.uint8)
        occ[:, -8:] = np.where(occ[:, -8:] == CELL_OCCUPIED, CELL_OCCUPIED, CELL_UNEXPLORED)
        grid = PlanningGrid(occ, 0.05, g.origin, map_id="warm-up", version=1)
        saved = (self._model_key, self._model, self._checker_key, self._checker)
        try:
            for lam in (1, 0):
                q = PlanQuery(start=(0.5, 0.5, 0.0), goal=(2.2, 0.5, 0.0), time_budget=0.0, iteration_budget=200)
                try:
                    self.plan(q, grid, pts, ("warm-up", lam), lam=lam)
                except PlanFailure:
                    pass  # only the compiling matters; the made-up room may well be too hard for 200 iterations
            try:
                self.route(grid, (0.5, 0.5, 0.0), None, to_unknown=True)
            except (PlanFailure, gridsearch.RouteError):
                pass
            tsp.solve(tsp.euclidean_matrix(np.random.default_rng(0).uniform(0, 3, (5, 2))), 0, True)
        finally:
            self._model_key, self._model, self._checker_key, self._checker = saved
        return time.perf_counter() - t0

    # ---- tsp ------------------------------------------------------------------------------------
    def travel_costs(self, grid: PlanningGrid | None, points) -> np.ndarray:
        if grid is None:
            raise NoMap("no grid received yet (travel costs are grid path lengths)")
        D = gridsearch.GridSearch(grid, self.config.occupied_radius, 0.0).travel_costs(points)
        if not np.all(np.isfinite(D)):
            i, j = np.argwhere(~np.isfinite(D))[0]
            raise NoValidPath(f"place {j} cannot be reached from place {i} on the grid")
        return D


__all__ = ["PLANNERS", "CoreConfig", "PlanCode", "PlanFailure", "PlannerCore", "tsp"]
