"""Algorithm 1 as a state machine, against a kinematic robot, a scripted planner and a scripted VSLAM."""

from __future__ import annotations

import math

import numpy as np
import pytest

from executive.follow import Motion, Waypoint
from executive.gridview import FREE, OCCUPIED, GridView
from executive.missions import Cause
from executive.navigator import (
    Frontier,
    Goal,
    NavConfig,
    Navigator,
    Observation,
    Phase,
    PlanResult,
    PlanStatus,
    Route,
    Tracking,
    TrackingInfo,
    falls_under,
    features_failing,
)
from executive.pose import PoseEstimate, wrap

DT = 0.05


def tft(start, x1, y1, th1=None):
    x0, y0, th0 = start
    d = math.atan2(y1 - y0, x1 - x0)
    path = [Waypoint(x0, y0, th0, Motion.START), Waypoint(x0, y0, d, Motion.TURN, wrap(d - th0)),
            Waypoint(x1, y1, d, Motion.FORWARD)]
    if th1 is not None:
        path.append(Waypoint(x1, y1, th1, Motion.TURN, wrap(th1 - d)))
    return path


class World:
    """Kinematic robot; tracking from `points(pose)`; the planner is a function of (world, start, goal)."""

    def __init__(self, planner, points=lambda p: 300, start=(0.0, 0.0, 0.0), frontiers=(), grid=None):
        self.pose = start
        self.t = 0.0
        self.planner, self.points = planner, points
        self.frontiers, self.grid = list(frontiers), grid
        self.log: list[tuple] = []
        self.plans: list = []
        self.lost_pose = None
        self.features = None  # pose -> ORB features of the frame (None: not known, -1)
        self.block = None  # (pose, commanded next pose) -> the pose reached (an obstacle in the way)

    def observe(self) -> Observation:
        n = self.points(self.pose)
        state = Tracking.LOST if n < 30 else Tracking.OK
        if state is Tracking.LOST and self.lost_pose is None:
            self.lost_pose = self.pose
        if state is Tracking.OK:
            self.lost_pose = None
        pose = PoseEstimate(self.pose if state is Tracking.OK else self.pose, self.t, self.t,
                            state is Tracking.LOST)
        f = self.features(self.pose) if self.features is not None else -1
        return Observation(self.t, pose, TrackingInfo(state, n, self.t, f), self.frontiers, self.grid)

    def run(self, nav: Navigator, seconds=200.0):
        while self.t < seconds:
            obs = self.observe()
            s = nav.step(obs, DT)
            if s.plan is not None:
                self.plans.append(s.plan)
                nav.plan_result(self.planner(self, s.plan.start, s.plan.goal), obs)
            if s.outcome is not None:
                return s.outcome
            c = s.command
            self.log.append((self.t, self.pose, c.linear, c.angular, nav.phase))
            x, y, th = self.pose
            nxt = (x + c.linear * math.cos(th) * DT, y + c.linear * math.sin(th) * DT, wrap(th + c.angular * DT))
            self.pose = nxt if self.block is None else self.block(self.pose, nxt)
            self.t += DT
        raise AssertionError("navigator did not finish")


def direct(world, start, goal):
    return PlanResult(PlanStatus.OK, tft(start, goal.x, goal.y, goal.theta if goal.has_theta else None), True)


def test_direct_path_reaches_the_goal_with_heading():
    w = World(direct)
    nav = Navigator(Goal(2.0, 1.0, 1.0, has_theta=True))
    out = w.run(nav)
    assert out.success and out.cause is Cause.REACHED and "goal reached" in out.reason
    assert math.hypot(w.pose[0] - 2, w.pose[1] - 1) < 0.15 and abs(wrap(w.pose[2] - 1.0)) < 0.5
    assert nav.replans == 0 and nav.proximity_explorations == 0
    assert nav.travelled == pytest.approx(math.hypot(2, 1), abs=0.1)


def test_partial_paths_proximity_exploration_and_replanning_until_success():
    """The planner only sees past the corner once the robot has faced the frontier there (new map points)."""
    state = {"seen": False}

    def planner(world, start, goal):
        if not state["seen"]:
            return PlanResult(PlanStatus.PARTIAL, tft(start, 1.0, 0.0), False, "most advanced state")
        return direct(world, start, goal)

    frontier = Frontier((1.0, 1.0), (1.0, 0.6))

    def points(p):  # facing the frontier (north) at the corner reveals it
        if math.hypot(p[0] - 1, p[1]) < 0.2 and abs(wrap(p[2] - math.pi / 2)) < 0.2:
            state["seen"] = True
        return 300

    w = World(planner, points, frontiers=[frontier])
    nav = Navigator(Goal(1.0, 2.0))
    out = w.run(nav)
    assert out.success, out
    assert nav.proximity_explorations == 1 and nav.replans >= 1
    phases = [e[4] for e in w.log]
    assert Phase.EXPLORING in phases and phases.index(Phase.EXPLORING) > phases.index(Phase.FOLLOWING)


def _one_partial_path_then_nothing(on: int = 1):
    """A planner: one partial path 1 m ahead (on its `on`-th request; nothing before), then nothing known."""
    calls = {"n": 0}

    def planner(world, start, goal):
        calls["n"] += 1
        if calls["n"] == on:
            return PlanResult(PlanStatus.PARTIAL, tft(start, 1.0, 0.0), False)
        return PlanResult(PlanStatus.NO_VALID_PATH, message="still unknown")

    return planner


def _frontier_beyond_the_floor_world() -> World:
    """One partial path 1 m ahead, then nothing known; a frontier at +90 degrees, but the associated points
    drop under 100 beyond +40 degrees."""
    points = lambda p: 80 if wrap(p[2]) > math.radians(40) else 400  # noqa: E731
    return World(_one_partial_path_then_nothing(), points, frontiers=[Frontier((1.0, 1.0), (1.0, 0.6))])


def test_proximity_exploration_stops_at_the_floor_and_rotates_back():
    """Facing a frontier at +90 degrees, but associated points drop under 100 beyond +40 degrees."""
    w = _frontier_beyond_the_floor_world()
    nav = Navigator(Goal(1.0, 3.0), NavConfig(no_progress_iterations=1))
    out = w.run(nav)
    assert out.cause is Cause.NO_PROGRESS
    headings = [e[1][2] for e in w.log if e[4] is Phase.EXPLORING]
    assert max(headings) < math.radians(40) + 0.25  # stopped close after the floor was crossed
    explore_end = [e for e in w.log if e[4] is Phase.EXPLORING][-1][1]
    assert abs(wrap(explore_end[2] - 0.0)) < 0.1  # rotated back to where it started


def test_an_exploring_turn_that_stalls_against_an_obstacle_rotates_back_and_the_mission_goes_on():
    """paper_env2 seed 4: an exploring turn beside the corridor wall met it and pushed on until the time limit
    (175 s). Here the robot cannot turn past +40 degrees (a wall): the turn stalls, is left as a floor stop and
    rotated back, and the round goes on (NO_PROGRESS after one round here, long before the time limit)."""

    w = _frontier_beyond_the_floor_world()
    w.points = lambda p: 400
    w.block = lambda p, n: (n[0], n[1], min(n[2], math.radians(40)))  # a wall: no turning past +40 degrees
    nav = Navigator(Goal(1.0, 3.0), NavConfig(no_progress_iterations=1))
    out = w.run(nav)
    assert out.cause is Cause.NO_PROGRESS and w.t < 40.0, (out, w.t)
    exploring = [e for e in w.log if e[4] is Phase.EXPLORING]
    assert abs(wrap(exploring[-1][1][2])) < 0.1  # rotated back to where it started
    assert any(abs(h - math.radians(40)) < 0.2 for _, _, _, h in nav._floor_stops)


def test_lost_stops_at_once_then_turning_back_recovers_and_the_mission_goes_on():
    """The final turn to +90 degrees loses tracking beyond +60 degrees, the first time only (VSLAM then knows
    more of the scene): the executive stops at once, turns back, tracking comes back, it replans and succeeds."""
    zone = {"entered": False, "left": False}

    def points(p):
        inside = p[0] > 0.5 and wrap(p[2]) > math.radians(60)
        if inside and not zone["left"]:
            zone["entered"] = True
            return 10
        if zone["entered"] and not inside:
            zone["left"] = True
        return 300

    w = World(direct, points)
    nav = Navigator(Goal(1.0, 0.0, math.pi / 2, has_theta=True))
    out = w.run(nav)
    assert out.success, out
    assert nav.frames_lost >= 1 and nav.replans >= 1 and nav.recoveries == 1
    first = next(i for i, e in enumerate(w.log) if e[4] is Phase.RECOVERING)
    assert w.log[first][2] == 0.0 and w.log[first][3] == 0.0  # stopped at once
    assert any(e[4] is Phase.RECOVERING and e[3] < 0 for e in w.log)  # turned back (clockwise)


