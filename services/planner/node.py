"""Planner node: answers robot/planner/plan, robot/planner/route and robot/planner/tsp.

It keeps the mapper's grid (robot/map/grid: versioned snapshots and deltas; a gap is answered by asking
robot/map/grid/snapshot) and the VSLAM's map points (robot/vslam/map_points, robot/vslam/map_points/snapshot)
and plans on the versions it holds. Every request gets a reply with a typed PlanError; bad input (NaN,
a goal outside the workspace, a start in an obstacle, no or a stale grid, map points of another map)
is an error naming the problem, counted, and the node carries on.
"""

from __future__ import annotations

import math
import time
from collections import Counter

import numpy as np
from pydantic import Field, field_validator

import mam
from planner import convert, tsp
from planner.core import PLANNERS, CoreConfig, PlannerCore
from planner.gridsearch import RouteError
from planner.mapstate import GridStore, MapPointStore, VersionGap
from planner.rrtstar import PlanCode, PlanFailure, RrtConfig
from runtime.bus import QueryError
from runtime.msgs import common, planning, slam
from runtime.msgs import map as map_pb
from runtime.node import Node
from runtime.settings import ServiceSettings


class PlannerSettings(ServiceSettings):
    service: str = "planner"
    min_map_points: int = Field(60, ge=0, description="default lambda: predicted associated map points on every state")
    time_budget: float = Field(1.0, gt=0, description="default RRT* wall-time budget per request [s]")
    unknown_blocked: bool = Field(True, description="states may not be in unexplored or frontier cells")
    unknown_radius: float | None = Field(None, ge=0, description="keep the centre this far from unexplored/frontier "
                                         "cells [m] (default: the footprint's radius: a wall not mapped yet may be there)")
    route_radius: float | None = Field(None, gt=0, description="walls grown by this much for the optimistic route "
                                       "[m] (default: footprint radius + clearance, as for paths)")
    rrt_range: float = Field(1.0, gt=0, description="longest RRT* edge [m]")
    check_step: float = Field(0.02, gt=0, description="search motion-check step [m]")
    check_angle_step_deg: float = Field(2.0, gt=0, description="search motion-check step [deg]")
    certify_step: float = Field(0.01, gt=0, description="returned paths are certified at this step [m]")
    certify_angle_step_deg: float = Field(1.0, gt=0, description="... and this turn step [deg]")
    allow_backward: bool = Field(True, description="straight parts may be driven in reverse")
    alpha_max_deg: float = Field(30.0, gt=0, lt=180, description="MAM viewing-angle limit [deg]")
    occlusion: bool = Field(False, description="MAM occlusion term through the occupied cells")
    mam_ratio_forget: bool = Field(False, description="MAM weighs points by their forgotten found/visible counts "
                                   "(MamConfig.ratio_forget, the model's default: bench-mam-validation 8.9 % "
                                   "against 11.0 %); off: the cumulative ratio. Off because paper_env1 seeds 3 and "
                                   "9 went from success to tracking_lost with it on (0 and 2 stayed successes)")
    mam_cache: bool = Field(False, description="exact MAM cache per map version")
    cost_weight: float = Field(1.0, ge=0, description="grid search: step cost multiplier 1 + w * cost / 254")
    workspace: list[float] | None = Field(None, description="[x0, y0, x1, y1] goals must lie in [m]; default the grid")
    max_grid_age: float = Field(0.0, ge=0, description="refuse plans on a grid older than this [s] (0 = off)")
    snapshot_timeout: float = Field(2.0, gt=0, description="wait this long for a snapshot reply [s]")
    approach_occupied_goal: bool = Field(True, description="a goal with no position within tolerance_xy clear of "
                                         "occupied cells is planned toward (PARTIAL, as a goal in unexplored space) "
                                         "when the request allows partial paths, not refused as GOAL_OCCUPIED")
    warm_up: bool = Field(True, description="plan once in a made-up room at start-up, while `starting`, so the "
                                            "kernels' compilation does not fall on the first mission's plan")

    def rrt_config(self) -> RrtConfig:
        """The RRT* settings of these settings (the node's, and the planner bench's)."""
        return RrtConfig(range=self.rrt_range, check_step=self.check_step,
                         check_angle_step=math.radians(self.check_angle_step_deg), certify_step=self.certify_step,
                         certify_angle_step=math.radians(self.certify_angle_step_deg),
                         allow_backward=self.allow_backward, approach_occupied_goal=self.approach_occupied_goal)

    def mam_config(self) -> mam.MamConfig:
        """The MAM settings of these settings (the node's, and the planner bench's)."""
        return mam.MamConfig(alpha_max=math.radians(self.alpha_max_deg), occlusion=self.occlusion,
                             ratio_forget=self.mam_ratio_forget)

    @field_validator("workspace")
    @classmethod
    def _ws(cls, v):
        if v is not None and (len(v) != 4 or not all(math.isfinite(a) for a in v) or v[0] >= v[2] or v[1] >= v[3]):
            raise ValueError("workspace must be [x0, y0, x1, y1] with x0 < x1 and y0 < y1")
        return v


