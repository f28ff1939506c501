"""Algorithm 1 of the paper as a state machine: plan, follow, proximity exploration, replan; with recovery.

Pure: one `step(observation, dt)` per control tick returns the velocity command and, when the navigator
needs a plan, a `PlanAsk`; the caller answers it with `plan_result(...)` (the node queries the planner on
robot/planner/plan). Time is the observation's robot time; nothing here reads a clock, the bus or ground
truth.

    waiting_for_pose -> planning -> following -> (goal reached: success)
                           ^            |  end of a partial path / nothing to follow
                           |            v
                           +---- proximity_exploration (rotate toward frontier clusters within r in
                           |     line of sight while the associated map points stay >= the floor,
                           |     then rotate back)
                           +---- recovering (tracking LOST: stop at once, turn back toward the last
                                 well-tracked heading, then retrace toward the last well-tracked place)

The path is also left for a replan when the mapper's grid shows an obstacle on what remains of it, or when
the robot is off it. A plan refused because the start is within the clearance of an obstacle (a few cm of pose
error at the end of a path) is answered by backing off along the robot's axis (no turn: the camera keeps its
view) and replanning. A partial path that ends where a round already ended (within `revisit_radius`: the state
nearest a goal behind a wall, in the dead end below it) is asked for again with the optimistic route (the planner's
known place nearest the goal along routes that may cross unexplored space), so the robot does not shuttle between the
dead end and the way round; so is one whose end is farther from the goal along that route than its start by more
than `route_backtrack`. Proximity exploration turns slowly (the floor is checked on every frame), faces the
nearest clusters beyond r when none lies within it, and does not repeat a turn that met the floor from the same
place. A turn that meets the floor first stands still for `floor_wait`: turning into a view never seen, the count
falls until the VSLAM makes its keyframe there, and the next frame associates the new points; the turn goes on when
the count is back well above the floor (`floor_resume`). A count falling fast so that the same fall once more goes
under the floor (a turn onto a plain wall: it halves per frame) counts as at the floor one frame early
(`floor_anticipate`; `anticipate_linear`: the same drop once more, off by default): the stop takes a frame to act.
Every watched turn (exploring, looking back, the final turn, a back-off's) also stops and rotates back at once when
the frame's ORB features fall under `feature_floor` or so fast that, falling as they did, they would be under it
within `features_lead` frames (the stop acts a frame or two late): the associated count
lags the view (keyframes keep it up while there are features), so a turn onto a plain wall shows in the features
first. A round with no frontier cluster in sight looks back (half
a turn the open way and back, once per place), and a turn that lost tracking is not made again from about there.
A goal with a heading whose position is reached but not its heading (the planner answers PARTIAL with a path to the goal's
position and a free heading when the goal heading predicts fewer than lambda at every position and heading of the goal
region: a view never taken, the MAM says ~0 there; or a partial path ends there) is finished by a watched final
turn rather than a round of exploration: in place, at the exploring turn speed, the floor, `floor_wait`,
`floor_resume` and `floor_anticipate` as in exploring turns (the VSLAM adds points as it turns, so the count facing
the new view comes back after its keyframe); it succeeds when the turn completes within the goal's tolerances, and a
turn that meets the floor for good rotates back, the next attempt going the other way round
(`final_turn_attempts`, then planning as before). Every state the planner returns keeps lambda; the final turn is the
one motion not certified by the MAM, and it is watched on the real count instead.
A start or goal refused as occupied is asked again (the start after backing off, along the axis or, beside a wall,
after a turn; that turn is watched like an exploring turn, `backoff_turn_watched`: slowly, stopped at the floor,
rotated back, its heading left out of the next back-offs from about there) until `occupied_horizon` has passed without a plan. The mission fails with a typed cause: TIME_LIMIT, NO_PROGRESS
(that many iterations without getting closer to the goal or learning a larger part of the map; with `route_progress`
closer along the planner's optimistic route when the plan replies give it, compared on one map with the start and the
earlier round ends, and a partial path then "ends where a round already ended" when it is no nearer along that route
than its start), TRACKING_LOST
(recovery did not bring tracking back), PLAN_FAILED, NO_POSE. Frontier clusters that proximity exploration has
faced (the turn toward them completed) `blacklist_attempts` times without their going away are blacklisted
(explore_lite style) and published for the mapper to leave out.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from executive.follow import STOP, Command, FollowerConfig, Motion, PathFollower, Waypoint
from executive.gridview import FREE as _FREE
from executive.gridview import UNEXPLORED as _UNEXPLORED
from executive.gridview import GridView
from executive.missions import Cause
from executive.navtypes import (  # noqa: F401 (re-exported)
    Frontier,
    Goal,
    NavConfig,
    Observation,
    Outcome,
    Phase,
    PlanAsk,
    PlanResult,
    PlanStatus,
    Route,
    Step,
    Tracking,
    TrackingInfo,
)
from executive.pose import Pose2, wrap
from executive.viewpoint import choose_viewpoint


def _dist(a, b) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


class Navigator:
    """One goal mission. `step()` every control period; answer a `PlanAsk` with `plan_result()`."""

    def __init__(self, goal: Goal, cfg: NavConfig | None = None, start_time: float = 0.0):
        self.goal, self.cfg = goal, cfg or NavConfig()
        self.start_time = start_time
        self.phase = Phase.WAIT_POSE
        self.reason = "waiting for a VSLAM pose"
        self.outcome: Outcome | None = None
        # counters (MissionRecord and the scenario runner's JSON)
        self.plans = 0
        self.proximity_explorations = 0
        self.travelled = 0.0
        self.frames_lost = 0
        self.blacklist: list[tuple[float, float]] = []
        self.blacklist_changed = False
        self.path: list[Waypoint] = []
        self.planned_paths: list[list[Waypoint]] = []
        # internals
        self._follower: PathFollower | None = None
        self._plan_pending = False
        self._plan_failures = 0
        self._occupied_since: float | None = None  # first of the start/goal-occupied answers in a row
        self._retry_at = 0.0
        self._best = math.inf
        self._known = 0  # known grid cells at the last progress
        self._stall = 0
        self._last_pose: Pose2 | None = None
        self._last_lost_stamp = -math.inf
        self._well: Pose2 | None = None  # last well-tracked pose
        self._trail: list[Pose2] = []  # well-tracked poses, >= 5 cm apart, newest last (to retrace)
        self._attempts: list[list] = []  # [x, y, attempts] per frontier faced
        self._place_attempts: list[list] = []  # [x, y, attempts, px, py] per frontier and place (blacklist_per_place)
        self._explore: _Exploration | None = None
        self._recovery: _Recovery | None = None
        self.recoveries = 0
        self._blocked_in_a_row = 0
        self._following_since = 0.0
        self._counted_pose: Pose2 | None = None
        self._backing_off = False  # the follower drives a back-off move, not a plan
        self._floor_stops: list[tuple[float, float, float, float]] = []  # where exploring turns hit the floor
        self._backoffs = 0
        self._round_ends: list[tuple[float, float]] = []  # where rounds of Algorithm 1 ended short of the goal
        # where rounds looked back (no frontier in sight), and which way round: (x, y, +1 left / -1 right)
        self._looked_around: list[tuple[float, float, float]] = []
        self._optimistic_next = False  # the next plan request asks for the optimistic route
        self._asked_optimistic = False
        self._asked_from: Pose2 | None = None  # the start of the pending plan request
        self._routes: list[tuple[float, float, Route]] = []  # (x, y, route): the last plan's start and path end
        self._route_places: tuple[float, ...] = ()  # the last plan reply's route distances of the asked places
        self._places_asked: tuple[tuple[float, float], ...] = ()  # ... and those places
        self._start_place: tuple[float, float] | None = None  # where the mission started
        self._looked_back_at = 0.0  # self.travelled at the last look-back of look_back_every
        self._final_turns: list[float] = []  # the final turns to the goal heading started (signed) [rad]
        # the turn of a turning back-off being watched: [floor, turn started (frame stamp), last count or None,
        # heading it started from, heading it turns to]
        self._backoff_watch: list | None = None
        self._backoff_refused: list[tuple[float, float, float]] = []  # (x, y, heading) of back-off turns stopped
        self._viewpoint_entries: list[tuple[float, float]] = []  # route entries a viewpoint was chosen for
        self._viewpoint: tuple[tuple[float, float], tuple[float, float]] | None = None  # (place, entry) to plan to
        self._viewpoint_asked: tuple[float, float] | None = None  # the entry of the pending viewpoint plan
        self._to_viewpoint: tuple[float, float] | None = None  # the entry whose viewpoint the follower drives to
        self._advances: list[tuple[float, float]] = []  # where watched advances began
        self._advance_watch: list | None = None  # [floor, last frame stamp, (stamp, associated, features) or None]
        self._refines = 0  # plans asked for to get nearer a goal already reached within its tolerances
        self._refining = False  # the pending plan request is one of them

    # ---- public ---------------------------------------------------------------------------------
    @property
    def replans(self) -> int:
        return max(0, self.plans - 1)

    def step(self, obs: Observation, dt: float) -> Step:
        if self.outcome is not None:
            return Step(STOP, outcome=self.outcome)
        self._account(obs)
        if obs.now - self.start_time > self.cfg.time_limit:
            return self._finish(False, Cause.TIME_LIMIT, f"time limit of {self.cfg.time_limit:g} s reached, "
                                f"{self._goal_distance(obs):.2f} m from the goal")
        # safety first: tracking lost (or silent) while moving -> stop at once, recover
        if self.phase in (Phase.FOLLOWING, Phase.EXPLORING, Phase.PLANNING) and self._lost(obs):
            self._start_recovery(obs)
            return Step(STOP, outcome=self.outcome)
        handler = {Phase.WAIT_POSE: self._wait_pose, Phase.PLANNING: self._planning,
                   Phase.FOLLOWING: self._following, Phase.EXPLORING: self._exploring,
                   Phase.RECOVERING: self._recovering}[self.phase]
        return handler(obs, dt)

    def plan_result(self, res: PlanResult, obs: Observation) -> None:
        """The planner's answer to the last PlanAsk."""
        self._plan_pending = False
        self._backing_off = False
        if self.outcome is not None or self.phase is not Phase.PLANNING:
            return
        occupied = res.status in (PlanStatus.START_OCCUPIED, PlanStatus.GOAL_OCCUPIED)
        if not occupied:
            self._occupied_since = None
        elif self._occupied_since is None:
            self._occupied_since = obs.now
        if res.status is PlanStatus.START_OCCUPIED and self._backoffs < self.cfg.max_backoffs:
            move = self._backoff(obs)
            if move is not None:
                self._backoffs += 1
                self._plan_failures = 0
                self._follower, self._backing_off = move, True
                self._following_since = obs.now
                self._set(Phase.FOLLOWING, f"backing off {self.cfg.backoff_distance:g} m from the obstacle before "
                          f"replanning ({res.message})")
                return
        if self._refining:
            self._refining = False
            if self._refine_result(res, obs):
                return
        entry, self._viewpoint_asked = self._viewpoint_asked, None
        if entry is not None and res.status not in (PlanStatus.START_OCCUPIED, PlanStatus.GOAL_OCCUPIED,
                                                    PlanStatus.NO_MAP, PlanStatus.FAILED):
            self._viewpoint_result(res, obs, entry)
            return
        if res.route_start is not None or res.route_end is not None:
            self._routes = []
            self._route_places = tuple(res.route_places) if len(res.route_places) == len(self._places_asked) else ()
            if res.route_start is not None and self._asked_from is not None:
                self._routes.append((self._asked_from[0], self._asked_from[1], res.route_start))
            if res.route_end is not None and res.path:
                self._routes.append((res.path[-1].x, res.path[-1].y, res.route_end))
        if res.status in (PlanStatus.OK, PlanStatus.PARTIAL):
            self._plan_failures = 0
            self._backoffs = 0
            self._backing_off = False
            at_goal = bool(res.path) and self._at_goal_position((res.path[-1].x, res.path[-1].y))  # the final turn is the executive's
            if not res.reaches_goal and not at_goal and not self._asked_optimistic and res.path:
                back = self._backtracks(res)
                if back is not None or self._revisits(res.path[-1], res):
                    self._optimistic_next = True
                    self.reason = ("the partial path ends where a round already ended" if back is None else
                                   f"the partial path leads {back:.2f} m away from the goal along the optimistic "
                                   f"route") + "; asking for the optimistic route instead"
                    return
            if not res.reaches_goal and not at_goal and self._asked_optimistic and res.path \
                    and self._revisits(res.path[-1], res) and self.cfg.no_shuttle:
                # the optimistic route leads back to where a round ended too: following either would shuttle
                # between the two; this round ends here (exploration, progress count)
                self._iteration_end(obs, "both the partial path and the optimistic route end where a round already "
                                         "ended")
                return
            self.path = list(res.path)
            self.planned_paths.append(self.path)
            f = PathFollower(self.path, self.cfg.follower)
            if not f.segments:  # the robot stands on the most advanced state already
                self._iteration_end(obs, "the plan does not move the robot")
                return
            self._follower = f
            self._following_since = obs.now
            self._set(Phase.FOLLOWING, f"following a {'' if res.reaches_goal else 'partial '}path of "
                      f"{len(f.segments)} motions")
        elif res.status in (PlanStatus.NO_VALID_PATH, PlanStatus.START_LOW_FEATURES):
            self._plan_failures = 0
            self._iteration_end(obs, f"planner: {res.status.value}: {res.message}")
        elif res.status is PlanStatus.NO_MAP:
            self._retry_at = obs.now + self.cfg.plan_retry_delay
            self.reason = f"waiting for the map ({res.message})"
        elif occupied:
            self._plan_failures = 0
            which = "start" if res.status is PlanStatus.START_OCCUPIED else "goal"
            if obs.now - self._occupied_since >= self.cfg.occupied_horizon:
                self._finish(False, Cause.PLAN_FAILED, f"the {which} was refused as occupied for "
                             f"{obs.now - self._occupied_since:.1f} s ({res.status.value}: {res.message})")
                return
            self._retry_at = obs.now + self.cfg.plan_retry_delay
            self.reason = f"planner: {res.status.value}: {res.message}; asking again (the map may clear)"
        else:
            self._plan_failures += 1
            if self._plan_failures >= self.cfg.plan_retries:
                self._finish(False, Cause.PLAN_FAILED, f"planning failed {self._plan_failures} times in a row: "
                             f"{res.status.value}: {res.message}")
                return
            self._retry_at = obs.now + self.cfg.plan_retry_delay
            self.reason = f"planner: {res.status.value}: {res.message}; retrying"

    def _revisits(self, end: Waypoint, res: PlanResult | None = None) -> bool:
        """Whether a partial path leads nowhere new: with the planner's optimistic routes (and route_progress),
        when its end is no nearer the goal along them than the start (by progress_epsilon; both on the map the plan
        was made on: the dead end below a goal behind a wall, from the way round it); else when it ends within
        revisit_radius of where a round already ended."""
        if self.cfg.route_progress and res is not None and res.route_end is not None \
                and res.route_start is not None and math.isfinite(res.route_start.distance):
            return res.route_end.distance > res.route_start.distance - self.cfg.progress_epsilon
        return any(math.hypot(end.x - x, end.y - y) <= self.cfg.revisit_radius for x, y in self._round_ends)

    def _backtracks(self, res: PlanResult) -> float | None:
        """How much farther from the goal along the optimistic route a partial path's end is than its start, when
        that is more than route_backtrack (both from the same plan reply, on one map); None otherwise."""
        a, b = res.route_start, res.route_end
        if self.cfg.route_backtrack <= 0 or a is None or b is None or not math.isfinite(a.distance):
            return None
        back = b.distance - a.distance
        return back if back > self.cfg.route_backtrack else None

    def _route_here(self, obs: Observation) -> Route | None:
        """The optimistic route from where the robot stands: the last plan's, from its start or its path's end,
        whichever lies within route_match_radius (the nearer); None when neither does."""
        if obs.pose is None:
            return None
        p = obs.pose.pose
        near = [(math.hypot(p[0] - x, p[1] - y), r) for x, y, r in self._routes]
        near = [(d, r) for d, r in near if d <= self.cfg.route_match_radius and math.isfinite(r.distance)]
        return min(near, key=lambda o: o[0])[1] if near else None

    def _backoff(self, obs: Observation) -> PathFollower | None:
        """A straight move along the robot's axis (no turn: the camera keeps its view), forward or backward,
        whichever gains more clearance from the occupied cells; when neither does, a turn and a move that does
        (backoff_turning); None when nothing does."""
        self._backoff_watch = None
        if obs.grid is None or obs.pose is None:
            return None
        x, y, th = obs.pose.pose
        d = self.cfg.backoff_distance
        here = obs.grid.clearance(x, y)
        best = None
        for sign, motion in ((1.0, Motion.FORWARD), (-1.0, Motion.BACKWARD)):
            pts = [(x + sign * f * d * math.cos(th), y + sign * f * d * math.sin(th)) for f in (0.25, 0.5, 0.75, 1.0)]
            cl = [obs.grid.clearance(px, py) for px, py in pts]
            if min(cl) < min(here, self.cfg.blocked_radius) - 1e-9 or cl[-1] <= here + 0.02:
                continue
            if obs.grid.state_at(np.array([pts[-1][0]]), np.array([pts[-1][1]]))[0] != _FREE:
                continue
            if best is None or cl[-1] > best[0]:
                best = (cl[-1], pts[-1], motion)
        if best is None:
            return self._turning_backoff(obs) if self.cfg.backoff_turning else None
        _, (tx, ty), motion = best
        f = PathFollower([Waypoint(x, y, th, Motion.START), Waypoint(tx, ty, th, motion)], self.cfg.follower)
        return f if f.segments else None

    def _turning_backoff(self, obs: Observation) -> PathFollower | None:
        x, y, th = obs.pose.pose
        d = self.cfg.backoff_distance
        here = obs.grid.clearance(x, y)
        best = None
        for k in (1, 2, 3, 5, 6, 7):  # directions of travel other than along the axis
            phi = th + k * math.pi / 4
            fwd = abs(wrap(phi - th)) <= math.pi / 2
            psi = wrap(phi if fwd else phi + math.pi)  # the heading to drive with, the nearer to the current one
            if any(math.hypot(x - rx, y - ry) <= self.cfg.blacklist_radius and abs(wrap(psi - rh)) < math.pi / 8
                   for rx, ry, rh in self._backoff_refused):
                continue  # a back-off turn toward it from about here met the floor
            pts = [(x + f * d * math.cos(phi), y + f * d * math.sin(phi)) for f in (0.25, 0.5, 0.75, 1.0)]
            cl = [obs.grid.clearance(px, py) for px, py in pts]
            if min(cl) < min(here, self.cfg.blocked_radius) - 1e-9 or cl[-1] <= here + 0.02:
                continue
            if obs.grid.state_at(np.array([pts[-1][0]]), np.array([pts[-1][1]]))[0] != _FREE:
                continue
            key = (round(cl[-1], 2), -abs(wrap(psi - th)))
            if best is None or key > best[0]:
                best = (key, pts[-1], psi, Motion.FORWARD if fwd else Motion.BACKWARD)
        if best is None:
            return None
        _, (tx, ty), psi, motion = best
        fcfg = self.cfg.follower
        if self.cfg.backoff_turn_watched:
            fcfg = self._watched_turn_follower()
            self._backoff_watch = [self._floor_here(obs, self.cfg.proximity_floor),
                                   obs.tracking.stamp if obs.tracking is not None else -math.inf, None, th, psi]
        f = PathFollower([Waypoint(x, y, th, Motion.START), Waypoint(x, y, psi, Motion.TURN, wrap(psi - th)),
                          Waypoint(tx, ty, psi, motion)], fcfg)
        return f if f.segments else None

    def _backoff_turn_meets_floor(self, obs: Observation, f: PathFollower) -> bool:
        """While the turn of a turning back-off is being made: whether this frame's count is under the floor, or
        falls fast enough to be under it at the next frame (as exploring turns judge it)."""
        w, t = self._backoff_watch, obs.tracking
        seg = f.current
        if w is None or t is None or seg is None or seg.motion is not Motion.TURN or t.stamp <= w[1]:
            if seg is not None and seg.motion is not Motion.TURN:
                self._backoff_watch = None  # the turn is made: the straight move is the planner-free part
            return False
        last, w[2] = w[2], (t.stamp, t.associated, t.features)
        if t.associated < w[0]:
            return True
        a, lin = self.cfg.floor_anticipate, self.cfg.anticipate_linear
        if features_failing(t, None if last is None else (last[0], last[2]), self.cfg.feature_floor, a,
                            lin or self.cfg.features_lead > 0, max(1, self.cfg.features_lead)):
            return True
        return last is not None and last[0] < t.stamp and falls_under(t.associated, last[1], w[0], a, lin)

    def take_blacklist(self) -> list[tuple[float, float]] | None:
        """The blacklist if it changed since the last call (to publish), else None."""
        if not self.blacklist_changed:
            return None
        self.blacklist_changed = False
        return list(self.blacklist)

    # ---- phases -----------------------------------------------------------------------------------
    def _wait_pose(self, obs: Observation, dt: float) -> Step:
        if obs.pose is not None and not obs.pose.dead_reckoning and obs.tracking is not None \
                and obs.tracking.state.tracked:
            self._best = self._goal_distance(obs)
            self._start_place = (float(obs.pose.pose[0]), float(obs.pose.pose[1]))
            if self.cfg.survey_at_start and self.cfg.look_around and self._survey(obs):
                return self._exploring(obs, dt)
            self._set(Phase.PLANNING, "planning toward the goal")
            return self._planning(obs, dt)
        if obs.now - self.start_time > self.cfg.pose_timeout:
            state = obs.tracking.state.value if obs.tracking else "no tracking report"
            return self._finish(False, Cause.NO_POSE, f"no trusted VSLAM pose within {self.cfg.pose_timeout:g} s "
                                f"(tracking: {state})")
        return Step(STOP)

    def _planning(self, obs: Observation, dt: float) -> Step:
        if self._plan_pending or obs.now < self._retry_at or obs.pose is None:
            return Step(STOP)
        arrival = self._arrival(obs)
        if arrival == "done":
            return self._finish(True, Cause.REACHED, self._reached_words(obs))
        if arrival == "refine":
            self._begin_refine(obs)
        self._plan_pending = True
        self.plans += 1
        self._to_viewpoint = self._advance_watch = None
        if self._viewpoint is not None:  # route_viewpoint: a plan to the place that sees the route's entry
            (vx, vy), self._viewpoint_asked = self._viewpoint
            self._viewpoint = None
            self._asked_optimistic, self._asked_from, self._places_asked = False, obs.pose.pose, ()
            goal = Goal(vx, vy, tolerance_xy=self.goal.tolerance_xy, min_map_points=self.goal.min_map_points)
            return Step(STOP, plan=PlanAsk(obs.pose.pose, goal, self.plans))
        self._viewpoint_asked = None
        self._asked_optimistic, self._optimistic_next = self._optimistic_next or self.cfg.route_first, False
        self._asked_from = obs.pose.pose
        places = ()
        if self.cfg.route_progress or self.cfg.progress_along_route:
            places = ((self._start_place,) if self._start_place is not None else ()) + tuple(
                (float(x), float(y)) for x, y in self._round_ends[-self.cfg.route_places_max:])
        self._places_asked = places
        return Step(STOP, plan=PlanAsk(obs.pose.pose, self.goal, self.plans, self._asked_optimistic, places))

    def _following(self, obs: Observation, dt: float) -> Step:
        f = self._follower
        assert f is not None and obs.pose is not None
        blocked = self._path_blocked(obs, f)
        if blocked:
            fresh = obs.now - self._following_since < 0.5  # the new path was blocked from the start
            self._blocked_in_a_row = self._blocked_in_a_row + 1 if fresh else 1
            if self._blocked_in_a_row > self.cfg.max_blocked_replans:
                return self._finish(False, Cause.BLOCKED, f"{self._blocked_in_a_row} new paths in a row were "
                                    f"blocked at once (last: {blocked})")
            self._set(Phase.PLANNING, f"replanning: {blocked}")
            return Step(STOP)
        if self._backing_off and self._backoff_watch is not None and self._backoff_turn_meets_floor(obs, f):
            _, _, _, th0, psi = self._backoff_watch
            p = obs.pose.pose
            self._backoff_watch = None
            self._backoff_refused.append((p[0], p[1], psi))
            # rotate back the way it came (toward the heading it was tracking at), then replan
            self._follower = _turn_path(p, wrap(th0 - p[2]), self._watched_turn_follower())
            self._set(Phase.FOLLOWING, f"the back-off turn toward {psi:+.2f} rad met the map-point floor "
                      f"({obs.tracking.associated} associated): rotating back to {th0:+.2f} rad, then replanning")
            return Step(STOP)
        if self._advance_watch is not None and self._advance_meets_floor(obs):
            self._advance_watch = None
            t = obs.tracking
            self._round_exploration(obs, f"the watched advance stopped at the map-point floor ({t.associated} "
                                         f"associated, {t.features} features)")
            return Step(STOP)
        cmd = f.step(obs.pose.pose, dt)
        if cmd.off_path:
            self._set(Phase.PLANNING, f"replanning: {cmd.off_path}")
            return Step(STOP)
        if cmd.done and self._backing_off:
            self._backing_off = False
            self._set(Phase.PLANNING, "replanning after backing off")
            return Step(STOP)
        if cmd.done:
            arrival = self._arrival(obs)
            if arrival == "done":
                return self._finish(True, Cause.REACHED, self._reached_words(obs))
            if arrival == "refine":
                self._set(Phase.PLANNING, "at the end of the path")
                return Step(STOP)
            if self._advance_watch is not None:
                self._advance_watch = None
                self._round_exploration(obs, "at the end of a watched advance")
                return Step(STOP)
            if self._to_viewpoint is not None:
                entry, self._to_viewpoint = self._to_viewpoint, None
                self._round_exploration(obs, "at the viewpoint of the route's entry", self._entry_target(obs, entry))
                return Step(STOP)
            self._iteration_end(obs, "end of a partial path")
            return Step(STOP)
        return Step(cmd)

    def _exploring(self, obs: Observation, dt: float) -> Step:
        ex = self._explore
        assert ex is not None and obs.pose is not None
        cmd = ex.step(obs, dt)
        for c in ex.faced_centroids:  # a frontier counts as tried once a turn has faced it (not when only aimed at)
            self._count_attempt(c, obs.pose.pose)
        ex.faced_centroids.clear()
        if cmd is None and ex.final:
            self._explore = None
            arrival = self._arrival(obs)
            if arrival == "done":
                return self._finish(True, Cause.REACHED, self._reached_words(obs) + " after a watched final turn")
            if arrival == "refine":
                self._set(Phase.PLANNING, f"after the final turn to the goal heading ({ex.summary()})")
                return Step(STOP)
            self._set(Phase.PLANNING, f"replanning after the final turn to the goal heading ({ex.summary()})")
            return Step(STOP)
        if cmd is None:
            self._explore = None
            if ex.faced == 0 and not ex.turned:
                # nothing was explored: wait a little for the maps to change rather than replanning on the same
                self._retry_at = obs.now + self.cfg.plan_retry_delay
            self._set(Phase.PLANNING, f"replanning after proximity exploration ({ex.summary()})")
            return Step(STOP)
        return Step(cmd)

    def _recovering(self, obs: Observation, dt: float) -> Step:
        rec = self._recovery
        assert rec is not None
        if self._tracking_back(obs):
            self._recovery = None
            self.recoveries += 1
            self._set(Phase.PLANNING, f"tracking back ({rec.summary()}); replanning")
            return Step(STOP)
        cmd = rec.step(obs, dt)
        if cmd is None:
            return self._finish(False, Cause.TRACKING_LOST, rec.give_up_reason())
        return Step(cmd)

    # ---- helpers ----------------------------------------------------------------------------------
    def _iteration_end(self, obs: Observation, why: str) -> None:
        """A round of Algorithm 1 ended short of the goal: check progress, then proximity exploration; at the
        position of a goal with a heading, the watched final turn first (while attempts are left)."""
        if self._start_final_turn(obs, why):
            return
        d = self._goal_distance(obs)
        if obs.pose is not None:
            self._round_ends.append(obs.pose.pose[:2])
        known = int(np.count_nonzero(obs.grid.occupancy != _UNEXPLORED)) if obs.grid is not None else 0
        # a goal behind a wall is approached the way round it, further from it for a while: what the robot
        # learnt of the map counts as progress too
        learnt = known > self._known * (1.0 + self.cfg.progress_known)
        along = self.cfg.route_progress or self.cfg.progress_along_route
        route = self._route_here(obs) if along and self._route_places else None
        closer = d < self._best - self.cfg.progress_epsilon  # in straight line
        if route is not None:  # along the optimistic route, on the map the route was measured on
            ref = min((r for r in self._route_places if math.isfinite(r)), default=math.inf)
            closer = (closer and not self.cfg.route_progress) or route.distance < ref - self.cfg.progress_epsilon
        if closer or learnt:
            self._best, self._stall = min(d, self._best), 0
            self._known = max(known, self._known)
        else:
            self._stall += 1
            if self._stall >= self.cfg.no_progress_iterations:
                parts = [] if self.cfg.route_progress and route is not None else [
                    f"{self._best:.2f} m" + (" in straight line" if route is not None else "")]
                if route is not None:
                    parts.append("the start and every earlier round's end along the optimistic route")
                best = " or ".join(parts)
                self._finish(False, Cause.NO_PROGRESS, f"{self._stall} rounds without getting closer to the goal "
                             f"than {best} (last: {why})")
                return
        assert obs.pose is not None
        if self.cfg.route_viewpoint > 0 and self._begin_viewpoint(obs, why):
            return
        if self.cfg.watched_advance > 0 and self._begin_advance(obs, why):
            return
        self._round_exploration(obs, why)

    def _round_exploration(self, obs: Observation, why: str, first=None) -> None:
        """The proximity exploration of a round (or its look-back); `first`: a target faced before the others."""
        if self.cfg.look_back_every > 0 and self.travelled - self._looked_back_at >= self.cfg.look_back_every:
            back = self._look_around_targets(obs)
            if back:
                self._looked_back_at = self.travelled
                self.proximity_explorations += 1
                side = self._begin_look_back(obs, back, stay=self.cfg.survey_stay)
                self._set(Phase.EXPLORING, f"{why}; looking back {side} ({self.cfg.look_back_every:g} m driven since "
                          "the last look-back)")
                return
        targets = self._exploration_targets(obs)
        if first is not None:
            targets = [first] + [t for t in targets if t[1] is None or first[1] is None or _dist(t[1], first[1]) > 1e-9]
        self.proximity_explorations += 1
        back = self._look_around_targets(obs) if not targets and self.cfg.look_around else []
        if back:
            side = self._begin_look_back(obs, back)
            self._set(Phase.EXPLORING, f"{why}; proximity exploration looking back {side} (no frontier cluster in sight)")
            return
        self._explore = self._exploration(obs, obs.pose.pose, targets, self._floor_here(obs, self.cfg.proximity_floor))
        self._set(Phase.EXPLORING, f"{why}; proximity exploration toward {len(targets)} frontier clusters")

    def _begin_viewpoint(self, obs: Observation, why: str) -> bool:
        """route_viewpoint: when the optimistic route from here enters unexplored space out of line of sight within
        viewpoint_range, ask for a plan to a place that sees the entry (once per entry); False when it does not."""
        route = self._route_here(obs)
        if route is None or route.entry is None or obs.grid is None or obs.pose is None or obs.pose.dead_reckoning:
            return False
        p, e = obs.pose.pose, route.entry
        if _dist(p, e) > self.cfg.viewpoint_range or obs.grid.line_of_sight((p[0], p[1]), e, through_unknown=True):
            return False
        if any(_dist(e, q) <= self.cfg.route_entry_radius for q in self._viewpoint_entries):
            return False
        self._viewpoint_entries.append(e)
        vp = choose_viewpoint(obs.grid, (p[0], p[1]), e, self.cfg.route_viewpoint, self.cfg.viewpoint_clearance)
        if vp is None:
            return False
        self._viewpoint = (vp, e)
        self._set(Phase.PLANNING, f"{why}; the optimistic route enters unexplored space at ({e[0]:.2f}, {e[1]:.2f}), "
                  f"out of sight: planning to ({vp[0]:.2f}, {vp[1]:.2f}), which sees it")
        return True

    def _begin_advance(self, obs: Observation, why: str) -> bool:
        """watched_advance: turn toward the optimistic route's entry and drive toward it through known free space,
        watched on the live count (see NavConfig); False when there is no route, no room, or it advanced from here."""
        route = self._route_here(obs)
        if route is None or route.entry is None or obs.grid is None or obs.pose is None or obs.pose.dead_reckoning:
            return False
        x, y, th = obs.pose.pose
        if any(math.hypot(x - a, y - b) <= self.cfg.revisit_radius for a, b in self._advances):
            return False
        e = route.entry
        length = min(self.cfg.watched_advance, _dist((x, y), e) - 0.4)
        if length < 0.2:
            return False
        h = math.atan2(e[1] - y, e[0] - x)
        f = np.arange(1, int(length / 0.05) + 1) * 0.05
        xs, ys = x + f * math.cos(h), y + f * math.sin(h)
        good = obs.grid.state_at(xs, ys) == _FREE
        for i in range(len(f)):
            good[i] = good[i] and not obs.grid.blocked(xs[i:i + 1], ys[i:i + 1], self.cfg.blocked_radius + 0.05)[0]
        n = int(np.argmin(good)) if not good.all() else len(f)
        if n == 0 or f[n - 1] < 0.2:
            return False
        self._advances.append((x, y))
        tx, ty = float(xs[n - 1]), float(ys[n - 1])
        fcfg = replace(self._watched_turn_follower(), max_linear=min(self.cfg.follower.max_linear,
                                                                     self.cfg.advance_speed))
        fol = PathFollower([Waypoint(x, y, th, Motion.START), Waypoint(x, y, h, Motion.TURN, wrap(h - th)),
                            Waypoint(tx, ty, h, Motion.FORWARD)], fcfg)
        if not fol.segments:
            return False
        self._follower = fol
        self._following_since = obs.now
        self._advance_watch = [self._floor_here(obs, self.cfg.proximity_floor),
                               obs.tracking.stamp if obs.tracking is not None else -math.inf, None]
        self._set(Phase.FOLLOWING, f"{why}; advancing {f[n - 1]:.2f} m toward where the optimistic route enters "
                  f"unexplored space ({e[0]:.2f}, {e[1]:.2f}), watched (floor {self._advance_watch[0]})")
        return True

    def _advance_meets_floor(self, obs: Observation) -> bool:
        """During a watched advance: whether this frame's count is under the floor, or falls fast enough to be
        under it at the next frame, or the features fail (as exploring turns judge it)."""
        w, t = self._advance_watch, obs.tracking
        if w is None or t is None or t.stamp <= w[1]:
            return False
        last, w[1], w[2] = w[2], t.stamp, (t.stamp, t.associated, t.features)
        if t.associated < w[0]:
            return True
        a, lin = self.cfg.floor_anticipate, self.cfg.anticipate_linear
        if features_failing(t, None if last is None else (last[0], last[2]), self.cfg.feature_floor, a,
                            lin or self.cfg.features_lead > 0, max(1, self.cfg.features_lead)):
            return True
        return last is not None and falls_under(t.associated, last[1], w[0], a, lin)

    def _viewpoint_result(self, res: PlanResult, obs: Observation, entry: tuple[float, float]) -> None:
        """The planner's answer to a viewpoint plan: follow it, or (no path, or none needed) explore from here with
        the entry first when it is in sight. The round was counted when it ended."""
        self._plan_failures = 0
        f = PathFollower(list(res.path), self.cfg.follower) if res.status in (PlanStatus.OK, PlanStatus.PARTIAL) \
            else None
        if f is None or not f.segments:
            what = "no motion to the viewpoint" if f is not None else f"no path to the viewpoint ({res.message})"
            self._round_exploration(obs, what, self._entry_target(obs, entry))
            return
        self.path = list(res.path)
        self.planned_paths.append(self.path)
        self._follower, self._to_viewpoint = f, entry
        self._following_since = obs.now
        self._set(Phase.FOLLOWING, f"following a {'' if res.reaches_goal else 'partial '}path of {len(f.segments)} "
                  "motions to the viewpoint of the route's entry")

    def _survey(self, obs: Observation) -> bool:
        """Begin looking back from the start (survey_at_start); False when there is no way to."""
        back = self._look_around_targets(obs)
        if not back:
            return False
        side = self._begin_look_back(obs, back, stay=self.cfg.survey_stay)
        self._set(Phase.EXPLORING, f"looking back {side} from the start before planning"
                  + (" (staying there if the turn completes)" if self.cfg.survey_stay else ""))
        return True

    def _begin_look_back(self, obs: Observation, targets, stay: bool = False) -> str:
        """Begin the look-back toward `targets` (its own floor; `stay`: no rotating back once it completes) and
        remember which way round it turns from here; 'left' or 'right'."""
        p = obs.pose.pose
        left = wrap(targets[0][0] - p[2]) > 0
        self._looked_around.append((p[0], p[1], 1.0 if left else -1.0))
        floor = max(self.cfg.look_around_floor, self.goal.min_map_points)
        self._explore = self._exploration(obs, p, targets, self._floor_here(obs, floor))
        self._explore.stay = stay
        return "left" if left else "right"

    def _watched_turn_follower(self) -> FollowerConfig:
        """The follower of a watched turn: at the exploring turn speed (the floor is checked on every frame)."""
        f = self.cfg.follower
        return replace(f, turn_speed=min(f.turn_speed, self.cfg.exploration_turn_speed))

    def _floor_here(self, obs: Observation, floor: int) -> int:
        """A watched turn's floor: `floor`, or, standing where fewer are associated already, 90 % of that count (not
        below lambda)."""
        if obs.tracking is not None and obs.tracking.associated < floor:
            return max(self.goal.min_map_points, int(0.9 * obs.tracking.associated))
        return floor

    def _exploration(self, obs: Observation, pose: Pose2, targets, floor: int, final: bool = False) -> _Exploration:
        f = self.cfg.follower
        back = replace(f, turn_speed=min(f.turn_speed, self.cfg.return_turn_speed)) if self.cfg.return_turn_speed > 0 \
            else None
        ex = _Exploration(pose, targets, floor, obs.now, self._watched_turn_follower(), self.cfg.floor_wait,
                          max(self.cfg.floor_wait_min, self.goal.min_map_points), self.cfg.floor_resume,
                          self.cfg.floor_anticipate, final=final, feature_floor=self.cfg.feature_floor,
                          linear=self.cfg.anticipate_linear, return_fcfg=back, slow=self.cfg.anticipate_slow,
                          features_lead=self.cfg.features_lead,
                          choose=self._exploring_turn if self.cfg.turn_memory_radius > 0 and not final else None)
        ex.floor_stops = self._floor_stops  # shared: appended to as turns stop at the floor
        return ex

    def _at_goal_position(self, p) -> bool:
        """Whether p (x, y, ...) is within tolerance_xy of the position of a goal with a heading."""
        g = self.goal
        return g.has_theta and self.cfg.final_turn_attempts > 0 and _dist(p, (g.x, g.y)) <= g.tolerance_xy

    def _start_final_turn(self, obs: Observation, why: str) -> bool:
        """At the goal's position but not its heading: begin the watched final turn (the short way first, then
        the other way round), unless the attempts are used up or a turn from about here already met the floor
        that way; False when it does not begin one."""
        if obs.pose is None or obs.pose.dead_reckoning or not self._at_goal_position(obs.pose.pose):
            return False
        if len(self._final_turns) >= self.cfg.final_turn_attempts:
            return False
        p = obs.pose.pose
        short = wrap(self.goal.theta - p[2])
        ways = [short, short - math.copysign(2.0 * math.pi, short)]
        tried = {math.copysign(1.0, t) for t in self._final_turns}
        ways = [t for t in ways if math.copysign(1.0, t) not in tried and not self._beyond_a_floor_stop(p, 0.0, t)]
        if not ways:
            return False
        turn = ways[0]
        self._final_turns.append(turn)
        floor = self._floor_here(obs, self.cfg.proximity_floor)
        self._explore = self._exploration(obs, p, [(turn, None)], floor, final=True)
        self._set(Phase.EXPLORING, f"{why}: watched final turn of {turn:+.2f} rad to the goal heading "
                  f"{self.goal.theta:+.2f} (attempt {len(self._final_turns)}, floor {floor})")
        return True

    def _look_around_targets(self, obs: Observation) -> list[tuple[float, tuple[float, float] | None]]:
        """Two quarter turns the same way (half round), toward the side with more free space ahead of the camera
        (a wall nearer than the camera's range loses tracking); where a round already looked back, the other way
        round (look_around_both_ways) or none; none where both ways already met the floor."""
        p = obs.pose.pose
        done = {q[2] for q in self._looked_around if _dist(p, q) <= self.cfg.revisit_radius}
        if done and not self.cfg.look_around_both_ways:
            return []
        sides = []
        for sgn in (1.0, -1.0):
            h1, h2 = wrap(p[2] + sgn * math.pi / 2), wrap(p[2] + sgn * math.pi)
            if sgn in done or self._beyond_a_floor_stop(p, h1):
                continue
            sides.append((-_free_ahead(obs.grid, p, h1), sgn, [(h1, None), (h2, None)]))
        if not sides:
            return []
        sides.sort(key=lambda s: (s[0], -s[1]))
        return sides[0][2]

    def _exploration_targets(self, obs: Observation) -> list[tuple[float, tuple[float, float]]]:
        """Headings toward the frontier clusters within r that are in line of sight and not blacklisted; when
        there is none, toward the `far_targets` nearest ones in line of sight further away (rotating in place
        costs nothing, and standing with nothing to explore only waits for the maps to change)."""
        near = self._targets(obs, 0.0, self.cfg.exploration_radius)
        targets = near or self._targets(obs, self.cfg.exploration_radius, math.inf)[: self.cfg.far_targets]
        first = self._route_target(obs) if self.cfg.route_exploring or self.cfg.route_viewpoint > 0 else None
        if first is None:
            return targets
        return [first] + [t for t in targets if t[1] is None or first[1] is None or _dist(t[1], first[1]) > 1e-9]

    def _route_target(self, obs: Observation) -> tuple[float, tuple[float, float] | None] | None:
        """(heading, frontier centroid or None) of the place where the optimistic route from here enters unexplored
        space: the nearest frontier cluster within route_entry_radius of it (not blacklisted, in line of sight),
        else the entry itself in line of sight; None when there is neither, or it lies beyond a floor stop."""
        route = self._route_here(obs)
        if route is None or route.entry is None:
            return None
        return self._entry_target(obs, route.entry)

    def _entry_target(self, obs: Observation, e: tuple[float, float]) -> tuple[float, tuple[float, float] | None] | None:
        """_route_target's (heading, centroid or None) for the route entry e."""
        if obs.pose is None:
            return None
        p = obs.pose.pose
        for fr in sorted(obs.frontiers, key=lambda f: _dist(e, f.centroid)):
            c = fr.centroid
            if _dist(e, c) > self.cfg.route_entry_radius:
                break
            if _dist(p, c) < 1e-3 or self._blacklisted(c, p):
                continue
            if obs.grid is not None and not obs.grid.line_of_sight((p[0], p[1]), fr.target):
                continue
            h = math.atan2(c[1] - p[1], c[0] - p[0])
            return None if self._beyond_a_floor_stop(p, h) else (h, c)
        # with route_viewpoint, nothing known in the way is enough: the depth camera is blind within 0.4 m, so an
        # entry just ahead of the robot lies behind cells it cannot have seen
        if _dist(p, e) < 1e-3 or (obs.grid is not None and not obs.grid.line_of_sight(
                (p[0], p[1]), e, through_unknown=self.cfg.route_viewpoint > 0)):
            return None
        h = math.atan2(e[1] - p[1], e[0] - p[0])
        return None if self._beyond_a_floor_stop(p, h) else (h, None)

    def _targets(self, obs: Observation, r0: float, r1: float) -> list[tuple[float, tuple[float, float]]]:
        p = obs.pose.pose
        out: list[tuple[float, float, tuple[float, float]]] = []
        for fr in sorted(obs.frontiers, key=lambda f: _dist(p, f.centroid)):
            c = fr.centroid
            if not r0 <= _dist(p, c) < r1 or _dist(p, c) < 1e-3:
                continue
            if self._blacklisted(c, p):
                continue
            if obs.grid is not None and not obs.grid.line_of_sight((p[0], p[1]), fr.target):
                continue
            h = math.atan2(c[1] - p[1], c[0] - p[0])
            if self._beyond_a_floor_stop(p, h) and (self.cfg.turn_memory_radius <= 0
                                                    or self._exploring_turn(p, (h, c)) is None):
                continue
            out.append((abs(wrap(h - p[2])), h, c))
            if math.isinf(r1) and len(out) >= self.cfg.far_targets:
                break
        out.sort(key=lambda o: o[0])
        return [(h, c) for _, h, c in out]

    def _beyond_a_floor_stop(self, p: Pose2, h: float, turn: float | None = None, radius: float | None = None) -> bool:
        """Whether turning (the short way, or by `turn` when given) from p's heading to h passes a heading where an
        exploring turn from about here (within `radius`, default blacklist_radius), the same way round, already met
        the map-point floor (it would only meet it again)."""
        turn = wrap(h - p[2]) if turn is None else turn
        radius = self.cfg.blacklist_radius if radius is None else radius
        for x, y, th_from, th_stop in self._floor_stops:
            if math.hypot(p[0] - x, p[1] - y) > radius:
                continue
            stop = wrap(th_stop - p[2])  # where it stopped, relative to the heading now
            if self.cfg.turn_memory_radius > 0 and abs(turn) > math.pi and stop * turn < 0:
                stop += math.copysign(2.0 * math.pi, turn)  # a turn the long way reaches it past half a turn
            if abs(wrap(th_stop - th_from)) > 1e-3 and (stop * turn > 0) and abs(stop) <= abs(turn) + 1e-9 \
                    and (wrap(th_stop - th_from) * turn > 0):
                return True
        return False

    def _exploring_turn(self, p: Pose2, target: tuple[float, tuple[float, float] | None]) -> float | None:
        """turn_memory_radius: the signed turn from p toward an exploring turn's target (heading, frontier centroid
        or None): the short way round, or the other way round for a frontier's when the short way passes a floor
        stop from about here, preferring a way that passes none made within turn_memory_radius; None when every
        way passes one (the target is left out)."""
        h, c = target
        short = wrap(h - p[2])
        ways = [short] if c is None else [short, short - math.copysign(2.0 * math.pi, short)]
        ways = [t for t in ways if not self._beyond_a_floor_stop(p, h, t)]
        clear = [t for t in ways if not self._beyond_a_floor_stop(p, h, t, self.cfg.turn_memory_radius)]
        return (clear or ways or [None])[0]

    def _blacklisted(self, c: tuple[float, float], p) -> bool:
        """Whether the frontier cluster at c is blacklisted, or (blacklist_per_place) left out from about p."""
        r = self.cfg.blacklist_radius
        return any(_dist(c, b) < r for b in self.blacklist) or any(
            _dist(c, a) < r and _dist(p, a[3:5]) <= self.cfg.revisit_radius and a[2] >= self.cfg.blacklist_attempts
            for a in self._place_attempts)

    def _count_attempt(self, c: tuple[float, float], p) -> None:
        """A turn faced the frontier cluster at c from p: count it (and blacklist it, or with blacklist_per_place
        leave it out from about p, once it has blacklist_attempts)."""
        if self.cfg.blacklist_per_place:
            a = next((a for a in self._place_attempts if _dist(c, a) < self.cfg.blacklist_radius
                      and _dist(p, a[3:5]) <= self.cfg.revisit_radius), None)
            if a is None:
                a = [c[0], c[1], 0, p[0], p[1]]
                self._place_attempts.append(a)
            a[2] += 1  # left out from about here once it has enough (_blacklisted); never published
            return
        a = next((a for a in self._attempts if _dist(c, a) < self.cfg.blacklist_radius), None)
        if a is None:
            a = [c[0], c[1], 0]
            self._attempts.append(a)
        a[2] += 1
        if a[2] >= self.cfg.blacklist_attempts and not any(_dist(a, b) < 1e-6 for b in self.blacklist):
            self.blacklist.append((a[0], a[1]))
            self.blacklist_changed = True

    def _path_blocked(self, obs: Observation, f: PathFollower) -> str:
        if obs.grid is None:
            return ""
        pts = _sample_ahead(f, obs.pose.pose, self.cfg.blocked_skip, self.cfg.blocked_check_step)
        if pts.size == 0:
            return ""
        hit, where = obs.grid.blocked(pts[:, 0], pts[:, 1], self.cfg.blocked_radius)
        return f"path blocked by an obstacle at ({where[0]:.2f}, {where[1]:.2f})" if hit else ""

    def _lost(self, obs: Observation) -> bool:
        t = obs.tracking
        if t is None:
            return False
        if t.state is Tracking.LOST:
            return True
        return obs.now - t.stamp > self.cfg.tracking_timeout and self.phase is not Phase.PLANNING

    def _tracking_back(self, obs: Observation) -> bool:
        t = obs.tracking
        return (t is not None and t.state.tracked and obs.now - t.stamp <= self.cfg.tracking_timeout
                and obs.pose is not None and not obs.pose.dead_reckoning and t.stamp > self._last_lost_stamp)

    def _start_recovery(self, obs: Observation) -> None:
        t = obs.tracking
        silent = t is not None and t.state is not Tracking.LOST
        why = f"no tracking report for {obs.now - t.stamp:.1f} s" if silent else "tracking LOST"
        assert obs.pose is not None or self._last_pose is not None
        here = obs.pose.pose if obs.pose is not None else self._last_pose
        if self.recoveries >= self.cfg.max_recoveries:
            self._finish(False, Cause.TRACKING_LOST, f"{why} at ({here[0]:.2f}, {here[1]:.2f}) for the "
                         f"{self.recoveries + 1}th time in this mission: giving up")
            return
        ex = self._explore
        if ex is not None and ex.turning_out() and self.cfg.remember_exploring_losses:
            # an exploring turn lost tracking: like a floor stop, that turn is not made again from about here
            self._floor_stops.append((here[0], here[1], ex._turn_from, here[2]))
        self._follower = None
        self._backing_off = False
        self._backoff_watch = None
        self._explore = None
        self._recovery = _Recovery(here, self._well, self._retrace_target(here), obs.now, self.cfg, why, obs.grid)
        self._set(Phase.RECOVERING, f"{why} at ({here[0]:.2f}, {here[1]:.2f}): stopped, recovering")

    def _retrace_target(self, here: Pose2) -> Pose2 | None:
        """The well-tracked pose `retrace_distance` back along the way the robot came (or the oldest one)."""
        d = 0.0
        prev = here
        for p in reversed(self._trail):
            d += _dist(prev, p)
            prev = p
            if d >= self.cfg.retrace_distance:
                return p
        return self._trail[0] if self._trail else None

    def _account(self, obs: Observation) -> None:
        t = obs.tracking
        if t is not None and t.state is Tracking.LOST and t.stamp > self._last_lost_stamp:
            self._last_lost_stamp = t.stamp
            self.frames_lost += 1
        if obs.pose is None:
            return
        p = obs.pose.pose
        if self._counted_pose is None:
            self._counted_pose = p
        elif _dist(p, self._counted_pose) >= 0.02:  # steps of 2 cm: the pose's jitter at a standstill is no travel
            self.travelled += _dist(p, self._counted_pose)
            self._counted_pose = p
        self._last_pose = p
        if t is not None and t.state.tracked and t.associated >= self.cfg.well_tracked_points \
                and not obs.pose.dead_reckoning:
            self._well = p
            if not self._trail or _dist(self._trail[-1], p) >= 0.05:
                self._trail.append(p)
                if len(self._trail) > 100:
                    del self._trail[:50]

    def _goal_distance(self, obs: Observation) -> float:
        if obs.pose is None:
            return math.inf
        return _dist(obs.pose.pose, (self.goal.x, self.goal.y))

    def _reached(self, obs: Observation) -> bool:
        if obs.pose is None or obs.pose.dead_reckoning:
            return False
        g = self.goal
        if self._goal_distance(obs) > g.tolerance_xy:
            return False
        return not g.has_theta or abs(wrap(obs.pose.pose[2] - g.theta)) <= g.tolerance_theta

    def _arrival(self, obs: Observation) -> str:
        """"done" when the goal is reached: within its tolerances, and within tolerance_xy - goal_refine of its
        position unless the refining plans are used up; "refine" when it is within its tolerances but not that near
        and a refining plan is left (see NavConfig.goal_refine); "" when it is not reached."""
        if not self._reached(obs):
            return ""
        if self.cfg.goal_refine <= 0 or self._refines >= self.cfg.goal_refine_attempts:
            return "done"
        return "done" if self._goal_distance(obs) <= self.goal.tolerance_xy - self.cfg.goal_refine else "refine"

    def _begin_refine(self, obs: Observation) -> None:
        """The next plan request is a refining one (the caller is about to ask it)."""
        self._refines += 1
        self._refining = True
        self._viewpoint = None
        self.reason = (f"{self.reason}: the goal is within its tolerances but {self._goal_distance(obs):.3f} m from "
                       f"it; planning once more to get within {self.goal.tolerance_xy - self.cfg.goal_refine:.3f} m")

    def _refine_result(self, res: PlanResult, obs: Observation) -> bool:
        """The answer to a refining plan request: True when it ended the mission (reached, as it was: the plan does
        not bring the robot within tolerance_xy - goal_refine of the goal, or failed); False: handled as any plan
        (a path that does; the follower drives it and the mission ends at its end)."""
        g, tight = self.goal, self.goal.tolerance_xy - self.cfg.goal_refine
        if res.status is PlanStatus.OK and res.reaches_goal and res.path:
            end = res.path[-1]
            if _dist((end.x, end.y), (g.x, g.y)) <= tight + 1e-9 \
                    and (not g.has_theta or abs(wrap(end.theta - g.theta)) <= g.tolerance_theta):
                return False
        if not self._reached(obs):
            return False
        words = ("the plan to get nearer it ends as far from it" if res.status in (PlanStatus.OK, PlanStatus.PARTIAL)
                 else f"no plan to get nearer it: {res.status.value}")
        self._finish(True, Cause.REACHED, f"{self._reached_words(obs)} ({words})")
        return True

    def _reached_words(self, obs: Observation) -> str:
        p = obs.pose.pose
        return (f"goal reached: {self._goal_distance(obs):.3f} m"
                + (f", {abs(wrap(p[2] - self.goal.theta)):.2f} rad" if self.goal.has_theta else "") + " from it")

    def _set(self, phase: Phase, reason: str) -> None:
        self.phase, self.reason = phase, reason

    def _finish(self, success: bool, cause: Cause, reason: str) -> Step:
        self.outcome = Outcome(success, cause, reason)
        self._set(Phase.DONE, reason)
        self._follower = self._explore = self._recovery = None
        return Step(STOP, outcome=self.outcome)