def test_unrecoverable_loss_gives_up_with_a_clear_reason():
    lost = {"v": False}

    def points(p):  # once lost, never relocalised
        lost["v"] = lost["v"] or p[0] > 0.8
        return 10 if lost["v"] else 300

    w = World(direct, points)
    nav = Navigator(Goal(2.0, 0.0))
    out = w.run(nav)
    assert not out.success and out.cause is Cause.TRACKING_LOST
    assert "tracking LOST" in out.reason and "retracing 0.60 m backward" in out.reason, out.reason
    back = [e for e in w.log if e[4] is Phase.RECOVERING and e[2] < 0]
    assert back and min(e[1][0] for e in w.log[-5:]) < 0.3  # it did drive back the way it came


def test_a_path_blocked_by_a_new_obstacle_is_left_for_a_replan():
    occ = np.full((40, 60), FREE, np.uint8)
    grid = GridView(occ, 0.05, (-0.5, -1.0))
    blocked_grid = GridView(occ.copy(), 0.05, (-0.5, -1.0))
    blocked_grid.occupancy[20:22, 40:42] = OCCUPIED  # around (1.5, 0.05)

    def planner(world, start, goal):
        if world.grid is blocked_grid:  # around the obstacle
            return PlanResult(PlanStatus.OK, tft(start, 1.5, -0.6) + tft((1.5, -0.6, 0.0), 2.0, -0.6)[1:]
                              + tft((2.0, -0.6, 0.0), 2.0, 0.0)[1:], True)
        return direct(world, start, goal)

    w = World(planner, grid=grid)
    nav = Navigator(Goal(2.0, 0.0))
    orig = nav.step

    def step(obs, dt):
        if w.pose[0] > 0.5:
            w.grid = blocked_grid
        return orig(obs, dt)

    nav.step = step
    reasons = []
    orig_set = nav._set
    nav._set = lambda ph, r: (reasons.append(r), orig_set(ph, r))
    out = w.run(nav)
    assert out.success, out
    assert nav.replans == 1 and any("blocked" in r for r in reasons)
    assert all(not (1.35 < e[1][0] < 1.75 and abs(e[1][1]) < 0.2) for e in w.log)  # never drove through it


def test_no_progress_when_the_planner_never_moves_the_robot():
    w = World(lambda *a: PlanResult(PlanStatus.PARTIAL, [Waypoint(0, 0, 0, Motion.START)], False))
    nav = Navigator(Goal(3.0, 0.0), NavConfig(no_progress_iterations=3))
    out = w.run(nav)
    assert out.cause is Cause.NO_PROGRESS and nav.proximity_explorations == 2


def test_time_limit():
    w = World(lambda *a: PlanResult(PlanStatus.NO_MAP, message="no grid yet"))
    out = w.run(Navigator(Goal(3.0, 0.0), NavConfig(time_limit=5.0)))
    assert out.cause is Cause.TIME_LIMIT and "5 s" in out.reason


def test_plan_failures_in_a_row():
    w = World(lambda *a: PlanResult(PlanStatus.FAILED, message="no reply on robot/planner/plan"))
    out = w.run(Navigator(Goal(3.0, 0.0)))
    assert out.cause is Cause.PLAN_FAILED and "3 times" in out.reason and "no reply" in out.reason
    assert w.t == pytest.approx(2.0, abs=0.2)  # retried after 1 s each


def test_no_pose():
    w = World(direct, points=lambda p: 0)
    out = w.run(Navigator(Goal(3.0, 0.0), NavConfig(pose_timeout=2.0)))
    assert out.cause is Cause.NO_POSE and "lost" in out.reason


def test_frontiers_faced_again_and_again_are_blacklisted():
    w = World(lambda *a: PlanResult(PlanStatus.NO_VALID_PATH), frontiers=[Frontier((0.0, 1.0), (0.0, 0.5))])
    nav = Navigator(Goal(3.0, 0.0), NavConfig(no_progress_iterations=4))
    out = w.run(nav)
    assert out.cause is Cause.NO_PROGRESS
    assert nav.blacklist == [(0.0, 1.0)] and nav.take_blacklist() == [(0.0, 1.0)] and nav.take_blacklist() is None
    assert nav.proximity_explorations == 3


def test_frontiers_out_of_reach_or_sight_are_not_faced():
    occ = np.full((40, 40), FREE, np.uint8)
    occ[24, :] = OCCUPIED  # a wall at y ~ 0.2
    grid = GridView(occ, 0.05, (-1.0, -1.0))
    fr = [Frontier((0.0, 0.8), (0.0, 0.6)),  # behind the wall
          Frontier((3.0, 0.0), (2.8, 0.0)),  # beyond r
          Frontier((0.0, -0.8), (0.0, -0.6))]  # visible
    w = World(lambda *a: PlanResult(PlanStatus.NO_VALID_PATH), frontiers=fr, grid=grid)
    nav = Navigator(Goal(3.0, 0.0), NavConfig(no_progress_iterations=2))
    reasons = []
    orig_set = nav._set
    nav._set = lambda ph, r: (reasons.append(r), orig_set(ph, r))
    w.run(nav)
    assert any("toward 1 frontier clusters" in r for r in reasons), reasons
    headings = [e[1][2] for e in w.log if e[4] is Phase.EXPLORING]
    assert min(headings) < -1.4 and max(headings) < 0.05  # faced -90 degrees only


def test_paths_blocked_from_the_start_again_and_again_end_the_mission():
    occ = np.full((40, 60), FREE, np.uint8)
    occ[18:22, 40:42] = OCCUPIED  # on the straight line to the goal, which the scripted planner keeps returning
    w = World(direct, grid=GridView(occ, 0.05, (-0.5, -1.0)))
    nav = Navigator(Goal(2.0, 0.0), NavConfig(max_blocked_replans=3))
    out = w.run(nav)
    assert out.cause is Cause.BLOCKED and "blocked at once" in out.reason and nav.replans == 3


def test_a_start_too_close_to_an_obstacle_backs_off_along_the_axis_then_replans():
    occ = np.full((40, 40), FREE, np.uint8)
    occ[:, 23] = OCCUPIED  # a wall at x ~ 0.15..0.2, right ahead
    grid = GridView(occ, 0.05, (-1.0, -1.0))

    def planner(world, start, goal):
        if grid.clearance(start[0], start[1]) < 0.213:
            return PlanResult(PlanStatus.START_OCCUPIED, message="start within 0.213 m of an occupied cell")
        return direct(world, start, goal)

    w = World(planner, grid=grid)
    nav = Navigator(Goal(-0.4, -0.6))
    out = w.run(nav)
    assert out.success, out
    assert w.plans[1].start[0] < -0.1  # replanned from where it backed off to
    first_turn = next(i for i, e in enumerate(w.log) if e[3] != 0.0)
    assert any(e[2] < 0 for e in w.log[:first_turn])  # drove backward before turning: the view kept


def test_a_start_too_close_with_no_way_to_back_off_fails_as_a_plan_failure():
    occ = np.full((40, 40), FREE, np.uint8)
    occ[:, 23] = OCCUPIED
    occ[:, 16] = OCCUPIED  # walls ahead and behind
    w = World(lambda *a: PlanResult(PlanStatus.START_OCCUPIED, message="start occupied"),
              grid=GridView(occ, 0.05, (-1.0, -1.0)))
    out = w.run(Navigator(Goal(0.0, -0.6)))
    assert out.cause is Cause.PLAN_FAILED and "start occupied" in out.reason


def test_a_turn_that_met_the_floor_is_not_tried_again_from_the_same_place():
    w = _frontier_beyond_the_floor_world()
    nav = Navigator(Goal(1.0, 3.0), NavConfig(no_progress_iterations=4, blacklist_attempts=10, look_around=False))
    out = w.run(nav)
    assert out.cause is Cause.NO_PROGRESS and nav.proximity_explorations >= 3
    turning = [e for e in w.log if e[4] is Phase.EXPLORING and e[3] > 0]
    starts = [i for i, e in enumerate(turning) if i == 0 or turning[i - 1][0] < e[0] - 2 * DT]
    assert len(starts) == 1, "turned toward the same frontier again from where the floor had stopped it"


