"""The navigator's types: its configuration (NavConfig, every setting with what was measured for it), the
observation it steps on, its plan requests and replies, and its outcome. Plain values; the navigator's logic is in
executive/navigator.py, which re-exports these names."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum

from executive.follow import Command, FollowerConfig, Waypoint
from executive.gridview import GridView
from executive.missions import Cause
from executive.pose import Pose2, PoseEstimate


class Phase(StrEnum):
    WAIT_POSE = "waiting_for_pose"
    PLANNING = "planning"
    FOLLOWING = "following"
    EXPLORING = "proximity_exploration"
    RECOVERING = "recovering"
    DONE = "done"


class Tracking(StrEnum):
    NOT_INITIALIZED = "not_initialized"
    OK = "ok"
    LOST = "lost"
    RELOCALIZED = "relocalized"

    @property
    def tracked(self) -> bool:
        return self in (Tracking.OK, Tracking.RELOCALIZED)


class PlanStatus(StrEnum):
    OK = "ok"
    PARTIAL = "partial"
    NO_VALID_PATH = "no_valid_path"
    START_LOW_FEATURES = "start_low_features"
    START_OCCUPIED = "start_occupied"
    GOAL_OCCUPIED = "goal_occupied"
    NO_MAP = "no_map"
    FAILED = "failed"  # timeout, internal error, invalid request, planner not answering


@dataclass(frozen=True)
class Goal:
    x: float
    y: float
    theta: float = 0.0
    has_theta: bool = False
    tolerance_xy: float = 0.15
    tolerance_theta: float = 0.5
    min_map_points: int = 60  # lambda; 0 = the naive robot (constraint off)


@dataclass(frozen=True)
class NavConfig:
    proximity_floor: int = 100  # associated map points below which proximity exploration stops
    # An exploring turn that meets the floor stops and waits this long [s] (robot time) for the count to come
    # back to the floor before it gives up and rotates back. Turning into a view never seen, the count falls
    # until the VSLAM makes a keyframe there, and the frame after that keyframe associates its new points
    # (measured: 96 -> 528 in paper_env2, 91 -> 690 in paper_env1, one frame apart); 0 stops at once.
    floor_wait: float = 1.0
    # ... but not when the count is already under this many (or lambda, when larger): it rotates back at once
    # (paper_env2 seed 1: a turn met the floor with 42 points, waited 1 s at 39-48, 30 is LOST)
    floor_wait_min: int = 60
    # ... and goes on only when a frame associates at least this many (or the floor, if larger): the keyframe of
    # a textured new view gave 440-690 (and 307) in paper_env1/env2 seeds 0-2; the two turns that went on at 283
    # and 181 lost tracking within 5 frames (paper_env1 seeds 1 and 0)
    floor_resume: int = 300
    # An exploring turn also counts as at the floor one frame early when the count falls fast (a frame keeps less
    # than this fraction of the last one's) and the same fall once more (a_k * a_k / a_k-1) goes under the floor:
    # turning onto a plain wall the count halves per frame (paper_env2 seeds 0/3/5: 241 -> 126 -> 69 -> 23 = LOST;
    # 258 -> 127 -> 63; 181 -> 133 -> 70), so the floor alone stops the turn with the next frame already lost. A
    # slow decay into an unseen textured view (0.9 per frame; the keyframe brings it back) is not stopped earlier.
    # 0: off.
    floor_anticipate: float = 0.75
    # ... and, linear, when the same drop once more (a_k - (a_k-1 - a_k)) goes under the floor, whatever the ratio:
    # a plain region sweeping across the image at a constant turn rate takes about the same number per frame, so
    # the ratio rule (a_k * a_k / a_k-1, never less than the linear one) sees the fall a frame late, and the stop
    # takes a frame to act: paper_env1 seed 13, features 446 -> 376 -> 297 -> 232 -> 163 -> 94 -> 30 (LOST, 23
    # associated) turning onto the plain outer wall, the ratio rule stopping at 94; seed 4 looking back, 133 -> 104 ->
    # 87 -> 57 -> 22 associated (LOST), stopped at 57. Off: the ratio rule with its gate (under floor_anticipate).
    # Off by default: measured on this machine (issue 12, seeds as bench-nav's), paper_env2 0/20 as without it, but
    # tracking lost in 2 trials, not 14 (no_progress 14, time_limit 4): the turns stopped earlier and the robot
    # stalled in the corridor instead; paper_env1 2/16 (seeds 0-15; without it 7/16 of those): 0, 3, 9, 11, 14 went
    # from success to no_progress, 6 to time_limit, 2 to tracking_lost; 1 and 4 from failures to success.
    anticipate_linear: bool = False
    # ... and the ORB features (feature_floor, below) by the linear rule projected this many frames ahead
    # (count + lead * (count - last) under feature_floor), whatever anticipate_linear says: the features do not dip
    # turning into an unseen textured view (the associated count does, until the keyframe), so a steady fall of the
    # features is a plain wall coming into view; and a stop acts one to two frames late (the next frame's command,
    # then the wheels slowing: 1.6-2.0 degrees more at 0.3 rad/s). Traces (features per frame, the last LOST):
    # paper_env1 seed 1 looking back onto the plain outer wall 1 m away, 433 377 329 246 171 88 28: the ratio
    # rule stops at 88, lead 1 at 171, lead 2 at 246; seed 3, 459 397 323 264 196 111 51 31: ratio and lead 1 at 111
    # (two frames more: LOST), lead 2 at 196; paper_env2 seed 2 turning onto the plain south wall, 308 268 200 119
    # 33: ratio and lead 1 at 119, lead 2 at 200. 0: off (the ratio rule, or anticipate_linear's one frame).
    # Measured on one machine (issue 12, bench-nav's seeds 0-19, constrained, with goal_refine), 2 against 0 (make
    # bench-nav at d12a149 the same day): paper_env1 16/20 (tracking_lost 3, goal_missed 1; path ratio 1.22) against
    # 8/20; paper_env2, with route_backtrack 0.25: see route_backtrack.
    features_lead: int = 2
    # A watched turn (exploring, looking back, the final turn) goes on at this fraction of its speed while the linear
    # rule (above) says the next frame would be under the floor, on the associated count or the features, and the
    # rule in force does not stop it yet: it still turns as far, but a frame turns less, so the stop that acts a
    # frame late overshoots less (paper_env1 seeds 13 and 4, above: the frame after the stop was LOST). 0: off.
    # Off by default: 0.5 measured on this machine with return_turn_speed 0.6 (issue 12, bench-nav's seeds), against
    # that alone: paper_env2 0/20 against 1/20 (tracking_lost 8 against 9, no_progress 9, time_limit 3), paper_env1
    # 5/10 on seeds 0-9 against 4/10 (successes 1, 3, 4, 6, 8; tracking_lost 0, 9): no difference to tell.
    anticipate_slow: float = 0.0
    # Every in-place turn that is watched (exploring, looking back, the final turn, a back-off's turn) also stops
    # and rotates back at once (no wait for a keyframe: a plain wall brings none) when the frame's ORB features
    # fall under this many, or fall fast (under floor_anticipate of the last frame's) and the same fall once more
    # goes under it. The associated count lags the view: while there are features the VSLAM's keyframes keep it
    # up, so a turn onto a plain wall is seen by the features first (paper_env1 seed 1, a back-off's turn:
    # features 434 -> 294 -> 130 -> 23 = LOST with 300+ associated two frames before; paper_env2 seed 1 with
    # more points kept: 217 -> 142 -> 86 -> 47 -> 33 while 128 and 115 were associated). 0: off.
    feature_floor: int = 100
    exploration_radius: float = 1.5  # r [m]
    # [rad/s] the floor is checked on every frame: slow enough to stop near it. 0.2 measured on this machine (issue
    # 12, bench-nav's seeds 0-19, constrained): paper_env2 0/20 against 1/20, tracking_lost 5 against 9, but
    # no_progress 13 and time_limit 2 (seed 9, the one success, lost tracking at 198.5 s): as anticipate_linear,
    # fewer losses, more stalls.
    exploration_turn_speed: float = 0.3
    # [rad/s] an exploring (or looking-back) turn rotates back at this rate (at most the follower's turn speed):
    # back through the views it has just tracked, where the map holds the keyframes it made on the way out. About
    # 40 % of a round's exploring time is rotating back. 0: at the exploring turn speed. Measured on this machine
    # (issue 12, bench-nav's seeds 0-19, constrained), 0.6 against 0: paper_env1 9/20 against 8/20 (successes
    # 1,2,4,7,11,16,17,18,19 in 114-213 s, mean 166 s; tracking_lost 7, no_progress 3, goal_missed 1, time_limit 0
    # against 3), paper_env2 1/20 against 0/20 (seed 9: 16.72 m in 238.7 s; tracking_lost 9 against 14, no_progress
    # 10 against 6). The one loss traced (paper_env2 seed 15, --trace) was on a turn out, not on the way back.
    return_turn_speed: float = 0.6
    far_targets: int = 2  # frontier clusters beyond r faced when none lies within r
    # When no frontier cluster is in sight, a round's proximity exploration looks back instead: it turns half
    # round (in two quarter turns, the way whose side has more free space in front of the camera) and back, once
    # per place (within revisit_radius). The map then holds points seen from the headings the planner needs (the
    # MAM predicts ~0 for views never taken: in paper_env1 seed 0 the planner found the way back round the corner
    # only after such a turn; nav-lambda's measurement). Its floor is look_around_floor (or lambda, if larger).
    look_around: bool = True
    look_around_floor: int = 80
    # ... and a later round there (still no frontier in sight) looks back the other way round: in paper_env2 seed 1
    # the open side was the plain south wall (stopped by the features), and the rounds after it, with nothing to
    # face, ended NO_PROGRESS in 20 s with 170 s left; the other side was the textured north wall. Off: once per place.
    look_around_both_ways: bool = True
    # Before the first plan, look back from the start (as a round with no frontier in sight does: half a turn the
    # open way, watched, and back). The robot starts facing along the corridor; the map behind it is unknown, and the
    # optimistic route to a goal behind a wall then leads there (paper_env2 seed 1: the corridor's west end and its
    # north wall never seen, the route went west round through them; the robot ended NO_PROGRESS 2.6 m from the
    # start, its look-backs there facing the plain south wall or the north wall too close for depth).
    # Off: measured on this machine, paper_env2 seeds 1 and 3 went on to the time limit (seed 1: 18.0 m, optimistic
    # subgoals in room B) but lost tracking there (223.5 s), seed 0 ended NO_PROGRESS as before (155 s), and
    # paper_env1 seed 0 went from success to NO_PROGRESS (136 s); 0/4 against 1/4 (issue 12).
    survey_at_start: bool = False
    # Every plan asks for the optimistic route (PlanRequest.prefer_optimistic_route): a goal not in valid space is
    # planned toward the known place nearest it along routes that may cross unexplored space (the planner falls
    # back to the state nearest the goal in straight line when that place is no nearer than the start), as nav2
    # plans through unknown space, rather than toward the state nearest it in straight line (the paper's rule,
    # which in paper_env2 leads to the corridor point under the goal, a dead end, first). Off: the straight line
    # first, the optimistic route when a partial path ends where a round already ended (revisit_radius).
    # Off by default: measured on this machine (issue 12, paper_env2, seeds 0-19, constrained) only with
    # survey_at_start (without it the route's cheapest way is the unexplored corridor end behind the start), with
    # turn_memory_radius 1.5, route_exploring and progress_along_route: 0/20 against the bench's 1/20 (no_progress
    # 13, tracking_lost 6, pose_error 1). The robots get to the corridor's east end quickly (the subgoals step east,
    # 1 m per round, to the doorway in 45-75 s) and stop there: 1.2 m west of the doorway the MAM predicts 60 or more
    # only facing 0-60 degrees and nothing from 75 to 345 (`python -m planner.snapshots mam`), east of there under
    # 60 for every heading; the doorway's frontier is hidden by the near jamb from beside the north wall; and the
    # route flips back west when the doorway closes on the route's grid (see planner route_radius). With
    # blacklist_per_place and the planner's route_radius 0.163 as well: 0/20 (no_progress 11, tracking_lost 9).
    route_first: bool = False
    # The look-back from the start (survey_at_start) that completes its half turn stays facing back (no rotating
    # back; so do the look-backs of look_back_every): the robot then faces the textured start wall, the planner's cheapest motion away from it is straight
    # backward (turning is free, and the least turn is tried first), and the VSLAM keeps the view it mapped as the
    # robot backs along the corridor, as the feature-aware drive of the world files does (paper_env2's `detour`:
    # backward along the corridor facing west, then clockwise through the north wall's view to the doorway). A
    # look-back stopped at the floor rotates back as before.
    # Off by default: measured with survey_at_start and route_first on this machine (issue 12, paper_env2, seeds
    # 0-19, constrained): 0/20 (no_progress 13, tracking_lost 6, pose_error 1). Seed 1 backed along the whole corridor
    # facing west (200-400 associated) and went through the doorway into room B (to (8.1, 3.7)), its VSLAM pose
    # drifting 0.27 m off the truth on the way (a pose_error failure); most others stalled within 2 m of the start.
    survey_stay: bool = False
    # A round that ends after the robot has driven this far [m] since the last look-back (or the start) looks back
    # (half a turn the open way, watched, as a round with no frontier in sight does) before facing frontiers: the
    # map then holds points seen facing back along the way, and the planner can back into a corner looking at them
    # (the feature-aware route; the MAM predicts ~0 for a heading never looked along: recorded paper_env2 route_first
    # run, 1.2 m west of the doorway, >= 60 predicted only for headings 0-60 degrees, 0 from 75 to 345). With
    # survey_stay such a look-back that completes stays facing back too. 0: off.
    # Off by default: 1.5 measured with survey_at_start, survey_stay and route_first on this machine (issue 12,
    # bench-nav's seeds 0-19, constrained): paper_env2 0/20 (tracking_lost 12, no_progress 7, pose_error 1), paper_env1
    # 5/20 against 9/20 (successes 5, 11, 15, 16, 19; tracking_lost 7, no_progress 7, goal_missed 1).
    look_back_every: float = 0.0
    # A tracking loss during an exploring turn is remembered as a floor stop (the same turn from within
    # blacklist_radius of there is not made again): paper_env1 seed 1 lost tracking twice, 18 s apart, turning from
    # about (4.2, -0.2) toward the same heading
    remember_exploring_losses: bool = True
    # An exploring turn toward a frontier cluster is judged against the floor stops when it begins, from the heading
    # it begins at (a round faces its clusters one after the other; the round's list is judged from the heading
    # the round began at): the short way round, unless that way passes a heading where a turn from about there
    # (blacklist_radius), the same way round, met the floor or the features; then the other way round, unless that
    # passes one too (the cluster is left out). Of the ways left, one that passes no stop made within this radius
    # [m] comes first (a corridor's plain wall is as plain a metre further on). paper_env2 seed 3: from the corridor
    # point under the goal, the cluster behind the start (west, heading -169) was faced after the one east (-8),
    # so its turn went clockwise through the plain south wall and was stopped by the features at -104 to -108 in
    # four rounds running (48 s), the round's own check having judged the counter-clockwise way from heading 24;
    # the robot never looked west. 0: off (the turns the short way; only the round's list is judged).
    # Off by default: 1.5 measured on this machine (issue 12, bench-nav's seeds 0-19, constrained): paper_env2 0/20
    # against 1/20, tracking_lost 13 against 9 (the long way round turns through more views never seen), no_progress
    # 7; paper_env1 7/20 against 9/20 (successes 0, 1, 4, 11, 17, 18, 19; tracking_lost 9, no_progress 4).
    turn_memory_radius: float = 0.0
    time_limit: float = 240.0  # [s] of robot time per mission
    no_progress_iterations: int = 8  # plan-follow-explore rounds without getting closer
    progress_epsilon: float = 0.10  # [m] closer than the best so far by this much counts as progress
    progress_known: float = 0.05  # ... and so does a known (explored) part of the grid this much larger than before
    pose_timeout: float = 30.0  # [s] without a trusted VSLAM pose at the start: NO_POSE
    tracking_timeout: float = 1.5  # [s] without a tracking report while moving: treated as lost
    plan_retries: int = 3  # consecutive failed plan requests before PLAN_FAILED (timeouts, errors)
    # A start or goal refused as occupied (an occupied cell within the footprint of it: often a spurious one the
    # mapper clears when it sees the place again) is asked again every plan_retry_delay, the start after backing
    # off; only when no plan came for this long [s] (robot time) does the mission end as PLAN_FAILED.
    occupied_horizon: float = 20.0
    plan_retry_delay: float = 1.0  # [s]
    well_tracked_points: int = 100  # a pose is "well tracked" with at least this many associated points
    recovery_settle: float = 1.0  # [s] standing still after LOST before moving (VSLAM may relocalise)
    recovery_wait: float = 1.5  # [s] standing still after each recovery move
    max_recoveries: int = 3  # tracking losses recovered from per mission; the next one ends it
    recovery_overshoot: float = 0.15  # [rad] turn back this much past the last well-tracked heading
    retrace_distance: float = 0.6  # [m] at most, back toward the last well-tracked place
    blocked_radius: float = 0.17  # [m] occupied cells this close to the path ahead block it (footprint disc)
    blocked_skip: float = 0.15  # [m] of path right ahead not checked (the robot's own cells)
    blocked_check_step: float = 0.05  # [m]
    max_blocked_replans: int = 5  # new paths blocked at once, in a row, before BLOCKED
    backoff_distance: float = 0.15  # [m] along its axis, away from the obstacle, when the start is too close
    max_backoffs: int = 3  # back-offs without a plan in between before the start's occupancy counts as a failure
    # When neither way along the axis gains clearance (the obstacle is beside the robot: paper_env2 seed 1 stood
    # 0.2 m from the wall it ran along, 21 START_OCCUPIED answers in a row), turn the least to a heading that does
    # (forward or backward, in steps of 45 degrees) and back off along it
    backoff_turning: bool = True
    # ... and that turn is watched like an exploring turn (at the exploring turn speed, stopped when the associated
    # points fall under the proximity floor, or fast enough to be under it at the next frame: floor_anticipate),
    # then rotated back; the next back-off from about there leaves that heading out (paper_env1 seed 1: the turn
    # of a back-off beside the inner wall of corridor 2 faced the plain outer wall at 0.6 rad/s, 23 features, LOST)
    backoff_turn_watched: bool = True
    revisit_radius: float = 0.5  # [m] a partial path ending this near where a round ended is asked for again,
    # the optimistic route this time (no shuttling back to a dead end)
    # ... and so is one (planned toward the goal in straight line) whose end is farther from the goal along the
    # planner's optimistic route than its start by more than this [m], when the plan reply gives both: it leads
    # back toward a dead end the map already shows (paper_env2 seed 0: at the corridor's east end, 1 m from the
    # doorway, the next plan's partial path went 2.3 m back west toward the corridor point under the goal, not
    # near any earlier round end, and the robot followed it). 0: off (only revisit_radius).
    # Off by default: 0.25 measured on this machine (issue 12, bench-nav's seeds 0-19, constrained), paper_env2 1/20
    # as without it (seed 9, the same trial), tracking_lost 12 against 9, no_progress 7 against 10: seeds 1, 2, 7, 8
    # got to the corridor's east end below the doorway (6.0-6.1 m from the goal) and lost tracking there; seed 0
    # went west to the unexplored corridor end behind the start instead (the optimistic route's way round while
    # that end is unknown) and ended NO_PROGRESS. paper_env1 9/20 as without it (path ratio 1.22 against 1.28;
    # seed 7 success -> time_limit, seed 12 tracking_lost -> success, 16 of 20 trials unchanged). That was with the
    # features' ratio rule, whose late stops lost tracking at the corridor's east end. With features_lead 2 (2026-12-25,
    # one machine, bench-nav's seeds 0-19, constrained): paper_env2 5/20 (seeds 7, 10, 11, 15, 17, 15.2-18.8 m in
    # 175-240 s; no_progress 9, tracking_lost 4, time_limit 2) against make bench-nav's 0/20 at d12a149 (the ratio
    # rule, off); one traced trial without it (seed 2) got through the doorway into room B at 213 s and the next plan's
    # partial path, 0.2 m nearer the goal in straight line, led 3.3 m back into the corridor. paper_env1 the same 16/20
    # with it as without it. On by default since.
    route_backtrack: float = 0.25
    # ... and when the optimistic route too ends where a round ended, the round ends where the robot is (paper_env2
    # seed 0 with 8a26653 shuttled 6 times between (1.6, 0.4) and (4.5, 0.65), 28.9 m in 240 s)
    no_shuttle: bool = True
    # Progress and "where a round already ended" judged by the planner's optimistic route to the goal (cost-to-go
    # through free and unexplored space, walls grown: PlanResult.route_start / route_end) instead of the straight
    # line, when the planner reports it: in paper_env2 the corridor point under the goal is the nearest place in
    # straight line (3.9 m through the wall) and a dead end; the way round (east, through the doorway) first leads
    # away from the goal in straight line. A place's route distance is that of the last plan from it, or to it
    # (the end of the path followed), within route_match_radius; a round gets closer when that is less than the
    # route distance, on the same map (the same plan reply's route_places), of every place where an earlier round
    # ended and of the mission's start (a map that shows a wall where the route went lengthens them all alike).
    # Off by default: with route_exploring, at 97f9387, paper_env2 seeds 0-5 went 1/6 (seed 2: 17.0 m, 230.2 s;
    # off 0/6), the others stalling 1 m west of the doorway (0, 5: no plan nearer the optimistic subgoal, nothing to
    # face) or losing tracking on turns onto the plain walls (1, 3, 4); but paper_env1 seeds 0/1/4/6/9 went 1/5, off
    # 3/5 on the same machine: 0 success -> no_progress, 9 success -> no_progress (the optimistic request gave only
    # straight-line partial paths, none nearer along the route, so every round ended where it stood), 6 success ->
    # time_limit 0.10 m from the goal, 4 tracking_lost -> success, 1 plan_failed (goal refused as occupied) ->
    # goal_missed (0.17 m pose error) (issue 12).
    route_progress: bool = False
    # A round also gets closer when it is closer along the optimistic route as route_progress judges it, besides
    # closer in straight line (route_progress alone: along the route only); partial paths are judged as without
    # it (their ends within revisit_radius of a round's end). In paper_env2 the way to the goal (through the doorway
    # 4.8 m east of it) leads away from it in straight line for 5 m: the robot ended NO_PROGRESS in the corridor
    # with 137 s left (seed 0: 8 rounds without getting closer than 4.02 m, never nearer the doorway than 1.9 m).
    # Off: measured with keyframe_drop on this machine, paper_env2 seeds 0-4 ended exactly as without it (seed 0
    # NO_PROGRESS at 104 s again, no nearer the doorway along the route either; issue 12).
    progress_along_route: bool = False
    route_match_radius: float = 0.3  # [m]
    route_places_max: int = 30  # round ends (the latest) asked about, besides the start
    # A round's exploring turns face first the frontier the optimistic route passes through (the cluster within
    # route_entry_radius of where the route from here enters unexplored space; or, with none there, that place's
    # heading), when it is in line of sight: the next plan can extend there only once the map has points seen
    # from that heading (the MAM predicts ~0 for views never taken). Off: nearest turn first. Off by default: measured
    # only together with route_progress (above); a route entry behind a door jamb is not in line of sight, so the
    # robot hugging the wall beside a doorway has no route target (paper_env2 seed 5; issue 12)
    route_exploring: bool = False
    route_entry_radius: float = 0.6  # [m]
    # When a round ends within viewpoint_range [m] of where the optimistic route from here enters unexplored space,
    # and that entry is not in line of sight (a doorway in the wall the robot stands beside is hidden by its near
    # jamb; a corner behind the start never looked at), the round first plans (under the feature constraint) to the
    # nearest known-free place within this many metres of the entry, viewpoint_clearance from the walls, that sees it
    # (executive/viewpoint.py), and there faces the entry before the other frontier clusters; once per entry
    # (route_entry_radius). Proximity exploration turns toward what is in line of sight only; from beside the
    # corridor's north wall paper_env2's doorway never is. 0: off.
    # Off by default: measured only with watched_advance (below).
    route_viewpoint: float = 0.0
    viewpoint_range: float = 1.5  # [m]
    viewpoint_clearance: float = 0.3  # [m]
    # A round that ends with the optimistic route from here entering unexplored space first advances toward that
    # entry, watched: it turns toward it and drives straight through known free space (clear of walls by
    # blocked_radius + 5 cm, ending 0.4 m short of the entry) up to this far [m], at advance_speed and the exploring
    # turn speed, stopping as an exploring turn does when the live associated count is under the proximity floor (or
    # falls fast enough to be under it at the next frame) or the features fail; then the round explores from there.
    # The MAM predicts only from views already taken, so a constrained plan cannot extend where driving on would
    # show the VSLAM new views of a textured wall it makes keyframes of (paper_env2, recorded route_first run at
    # 60 s: nothing >= 60 predicted beyond 1 m east of the robot, the corridor's north wall textured all along). Once
    # per place (revisit_radius). 0: off.
    # Off by default: measured on this machine (issue 12, bench-nav's seeds, constrained). 0.75 with route_viewpoint
    # 2.0, survey_at_start and route_first: paper_env2 0/20 (no_progress 10, tracking_lost 10); the robots reach the
    # corridor's east end by the doorway in about 60-100 s (17 of 20 ended 4.6-5.7 m from the goal, the doorway is
    # about 5.3 m from it) and stall there or lose tracking turning there: beside the wall west of the near jamb the
    # MAM predicts >= 60 only facing 15-60 degrees, 0.4 m off the wall nothing (recorded seed 0 at 90 s), and the
    # turns toward the doorway meet the floor. 0.75 alone: paper_env1 1/6 on
    # seeds 0-5 (seed 0; 1-5 tracking_lost) against the bench's 3/6 (1, 2, 4), so it was stopped there.
    watched_advance: float = 0.0
    advance_speed: float = 0.1  # [m/s]
    # A goal with a heading whose position is reached (within tolerance_xy) but not its heading (the planner
    # leaves the final turn to the executive when the goal heading predicts fewer than lambda: a view never taken)
    # is finished by a watched final turn: in place, at the exploring turn speed, stopping at the proximity floor
    # and waiting there for the VSLAM's keyframe like an exploring turn (floor_wait, floor_resume,
    # floor_anticipate). A turn that meets the floor for good rotates back; the next attempt goes the other way
    # round. This many attempts per mission (0: off, the position is planned for with the goal heading only).
    final_turn_attempts: int = 2
    # A goal reached within its tolerances but farther from its position than tolerance_xy - goal_refine [m] is
    # planned for once more before the mission ends (goal_refine_attempts times at most): the robot is judged by
    # where it truly is, its own pose is a few cm off, and a path that ends on the tolerance's edge leaves no room
    # for that. The first plan often ends there because the goal's own cells were unexplored when it was made
    # (the planner then ends at the nearest valid position within tolerance_xy; paper_env1 seed 0: the path ended
    # 0.131 m from the goal, the robot said 0.145 m after its final turn, the truth was 0.16 m, goal_missed). Once
    # the robot stands there the map around the goal is known. The refining plan is followed only when it reaches
    # the goal within tolerance_xy - goal_refine; otherwise (or when it fails) the mission ends as reached. 0: off.
    goal_refine: float = 0.05
    goal_refine_attempts: int = 1
    blacklist_attempts: int = 2
    # Attempts counted per place (within revisit_radius of where the robot stood when it faced the cluster): a
    # cluster faced blacklist_attempts times from about here is left out from here only (not published); from
    # elsewhere it is faced again. A frontier seen obliquely from afar does not go away however often it is faced:
    # in paper_env2 seed 8 (route_first) the doorway's frontier, faced twice from 1.2 m west of it, was blacklisted,
    # and at the doorway itself the robot found no frontier in sight and ended NO_PROGRESS with 146 s left. Off:
    # blacklisted everywhere (explore_lite style). Off by default: measured only with route_first and the rest (see
    # there): no success either way.
    blacklist_per_place: bool = False
    blacklist_radius: float = 0.3  # [m]
    follower: FollowerConfig = field(default_factory=FollowerConfig)


@dataclass(frozen=True)
class TrackingInfo:
    state: Tracking
    associated: int  # associated map points of the last frame
    stamp: float  # frame time [s]
    features: int = -1  # ORB features extracted from the frame (-1: not known)


@dataclass(frozen=True)
class Frontier:
    centroid: tuple[float, float]
    target: tuple[float, float]
    size: int = 0


@dataclass(frozen=True)
class Observation:
    now: float  # robot time [s]
    pose: PoseEstimate | None
    tracking: TrackingInfo | None
    frontiers: Sequence[Frontier] = ()
    grid: GridView | None = None


@dataclass(frozen=True)
class PlanAsk:
    start: Pose2
    goal: Goal
    number: int  # 1 for the first plan of the mission
    optimistic: bool = False  # ask for the optimistic route straight away (PlanRequest.prefer_optimistic_route)
    route_places: tuple[tuple[float, float], ...] = ()  # places whose route distance to report (PlanRequest)


@dataclass(frozen=True)
class Route:
    """The planner's optimistic route from a place to the goal (PlanReply.route_from_start / route_from_end):
    cost-to-go [m] through free and unexplored space, walls grown, and where it first enters unexplored space."""

    distance: float
    entry: tuple[float, float] | None = None


@dataclass(frozen=True)
class PlanResult:
    status: PlanStatus
    path: Sequence[Waypoint] = ()
    reaches_goal: bool = False
    message: str = ""
    route_start: Route | None = None  # from the request's start (a plan short of the goal, or NO_VALID_PATH)
    route_end: Route | None = None  # from the path's last state
    route_places: tuple[float, ...] = ()  # the route distance of each of the PlanAsk's route_places, same map


@dataclass(frozen=True)
class Outcome:
    success: bool
    cause: Cause
    reason: str


@dataclass(frozen=True)
class Step:
    command: Command
    plan: PlanAsk | None = None
    outcome: Outcome | None = None