def _free_ahead(grid: GridView | None, p: Pose2, h: float, reach: float = 3.0) -> float:
    """Free distance [m] from p along heading h on the grid, up to `reach` (reach when there is no grid)."""
    if grid is None:
        return reach
    d = np.arange(0.0, reach, 0.5 * grid.resolution)
    st = grid.state_at(p[0] + d * math.cos(h), p[1] + d * math.sin(h))
    stop = np.flatnonzero(st != _FREE)
    return float(d[stop[0]]) if stop.size else reach


def _sample_ahead(f: PathFollower, pose: Pose2, skip: float, step: float) -> np.ndarray:
    """Points of the straight motions still to drive, from `skip` metres ahead of the robot on."""
    pts: list[tuple[float, float]] = []
    travelled = 0.0
    for k, seg in enumerate(f.remaining_path()):
        if seg.motion is Motion.TURN:
            continue
        a = seg.start
        if k == 0:  # the segment being driven: from the robot's projection on it
            ux, uy = seg.end[0] - a[0], seg.end[1] - a[1]
            L = math.hypot(ux, uy)
            s = max(0.0, min(L, ((pose[0] - a[0]) * ux + (pose[1] - a[1]) * uy) / L)) if L > 0 else 0.0
            a = (a[0] + ux / L * s, a[1] + uy / L * s, a[2]) if L > 0 else a
        L = math.hypot(seg.end[0] - a[0], seg.end[1] - a[1])
        n = max(1, int(math.ceil(L / step)))
        for i in range(n + 1):
            d = travelled + L * i / n
            if d >= skip:
                pts.append((a[0] + (seg.end[0] - a[0]) * i / n, a[1] + (seg.end[1] - a[1]) * i / n))
        travelled += L
    return np.array(pts, float).reshape(-1, 2)