def test_a_partial_path_back_to_where_a_round_ended_is_asked_for_again_with_the_optimistic_route():
    """The state nearest the goal in straight line is a dead end at (1, 0); the way round starts at (0, -1). The
    plain plan always leads to the dead end; once a round ended there, the navigator asks for the optimistic
    route instead of going back (and forth) to it."""
    def planner(world, start, goal):
        if world.plans[-1].optimistic:
            if math.hypot(start[0], start[1] + 1.0) < 0.15:  # round the corner: the goal is in sight
                return direct(world, start, goal)
            return PlanResult(PlanStatus.PARTIAL, tft(start, 0.0, -1.0), False, "optimistic route")
        return PlanResult(PlanStatus.PARTIAL, tft(start, 1.0, 0.0), False, "most advanced state")

    w = World(planner)
    nav = Navigator(Goal(1.0, -3.0))
    out = w.run(nav)
    assert out.success, out
    ends = [(round(p.start[0], 1), round(p.start[1], 1), p.optimistic) for p in w.plans]
    assert ends[0][2] is False
    # back at the dead end at most once after the first round there, then the way round
    assert sum(1 for p in w.plans if p.optimistic) >= 2, ends
    x_dead = [e for e in w.log if math.hypot(e[1][0] - 1.0, e[1][1]) < 0.1]
    visits = sum(1 for a, b in zip(x_dead, x_dead[1:], strict=False) if b[0] - a[0] > 2 * DT) + bool(x_dead)
    assert visits == 1, f"went back to the dead end {visits - 1} times: {ends}"


def _lagging_keyframe_world(wait_frames: int, dip: int = 80, back: int = 500) -> tuple[World, dict]:
    """One partial path, then nothing; a frontier at +90 degrees. Beyond +40 degrees the view is new: the count
    falls under the floor (the VSLAM has no map points there yet) and comes back to `back` `wait_frames` frames
    later (its keyframe of the new view), whether the robot turns or stands still."""
    st = {"dipped_at": None, "faced": False}

    def points(p):
        if abs(wrap(p[2] - math.pi / 2)) < 0.1:
            st["faced"] = True
        if wrap(p[2]) <= math.radians(40):
            return 400
        if st["dipped_at"] is None:
            st["dipped_at"] = w.t
        return dip if w.t < st["dipped_at"] + wait_frames * DT - 1e-9 else back

    w = World(_one_partial_path_then_nothing(), points, frontiers=[Frontier((1.0, 1.0), (1.0, 0.6))])
    return w, st


def test_an_exploring_turn_waits_at_the_floor_for_the_new_view_and_goes_on():
    w, st = _lagging_keyframe_world(wait_frames=4)
    nav = Navigator(Goal(1.0, 3.0), NavConfig(no_progress_iterations=1, floor_wait=1.0))
    w.run(nav)
    assert st["faced"], "the turn gave up at the floor instead of waiting for the count to come back"
    stops = [e for e in w.log if e[4] is Phase.EXPLORING and e[3] == 0.0 and wrap(e[1][2]) > math.radians(40)]
    assert stops, "it did not stop turning while the count was under the floor"
    end = [e for e in w.log if e[4] is Phase.EXPLORING][-1][1]
    assert abs(wrap(end[2])) < 0.1  # then rotated back


def test_without_a_floor_wait_the_same_turn_stops_at_the_floor():
    w, st = _lagging_keyframe_world(wait_frames=4)
    nav = Navigator(Goal(1.0, 3.0), NavConfig(no_progress_iterations=1, floor_wait=0.0))
    w.run(nav)
    assert not st["faced"]


def test_a_floor_wait_that_runs_out_stops_the_turn_after_the_wait():
    w, st = _lagging_keyframe_world(wait_frames=1000)  # the count never comes back
    nav = Navigator(Goal(1.0, 3.0), NavConfig(no_progress_iterations=1, floor_wait=0.5))
    w.run(nav)
    assert not st["faced"]
    still = [e for e in w.log if e[4] is Phase.EXPLORING and e[2] == 0.0 and e[3] == 0.0]
    assert 0.5 - 2 * DT <= len(still) * DT <= 0.5 + 4 * DT  # waited about floor_wait, standing still


def test_a_frontier_never_faced_is_not_blacklisted():
    """The turn toward the frontier always meets the floor (the count never comes back): aiming at it is no
    attempt, so it stays a candidate for when the robot is elsewhere."""
    w = _frontier_beyond_the_floor_world()
    nav = Navigator(Goal(1.0, 3.0), NavConfig(no_progress_iterations=4, blacklist_attempts=1, floor_wait=0.2))
    out = w.run(nav)
    assert out.cause is Cause.NO_PROGRESS and nav.proximity_explorations >= 3
    assert nav.blacklist == [] and nav.take_blacklist() is None


def test_a_faced_frontier_counts_once_per_turn_and_a_blacklisted_one_is_not_faced_again():
    w = World(lambda *a: PlanResult(PlanStatus.NO_VALID_PATH), frontiers=[Frontier((0.0, 1.0), (0.0, 0.5))])
    nav = Navigator(Goal(3.0, 0.0), NavConfig(no_progress_iterations=5, blacklist_attempts=1, look_around=False))
    w.run(nav)
    assert nav.blacklist == [(0.0, 1.0)]
    turning = [e for e in w.log if e[4] is Phase.EXPLORING and e[3] > 0]
    starts = [i for i, e in enumerate(turning) if i == 0 or turning[i - 1][0] < e[0] - 2 * DT]
    assert len(starts) == 1, "faced a blacklisted frontier again"


def _occupied_then_ok(status: PlanStatus, answers: int):
    n = {"k": 0}

    def planner(world, start, goal):
        n["k"] += 1
        if n["k"] <= answers:
            return PlanResult(status, message=f"{status.value}: a cell within the footprint")
        return direct(world, start, goal)
    return planner


def test_a_goal_refused_as_occupied_a_few_times_is_asked_again_until_it_clears():
    w = World(_occupied_then_ok(PlanStatus.GOAL_OCCUPIED, 6))
    nav = Navigator(Goal(2.0, 0.0))
    out = w.run(nav)
    assert out.success, out
    assert len(w.plans) == 7


def test_a_start_refused_as_occupied_with_no_way_to_back_off_is_asked_again_until_it_clears():
    w = World(_occupied_then_ok(PlanStatus.START_OCCUPIED, 5))  # no grid: no back-off to compute
    out = w.run(Navigator(Goal(0.0, -0.6)))
    assert out.success, out
    assert len(w.plans) == 6


def test_a_goal_occupied_for_longer_than_the_horizon_fails_with_the_cause():
    w = World(lambda *a: PlanResult(PlanStatus.GOAL_OCCUPIED, message="goal (3, 0) is 0.1 m from an occupied cell"))
    out = w.run(Navigator(Goal(3.0, 0.0), NavConfig(occupied_horizon=8.0)))
    assert out.cause is Cause.PLAN_FAILED
    assert "goal was refused as occupied for 8." in out.reason and "0.1 m from an occupied cell" in out.reason
    assert 8.0 <= w.t <= 9.5 and len(w.plans) >= 8  # asked again about every plan_retry_delay


def _loses_tracking_turning_north_world() -> World:
    """Nothing to plan; a frontier at +90 degrees; turning beyond +40 degrees the count falls to 70 (above the
    floor of 50, not well tracked), beyond +50 degrees tracking is lost (back once turned back), every time."""
    def points(p):
        h = wrap(p[2])
        return 10 if h > math.radians(50) else 70 if h > math.radians(40) else 400

    w = World(lambda *a: PlanResult(PlanStatus.NO_VALID_PATH, message="nothing"), points,
              frontiers=[Frontier((0.0, 1.0), (0.0, 0.6))])
    return w


@pytest.mark.parametrize("remember", [True, False])
def test_a_turn_that_lost_tracking_is_not_made_again_from_the_same_place(remember):
    w = _loses_tracking_turning_north_world()
    # floor_anticipate off: it would stop the turn at the fall 400 -> 70 and never lose tracking (this is about a loss)
    nav = Navigator(Goal(3.0, 0.0), NavConfig(no_progress_iterations=4, blacklist_attempts=10, proximity_floor=50,
                                               remember_exploring_losses=remember, floor_anticipate=0.0))
    out = w.run(nav)
    if remember:
        assert nav.recoveries == 1 and out.cause is Cause.NO_PROGRESS, out
    else:
        assert nav.recoveries >= 2 or out.cause is Cause.TRACKING_LOST, out