class PlannerNode(Node):
    name = "planner"

    def setup(self) -> None:
        s = self.settings
        fp = self.robot.footprint
        rrt = s.rrt_config()
        cfg = CoreConfig(occupied_radius=fp.radius + fp.clearance, lambda_default=s.min_map_points,
                         unknown_blocked=s.unknown_blocked, unknown_radius=fp.radius if s.unknown_radius is None else s.unknown_radius, rrt=rrt,
                         mam=s.mam_config(),
                         cache=s.mam_cache, cost_weight=s.cost_weight,
                         workspace=tuple(s.workspace) if s.workspace else None, route_radius=s.route_radius)
        self.core = PlannerCore(cfg, mam.camera_from_robot_yaml(s.robot_description))
        if s.warm_up:
            self.log.info("warming up (the first plan compiles the MAM's and the planner's kernels) ...")
            self.log.info("warmed up in %.1f s", self.core.warm_up())
        self.grid = GridStore()
        self.points = MapPointStore()
        self.stats: Counter[str] = Counter()
        self.bus.subscribe("robot/map/grid", map_pb.OccupancyGrid, self._on_grid)
        self.bus.subscribe("robot/vslam/map_points", slam.MapPoints, self._on_points)
        self.bus.queryable("robot/planner/plan", planning.PlanRequest, planning.PlanReply, self._on_plan)
        self.bus.queryable("robot/planner/route", planning.RouteRequest, planning.RouteReply, self._on_route)
        self.bus.queryable("robot/planner/tsp", planning.TspRequest, planning.TspReply, self._on_tsp)
        self._update_health()

    def counters(self) -> dict[str, int]:
        return dict(self.stats)

    def _update_health(self) -> None:
        from runtime.msgs import system

        if self.grid.empty:
            self.set_health(system.ServiceState.SERVICE_DEGRADED, "no grid yet (robot/map/grid)")
        elif not self.points.received:
            self.set_health(system.ServiceState.SERVICE_DEGRADED, "no map points yet (robot/vslam/map_points)")
        else:
            self.set_health(system.ServiceState.SERVICE_OK)

    # ---- maps ----------------------------------------------------------------------------------
    def _on_grid(self, m) -> None:
        try:
            convert.apply_grid(self.grid, m, self.clock.now())
            self.stats["grid_messages"] += 1
        except VersionGap as e:
            self.stats["grid_gaps"] += 1
            self.log.info("%s: asking robot/map/grid/snapshot", e)
            self._grid_snapshot(m.version.map_id)
        except Exception as e:  # a bad message: counted, logged, dropped
            self.stats["grid_rejected"] += 1
            self.log.warning("grid message rejected: %s", e)
        self._update_health()

    def _grid_snapshot(self, map_id: str) -> None:
        try:
            snap = self.bus.query("robot/map/grid/snapshot", common.SnapshotRequest(map_id=map_id),
                                  map_pb.OccupancyGrid, timeout=self.settings.snapshot_timeout)
            convert.apply_grid(self.grid, snap, self.clock.now())
            self.stats["grid_snapshots"] += 1
        except (QueryError, ValueError, VersionGap) as e:
            self.stats["grid_snapshot_failures"] += 1
            self.log.warning("grid snapshot failed: %s", e)

    def _on_points(self, m) -> None:
        try:
            convert.apply_map_points(self.points, m)
            self.stats["map_point_messages"] += 1
        except VersionGap as e:
            self.stats["map_point_gaps"] += 1
            self.log.info("%s: asking robot/vslam/map_points/snapshot", e)
            try:
                snap = self.bus.query("robot/vslam/map_points/snapshot", common.SnapshotRequest(map_id=m.version.map_id),
                                      slam.MapPoints, timeout=self.settings.snapshot_timeout)
                convert.apply_map_points(self.points, snap)
                self.stats["map_point_snapshots"] += 1
            except (QueryError, ValueError, VersionGap) as e2:
                self.stats["map_point_snapshot_failures"] += 1
                self.log.warning("map-point snapshot failed: %s", e2)
        except Exception as e:
            self.stats["map_points_rejected"] += 1
            self.log.warning("map-point message rejected: %s", e)
        self._update_health()

    def _maps(self, min_grid_version: int = 0, min_points_version: int = 0):
        """(grid, points, points_key) or a PlanFailure (NO_MAP) naming what is missing or stale."""
        from planner.rrtstar import NoMap

        if self.grid.empty:
            raise NoMap("no grid received yet on robot/map/grid")
        if min_grid_version and self.grid.version < min_grid_version:
            raise NoMap(f"grid is stale: version {self.grid.version} held, {min_grid_version} asked for")
        age = self.clock.now() - self.grid.updated_at
        if self.settings.max_grid_age > 0 and age > self.settings.max_grid_age:
            raise NoMap(f"grid is stale: last update {age:.1f} s ago (max_grid_age {self.settings.max_grid_age} s)")
        if min_points_version and self.points.version < min_points_version:
            raise NoMap(f"map points are stale: version {self.points.version} held, {min_points_version} asked for")
        grid = self.grid.grid()
        # the grid names the VSLAM map it was built in (source_map_id); its own id is the grid's identity
        src = self.grid.source_map_id
        if self.points.received and src and self.points.map_id and self.points.map_id != src:
            raise NoMap(f"map points belong to VSLAM map {self.points.map_id!r}, the grid (id {self.grid.map_id!r}) "
                        f"to VSLAM map {src!r}")
        pts = self.points.points() if self.points.received else None
        return grid, pts, (self.points.map_id, self.points.version)

    # ---- queries -------------------------------------------------------------------------------
    def _on_plan(self, req):
        rep = planning.PlanReply(header=self.header("map"), id=req.id)
        t0 = time.perf_counter()
        try:
            if req.planner and req.planner not in PLANNERS:
                raise convert_invalid(f"unknown planner {req.planner!r} ({', '.join(PLANNERS)})")
            grid, pts, key = self._maps(req.min_grid_version, req.min_map_points_version)
            q = convert.plan_query(req, self.settings.time_budget)
            res = self.core.plan(q, grid, pts, key, convert.request_lambda(req), req.planner)
            convert.plan_reply(rep, res, q.goal)
            rep.map_id, rep.grid_version, rep.map_points_version = grid.map_id, grid.version, self.points.version
            self.stats["plans_ok" if res.code == PlanCode.OK else "plans_partial"] += 1
        except PlanFailure as e:
            rep.error, rep.message = int(e.code), str(e)
            rep.iterations, rep.planning_time = e.iterations, e.planning_time or (time.perf_counter() - t0)
            rep.first_solution_time = -1.0
            convert.optimistic_route(e.route_start, rep.route_from_start)
            rep.route_place_distances.extend(float(d) for d in e.route_places)
            self.stats[f"plans_{e.code.name.lower()}"] += 1
            self.log.info("plan %s: %s: %s", req.id, e.code.name, e)
        except Exception as e:
            rep.error, rep.message = int(PlanCode.INTERNAL_ERROR), f"{type(e).__name__}: {e}"
            self.stats["plans_internal_error"] += 1
            self.log.exception("plan %s failed", req.id)
        return rep

    def _on_route(self, req):
        rep = planning.RouteReply(header=self.header("map"), id=req.id)
        try:
            grid, _, _ = self._maps()
            to_unknown = req.target == planning.ROUTE_TARGET_UNKNOWN
            if req.target == planning.ROUTE_TARGET_UNSPECIFIED:
                raise convert_invalid("route target must be ROUTE_TARGET_POINT or ROUTE_TARGET_UNKNOWN")
            start = (req.start.x, req.start.y, req.start.theta)
            goal = None if to_unknown else (req.goal.x, req.goal.y)
            states = self.core.route(grid, start, goal, to_unknown)
            convert.path_msg(states, rep.path, goal=goal, reaches=not to_unknown)
            rep.error = int(PlanCode.OK)
            self.stats["routes_ok"] += 1
        except RouteError as e:
            codes = {"start_blocked": PlanCode.START_OCCUPIED, "goal_blocked": PlanCode.GOAL_OCCUPIED}
            rep.error, rep.message = int(codes.get(e.code, PlanCode.NO_VALID_PATH)), str(e)
            self.stats[f"routes_{e.code}"] += 1
        except PlanFailure as e:
            rep.error, rep.message = int(e.code), str(e)
            self.stats[f"routes_{e.code.name.lower()}"] += 1
        except Exception as e:
            rep.error, rep.message = int(PlanCode.INTERNAL_ERROR), f"{type(e).__name__}: {e}"
            self.log.exception("route %s failed", req.id)
        return rep

    def _on_tsp(self, req):
        rep = planning.TspReply(header=self.header("map"), id=req.id)
        try:
            if req.points and req.distances.data:
                raise convert_invalid("give either points or a distance matrix, not both")
            if req.points:
                pts = np.array([(p.x, p.y) for p in req.points], dtype=np.float64)
                if not np.all(np.isfinite(pts)):
                    raise convert_invalid("points must be finite")
                D = self.core.travel_costs(self._maps()[0], pts) if req.use_grid else tsp.euclidean_matrix(pts)
            elif req.distances.data:
                D = convert.matrix(req.distances)
            else:
                raise convert_invalid("no points and no distance matrix")
            res = tsp.solve(D, int(req.start_index), bool(req.return_to_start), req.solver or "auto", seed=int(req.seed))
            rep.order.extend(res.order)
            rep.length, rep.solver, rep.optimal = res.length, res.solver, res.optimal
            rep.error = int(PlanCode.OK)
            self.stats["tsp_ok"] += 1
        except tsp.TspError as e:
            rep.error, rep.message = int(PlanCode.INVALID_REQUEST), str(e)
            self.stats["tsp_invalid"] += 1
        except PlanFailure as e:
            rep.error, rep.message = int(e.code), str(e)
            self.stats[f"tsp_{e.code.name.lower()}"] += 1
        except Exception as e:
            rep.error, rep.message = int(PlanCode.INTERNAL_ERROR), f"{type(e).__name__}: {e}"
            self.log.exception("tsp %s failed", req.id)
        return rep


def convert_invalid(message: str):
    from planner.rrtstar import InvalidRequest

    return InvalidRequest(message)