class _Exploration:
    """Proximity exploration at one pose: face each target heading in turn while the associated map points
    stay at or above the floor, then rotate back (retracing the rotation) to the heading it started at. A turn
    that meets the floor stops and waits up to `wait` seconds for a frame back at the floor (the VSLAM's keyframe
    of the new view), then goes on; otherwise it ends the turns there (a floor stop)."""

    def __init__(self, start: Pose2, targets: list[tuple[float, tuple[float, float]]], floor: int, now: float,
                 fcfg: FollowerConfig, wait: float = 0.0, wait_min: int = 0, resume: int = 0,
                 anticipate: float = 0.0, final: bool = False, feature_floor: int = 0, linear: bool = False,
                 return_fcfg: FollowerConfig | None = None, slow: float = 0.0, choose=None,
                 features_lead: int = 0):
        # choose(pose, target) -> signed turn toward the target, or None to leave it out (turn_memory_radius);
        # None: the short way round
        self.choose = choose
        self.stay = False  # when every target was faced, end there (no rotating back): survey_stay
        self.skipped = 0  # targets left out when their turn was to begin (choose)
        self.start, self.floor, self.fcfg, self.wait, self.wait_min = start, floor, fcfg, wait, wait_min
        self.return_fcfg = return_fcfg or fcfg  # of rotating back
        self.slow = slow  # fraction of the turn speed while the linear rule says the next frame is under the floor
        self._slowed, self._slow_stamp = False, -math.inf
        # the final turn to the goal heading: one target, given as a signed turn (either way round); when it
        # completes the robot stays there (no rotating back); a floor stop rotates back as usual
        self.final = final
        self.anticipate, self.linear = anticipate, linear
        self.features_lead = features_lead  # frames the features' linear rule looks ahead (0: as the count's rule)
        self._last_count: tuple[float, int] | None = None  # (stamp, associated) of the last new tracking frame
        self.feature_floor = feature_floor
        self._last_features: tuple[float, int] | None = None  # (stamp, features) of the last frame looked at
        self.featureless = 0  # turns stopped by the features (a plain wall ahead)
        self.stalled = ""  # why a turn stalled (the exploration ends there)
        self.resume = max(resume, floor)
        self.todo = list(targets)  # (heading, frontier centroid)
        self.faced = 0
        self.faced_centroids: list[tuple[float, float]] = []  # frontiers faced (the navigator counts them)
        self.stopped_by_floor = False
        self.pauses = 0  # waits at the floor
        self.resumed = 0  # ... after which the count came back and the turn went on
        self._turn: PathFollower | None = None
        self._target: tuple[float, tuple[float, float]] | None = None  # of the turn being made
        self._turn_started = now
        self._paused_since: float | None = None
        self._paused_stamp = -math.inf
        self._returning = False
        self._net = 0.0  # rotation so far [rad], unwrapped
        self._last_theta = start[2]
        self.turned = False  # a turn was started
        self.floor_stops: list[tuple[float, float, float, float]] = []  # (x, y, turned from, stopped at)
        self._turn_from = start[2]
        self._turn_total, self._net_at_turn = 0.0, 0.0  # the signed turn being made, and _net when it began

    def turning_out(self) -> bool:
        """Turning (or waiting at the floor) toward a target, not rotating back."""
        return not self._returning and self._target is not None

    def summary(self) -> str:
        todo = len(self.todo) + (1 if self._target is not None and not self._returning else 0)
        s = f"faced {self.faced} of {self.faced + todo}"
        if self.skipped:
            s += f" ({self.skipped} left out: every way round passes a floor stop)"
        if self.pauses:
            s += f", waited at the map-point floor {self.pauses} times ({self.resumed} went on)"
        if self.stalled:
            return s + f", {self.stalled}"
        if self.featureless:
            return s + ", stopped by the features (a plain view ahead)"
        return s + (", stopped at the map-point floor" if self.stopped_by_floor else "")

    def step(self, obs: Observation, dt: float) -> Command | None:
        pose = obs.pose.pose
        self._net += wrap(pose[2] - self._last_theta)
        self._last_theta = pose[2]
        t = obs.tracking
        self._judge_slow(t)
        if self._paused_since is not None:
            if t is not None and t.stamp > self._paused_stamp and t.associated >= self.resume:
                self._paused_since = None  # the count came back: go on toward the same heading
                self.resumed += 1
                if self.final:
                    left = self._target[0] - self._net
                elif self.choose is not None:  # the rest of the turn, the way round it was begun
                    left = self._turn_total - (self._net - self._net_at_turn)
                else:
                    left = wrap(self._target[0] - pose[2])
                self._turn = _turn_path(pose, left, self.fcfg)
                self._turn_started = obs.now
            elif obs.now - self._paused_since >= self.wait or (t is not None and t.associated < self.wait_min):
                self._paused_since = None
                self._floor_stop(pose, obs.now)
            else:
                return STOP
        elif not self._returning and self._turn is not None and t is not None and t.stamp > self._turn_started \
                and self._featureless(t):
            self.featureless += 1  # a plain wall ahead: no keyframe will bring points, rotate back at once
            self._floor_stop(pose, obs.now)
        elif not self._returning and self._turn is not None and t is not None and t.stamp > self._turn_started \
                and (t.associated < self.floor or self._next_under_floor(t)):
            if self.wait > 0 and t.associated >= self.wait_min:
                self.pauses += 1
                self._paused_since, self._paused_stamp = obs.now, t.stamp
                self._turn = None
                return STOP
            self._floor_stop(pose, obs.now)
        if self._turn is None:
            while not self._returning and self.todo and self._turn is None:
                target = self.todo.pop(0)
                if self.final:
                    turn = target[0]
                elif self.choose is not None:
                    turn = self.choose(pose, target)
                else:
                    turn = wrap(target[0] - pose[2])
                if turn is None:
                    self.skipped += 1
                    continue
                self._target, self._turn_total, self._net_at_turn = target, turn, self._net
                self._turn = _turn_path(pose, turn, self.fcfg)
                self._turn_from = pose[2]
                self.turned = True
                self._turn_started = obs.now
            if not self._returning and self._turn is None:
                self._begin_return(pose, obs.now)
            if self._turn is None:
                return None
        cmd = self._turn.step(pose, dt)
        if cmd.off_path:  # stalled (an obstacle met while turning): no turning on into it; rotate back
            self._turn = None
            self.stalled = cmd.off_path
            if self._returning:
                return None  # rotating back stalled too: the exploration ends here
            self._floor_stop(pose, obs.now)
            return STOP if self._turn is not None else None
        if cmd.done:
            self._turn = None
            if self._returning:
                return None
            self.faced += 1
            if self._target is not None and self._target[1] is not None:
                self.faced_centroids.append(self._target[1])
            self._target = None
            if self.final or (self.stay and not self.todo):
                return None  # at the goal heading (or the survey's last target, survey_stay): no rotating back
            return self.step(obs, dt)
        if self._slowed and not self._returning:
            return replace(cmd, angular=cmd.angular * self.slow)
        return cmd

    def _judge_slow(self, t: TrackingInfo | None) -> None:
        """On each new frame of a turn out: whether the linear rule says the next frame would be under the floor
        (associated) or the feature floor (`slow`; judged on the last frame's values, before the floor checks
        take this one's)."""
        if self.slow <= 0 or t is None or t.stamp <= self._slow_stamp:
            return
        self._slow_stamp = t.stamp
        lf, lc = self._last_features, self._last_count
        feat = (self.feature_floor > 0 and t.features >= 0 and lf is not None and lf[0] < t.stamp
                and falls_under(t.features, lf[1], self.feature_floor, 1.0, True))
        assoc = lc is not None and lc[0] < t.stamp and falls_under(t.associated, lc[1], self.floor, 1.0, True)
        self._slowed = self._turn is not None and (feat or assoc)  # applied to turns out only (step)

    def _featureless(self, t: TrackingInfo) -> bool:
        last = self._last_features
        if last is None or last[0] < t.stamp:
            self._last_features = (t.stamp, t.features)
        return features_failing(t, last, self.feature_floor, self.anticipate, self.linear or self.features_lead > 0,
                                max(1, self.features_lead))

    def _next_under_floor(self, t: TrackingInfo) -> bool:
        """Whether the count falls so that the next frame would be under the floor (`falls_under`)."""
        last, self._last_count = self._last_count, (t.stamp, t.associated)
        if last is None or last[0] >= t.stamp:
            return False
        return falls_under(t.associated, last[1], self.floor, self.anticipate, self.linear)

    def _floor_stop(self, pose: Pose2, now: float) -> None:
        self.stopped_by_floor = True
        self.floor_stops.append((pose[0], pose[1], self._turn_from, pose[2]))
        self._begin_return(pose, now)

    def _begin_return(self, pose: Pose2, now: float) -> None:
        self._returning = True
        f = self.return_fcfg
        self._turn = _turn_path(pose, -self._net, f) if abs(self._net) > f.angle_tolerance else None
        self._turn_started = now