def test_a_turn_that_meets_the_floor_far_under_it_rotates_back_without_waiting():
    w, st = _lagging_keyframe_world(wait_frames=4, dip=50)  # under floor_wait_min (60): too close to LOST
    nav = Navigator(Goal(1.0, 3.0), NavConfig(no_progress_iterations=1, floor_wait=1.0, floor_wait_min=60))
    w.run(nav)
    assert not st["faced"]
    still = [e for e in w.log if e[4] is Phase.EXPLORING and e[2] == 0.0 and e[3] == 0.0]
    assert len(still) <= 2


def _plain_wall_world() -> tuple[World, dict]:
    """As the lagging-keyframe world, but beyond +20 degrees the camera turns onto a plain wall: the count halves
    with every frame of the exploring turn (0.015 rad at 0.3 rad/s), and standing there it never comes back."""
    st = {"min": 10**6}

    def points(p):
        over = wrap(p[2]) - math.radians(20.0)
        n = 400 if over <= 0 else int(400 * 0.5 ** (over / 0.015))
        st["min"] = min(st["min"], n)
        return n

    return World(_one_partial_path_then_nothing(), points, frontiers=[Frontier((1.0, 1.0), (1.0, 0.6))]), st


@pytest.mark.parametrize("anticipate", [0.75, 0.0])
def test_a_count_falling_fast_stops_the_turn_a_frame_before_the_floor(anticipate):
    w, st = _plain_wall_world()
    nav = Navigator(Goal(1.0, 3.0), NavConfig(no_progress_iterations=1, floor_anticipate=anticipate))
    w.run(nav)
    if anticipate:
        assert st["min"] >= 100, f"the turn went on to {st['min']} points (floor 100)"
    else:  # the floor alone lets the turn run a frame under it (with a camera's latency: two): what anticipation is for
        assert st["min"] < 100
    assert w.lost_pose is None


def _corridor_world(points=lambda p: 300) -> World:
    """Nothing to plan, no frontier; a wall 0.3 m to the robot's left (north), open space to its right."""
    occ = np.full((60, 60), FREE, np.uint8)
    occ[36, :] = OCCUPIED  # y ~ 0.3
    return World(lambda *a: PlanResult(PlanStatus.NO_VALID_PATH, message="no valid motion"), points,
                 grid=GridView(occ, 0.05, (-1.5, -1.5)))


@pytest.mark.parametrize("both_ways", [False, True])
def test_with_no_frontier_in_sight_a_round_looks_back_the_open_way_first_once_per_place(both_ways):
    """The open way first (right, away from the wall); with look_around_both_ways a later round from the same place
    looks back the other way round (left, toward the wall), once each."""
    w = _corridor_world()
    nav = Navigator(Goal(3.0, 0.0), NavConfig(no_progress_iterations=3, look_around_both_ways=both_ways))
    out = w.run(nav)
    assert out.cause is Cause.NO_PROGRESS
    ex = [e for e in w.log if e[4] is Phase.EXPLORING]
    first_left = next((e[0] for e in ex if e[1][2] > 0.1), math.inf)
    assert min(e[1][2] for e in ex if e[0] < first_left) < -1.4  # turned right (clockwise) first, away from the wall
    assert any(abs(wrap(e[1][2] - math.pi)) < 0.15 for e in ex)  # looked back
    assert abs(wrap(ex[-1][1][2])) < 0.1  # then turned back
    for sign in (-1, 1):
        turning = [e for e in w.log if e[4] is Phase.EXPLORING and e[3] * sign > 0]
        starts = [i for i, e in enumerate(turning) if i == 0 or turning[i - 1][0] < e[0] - 2 * DT]
        if sign < 0 or both_ways:  # a look-back is two quarter turns one way, then the rotation back the other way
            assert len(starts) == (1 if not both_ways else 2), (sign, len(starts))
    if both_ways:
        assert first_left < math.inf and max(e[1][2] for e in ex) > 1.4  # looked back left too
    else:
        assert first_left == math.inf and max(e[1][2] for e in ex) < 0.1  # never toward the wall


@pytest.mark.parametrize("survey", [True, False])
def test_survey_at_start_looks_back_from_the_start_before_the_first_plan(survey):
    """The open way (right, away from the wall at the robot's left), half round, and back; then plan and go."""
    w = _corridor_world()
    w.planner = direct
    nav = Navigator(Goal(1.0, -0.5), NavConfig(survey_at_start=survey))
    out = w.run(nav)
    assert out.success, out
    before = [e for e in w.log if e[4] is Phase.EXPLORING]
    if survey:
        assert min(e[1][2] for e in before) < -1.4 and any(abs(wrap(e[1][2] - math.pi)) < 0.15 for e in before)
        assert abs(wrap(before[-1][1][2])) < 0.1  # turned back before the plan
        assert w.plans and all(abs(e[1][0]) < 1e-6 for e in before)  # in place
    else:
        assert not before


def test_looking_back_uses_its_own_floor():
    """Looking back, the count dips to 85 (under the proximity floor, above look_around_floor) at -90 degrees, over
    a few frames. Which floor the turn keeps is tested alone: anticipation off (a ramp of 21 a frame into the dip at
    85 is, by the linear rule, a fall to 64 next: the turn would stop there under either floor)."""

    def pts(p):
        d = abs(wrap(p[2] + math.pi / 2))
        return 85 if d < 0.3 else int(85 + 215 * min(1.0, (d - 0.3) / 0.3))

    for floor, looked in ((80, True), (90, False)):
        w = _corridor_world(pts)
        nav = Navigator(Goal(3.0, 0.0), NavConfig(no_progress_iterations=2, look_around_floor=floor, floor_wait=0.3,
                                                  look_around_both_ways=False,  # the right side only
                                                  floor_anticipate=0.0))
        w.run(nav)
        back = any(abs(wrap(e[1][2] - math.pi)) < 0.15 for e in w.log if e[4] is Phase.EXPLORING)
        assert back is looked, floor


@pytest.mark.parametrize("back_speed", [0.0, 0.6])
def test_a_look_back_turns_out_slowly_and_rotates_back_at_the_return_turn_speed(back_speed):
    w = _corridor_world()
    nav = Navigator(Goal(3.0, 0.0), NavConfig(no_progress_iterations=2, look_around_both_ways=False,
                                              return_turn_speed=back_speed))
    w.run(nav)
    out = [abs(e[3]) for e in w.log if e[4] is Phase.EXPLORING and e[3] < 0]  # clockwise: the open way
    back = [e[3] for e in w.log if e[4] is Phase.EXPLORING and e[3] > 0]
    slow = NavConfig().exploration_turn_speed
    assert out and max(out) <= slow + 1e-9
    assert back and max(back) <= max(slow, back_speed) + 1e-9 and (max(back) > 0.5) is (back_speed > 0)
    assert abs(wrap(w.pose[2])) < 0.1  # back at the heading it started at


def test_no_look_back_when_disabled():
    w = _corridor_world()
    w.run(Navigator(Goal(3.0, 0.0), NavConfig(no_progress_iterations=2, look_around=False)))
    assert all(e[3] == 0.0 for e in w.log)


def _beside_a_wall_world(backoff_turning: bool):
    occ = np.full((40, 40), FREE, np.uint8)
    occ[23, :] = OCCUPIED  # a wall at y ~ 0.15..0.2 along the robot's axis (heading east), on its left
    grid = GridView(occ, 0.05, (-1.0, -1.0))

    def planner(world, start, goal):
        if grid.clearance(start[0], start[1]) < 0.213:
            return PlanResult(PlanStatus.START_OCCUPIED, message="start within 0.213 m of an occupied cell")
        return direct(world, start, goal)

    return World(planner, grid=grid), Navigator(Goal(0.5, -0.6), NavConfig(backoff_turning=backoff_turning,
                                                                            occupied_horizon=10.0))


def test_a_start_too_close_to_a_wall_beside_it_turns_and_backs_off_away_from_it():
    w, nav = _beside_a_wall_world(True)
    out = w.run(nav)
    assert out.success, out
    assert w.plans[1].start[1] < -0.05  # moved away from the wall before replanning
    assert max(e[1][1] for e in w.log) < 0.02  # never toward it


def test_a_start_too_close_to_a_wall_beside_it_without_turning_back_off_fails_after_the_horizon():
    w, nav = _beside_a_wall_world(False)
    out = w.run(nav)
    assert out.cause is Cause.PLAN_FAILED and "start was refused as occupied" in out.reason


