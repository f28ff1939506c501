"""The navigator's types: its configuration (NavConfig; the measurements behind its defaults are in
docs/executive-settings.md), the observation it steps on, its plan requests and replies, and its outcome. Plain
values; the navigator's logic is in executive/navigator.py, which re-exports these names."""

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
    """The navigator's settings. What each does is said here in short; why it has its default, with the A/B
    measurements behind it (issue 12: paper_env1 and paper_env2, bench-nav's seeds), is in
    docs/executive-settings.md, one section per setting."""

    proximity_floor: int = 100  # associated map points below which proximity exploration stops
    # An exploring turn that meets the floor stops and waits this long [s] for the VSLAM's keyframe of the new view
    # (the count comes back the frame after it), then gives up and rotates back; 0 stops at once.
    floor_wait: float = 1.0
    floor_wait_min: int = 60  # ... but not when the count is already under this (or lambda): it rotates back at once
    floor_resume: int = 300  # ... and goes on only when a frame associates this many (or the floor, if larger)
    # A count falling fast (a frame keeps less than this fraction of the last one's) so that the same fall once
    # more goes under the floor counts as at the floor one frame early (a plain wall halves it per frame). 0: off.
    floor_anticipate: float = 0.75
    # ... and, linear, when the same drop once more goes under the floor, whatever the ratio. Off by default.
    anticipate_linear: bool = False
    # The ORB features (feature_floor) by the linear rule projected this many frames ahead: a watched turn stops
    # when count + lead * (count - last) is under feature_floor (a stop acts one to two frames late). 0: off.
    features_lead: int = 2
    # A watched turn goes on at this fraction of its speed while the linear rule says the next frame would be under
    # the floor and the rule in force does not stop it yet. 0: off (the default).
    anticipate_slow: float = 0.0
    # Every watched in-place turn (exploring, looking back, the final turn, a back-off's) stops and rotates back at
    # once when the frame's ORB features fall under this many, or fall fast (floor_anticipate) so that the same
    # fall once more goes under it: the associated count lags the view, the features do not. 0: off.
    feature_floor: int = 100
    exploration_radius: float = 1.5  # r [m]
    exploration_turn_speed: float = 0.3  # [rad/s] the floor is checked on every frame: slow enough to stop near it
    # [rad/s] an exploring (or looking-back) turn rotates back at this rate (at most the follower's turn speed),
    # back through views just tracked. 0: at the exploring turn speed.
    return_turn_speed: float = 0.6
    far_targets: int = 2  # frontier clusters beyond r faced when none lies within r
    # A round with no frontier cluster in sight looks back instead: half a turn (two quarter turns, the way whose
    # side has more free space in front of the camera) and back, once per place (revisit_radius), watched at
    # look_around_floor (or lambda, if larger): the map then holds points seen from the headings the planner needs.
    look_around: bool = True
    look_around_floor: int = 80
    look_around_both_ways: bool = True  # ... and a later round there looks back the other way round
    # Before the first plan, look back from the start (as a round with no frontier in sight does): the map behind
    # the start is unknown, and the optimistic route to a goal behind a wall may lead there.
    survey_at_start: bool = False
    # Every plan asks for the optimistic route (PlanRequest.prefer_optimistic_route), as nav2 plans through unknown
    # space, rather than toward the state nearest the goal in straight line (the paper's rule). Off: the straight
    # line first, the optimistic route when a partial path ends where a round already ended (revisit_radius).
    route_first: bool = False
    # A look-back from the start that completes its half turn stays facing back (so do look_back_every's): the
    # robot then backs along the way facing the view it mapped. A look-back stopped at the floor rotates back.
    survey_stay: bool = False
    # A round that ends after the robot has driven this far [m] since the last look-back (or the start) looks back
    # before facing frontiers. 0: off.
    look_back_every: float = 0.0
    # A tracking loss during an exploring turn is remembered as a floor stop (the same turn from within
    # blacklist_radius of there is not made again)
    remember_exploring_losses: bool = True
    # An exploring turn passing a heading where a turn from about here (blacklist_radius), the same way round, met
    # the floor or the features goes the other way round (unless that passes one too); of the ways left, one that
    # passes no stop made within this radius [m] comes first. 0: off (the turns the short way; only the round's
    # list of clusters is judged, from the heading the round began at).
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
    # When neither way along the axis gains clearance (the obstacle is beside the robot), turn the least to a
    # heading that does (forward or backward, in steps of 45 degrees) and back off along it
    backoff_turning: bool = True
    # ... and that turn is watched like an exploring turn, then rotated back; the next back-off from about there
    # leaves that heading out
    backoff_turn_watched: bool = True
    revisit_radius: float = 0.5  # [m] a partial path ending this near where a round ended is asked for again,
    # the optimistic route this time (no shuttling back to a dead end)
    # ... and so is one (planned toward the goal in straight line) whose end is farther from the goal along the
    # planner's optimistic route than its start by more than this [m], when the plan reply gives both: it leads
    # back toward a dead end the map already shows. 0: off (only revisit_radius).
    route_backtrack: float = 0.25
    # ... and when the optimistic route too ends where a round ended, the round ends where the robot is
    no_shuttle: bool = True
    # Progress and "where a round already ended" judged by the planner's optimistic route to the goal (cost-to-go
    # through free and unexplored space, walls grown: PlanResult.route_start / route_end) instead of the straight
    # line, when the planner reports it; a place's route distance is that of the last plan from it, or to it,
    # within route_match_radius, compared on one map with the start and every earlier round end.
    route_progress: bool = False
    # A round also gets closer when it is closer along the optimistic route (route_progress's judgement), besides
    # closer in straight line; partial paths are judged as without it.
    progress_along_route: bool = False
    route_match_radius: float = 0.3  # [m]
    route_places_max: int = 30  # round ends (the latest) asked about, besides the start
    # A round's exploring turns face first the frontier the optimistic route passes through (the cluster within
    # route_entry_radius of where the route from here enters unexplored space, or that place's heading), when it
    # is in line of sight. Off: nearest turn first.
    route_exploring: bool = False
    route_entry_radius: float = 0.6  # [m]
    # A round within viewpoint_range [m] of where the optimistic route enters unexplored space out of line of
    # sight first plans to the nearest known-free place within this many metres of the entry, viewpoint_clearance
    # from the walls, that sees it (executive/viewpoint.py), and faces the entry there; once per entry. 0: off.
    route_viewpoint: float = 0.0
    viewpoint_range: float = 1.5  # [m]
    viewpoint_clearance: float = 0.3  # [m]
    # A round that ends with the optimistic route entering unexplored space first advances toward that entry,
    # watched (turn, then straight through known free space, ending 0.4 m short of it) up to this far [m] at
    # advance_speed, stopping as an exploring turn does; once per place (revisit_radius). 0: off.
    watched_advance: float = 0.0
    advance_speed: float = 0.1  # [m/s]
    # A goal with a heading whose position is reached but not its heading is finished by a watched final turn (the
    # exploring turn's speed, floor, floor_wait, floor_resume, floor_anticipate); a turn that meets the floor for
    # good rotates back, the next attempt going the other way round. This many attempts per mission (0: off).
    final_turn_attempts: int = 2
    # A goal reached within its tolerances but farther from its position than tolerance_xy - goal_refine [m] is
    # planned for once more (goal_refine_attempts times at most); the refining plan is followed only when it
    # reaches the goal within tolerance_xy - goal_refine, otherwise the mission ends as reached. 0: off.
    goal_refine: float = 0.05
    goal_refine_attempts: int = 1
    blacklist_attempts: int = 2
    # Attempts counted per place (within revisit_radius of where the robot stood when it faced the cluster): a
    # cluster faced blacklist_attempts times from about here is left out from here only. Off: blacklisted
    # everywhere (explore_lite style).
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