def falls_under(count: int, last: int | None, floor: int, anticipate: float, linear: bool, lead: int = 1) -> bool:
    """Whether a count that fell from `last` (the previous frame's) to `count` is under `floor` at the next frame
    if it falls alike: the same ratio (count * count / last; only for a fast fall, under `anticipate` of last) or,
    `linear`, the same drop (2 count - last; for any fall), or with `lead` the same drop `lead` times (the frame that
    many ahead). False when off (anticipate 0) or last is unknown."""
    if anticipate <= 0 or last is None or last <= 0 or count >= last:
        return False
    if linear:
        return count + lead * (count - last) < floor
    return count < anticipate * last and count * count / last < floor


def features_failing(t: TrackingInfo, last: tuple[float, int] | None, floor: int, anticipate: float,
                     linear: bool = False, lead: int = 1) -> bool:
    """Whether a turn's frame `t` has fewer ORB features than `floor`, or they fall so that the next frame would be
    under it (`falls_under`; `last` = (stamp, features) of the last frame). False when off (floor 0) or the
    features are not known (-1)."""
    if floor <= 0 or t.features < 0:
        return False
    if t.features < floor:
        return True
    return last is not None and last[0] < t.stamp and falls_under(t.features, last[1], floor, anticipate, linear,
                                                                  lead)