@pytest.mark.parametrize("resume, faced", [(300, False), (150, True)])
def test_a_turn_goes_on_after_a_floor_wait_only_when_the_count_is_back_well_above_the_floor(resume, faced):
    """After the wait the new view associates 200 only (a poor view): under floor_resume the turn rotates back."""
    w, st = _lagging_keyframe_world(wait_frames=4, back=200)
    w.run(Navigator(Goal(1.0, 3.0), NavConfig(no_progress_iterations=1, floor_resume=resume, look_around=False)))
    assert st["faced"] is faced


@pytest.mark.parametrize("no_shuttle", [True, False])
def test_no_shuttling_when_the_optimistic_route_also_leads_back_to_where_a_round_ended(no_shuttle):
    """Both the plain partial path and the optimistic route lead to the other of A = (1, 0) and B = (-1, 0)
    (to A from the start): each end of the corridor looks like the way on from the other."""
    def planner(world, start, goal):
        x = -1.0 if start[0] > 0.5 else 1.0
        return PlanResult(PlanStatus.PARTIAL, tft(start, x, 0.0), False, "partial")

    w = World(planner)
    nav = Navigator(Goal(0.0, 3.0), NavConfig(no_progress_iterations=6, no_shuttle=no_shuttle, look_around=False,
                                               time_limit=150.0))
    out = w.run(nav)
    xs = [e[1][0] for e in w.log]
    crossings = sum(1 for a, b in zip(xs, xs[1:], strict=False) if (a - 0.0) * (b - 0.0) < 0)
    if no_shuttle:
        assert out.cause is Cause.NO_PROGRESS and crossings <= 2, (out, crossings)
    else:
        assert crossings > 2


# ---- progress along the optimistic route (PlanResult.route_start / route_end) ----------------------------------
# A corridor along y = 0 with the goal (0, 3) behind its north wall; the way round is east, through an opening at
# x = 5: the optimistic route's distance from (x, y) in the corridor is (5 - x) + 8 whatever y (the corridor's north
# side under the goal is a dead end), while the straight line to the goal grows as the robot goes east.
def _route(x: float, y: float, grow: float = 0.0) -> Route:
    return Route(abs(5.0 - x) + 8.0 + grow, (5.0, 1.0))


def _corridor_planner(dead_end: bool, grow: float = 0.0):
    """Plain plans: the state nearest the goal in straight line, (x, 0.8) below it, while the robot is in the
    corridor's middle (dead_end), else 1 m further east; optimistic ones: 1 m further east. From x >= 4.5 the
    goal is in sight (a plan reaching it). Each plan's map lengthens every route by `grow` more (walls seen)."""
    def planner(world, start, goal):
        x, y = start[0], start[1]
        if x >= 4.5:
            return direct(world, start, goal)
        g = grow * len(world.plans)
        places = tuple(_route(px, py, g).distance for px, py in world.plans[-1].route_places)
        if dead_end and not world.plans[-1].optimistic:
            if y > 0.5:
                return PlanResult(PlanStatus.NO_VALID_PATH, message="nothing nearer the goal",
                                  route_start=_route(x, y, g), route_places=places)
            end = (x, 0.8)
        else:
            end = (x + 1.0, 0.0)
        return PlanResult(PlanStatus.PARTIAL, tft(start, *end), False, "partial", _route(x, y, g), _route(*end, g),
                          places)
    return planner


@pytest.mark.parametrize("route_progress", [True, False])
def test_progress_is_judged_along_the_optimistic_route_not_in_straight_line(route_progress):
    """Going east is the way round: the straight line to the goal grows every round (no progress in straight
    line), the optimistic route's distance falls."""
    w = World(_corridor_planner(dead_end=False))
    nav = Navigator(Goal(0.0, 3.0), NavConfig(no_progress_iterations=3, look_around=False,
                                               route_progress=route_progress))
    out = w.run(nav)
    if route_progress:
        assert out.success, out
        assert nav.proximity_explorations >= 4
    else:
        assert out.cause is Cause.NO_PROGRESS and "3 rounds" in out.reason, out


@pytest.mark.parametrize("along", [True, False])
def test_progress_along_route_counts_a_round_closer_along_the_route_as_progress_too(along):
    """progress_along_route (the default is route_progress off): going east is no progress in straight line but is
    along the optimistic route, so the robot keeps going round; partial paths are still judged by where rounds
    ended (with the dead end below the goal the robot goes into it first, as without route_progress)."""
    w = World(_corridor_planner(dead_end=False))
    nav = Navigator(Goal(0.0, 3.0), NavConfig(no_progress_iterations=3, look_around=False, progress_along_route=along))
    out = w.run(nav)
    if along:
        assert out.success, out
    else:
        assert out.cause is Cause.NO_PROGRESS and "3 rounds" in out.reason and "straight line" not in out.reason, out
    w = World(_corridor_planner(dead_end=True))
    nav = Navigator(Goal(0.0, 3.0), NavConfig(no_progress_iterations=3, look_around=False, progress_along_route=along))
    out = w.run(nav)
    east = next((e[0] for e in w.log if e[1][0] >= 4.45), math.inf)
    assert max(e[1][1] for e in w.log if e[0] < east) > 0.6
    if along and not out.success:
        assert "in straight line or the start and every earlier round's end" in out.reason, out


def test_route_progress_compares_places_on_one_map_when_every_route_grows():
    """Every new map lengthens every optimistic route by 3 m (walls seen where the routes went): measured against
    the least route distance so far the robot would never get closer; against where earlier rounds ended, on the
    same map, each round east does."""
    w = World(_corridor_planner(dead_end=False, grow=3.0))
    nav = Navigator(Goal(0.0, 3.0), NavConfig(no_progress_iterations=3, look_around=False, route_progress=True))
    out = w.run(nav)
    assert out.success, out
    last = [p for p in w.plans if p.route_places][-1]
    assert last.route_places[0] == (0.0, 0.0) and len(last.route_places) >= 4, last  # the start, then round ends


@pytest.mark.parametrize("route_progress", [True, False])
def test_a_partial_path_no_nearer_along_the_optimistic_route_is_asked_for_again_optimistically(route_progress):
    """The plain plan's end (x, 0.8) is nearer the goal in straight line and a place no round has ended at, but
    no nearer along the optimistic route than the start: the navigator asks for the optimistic route at once,
    and never goes into the dead end."""
    w = World(_corridor_planner(dead_end=True))
    nav = Navigator(Goal(0.0, 3.0), NavConfig(no_progress_iterations=3, look_around=False,
                                               route_progress=route_progress))
    out = w.run(nav)
    east = next((e[0] for e in w.log if e[1][0] >= 4.45), math.inf)  # the goal in sight from there on
    north = max(e[1][1] for e in w.log if e[0] < east)
    if route_progress:
        assert out.success, out
        assert w.plans[1].optimistic and north < 0.2, (w.plans[:2], north)
    else:
        assert not out.success and north > 0.6, (out, north)


@pytest.mark.parametrize("backtrack", [0.25, 0.0])
def test_a_partial_path_leading_back_along_the_optimistic_route_is_asked_for_again_optimistically(backtrack):
    """Plain plans lead 1 m west and up to the corridor's north side (nearer the goal in straight line, never where a
    round ended, 1 m farther along the optimistic route); optimistic ones 1 m east, the way round. With
    route_backtrack the navigator asks for the optimistic route each time and goes round; without it the robot
    follows the plain paths west."""
    def planner(world, start, goal):
        x, y = start[0], start[1]
        if x >= 4.5:
            return direct(world, start, goal)
        end = (x + 1.0, 0.0) if world.plans[-1].optimistic else (x - 1.0, 0.8)
        return PlanResult(PlanStatus.PARTIAL, tft(start, *end), False, "partial", _route(x, y), _route(*end))

    w = World(planner)
    nav = Navigator(Goal(0.0, 3.0), NavConfig(look_around=False, route_backtrack=backtrack, time_limit=150.0))
    out = w.run(nav)
    west = min(e[1][0] for e in w.log)
    if backtrack:
        assert out.success and west > -0.1, (out, west)
        assert not w.plans[0].optimistic and w.plans[1].optimistic, w.plans[:2]
    else:
        assert not out.success and west < -0.9 and not any(p.optimistic for p in w.plans), (out, west)


