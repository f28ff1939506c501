"""Executive node: the mission queue and Algorithm 1 on the bus.

In: robot/mission/command (queryable: submit, cancel), robot/mission/queue and robot/mission/state
(queryables: the whole queue, one mission), robot/safety/estop, robot/vslam/pose and robot/vslam/tracking
(the pose and its quality), robot/drive/odom (between frames), robot/map/grid (versioned; snapshot query
on a gap) and robot/map/frontiers. Out: robot/drive/cmd_vel, robot/mission/status (on change and every
`status_period`), robot/map/frontier_blacklist; plans from robot/planner/plan.

Every `control_period` of robot time the active mission's `Navigator` (navigator.py) gets the latest
observation and returns a velocity command; when it asks for a plan, the planner is queried right there
(the robot is stopped meanwhile; the motor bridge's e-stop and command timeout do not depend on this
process). The queue is persisted in `state_dir` after every change; a restarted executive fails the
mission that was active and cancels the queued ones (it never drives on by itself) and says so in its
status.
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import replace
from pathlib import Path

from pydantic import Field

from executive import convert
from executive.follow import FollowerConfig
from executive.gridview import GridGap, GridState
from executive.missions import (
    CommandError,
    Mission,
    MissionQueue,
    MissionState,
    QueueLimits,
    Rejected,
)
from executive.navigator import Goal, NavConfig, Navigator, Observation, PlanResult, PlanStatus, Tracking
from executive.pose import PoseEstimator
from executive.store import StateStore
from runtime import codec
from runtime.bus import Qos, QueryError
from runtime.msgs import common, drive, mission, planning, slam, system
from runtime.msgs import map as map_pb
from runtime.node import Node
from runtime.settings import ServiceSettings

State = system.ServiceState


def default_state_dir() -> Path:
    base = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(base) / "robotstack" / "executive"


_NAV = NavConfig()  # the navigator's settings that the service exposes take their defaults from it


class ExecutiveSettings(ServiceSettings):
    service: str = "executive"
    state_dir: Path = Field(default_factory=default_state_dir,
                            description="where the mission queue is kept across restarts (missions.json)")
    persist: bool = Field(True, description="keep the queue in state_dir (off: in memory only, e.g. scenario runs)")
    status_period: float = Field(0.5, gt=0, description="robot/mission/status at least this often [s]")
    status_history: int = Field(5, ge=0, description="finished missions also listed in the status")
    max_queued: int = Field(100, ge=1, description="queued missions beyond this are refused (BUSY)")
    history: int = Field(200, ge=0, description="finished missions kept in the queue's history")
    min_map_points: int = Field(60, ge=0, description="default feature threshold lambda of a goal (0: off)")
    control_period: float = Field(0.05, gt=0, le=0.2, description="control loop period [s] of robot time")
    time_limit: float = Field(600.0, gt=0, description="default time limit of a mission [s] of robot time")
    proximity_floor: int = Field(_NAV.proximity_floor, ge=0,
                                 description="proximity exploration stops below this many associated points")
    exploration_radius: float = Field(_NAV.exploration_radius, gt=0,
                                      description="r: frontier clusters closer than this are faced [m]")
    no_progress_iterations: int = Field(_NAV.no_progress_iterations, ge=1,
                                        description="rounds without getting closer before NO_PROGRESS")
    pose_timeout: float = Field(_NAV.pose_timeout, gt=0,
                                description="no trusted VSLAM pose this long after a start: NO_POSE [s]")
    tracking_timeout: float = Field(_NAV.tracking_timeout, gt=0,
                                    description="no tracking report this long while moving: stop [s]")
    max_recoveries: int = Field(_NAV.max_recoveries, ge=0, description="tracking losses recovered from per mission")
    retrace_distance: float = Field(_NAV.retrace_distance, ge=0,
                                    description="recovery drives back at most this far [m]")
    max_linear: float = Field(0.0, ge=0, description="speed limit [m/s]; 0: the robot description's")
    max_angular: float = Field(0.0, ge=0, description="yaw rate limit [rad/s]; 0: the robot description's")
    turn_speed: float = Field(0.6, gt=0, description="cruising yaw rate of turns in place [rad/s]")
    planner: str = Field("", description="planner name in plan requests (empty: the planner's default)")
    plan_time_budget: float = Field(0.0, ge=0, description="planning time per request [s] (0: the planner's default)")
    plan_iterations: int = Field(0, ge=0, description="RRT* iterations per request (deterministic runs); 0: time")
    plan_timeout: float = Field(15.0, gt=0, description="wait this long for the planner's reply [s]")
    blacklist_radius: float = Field(_NAV.blacklist_radius, gt=0, description="frontier blacklist radius [m]")
    route_progress: bool = Field(_NAV.route_progress,
                                 description="progress and partial-path ends judged along the planner's "
                                 "optimistic route, not in straight line (off until benched: issue 12)")
    route_exploring: bool = Field(_NAV.route_exploring,
                                  description="exploring turns face first where the optimistic route "
                                  "enters unexplored space (off until benched: issue 12)")
    route_viewpoint: float = Field(_NAV.route_viewpoint, ge=0,
                                   description="a round whose optimistic route enters unexplored space "
                                   "out of sight within 1.5 m first drives (planned) to a place within this many m of "
                                   "the entry that sees it, and faces it there; once per entry (0: off)")
    watched_advance: float = Field(_NAV.watched_advance, ge=0,
                                   description="a round with an optimistic route first drives up to "
                                   "this many m toward where it enters unexplored space, slowly, stopped at the "
                                   "map-point floor on the live count (0: off)")
    features_lead: int = Field(_NAV.features_lead, ge=0, le=5,
                               description="watched turns stop when the ORB features, falling as "
                               "they did from the last frame, would be under feature_floor this many frames ahead "
                               "(a plain wall coming into view; 0: the ratio rule)")
    goal_refine: float = Field(_NAV.goal_refine, ge=0,
                               description="a goal reached within its tolerances but farther than "
                               "tolerance_xy minus this [m] from its position is planned for once more, to get "
                               "nearer (the robot's own pose is a few cm off; 0: off)")
    progress_along_route: bool = Field(_NAV.progress_along_route,
                                       description="a round also gets closer when it is closer along the "
                                       "planner's optimistic route (besides in straight line)")
    route_backtrack: float = Field(_NAV.route_backtrack, ge=0,
                                   description="a partial path whose end is farther from the goal "
                                   "along the planner's optimistic route than its start by more than this [m] is "
                                   "asked for again as the optimistic route (0: off)")
    look_around_both_ways: bool = Field(_NAV.look_around_both_ways,
                                        description="with no frontier in sight, a later round from a place "
                                        "that looked back once looks back the other way round")
    turn_memory_radius: float = Field(_NAV.turn_memory_radius, ge=0,
                                      description="exploring turns judged against the floor stops as "
                                      "each begins, taking the other way round when the short way passes one from "
                                      "about there, and preferring a way past no stop made within this radius [m] "
                                      "(0: off)")
    blacklist_per_place: bool = Field(_NAV.blacklist_per_place,
                                      description="frontier clusters faced blacklist_attempts times from "
                                      "about one place are left out from there only, not blacklisted everywhere")
    survey_stay: bool = Field(_NAV.survey_stay,
                              description="a look-back from the start that completes stays facing back "
                              "(no rotating back)")
    look_back_every: float = Field(_NAV.look_back_every, ge=0,
                                   description="a round ending this far [m] of driving after the last "
                                   "look-back looks back (half a turn, watched) before facing frontiers (0: off)")
    route_first: bool = Field(_NAV.route_first,
                              description="every plan asks for the optimistic route (toward the known "
                              "place nearest the goal along routes through unexplored space), not the straight "
                              "line first")
    survey_at_start: bool = Field(_NAV.survey_at_start,
                                  description="look back from the start (half a turn, watched, and back) "
                                  "before the first plan")
    exploration_turn_speed: float = Field(_NAV.exploration_turn_speed, gt=0,
                                          description="yaw rate of watched turns (exploring, looking "
                                          "back, the final turn) [rad/s]")
    return_turn_speed: float = Field(_NAV.return_turn_speed, ge=0,
                                     description="yaw rate of an exploring or looking-back turn's "
                                     "rotation back [rad/s], at most turn_speed; 0: the exploring turn speed")
    anticipate_linear: bool = Field(_NAV.anticipate_linear,
                                    description="a watched turn stops a frame early when the same drop once "
                                    "more would be under the floor (not the same ratio; off: measured worse, issue 12)")
    anticipate_slow: float = Field(_NAV.anticipate_slow, ge=0, le=1,
                                   description="a watched turn goes on at this fraction of its "
                                   "speed while the same drop once more would be under the floor (0: off)")



_SHARED = tuple(n for n in ExecutiveSettings.model_fields if n in NavConfig.__dataclass_fields__)

class ExecutiveNode(Node):
    name = "executive"

    def setup(self) -> None:
        s: ExecutiveSettings = self.settings  # type: ignore[assignment]
        self.limits = QueueLimits(max_queued=s.max_queued, history=s.history)
        self.n = {k: 0 for k in ("commands", "accepted", "rejected", "state_writes", "state_write_errors")}
        self.store = StateStore(s.state_dir) if s.persist else None
        self.reason = "idle"
        self.queue = MissionQueue(self.limits)
        if self.store is not None:
            loaded, problem = self.store.load(self.limits)
            if problem:
                self.log.error("%s", problem)
                self.set_health(State.SERVICE_DEGRADED, problem)
            if loaded is not None:
                self.queue = loaded
                ended = self.queue.recover(self.clock.now())
                if ended:
                    self.reason = "restarted: " + "; ".join(f"mission {m.id} {m.state.value}" for m in ended)
                    self.log.warning("%s", self.reason)
        self.nav_cfg = self._nav_config()
        self.nav: Navigator | None = None
        self.estimator = PoseEstimator()
        self.tracking_info = None
        self.frontier_list: list = []
        self.grid = GridState()
        self._grid_gap = False
        self._lost_frames = 0
        self._idle_zeros = 0
        self.n.update({k: 0 for k in ("plans", "plan_errors", "cmd_vel", "grid_gaps", "bad_inputs", "missions_done")})
        self.pub_status = self.bus.publisher("robot/mission/status", mission.MissionStatus)
        self.pub_cmd = self.bus.publisher("robot/drive/cmd_vel", drive.VelocityCommand)
        self.pub_blacklist = self.bus.publisher("robot/map/frontier_blacklist", map_pb.FrontierBlacklist)
        self.bus.subscribe("robot/safety/estop", drive.EStop, self.on_estop, qos=Qos.RELIABLE)
        self.bus.subscribe("robot/drive/odom", drive.Odometry, self.on_odom, qos=Qos.RELIABLE)
        self.bus.subscribe("robot/vslam/pose", slam.VslamPose, self.on_vslam_pose, qos=Qos.RELIABLE)
        self.bus.subscribe("robot/vslam/tracking", slam.TrackingState, self.on_tracking, qos=Qos.RELIABLE)
        self.bus.subscribe("robot/map/grid", map_pb.OccupancyGrid, self.on_grid, qos=Qos.RELIABLE)
        self.bus.subscribe("robot/map/frontiers", map_pb.FrontierClusters, self.on_frontiers)
        self.bus.queryable("robot/mission/command", mission.MissionCommand, mission.MissionCommandReply,
                           self.on_command)
        self.bus.queryable("robot/mission/queue", mission.MissionQueueRequest, mission.MissionQueue, self.on_queue)
        self.bus.queryable("robot/mission/state", mission.MissionStateRequest, mission.MissionStateReply,
                           self.on_state)
        self._save()
        self.every(s.status_period, self.publish_status)
        self.every(s.control_period, self.control)
        self.publish_status()

    def _nav_config(self) -> NavConfig:
        s: ExecutiveSettings = self.settings  # type: ignore[assignment]
        fol = FollowerConfig.from_robot(self.robot, turn_speed=s.turn_speed,
                                        **({"max_linear": s.max_linear} if s.max_linear else {}),
                                        **({"max_angular": s.max_angular} if s.max_angular else {}))
        shared = {name: getattr(s, name) for name in _SHARED}  # the settings NavConfig has by the same name
        return NavConfig(**shared, well_tracked_points=s.proximity_floor, blocked_radius=self.robot.footprint.radius,
                         follower=fol)

    def counters(self) -> dict[str, int]:
        return dict(self.n)

    # ---- commands ---------------------------------------------------------------------------------
    def on_command(self, cmd: mission.MissionCommand) -> mission.MissionCommandReply:
        self.n["commands"] += 1
        now = self.clock.now()
        reply = mission.MissionCommandReply(header=self.header(""), id=cmd.id)
        try:
            if cmd.action == mission.COMMAND_SUBMIT:
                m, created = self.queue.submit(cmd.id, convert.spec_from_command(cmd), now)
                reply.reason = "accepted" if created else "already accepted (same id and goal)"
                if created:
                    self.log.info("mission %s accepted: goal (%.2f, %.2f%s) in map, place %d in the queue", m.id,
                                  m.spec.x, m.spec.y, f", {m.spec.theta:.2f}" if m.spec.has_theta else "",
                                  self.queue.queue_position(m))
            elif cmd.action == mission.COMMAND_CANCEL:
                was_active = self.queue.active is not None and self.queue.active.id == cmd.id
                m = self.queue.cancel(cmd.id, now)
                if was_active:
                    self.on_active_ended(m)
                reply.reason = m.reason
                self.log.info("mission %s canceled%s", m.id, " (it was active)" if was_active else "")
            else:
                raise Rejected(CommandError.INVALID, f"unknown action {cmd.action} (COMMAND_SUBMIT, COMMAND_CANCEL)")
        except Rejected as e:
            self.n["rejected"] += 1
            self.log.info("command %s on %r refused: %s", mission.CommandAction.Name(cmd.action), cmd.id, e.reason)
            reply.accepted, reply.error, reply.reason = False, convert.ERROR_TO_PB[e.error], e.reason
            known = self.queue.get(cmd.id) if cmd.id else None
            if known is not None:
                reply.state = convert.STATE_TO_PB[known.state]
                reply.mission.CopyFrom(self._record(known))
            return reply
        self.n["accepted"] += 1
        reply.id, reply.accepted, reply.error = m.id, True, mission.COMMAND_OK
        reply.state = convert.STATE_TO_PB[m.state]
        self._changed()
        reply.mission.CopyFrom(self._record(m))
        return reply

    def on_queue(self, req: mission.MissionQueueRequest) -> mission.MissionQueue:
        active = self.queue.active
        out = mission.MissionQueue(header=self.header(""), active_id=active.id if active else "",
                                   revision=self.queue.revision, estop_engaged=self.queue.estop_engaged)
        for m in self.queue.missions(include_finished=req.include_finished):
            out.missions.append(self._record(m))
        return out

    def on_state(self, req: mission.MissionStateRequest) -> mission.MissionStateReply:
        out = mission.MissionStateReply(header=self.header(""), id=req.id, revision=self.queue.revision)
        m = self.queue.get(req.id) if req.id else None
        if not req.id:
            out.error, out.reason = mission.COMMAND_INVALID, "id is empty"
        elif m is None:
            out.error, out.reason = mission.COMMAND_UNKNOWN_ID, f"no mission {req.id!r}"
        else:
            out.found, out.error, out.reason = True, mission.COMMAND_OK, m.reason
            out.mission.CopyFrom(self._record(m))
        return out

    def on_estop(self, msg: drive.EStop) -> None:
        engaged = bool(msg.engaged)
        if engaged == self.queue.estop_engaged:
            return
        why = f"e-stop engaged by {msg.source or '?'}" + (f": {msg.reason}" if msg.reason else "")
        active = self.queue.active
        ended = self.queue.estop(engaged, self.clock.now(), why)
        if active is not None and active in ended:
            self.on_active_ended(active)
        self.reason = why if engaged else "e-stop released; idle until a new mission is submitted"
        self.log.log(logging.WARNING if engaged else logging.INFO, "%s", self.reason)
        self._changed()

    def on_active_ended(self, m) -> None:
        """The active mission ended from outside (cancel, e-stop): stop what drives it."""
        self.nav = None
        self._stop_robot()

    # ---- inputs -----------------------------------------------------------------------------------
    def on_odom(self, m: drive.Odometry) -> None:
        t, p = convert.odometry(m)
        self.estimator.add_odom(t, p)

    def on_vslam_pose(self, m: slam.VslamPose) -> None:
        t, p, trusted = convert.vslam_pose(m)
        if not all(map(math.isfinite, p)):
            self.n["bad_inputs"] += 1
            return
        self.estimator.add_vslam(t, p, trusted)

    def on_tracking(self, m: slam.TrackingState) -> None:
        self.tracking_info = convert.tracking(m)
        if not self.tracking_info.state.tracked:
            self.estimator.tracking = False  # VSLAM gives no pose while lost: odometry alone from here
        if self.tracking_info.state is Tracking.LOST and self.nav is not None:
            self._lost_frames += 1

    def on_frontiers(self, m: map_pb.FrontierClusters) -> None:
        self.frontier_list = convert.frontiers(m)

    def on_grid(self, m: map_pb.OccupancyGrid) -> None:
        try:
            convert.apply_grid(self.grid, m)
        except GridGap as e:
            self.n["grid_gaps"] += 1
            self.log.info("grid: %s; asking for a snapshot", e)
            self._grid_snapshot(m.version.map_id)
        except (ValueError, codec.DecodeError) as e:
            self.n["bad_inputs"] += 1
            self.log.warning("grid message dropped: %s", e)

    def _grid_snapshot(self, map_id: str) -> None:
        try:
            snap = self.bus.query("robot/map/grid/snapshot", common.SnapshotRequest(map_id=map_id),
                                  map_pb.OccupancyGrid, timeout=2.0)
            convert.apply_grid(self.grid, snap)
        except (QueryError, ValueError, GridGap, codec.DecodeError) as e:
            self.log.warning("grid snapshot failed: %s (the next snapshot or delta will tell)", e)

    # ---- the control loop -------------------------------------------------------------------------
    def observation(self) -> Observation:
        return Observation(self.clock.now(), self.estimator.estimate(), self.tracking_info, self.frontier_list,
                           self.grid.view)

    def control(self) -> None:
        s: ExecutiveSettings = self.settings  # type: ignore[assignment]
        now = self.clock.now()
        if self.nav is None:
            m = self.queue.start_next(now)
            if m is None:
                if self._idle_zeros < 3:  # a few stops after a mission ends, then silence
                    self._idle_zeros += 1
                    self._send(0.0, 0.0)
                return
            self._start(m, now)
        active = self.queue.active
        nav = self.nav
        obs = self.observation()
        step = nav.step(obs, s.control_period)
        if step.plan is not None:
            nav.plan_result(self._plan(step.plan, active), obs)
        self._send(step.command.linear, step.command.angular)
        bl = nav.take_blacklist()
        if bl is not None:
            msg = map_pb.FrontierBlacklist(header=self.header("map"), radius=s.blacklist_radius)
            for x, y in bl:
                msg.points.add(x=x, y=y)
            self.pub_blacklist.put(msg)
        if nav.outcome is not None:
            self._end(active, nav, now)
            return
        if nav.phase.value != active.phase:
            self.log.info("mission %s: %s: %s", active.id, nav.phase.value, nav.reason)
        if self.queue.progress(active.id, now, phase=nav.phase.value, reason=nav.reason, replans=nav.replans,
                               proximity_explorations=nav.proximity_explorations, frames_lost=self._lost_frames):
            self.queue.progress(active.id, now, travelled=round(nav.travelled, 2))
            self._changed()

    def _start(self, m: Mission, now: float) -> None:
        s: ExecutiveSettings = self.settings  # type: ignore[assignment]
        sp = m.spec
        lam = s.min_map_points if sp.min_map_points is None else sp.min_map_points
        goal = Goal(sp.x, sp.y, sp.theta, sp.has_theta, sp.tolerance_xy, sp.tolerance_theta, lam)
        cfg = replace(self.nav_cfg, time_limit=sp.time_limit or s.time_limit)
        self.nav = Navigator(goal, cfg, now)
        self._lost_frames = 0
        self._idle_zeros = 0
        self.reason = f"mission {m.id} active"
        self.log.info("mission %s started: goal (%.2f, %.2f) in map, lambda %d, time limit %g s", m.id, sp.x, sp.y,
                      lam, cfg.time_limit)
        self._changed()

    def _end(self, m: Mission, nav: Navigator, now: float) -> None:
        out = nav.outcome
        self.queue.progress(m.id, now, replans=nav.replans, proximity_explorations=nav.proximity_explorations,
                            travelled=round(nav.travelled, 3), frames_lost=self._lost_frames)
        self.queue.finish(m.id, MissionState.SUCCEEDED if out.success else MissionState.FAILED, out.cause,
                          out.reason, now)
        self.nav = None
        self.n["missions_done"] += 1
        self.reason = f"idle: mission {m.id} {'succeeded' if out.success else 'failed'}: {out.reason}"
        self.log.log(logging.INFO if out.success else logging.WARNING, "mission %s %s: %s (%d replans, %d proximity "
                     "explorations, %.2f m)", m.id, "succeeded" if out.success else "failed", out.reason,
                     nav.replans, nav.proximity_explorations, nav.travelled)
        self._stop_robot()
        self._changed()

    def _plan(self, ask, m: Mission) -> PlanResult:
        s: ExecutiveSettings = self.settings  # type: ignore[assignment]
        seed = (s.seed * 1_000_003 + m.sequence * 1_009 + ask.number) % (2**63)
        req = convert.plan_request(ask, self.header("map"), m.id, s.planner, s.plan_time_budget, s.plan_iterations,
                                   seed, self.grid.version)
        self.n["plans"] += 1
        self.queue.progress(m.id, self.clock.now(), phase="planning", reason=f"planning (request {ask.number})")
        try:
            rep = self.bus.query("robot/planner/plan", request=req, reply_type=planning.PlanReply,
                                 timeout=s.plan_timeout)
        except QueryError as e:
            self.n["plan_errors"] += 1
            return PlanResult(PlanStatus.FAILED, message=f"robot/planner/plan: {e}")
        res = convert.plan_result(rep)
        self.log.info("plan %s: %s, %d states, %.2f m%s", req.id, res.message, len(res.path), rep.path.length,
                      ", reaches the goal" if res.reaches_goal else "")
        return res

    def _send(self, v: float, w: float) -> None:
        self.pub_cmd.put(drive.VelocityCommand(header=self.header("base_link"), linear=v, angular=w,
                                               source="executive"))
        self.n["cmd_vel"] += 1

    def _stop_robot(self) -> None:
        self._idle_zeros = 0
        self._send(0.0, 0.0)

    # ---- status and persistence -------------------------------------------------------------------
    def _record(self, m) -> mission.MissionRecord:
        return convert.record(m, self.queue, self.settings.min_map_points, self.settings.time_limit)

    def status(self) -> mission.MissionStatus:
        q = self.queue
        active = q.active
        st = mission.MissionStatus(header=self.header("map"), active_id=active.id if active else "",
                                   phase=active.phase if active else "idle", estop_engaged=q.estop_engaged,
                                   queue_revision=q.revision, reason=active.reason if active else self.reason)
        est = self.estimator.estimate()
        if est is not None:
            st.pose_map_base.x, st.pose_map_base.y, st.pose_map_base.theta = est.pose
        if self.nav is not None and self.nav.path:
            st.path.CopyFrom(convert.path_msg(self.nav.path, self.header("map")))
        shown = q.missions(include_finished=False)
        done = q.finished()
        k = self.settings.status_history
        for m in shown + (done[-k:] if k else []):
            st.missions.append(self._record(m))
        return st

    def publish_status(self) -> None:
        self.pub_status.put(self.status())

    def _changed(self) -> None:
        self._save()
        self.publish_status()

    def _save(self) -> None:
        if self.store is None:
            return
        try:
            self.store.save(self.queue)
            self.n["state_writes"] += 1
            if self.health[0] != State.SERVICE_OK and self.health[1].startswith("cannot write"):
                self.set_health(State.SERVICE_OK)
        except OSError as e:
            self.n["state_write_errors"] += 1
            self.set_health(State.SERVICE_DEGRADED, f"cannot write {self.store.path}: {e}")