def _turn_path(pose: Pose2, turn: float, fcfg: FollowerConfig) -> PathFollower:
    x, y, th = pose
    return PathFollower([Waypoint(x, y, th, Motion.START), Waypoint(x, y, wrap(th + turn), Motion.TURN, turn)], fcfg)


class _Recovery:
    """After LOST: stand still (VSLAM may relocalise by itself), turn back toward the last well-tracked heading,
    stand still, retrace (straight) toward the last well-tracked place, stand still; then give up."""

    def __init__(self, here: Pose2, well: Pose2 | None, back: Pose2 | None, now: float, cfg: NavConfig, why: str,
                 grid: GridView | None):
        self.cfg, self.why, self.here, self.well, self.back, self.grid = cfg, why, here, well, back, grid
        self.stage = "settle"
        self._until = now + cfg.recovery_settle
        self._move: PathFollower | None = None
        self.done_moves: list[str] = []

    def summary(self) -> str:
        return "after " + (", ".join(self.done_moves) if self.done_moves else "standing still")

    def give_up_reason(self) -> str:
        where = f"at ({self.here[0]:.2f}, {self.here[1]:.2f})"
        tried = ", ".join(self.done_moves) if self.done_moves else (
            "no recovery move possible: " + ("no well-tracked pose yet" if self.well is None else
                                             "already at the last well-tracked pose, no clear way back"))
        return f"{self.why} {where}; not recovered after standing still, {tried}"

    def step(self, obs: Observation, dt: float) -> Command | None:
        pose = obs.pose.pose if obs.pose is not None else self.here
        if self._move is not None:
            cmd = self._move.step(pose, dt)
            if not (cmd.done or cmd.off_path):
                return cmd
            self._move = None
            self._until = obs.now + self.cfg.recovery_wait
        if obs.now < self._until:
            return STOP
        if self.stage == "settle":
            self.stage = "turn_back"
            if self.well is not None:
                turn = wrap(self.well[2] - pose[2])
                # a little past it: where tracking degraded is not a sharp line
                turn += math.copysign(self.cfg.recovery_overshoot, turn)
                if abs(turn) > self.cfg.recovery_overshoot + self.cfg.follower.angle_tolerance:
                    self._move = _turn_path(pose, turn, self.cfg.follower)
                    self.done_moves.append(f"turning back {turn:+.2f} rad to the last well-tracked heading "
                                           f"{self.well[2]:+.2f}")
                    return self.step(obs, dt)
        if self.stage == "turn_back":
            self.stage = "retrace"
            b = self.back
            if b is not None:
                d = _dist(pose, b)
                if d > 0.05 and (self.grid is None or self.grid.line_of_sight(pose[:2], b[:2])):
                    f = min(1.0, self.cfg.retrace_distance / d)
                    tx, ty = pose[0] + f * (b[0] - pose[0]), pose[1] + f * (b[1] - pose[1])
                    heading = math.atan2(ty - pose[1], tx - pose[0])
                    # keep facing the way it faced there: drive backward when the place is behind that heading
                    back = abs(wrap(heading - b[2])) > math.pi / 2
                    th = wrap(heading + math.pi) if back else heading
                    path = [Waypoint(*pose, Motion.START), Waypoint(pose[0], pose[1], th, Motion.TURN,
                                                                     wrap(th - pose[2])),
                            Waypoint(tx, ty, th, Motion.BACKWARD if back else Motion.FORWARD)]
                    self._move = PathFollower(path, replace(self.cfg.follower, max_cross_track=0.5))
                    self.done_moves.append(f"retracing {f * d:.2f} m {'backward ' if back else ''}the way it came, "
                                           f"to ({tx:.2f}, {ty:.2f})")
                    return self.step(obs, dt)
        return None