def test_the_route_of_a_place_is_the_last_plans_from_its_start_or_to_its_end():
    """The progress test takes the optimistic route of the place the robot stands at: the plan's start (a round
    ending there) or its path's end (a round ending at the end of the path), within route_match_radius."""
    nav = Navigator(Goal(0.0, 3.0), NavConfig(route_progress=True))
    obs = Observation(0.0, PoseEstimate((1.0, 0.0, 0.0), 0.0, 0.0, False), TrackingInfo(Tracking.OK, 300, 0.0))
    nav.phase = Phase.PLANNING
    nav._asked_from = (1.0, 0.0, 0.0)
    nav.plan_result(PlanResult(PlanStatus.PARTIAL, tft((1.0, 0.0, 0.0), 2.0, 0.0), False, "", Route(12.0),
                               Route(11.0, (5.0, 1.0))), obs)
    at = lambda x, y: Observation(0.0, PoseEstimate((x, y, 0.0), 0.0, 0.0, False), None)  # noqa: E731
    assert nav._route_here(at(1.1, 0.0)).distance == 12.0
    assert nav._route_here(at(1.95, 0.1)) == Route(11.0, (5.0, 1.0))
    assert nav._route_here(at(1.5, 0.0)) is None


@pytest.mark.parametrize("route_exploring", [True, False])
def test_the_exploring_turn_faces_first_the_frontier_the_optimistic_route_passes_through(route_exploring):
    """Two frontier clusters within r: one 45 degrees left (the shortest turn), one 80 degrees right, where the
    optimistic route from the path's end enters unexplored space. The round's first exploring turn faces the
    route's (right); without route_exploring the nearest turn (left) comes first."""
    calls = {"n": 0}

    def planner(world, start, goal):
        calls["n"] += 1
        if calls["n"] == 1:
            return PlanResult(PlanStatus.PARTIAL, tft(start, 1.0, 0.0), False, "", Route(9.0), Route(8.0, entry))
        return PlanResult(PlanStatus.NO_VALID_PATH, message="still unknown", route_start=Route(8.0, entry))

    left = (1.0 + math.cos(math.radians(45)), math.sin(math.radians(45)))
    entry = (1.0 + math.cos(math.radians(-80)), math.sin(math.radians(-80)))
    near_entry = (entry[0] + 0.1, entry[1] - 0.1)
    w = World(planner, frontiers=[Frontier(left, left), Frontier(near_entry, near_entry)])
    nav = Navigator(Goal(5.0, -5.0), NavConfig(no_progress_iterations=1, look_around=False, route_progress=True,
                                               route_exploring=route_exploring))
    w.run(nav)
    turning = [e for e in w.log if e[4] is Phase.EXPLORING and abs(e[3]) > 0]
    assert turning, "no exploring turn"
    assert (turning[0][3] < 0) is route_exploring, turning[0]


def test_the_route_target_is_the_entry_itself_when_no_frontier_cluster_lies_near_it():
    nav = Navigator(Goal(5.0, -5.0), NavConfig(route_exploring=True))
    nav._routes = [(0.0, 0.0, Route(8.0, (0.0, -1.0)))]
    obs = Observation(0.0, PoseEstimate((0.0, 0.0, 0.0), 0.0, 0.0, False), TrackingInfo(Tracking.OK, 300, 0.0),
                      [Frontier((1.0, 0.0), (1.0, 0.0))])
    h, c = nav._route_target(obs)
    assert h == pytest.approx(-math.pi / 2) and c is None
    assert nav._exploration_targets(obs)[0] == (h, None) and len(nav._exploration_targets(obs)) == 2
    nav._routes = []
    assert nav._route_target(obs) is None


def position_only(world, start, goal):
    """The planner when the goal heading predicts fewer than lambda (a view never taken): a PARTIAL path to the
    goal's position with a free heading; from there, a path that does not move the robot."""
    if math.hypot(start[0] - goal.x, start[1] - goal.y) < 0.05:
        return PlanResult(PlanStatus.PARTIAL, [Waypoint(*start, Motion.START)], False, "goal heading not reached")
    return PlanResult(PlanStatus.PARTIAL, tft(start, goal.x, goal.y), False, "goal heading not reached")


def test_goal_heading_never_seen_is_reached_by_a_watched_final_turn_that_waits_for_the_keyframe():
    """At the goal's position the turn toward the unseen goal heading sees the count fall under the floor (90):
    it stops and stands still until the VSLAM's keyframe there associates 400, then turns on to the goal heading
    and the mission succeeds; no proximity exploration, no frame lost. With the final turn off the robot only
    explores and replans at the goal's position until NO_PROGRESS."""
    low = {"frames": 0}

    def points(p):
        if math.hypot(p[0] - 1.0, p[1]) < 0.2 and wrap(p[2]) > 0.8:
            if low["frames"] < 6:
                low["frames"] += 1
                return 90  # under the floor 100, above floor_wait_min: wait for the keyframe
            return 400  # the keyframe's new points
        return 300

    w = World(position_only, points)
    nav = Navigator(Goal(1.0, 0.0, math.pi / 2, has_theta=True))
    out = w.run(nav)
    assert out.success and out.cause is Cause.REACHED and "after a watched final turn" in out.reason, out.reason
    assert abs(wrap(w.pose[2] - math.pi / 2)) < 0.1 and nav.frames_lost == 0
    assert nav.proximity_explorations == 0 and nav._final_turns == [pytest.approx(math.pi / 2, abs=0.05)]
    waits = [e for e in w.log if e[4] is Phase.EXPLORING and e[2] == 0.0 and e[3] == 0.0]
    assert len(waits) >= 5  # stood still at the floor, several frames
    turning = [e for e in w.log if e[4] is Phase.EXPLORING and e[3] != 0.0]
    assert turning and max(abs(e[3]) for e in turning) <= NavConfig().exploration_turn_speed + 1e-9
    assert any(e[3] > 0 and wrap(e[1][2]) > 0.9 for e in turning)  # turned on after the wait

    low["frames"] = 0
    w = World(position_only, points)
    nav = Navigator(Goal(1.0, 0.0, math.pi / 2, has_theta=True), NavConfig(final_turn_attempts=0))
    out = w.run(nav, seconds=300.0)
    assert not out.success and out.cause is Cause.NO_PROGRESS


def test_final_turn_meeting_a_plain_wall_rotates_back_and_goes_the_other_way_round():
    """The short way to the goal heading (2.8 rad, counter-clockwise) passes a plain wall (40 points, under
    floor_wait_min: no waiting); that turn rotates back and the second attempt turns clockwise, through well-tracked
    headings, to the goal heading."""

    def points(p):
        return 40 if 0.6 < wrap(p[2]) < 2.2 else 300

    w = World(position_only, points)
    nav = Navigator(Goal(1.0, 0.0, 2.8, has_theta=True))
    out = w.run(nav)
    assert out.success and "after a watched final turn" in out.reason, out.reason
    assert abs(wrap(w.pose[2] - 2.8)) < 0.1 and nav.frames_lost == 0
    assert len(nav._final_turns) == 2 and nav._final_turns[0] > 0 > nav._final_turns[1]
    assert nav._final_turns[1] == pytest.approx(2.8 - 2 * math.pi, abs=0.1)
    assert min(points(e[1]) for e in w.log) == 40 and sum(points(e[1]) == 40 for e in w.log) <= 3


def test_final_turns_meeting_the_floor_both_ways_end_in_no_progress_not_a_loop():
    """Every heading but the arrival one is a plain wall at the goal's position: both final turns rotate back at
    once, and the mission goes on as before (rounds of exploration, NO_PROGRESS), tracking kept throughout."""

    def points(p):
        return 300 if abs(wrap(p[2])) < 0.3 or p[0] < 0.8 else 40

    w = World(position_only, points)
    nav = Navigator(Goal(1.0, 0.0, math.pi / 2, has_theta=True))
    out = w.run(nav, seconds=300.0)
    assert not out.success and out.cause is Cause.NO_PROGRESS, out
    assert len(nav._final_turns) == 2 and nav._final_turns[0] > 0 > nav._final_turns[1]
    assert nav.frames_lost == 0


@pytest.mark.parametrize("watched", [True, False])
def test_the_turn_of_a_back_off_beside_a_wall_is_watched_stopped_at_the_floor_and_not_made_again(watched):
    """Beside the wall, the back-off that gains the most clearance turns to face south (-90 degrees): there is a
    plain wall (under the floor from -0.6 rad, LOST beyond -1.0 rad). Watched, the turn stops at the floor, rotates
    back and the next back-offs leave that heading out (-45 degrees meets the floor too; +45 degrees, backward, is
    well tracked): the mission succeeds with no frame lost. Unwatched, the turn runs into the plain wall and loses
    tracking (paper_env1 seed 1 at t=99.2 s)."""
    w, _ = _beside_a_wall_world(True)

    def points(p):
        h = wrap(p[2])
        return 10 if h < -1.0 else 80 if h < -0.6 else 300

    w.points = points
    nav = Navigator(Goal(0.5, -0.6), NavConfig(occupied_horizon=10.0, backoff_turn_watched=watched))
    out = w.run(nav)
    if not watched:
        assert nav.frames_lost > 0
        return
    assert out.success and nav.frames_lost == 0, out
    refused = [h for _, _, h in nav._backoff_refused]
    assert refused == [pytest.approx(-math.pi / 2, abs=0.1), pytest.approx(-math.pi / 4, abs=0.1)]
    assert min(wrap(e[1][2]) for e in w.log) > -1.0  # never into the plain wall
    turns = [abs(e[3]) for e in w.log if e[4] is Phase.FOLLOWING and e[2] == 0.0 and e[3] != 0.0]
    assert turns and max(turns[:10]) <= NavConfig().exploration_turn_speed + 1e-9  # the back-off turn: slowly


# features per frame of two turns onto a plain wall in the trials (VSLAM recordings): the associated count
# stayed high until the features ran out; and a slow decay into a textured view never seen (keyframes follow)
_BACKOFF_TURN = [880, 806, 743, 664, 541, 434, 294, 130, 23]  # paper_env1 seed 1, LOST at 23
_EXPLORING_TURN = [433, 435, 455, 396, 338, 323, 275, 217, 142, 86, 47, 33]  # paper_env2 seed 1, more points kept
_SLOW_DECAY = [int(400 * 0.9 ** k) for k in range(20)]


@pytest.mark.parametrize("trace,stop_at", [(_BACKOFF_TURN, 130), (_EXPLORING_TURN, 142), (_SLOW_DECAY, 91)])
def test_a_turn_is_stopped_by_features_falling_fast_before_they_run_out(trace, stop_at):
    last, stopped = None, None
    for k, f in enumerate(trace):
        t = TrackingInfo(Tracking.OK, 300, float(k), f)
        if features_failing(t, last, 100, 0.75):
            stopped = f
            break
        last = (t.stamp, f)
    assert stopped == stop_at


# paper_env1 seed 13 (features, an exploring turn onto the plain outer wall) and seed 4 (associated points, looking
# back toward the far end of corridor 2): each next frame after the last listed was LOST; the stop acts a frame late
_LINEAR_FEATURES = [691, 664, 620, 581, 527, 508, 446, 376, 297, 232, 163, 94, 30]
_LINEAR_ASSOCIATED = [173, 152, 150, 146, 117, 188, 133, 104, 87, 57, 22]


@pytest.mark.parametrize("linear,stop_at", [(True, 163), (False, 94)])
def test_a_steady_fall_of_features_is_anticipated_by_the_linear_rule_a_frame_before_the_ratio_rule(linear, stop_at):
    last, stopped = None, None
    for k, f in enumerate(_LINEAR_FEATURES):
        t = TrackingInfo(Tracking.OK, 300, float(k), f)
        if features_failing(t, last, 100, 0.75, linear):
            stopped = f
            break
        last = (t.stamp, f)
    assert stopped == stop_at


@pytest.mark.parametrize("linear,stop_at", [(True, 133), (False, 57)])
def test_the_associated_count_is_anticipated_alike(linear, stop_at):
    last = None
    for a in _LINEAR_ASSOCIATED:
        if a < 80 or falls_under(a, last, 80, 0.75, linear):
            assert a == stop_at
            return
        last = a
    raise AssertionError("never stopped")


def test_falls_under_only_for_a_fall_and_when_on():
    assert not falls_under(150, 100, 100, 0.75, True)  # rising
    assert not falls_under(150, None, 100, 0.75, True)  # no last frame
    assert not falls_under(101, 300, 100, 0.0, True)  # off
    assert falls_under(120, 150, 100, 0.75, True)  # 120 - 30 = 90
    assert not falls_under(120, 150, 100, 0.75, False)  # 0.8 of the last: not a fast fall for the ratio rule
    assert falls_under(120, 180, 100, 0.75, False)  # 120 * 120 / 180 = 80


def test_features_not_known_or_floor_off_never_stop_a_turn():
    assert not features_failing(TrackingInfo(Tracking.OK, 300, 1.0), (0.0, 900), 100, 0.75)
    assert not features_failing(TrackingInfo(Tracking.OK, 300, 1.0, 10), (0.0, 900), 0, 0.75)


def test_a_turn_the_linear_rule_warns_of_goes_on_slower_as_far_as_before():
    """A frontier at +90 degrees; past +30 degrees the features fall by 40 a degree (34 a control step): the linear
    rule warns at about 134 (134 - 34 = 100), the ratio rule does not (a fall to 0.8 of the last), and the floor (100)
    stops the turn. With anticipate_slow the turn goes on at half speed from the warning to the stop (the features'
    own rule, features_lead, off: it would stop the turn at the warning)."""
    stops = {}
    for s in (0.0, 0.5):
        w = World(_one_partial_path_then_nothing(), frontiers=[Frontier((1.0, 1.0), (1.0, 0.6))])
        w.features = lambda p: max(0, int(600 - 40 * (math.degrees(wrap(p[2])) - 30.0)))  # noqa: E731
        nav = Navigator(Goal(1.0, 3.0), NavConfig(no_progress_iterations=1, anticipate_slow=s, features_lead=0))
        w.run(nav)
        out = [e for e in w.log if e[4] is Phase.EXPLORING and e[3] > 0]
        stops[s] = max(e[1][2] for e in w.log)
        falling = [e for e in out if 100 < w.features(e[1]) < 600]  # past +30 degrees, before the stop
        half = [e for e in falling if e[3] <= 0.15 + 1e-9]
        assert bool(half) is (s > 0)  # half speed between the warning and the stop, only when asked
        if s > 0:
            assert all(w.features(e[1]) < 140 for e in half)  # ... and only after the warning
        assert nav.frames_lost == 0
    assert math.degrees(stops[0.5] - stops[0.0]) == pytest.approx(0.0, abs=1.0)  # as far as before


@pytest.mark.parametrize("feature_floor", [100, 0])
def test_an_exploring_turn_onto_a_plain_wall_stops_on_the_features_while_the_count_is_still_high(feature_floor):
    """A frontier at +90 degrees; past +30 degrees the view's features halve every 3 degrees (a plain wall), while
    the associated count stays at 300 (the keyframes keep it up) until the features run out (< 40): then LOST. The
    count alone never warns; the features do, and the turn rotates back with no frame lost."""
    w = World(_one_partial_path_then_nothing(), frontiers=[Frontier((1.0, 1.0), (1.0, 0.6))])
    w.features = lambda p: int(600 * 0.5 ** (max(0.0, math.degrees(wrap(p[2])) - 30.0) / 3.0))  # noqa: E731
    w.points = lambda p: 300 if w.features(p) >= 40 else 10  # noqa: E731
    nav = Navigator(Goal(1.0, 3.0), NavConfig(no_progress_iterations=1, feature_floor=feature_floor))
    w.run(nav)
    if not feature_floor:
        assert nav.frames_lost > 0
        return
    assert nav.frames_lost == 0 and w.lost_pose is None
    assert min(w.features(e[1]) for e in w.log) >= 60
    ex = [e for e in w.log if e[4] is Phase.EXPLORING]
    assert ex and abs(wrap(ex[-1][1][2])) < 0.1  # rotated back to where it started


def _plain_south_world() -> World:
    """Nothing to plan, the robot at the origin heading +20 degrees; frontier clusters east (heading -10) and west
    (heading -165); facing south (-150 .. -40 degrees, a plain wall) the associated count falls under the floor."""
    def points(p):
        return 80 if math.radians(-150) < wrap(p[2]) < math.radians(-40) else 400

    return World(lambda *a: PlanResult(PlanStatus.NO_VALID_PATH, message="nothing"), points,
                 start=(0.0, 0.0, math.radians(20)),
                 frontiers=[Frontier((1.0, -0.18), (0.6, -0.1)), Frontier((-1.0, -0.27), (-0.6, -0.16))])


def _episodes(log, inside) -> int:
    """How many times the robot's heading entered the band `inside(heading)` while exploring."""
    n, was = 0, False
    for e in log:
        now = e[4] is Phase.EXPLORING and inside(wrap(e[1][2]))
        n += now and not was
        was = now
    return n


@pytest.mark.parametrize("memory", [0.0, 1.5])
def test_an_exploring_turn_whose_short_way_met_the_floor_goes_the_other_way_round(memory):
    """The west cluster is faced after the east one: from there its short way is clockwise, through the plain south
    wall (the round's own list judged it from +20 degrees, counter-clockwise). Without turn_memory_radius every
    round makes that turn again; with it, the turn that met the floor is made once and the later rounds go round
    the other way, through the north, and face the west cluster."""
    w = _plain_south_world()
    nav = Navigator(Goal(0.0, 3.0), NavConfig(no_progress_iterations=4, blacklist_attempts=10, look_around=False,
                                               turn_memory_radius=memory))
    out = w.run(nav)
    assert out.cause is Cause.NO_PROGRESS and nav.proximity_explorations >= 3, out
    south = _episodes(w.log, lambda h: math.radians(-150) < h < math.radians(-35))
    west = _episodes(w.log, lambda h: abs(h) > math.radians(160))
    if memory:
        assert south == 1 and west >= 2, (south, west)
    else:
        assert south >= 3 and west == 0, (south, west)


@pytest.mark.parametrize("per_place", [False, True])
def test_a_frontier_faced_in_vain_is_left_out_from_that_place_only_with_blacklist_per_place(per_place):
    """A frontier north of the corridor, faced again and again from the west end without going away. The
    planner moves the robot 1 m east on its fourth request: with blacklist_per_place the frontier is faced again
    from there (and never published); without it, it was blacklisted at the west end and is not."""
    w = World(_one_partial_path_then_nothing(on=4), frontiers=[Frontier((0.5, 1.0), (0.5, 0.6))])
    nav = Navigator(Goal(3.0, 3.0), NavConfig(no_progress_iterations=6, look_around=False,
                                               blacklist_per_place=per_place))
    out = w.run(nav)
    assert out.cause is Cause.NO_PROGRESS, out
    east = [e for e in w.log if e[4] is Phase.EXPLORING and e[1][0] > 0.9 and e[3] > 0]  # turning toward it there
    if per_place:
        assert east and nav.blacklist == [] and nav.take_blacklist() is None
    else:
        assert not east and nav.blacklist == [(0.5, 1.0)]


@pytest.mark.parametrize("stay", [False, True])
def test_a_completed_survey_stays_facing_back_with_survey_stay(stay):
    """survey_stay: the half turn of the look-back from the start completes, and the robot plans from there, facing
    back (the first plan's start heading is about pi); a survey stopped at the floor rotates back as before."""
    w = _corridor_world()
    w.planner = direct
    nav = Navigator(Goal(1.0, -0.5), NavConfig(survey_at_start=True, survey_stay=stay))
    out = w.run(nav)
    assert out.success, out
    first = w.plans[0].start
    assert (abs(wrap(first[2] - math.pi)) < 0.1) if stay else (abs(wrap(first[2])) < 0.1), first
    # stopped at the floor beyond -60 degrees: rotated back whatever survey_stay says
    w = _corridor_world(points=lambda p: 40 if wrap(p[2]) < math.radians(-60) else 300)
    w.planner = direct
    nav = Navigator(Goal(1.0, -0.5), NavConfig(survey_at_start=True, survey_stay=stay, floor_wait=0.0))
    out = w.run(nav)
    assert out.success and abs(wrap(w.plans[0].start[2])) < 0.1, (out, w.plans[0].start)


@pytest.mark.parametrize("every", [0.0, 1.5])
def test_look_back_every_looks_back_along_the_way_though_frontiers_are_in_sight(every):
    """Partial paths 1 m east each round, a frontier cluster always in sight ahead-left: no round looks back,
    unless look_back_every: then the round that ends 2 m from the start (1.5 m driven since the start) does, the
    one after it (1 m since) does not, the next (2 m since) does."""
    def planner(world, start, goal):
        return PlanResult(PlanStatus.PARTIAL, tft(start, start[0] + 1.0, 0.0), False)

    w = World(planner)
    w.frontiers = [Frontier((5.0, 1.0), (5.0, 0.8))]
    nav = Navigator(Goal(10.0, 3.0), NavConfig(no_progress_iterations=3, look_back_every=every, time_limit=60.0,
                                               blacklist_attempts=100))  # the frontier stays in sight
    w.run(nav, seconds=70.0)
    back = [e for e in w.log if e[4] is Phase.EXPLORING and abs(wrap(e[1][2])) > 2.8]
    if every:
        places = sorted({round(e[1][0]) for e in back})
        assert places[:2] == [2, 4] and all(abs(e[1][0] - round(e[1][0])) < 0.15 for e in back), places
    else:
        assert not back


def _edge_then(second):
    """A planner whose first path ends 0.13 m short of the goal (on its tolerance's edge: the goal's own cells were
    unexplored), reaching it; later requests are answered by `second`."""
    calls = {"n": 0}

    def planner(world, start, goal):
        calls["n"] += 1
        if calls["n"] == 1:
            return PlanResult(PlanStatus.OK, tft(start, goal.x - 0.13, goal.y, goal.theta), True)
        return second(world, start, goal)

    return planner, calls


def test_a_goal_reached_on_its_tolerance_edge_is_planned_for_once_more_and_approached():
    planner, calls = _edge_then(direct)
    w = World(planner)
    nav = Navigator(Goal(2.0, 0.0, 0.0, has_theta=True))
    out = w.run(nav)
    assert out.success and out.cause is Cause.REACHED, out
    assert calls["n"] == 2 and math.hypot(w.pose[0] - 2.0, w.pose[1]) < 0.05
    # off: the mission ends where the first path did
    planner, calls = _edge_then(direct)
    w = World(planner)
    out = w.run(Navigator(Goal(2.0, 0.0, 0.0, has_theta=True), NavConfig(goal_refine=0.0)))
    assert out.success and calls["n"] == 1 and math.hypot(w.pose[0] - 2.0, w.pose[1]) == pytest.approx(0.13, abs=0.02)


@pytest.mark.parametrize("second,words", [
    (lambda w, s, g: PlanResult(PlanStatus.NO_VALID_PATH, message="unknown"), "no plan to get nearer it: no_valid_path"),
    (lambda w, s, g: PlanResult(PlanStatus.OK, [Waypoint(*s, Motion.START)], True), "ends as far from it"),
])
def test_a_refining_plan_that_gets_no_nearer_ends_the_mission_as_reached_where_it_stands(second, words):
    planner, calls = _edge_then(second)
    w = World(planner)
    nav = Navigator(Goal(2.0, 0.0, 0.0, has_theta=True))
    out = w.run(nav)
    assert out.success and out.cause is Cause.REACHED and words in out.reason, out.reason
    assert calls["n"] == 2 and nav.proximity_explorations == 0
    assert math.hypot(w.pose[0] - 2.0, w.pose[1]) == pytest.approx(0.13, abs=0.02)


# features per frame of watched turns onto plain walls in the trials (the frame after the last was LOST): paper_env1
# seed 1 looking back onto the plain outer wall 1 m away, seed 3 an exploring turn; paper_env2 seed 2 onto the south wall
_LOOK_BACK_FEATURES = [900, 886, 855, 820, 776, 720, 661, 600, 552, 513, 463, 433, 377, 329, 246, 171, 88]
_SEED3_FEATURES = [628, 604, 551, 521, 459, 397, 323, 264, 196, 111, 51]
_ENV2_SEED2_FEATURES = [581, 615, 570, 540, 502, 408, 343, 308, 268, 200, 119]


@pytest.mark.parametrize("trace,lead,stop_at", [
    (_LOOK_BACK_FEATURES, 0, 88), (_LOOK_BACK_FEATURES, 1, 171), (_LOOK_BACK_FEATURES, 2, 246),
    (_SEED3_FEATURES, 0, 111), (_SEED3_FEATURES, 1, 111), (_SEED3_FEATURES, 2, 196),
    (_ENV2_SEED2_FEATURES, 0, 119), (_ENV2_SEED2_FEATURES, 1, 119), (_ENV2_SEED2_FEATURES, 2, 200),
    (_SLOW_DECAY, 2, 125),  # a slow decay: two frames of it ahead of the floor (the ratio rule: 91)
])
def test_features_lead_stops_a_turn_onto_a_plain_wall_frames_earlier_and_leaves_the_count_to_the_ratio_rule(
        trace, lead, stop_at):
    nav = Navigator(Goal(1.0, 3.0), NavConfig(features_lead=lead))
    obs = Observation(0.0, PoseEstimate((0.0, 0.0, 0.0), 0.0, 0.0, False), TrackingInfo(Tracking.OK, 300, 0.0, 900))
    ex = nav._exploration(obs, (0.0, 0.0, 0.0), [(1.0, None)], 100)
    assert ex.features_lead == lead and ex.linear is False  # the associated count: the ratio rule
    stopped = None
    for k, f in enumerate(trace):
        if ex._featureless(TrackingInfo(Tracking.OK, 300, float(k + 1), f)):
            stopped = f
            break
    assert stopped == stop_at
