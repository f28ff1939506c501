"""Feature-constrained RRT* (paper section V-C) on OMPL's RRTstar over SE(2).

OMPL (PyPI `ompl`, 2.0) grows and rewires the tree; every edge it asks about is checked by our
motion validator along the differential-drive motion of `planner.motion` (turn in place, straight
forward or backward, final turn) at (`check_step`, `check_angle_step`), every pose by
`planner.validity.StateChecker` (footprint + clearance clear of occupied cells, not in unexplored or
frontier cells, MAM >= lambda). The state space's distance is the translation alone (the rotation
subspace weighs 0), so RRT* minimises the length the robot drives; turning in place is free.

After the budget (wall time, or an iteration count for deterministic runs) the path is shortened by
OMPL's PathSimplifier (vertex reduction and shortcuts, each new edge checked by the same validator),
intermediate headings are dropped where turning straight to the next edge is valid (so the robot
does not turn to a sampled heading and back), and so is the final heading of a partial path, and the result is certified along the motion model at
(`certify_step`, `certify_angle_step`) (1 cm and 1 degree by default): every pose the robot passes
through, sampled as `planner.motion.path_samples` defines. A part that fails certification cuts the
path there, so a returned path never breaks a constraint at the certified resolution.

Before the search, the grid A* path (on the cost layer) is turned into the robot's motion and certified the same
way (`grid_seed`): when it reaches the goal under every constraint it is a first solution, and it is returned
if the search finds nothing shorter that reaches the goal. Optionally (`restart_iterations` > 0; off by default) the search restarts with a fresh tree until the first
solution, after that many iterations, then twice as many, and so on (the RNG goes on, so a seed still gives one
result): it shortens the heavy tail of the iterations to a first solution on feature-poor maps (a tree whose state
nearest the goal cannot connect to it wastes every goal sample), but delays the solutions that need one big tree.
Once a tree has a solution it grows and rewires until the budget ends.

When the goal cannot be reached (unexplored, or not under the constraints, or not within the
budget) the tree's state closest to the goal is returned (the paper's "most advanced state"),
marked PARTIAL, if the request allows it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from enum import IntEnum

import numpy as np

from planner.motion import (
    Motion,
    PathState,
    edge_motions,
    edge_poses,
    edge_states,
    path_length,
    path_rotation,
    path_samples,
    with_mam,
    wrap,
)
from planner.validity import StateChecker


class PlanCode(IntEnum):
    """Values of robot.planning.v1.PlanError."""

    OK = 1
    PARTIAL = 2
    START_OCCUPIED = 3
    GOAL_OCCUPIED = 4
    NO_VALID_PATH = 5
    TIMEOUT = 6
    INVALID_REQUEST = 7
    NO_MAP = 8
    START_LOW_FEATURES = 9
    INTERNAL_ERROR = 10


class PlanFailure(Exception):
    """A request the planner cannot answer with a path; `code` says why."""

    code = PlanCode.INTERNAL_ERROR

    route_start = None  # planner.optroute.RouteInfo from the start (PlannerCore, on NoValidPath)
    route_places: tuple = ()  # ... and the route distances of the query's route_places

    def __init__(self, message: str, iterations: int = 0, planning_time: float = 0.0):
        super().__init__(message)
        self.iterations = iterations
        self.planning_time = planning_time


class InvalidRequest(PlanFailure):
    code = PlanCode.INVALID_REQUEST


class NoMap(PlanFailure):
    code = PlanCode.NO_MAP


class StartOccupied(PlanFailure):
    code = PlanCode.START_OCCUPIED


class StartLowFeatures(PlanFailure):
    code = PlanCode.START_LOW_FEATURES


class GoalOccupied(PlanFailure):
    code = PlanCode.GOAL_OCCUPIED


class NoValidPath(PlanFailure):
    code = PlanCode.NO_VALID_PATH


class Timeout(PlanFailure):
    code = PlanCode.TIMEOUT


@dataclass(frozen=True)
class RrtConfig:
    """range [m]: longest edge RRT* adds; goal_bias: probability of sampling the goal; check_step [m],
    check_angle_step [rad]: the search's motion-check resolution; certify_step, certify_angle_step: the
    returned path's; mam_stride: the search evaluates the MAM on every mam_stride-th pose of a motion (and
    its last) and on every turn pose, the grid tests on all; lambda_margin: the search asks for lambda +
    lambda_margin (certification for lambda), so that fewer paths fail certification; allow_backward: straight parts may be driven in reverse; simplify_time [s]: budget
    of the shortening after planning (0 = none; a request with an iteration budget alone, deterministic, runs every
    step of it whatever the time); rewire_factor: OMPL's k-nearest rewiring factor; stop_at_first:
    end the search as soon as an exact solution exists (not the service's setting: the benchmark's solvability run).
    """

    range: float = 1.0
    goal_bias: float = 0.05
    check_step: float = 0.02
    check_angle_step: float = math.radians(2.0)
    mam_stride: int = 3
    lambda_margin: int = 2
    certify_step: float = 0.01
    certify_angle_step: float = math.radians(1.0)
    allow_backward: bool = True
    simplify_time: float = 0.25
    rewire_factor: float = 1.1
    stop_at_first: bool = False  # end the search at the first exact solution (the benchmark's solvability run)
    restart_iterations: int = 0  # a new tree after this many iterations without a solution, then 2x, ... (0: never)
    grid_seed: bool = True  # try the grid A* path first (a first solution when it keeps every constraint)
    seed_cost_weight: float = 1.0  # the seed's grid search step cost 1 + w * cost / 254
    # A goal whose region (its valid positions, at the headings within tolerance_theta) predicts fewer than lambda
    # at every pose (a view never taken: no map point was made facing it, so the MAM says ~0 whatever the camera
    # would see; paper_env1 seed 1: 16 at the goal heading) is planned to with a free final heading: a PARTIAL
    # path (reaches_goal false) that ends within tolerance_xy of the goal's position, every state certified above
    # lambda; the turn to the goal heading is the executive's, watched on the real count (FeatureRrtStar.plan).
    release_goal_heading: bool = True
    # A goal whose every position within tolerance_xy is within footprint radius + clearance of an occupied cell is
    # planned toward like a goal in unexplored space (PARTIAL, the state nearest it) when the request allows partial
    # paths, rather than refused (GOAL_OCCUPIED): cells seen occupied from afar at the goal are often spurious
    # (the far floor raised into the height band by the VSLAM map's tilt), and only seeing the place again from nearer
    # clears them; a robot refused the goal stands and asks again from the same place (paper_env1 seed 7 in an A/B: the
    # goal 0.000 m from such cells seen from 3.7 m, refused for 20 s, PLAN_FAILED). The planner service turns it on.
    approach_occupied_goal: bool = False

    def __post_init__(self) -> None:
        for name in ("range", "check_step", "check_angle_step", "certify_step", "certify_angle_step"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"RrtConfig.{name} must be finite and > 0, got {v!r}")
        if not (isinstance(self.mam_stride, int) and self.mam_stride >= 1):
            raise ValueError(f"RrtConfig.mam_stride must be an integer >= 1, got {self.mam_stride!r}")
        if not (isinstance(self.restart_iterations, int) and self.restart_iterations >= 0):
            raise ValueError(f"RrtConfig.restart_iterations must be an integer >= 0, got {self.restart_iterations!r}")
        if not (isinstance(self.lambda_margin, int) and self.lambda_margin >= 0):
            raise ValueError(f"RrtConfig.lambda_margin must be an integer >= 0, got {self.lambda_margin!r}")
        if not 0.0 <= self.goal_bias <= 1.0:
            raise ValueError(f"RrtConfig.goal_bias must be in [0, 1], got {self.goal_bias!r}")
        if not (math.isfinite(self.simplify_time) and self.simplify_time >= 0):
            raise ValueError(f"RrtConfig.simplify_time must be finite and >= 0 s, got {self.simplify_time!r}")


@dataclass(frozen=True)
class PlanQuery:
    """start, goal: (x, y, theta) [m, m, rad] in map. tolerance_theta >= pi: any final heading.

    time_budget [s] (> 0) and/or iteration_budget (> 0, deterministic for a seed): planning stops at
    whichever comes first; with only an iteration budget, time_budget may be 0.
    """

    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    tolerance_xy: float = 0.15
    tolerance_theta: float = 0.5
    time_budget: float = 1.0
    iteration_budget: int = 0
    seed: int = 0
    allow_partial: bool = True
    prefer_optimistic: bool = False  # PlanRequest.prefer_optimistic_route (PlannerCore.plan)
    route_places: tuple = ()  # PlanRequest.route_places: ((x, y), ...) whose route distances PlannerCore reports

    @property
    def goal_heading_free(self) -> bool:
        return self.tolerance_theta >= math.pi


@dataclass
class PlanResult:
    code: PlanCode
    states: list[PathState]
    length: float
    rotation: float
    reaches_goal: bool
    distance_to_goal: float
    planning_time: float  # [s] wall, search and shortening
    first_solution_time: float  # [s] wall until the tree first reached the goal, -1 if never
    iterations: int
    min_map_points: int
    check_step: float
    check_angle_step: float
    message: str = ""
    exact: bool = False  # OMPL found an exact solution
    certified_cut: bool = False  # certification cut the path short
    stats: dict = field(default_factory=dict)
    # the optimistic route (planner.optroute.RouteInfo) from the start and from the last state: set by PlannerCore
    # for a path short of the goal
    route_start: object = None
    route_end: object = None
    route_places: tuple = ()  # the optimistic route distance of each of the query's route_places


def search_margin_for(config: RrtConfig) -> float:
    """The StateChecker.search_margin a planner with this config needs [m]."""
    return 0.5 * config.check_step * (1.0 + 1e-9)


def _quiet_ompl():
    from ompl import util as ou

    ou.setLogLevel(ou.LogLevel.LOG_NONE)


def _finite(v) -> bool:
    return all(math.isfinite(float(a)) for a in v)


GOAL_MARGIN = 20.0  # [m] beyond the grid a goal may lie by default (see FeatureRrtStar)
GOAL_SPACING = 0.02  # [m] lattice of the candidate goal positions within tolerance_xy (a goal not in valid space)
GOAL_SLACK = 0.03  # [m] a path to such a goal ends at most this much farther from it than the nearest valid position
STRAIGHT_DIRECTIONS = 72  # directions of the straight move toward the goal when the tree has nothing nearer it
STRAIGHT_GAIN = 0.05  # [m] ... which must end at least this much nearer the goal than the start
START_ESCAPE = 0.06  # [m] longest straight move that leaves an obstacle a start is too close to (see _escape)
ESCAPE_DIRECTIONS = 24  # directions tried for that move (the robot's axis, forward and backward, first)


def _box_distance(xy: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """(N,) distance [m] from each point of xy (N, 2) to the nearest box (M, 4: x0, x1, y0, y1); inf if none."""
    if len(boxes) == 0:
        return np.full(len(xy), math.inf)
    dx = np.maximum(np.maximum(boxes[None, :, 0] - xy[:, None, 0], 0.0), xy[:, None, 0] - boxes[None, :, 1])
    dy = np.maximum(np.maximum(boxes[None, :, 2] - xy[:, None, 1], 0.0), xy[:, None, 1] - boxes[None, :, 3])
    return np.sqrt(np.min(dx * dx + dy * dy, axis=1))


class FeatureRrtStar:
    """The planner on one map (a `StateChecker`: grid + MAM model + lambda). Not thread-safe.

    workspace: (x0, y0, x1, y1) [m] goals must lie in (None: the grid's extent grown by GOAL_MARGIN, so that a
    goal in still unexplored space is planned toward, partially: the paper's most advanced state).
    """

    def __init__(self, checker: StateChecker, config: RrtConfig = RrtConfig(),
                 workspace: tuple[float, float, float, float] | None = None):
        if checker.search_margin < 0.5 * config.check_step:
            raise ValueError(f"the checker's search_margin ({checker.search_margin} m) must be at least half the "
                             f"check step ({config.check_step} m): build it with search_margin_for(config)")
        self.checker = checker
        self.config = config
        self.motion_checks = 0
        self.exempt: tuple[float, float] | None = None  # the start's position when its own heading is below lambda
        # positions within tolerance_xy of a goal not in valid space, nearest first (set by validate; None: the goal)
        self.goal_xy: np.ndarray | None = None
        self.goal_threshold = 0.0  # [m] OMPL's goal region: tolerance_xy, or less for a goal not in valid space
        if workspace is None:
            x0, y0, x1, y1 = checker.grid.extent
            workspace = (x0 - GOAL_MARGIN, y0 - GOAL_MARGIN, x1 + GOAL_MARGIN, y1 + GOAL_MARGIN)
        self.workspace = workspace

    # ---- motion checks -------------------------------------------------------------------------
    def _edge_valid(self, s0, s1, free_end: bool) -> bool:
        c = self.config
        for m in edge_motions(s0, s1, c.allow_backward, free_end):
            self.motion_checks += 1
            poses, mask = edge_poses(s0, m, s1[:2], c.check_step, c.check_angle_step, c.mam_stride)
            if self.checker.valid(poses, mask, c.lambda_margin, self.exempt):
                return True
        return False

    def _certify(self, prev: PathState, states: list[PathState]) -> tuple[bool, np.ndarray, np.ndarray]:
        """Check the motion prev -> states at the certify resolution: (ok, mam per state, segment minima)."""
        c = self.config
        poses, seg = path_samples([prev, *states], c.certify_step, c.certify_angle_step)
        ok, m = self.checker.valid_each(poses, self.exempt)
        if not ok.all():
            return False, np.zeros(0), np.zeros(0)
        n = len(states) + 1
        seg_min = np.full(n, np.iinfo(np.int64).max, np.int64)
        np.minimum.at(seg_min, seg, m)
        # each state's own pose is the last sample of its segment
        last = np.r_[np.flatnonzero(np.diff(seg)), len(seg) - 1]
        return True, m[last][1:], seg_min[1:]

    # ---- the request ---------------------------------------------------------------------------
    def validate(self, q: PlanQuery) -> None:
        """Raise InvalidRequest, StartOccupied, StartLowFeatures or GoalOccupied; else return."""
        self._validate_request(q)
        self._validate_states(q)

    def _validate_request(self, q: PlanQuery) -> None:
        """InvalidRequest: not finite, tolerances not > 0, no budget, the goal outside the workspace."""
        if not (_finite(q.start) and _finite(q.goal)):
            raise InvalidRequest(f"start and goal must be finite, got start {q.start}, goal {q.goal}")
        for name in ("tolerance_xy", "tolerance_theta"):
            v = getattr(q, name)
            if not (math.isfinite(v) and v > 0):
                raise InvalidRequest(f"{name} must be finite and > 0, got {v!r}")
        if not (q.time_budget > 0 or q.iteration_budget > 0) or not math.isfinite(q.time_budget) or q.time_budget < 0:
            raise InvalidRequest(f"need a time budget > 0 s or an iteration budget > 0, got {q.time_budget}, {q.iteration_budget}")
        x0, y0, x1, y1 = self.workspace
        gx, gy, _ = q.goal
        if not (x0 <= gx <= x1 and y0 <= gy <= y1):
            raise InvalidRequest(f"goal ({gx:.3f}, {gy:.3f}) is outside the workspace [{x0}, {x1}] x [{y0}, {y1}]")

    def _validate_states(self, q: PlanQuery) -> None:
        gx, gy, _ = q.goal
        ch = self.checker
        s = np.array([q.start], np.float64)
        if not ch.occupied_clear(s)[0]:
            raise StartOccupied(f"start ({q.start[0]:.3f}, {q.start[1]:.3f}) is within "
                                f"{ch.config.occupied_radius:.3f} m of an occupied cell")
        if not ch.grid_valid(s)[0]:
            raise StartOccupied(f"start ({q.start[0]:.3f}, {q.start[1]:.3f}) is in unexplored or frontier space")
        self.exempt = None
        if ch.constrained:
            m = int(ch.mam(s)[0])
            lam = ch.config.min_map_points
            if m < lam:
                # The robot is where it is: the start is taken as given (the tracker, not the model, says how
                # well it tracks there), and so is turning in place at it; from the first straight motion on,
                # every pose keeps lambda. Refused only when no heading at the start's position keeps it.
                ring = np.array([(q.start[0], q.start[1], q.start[2] + a)
                                 for a in np.arange(0.0, 2 * math.pi, self.config.check_angle_step)])
                best = int(ch.mam(ring).max())
                if best < lam:
                    raise StartLowFeatures(f"start predicts {m} associated map points, at most {best} at any "
                                           f"heading, below lambda = {lam}")
                self.exempt = (float(q.start[0]), float(q.start[1]))
        self.goal_xy, self.goal_threshold = None, float(q.tolerance_xy)
        cand = self.goal_candidates(q)
        if cand is not None and len(cand):
            # the goal itself is not in valid space: a valid position within tolerance_xy, near the nearest one (not
            # anywhere within tolerance: a path ending on its edge would leave no room for the follower's error)
            if ch.constrained and not q.goal_heading_free:
                poses = np.column_stack([cand, np.full(len(cand), float(q.goal[2]))])
                keeps = ch.valid_each(poses)[0]  # every candidate is grid-valid already: this is their MAM
                if keeps.any():
                    cand = cand[keeps]
            near = float(math.hypot(cand[0, 0] - gx, cand[0, 1] - gy))
            self.goal_threshold = min(float(q.tolerance_xy), near + GOAL_SLACK)
            d = np.hypot(cand[:, 0] - gx, cand[:, 1] - gy)
            self.goal_xy = cand[d <= self.goal_threshold + 1e-12]
        elif not ch.occupied_clear(np.array([q.goal], np.float64))[0] \
                and not (self.config.approach_occupied_goal and q.allow_partial):
            R, tol = ch.config.occupied_radius, float(q.tolerance_xy)
            d = self._occupied_distance(np.array([q.goal[:2]], np.float64), R + tol)[0]
            ring = self._goal_lattice(q)
            clear = int(ch.occupied_clear(ring).sum())
            why = (f"so is every position within tolerance_xy = {tol:.3f} m of it" if clear == 0 else
                   f"the {clear} positions within tolerance_xy = {tol:.3f} m of it that are clear of occupied cells "
                   f"are unexplored or frontier")
            raise GoalOccupied(f"goal ({gx:.3f}, {gy:.3f}) is {d:.3f} m from an occupied cell, within footprint "
                               f"radius + clearance ({R:.3f} m), and {why} (checked every "
                               f"{self._goal_spacing(q):.3f} m)")

    # ---- a goal not in valid space: the positions within its tolerance ---------------------------
    @staticmethod
    def _goal_spacing(q: PlanQuery) -> float:
        n = min(100, max(1, math.ceil(q.tolerance_xy / GOAL_SPACING)))
        return float(q.tolerance_xy) / n

    def _goal_lattice(self, q: PlanQuery) -> np.ndarray:
        """Poses (K, 3) on a square lattice (spacing <= GOAL_SPACING) within tolerance_xy of the goal, at the
        goal's heading, nearest the goal first (ties by angle: deterministic)."""
        h = self._goal_spacing(q)
        n = int(round(q.tolerance_xy / h))
        k = np.arange(-n, n + 1) * h
        X, Y = np.meshgrid(k, k)
        X, Y = X.ravel(), Y.ravel()
        d = np.hypot(X, Y)
        keep = d <= q.tolerance_xy * (1.0 + 1e-9)
        X, Y, d = X[keep], Y[keep], d[keep]
        order = np.lexsort((np.arctan2(Y, X), np.round(d, 9)))
        out = np.empty((len(order), 3))
        out[:, 0] = q.goal[0] + X[order]
        out[:, 1] = q.goal[1] + Y[order]
        out[:, 2] = q.goal[2]
        return out

    def goal_candidates(self, q: PlanQuery) -> np.ndarray | None:
        """None when the goal's position is valid on the grid for the search (clear of occupied cells by
        footprint radius + clearance + the search margin, not unexplored); else the positions (K, 2) within
        tolerance_xy of it that are, nearest the goal first (K may be 0). Any of them ends a path that reaches
        the goal (OMPL's goal region is every state within tolerance_xy); the planner samples them as goals
        and the grid seed routes to the nearest (as nav2's planners do with their goal `tolerance`)."""
        ch = self.checker
        if ch.grid_valid(np.array([q.goal], np.float64), search=True)[0]:
            return None
        lat = self._goal_lattice(q)
        return lat[ch.grid_valid(lat, search=True), :2]

    def goal_region_valid(self, q: PlanQuery) -> bool:
        """Whether the goal, or a position within tolerance_xy of it, is valid on the grid for the search."""
        c = self.goal_candidates(q)
        return c is None or len(c) > 0

    def _occupied_distance(self, xy: np.ndarray, reach: float) -> np.ndarray:
        """(N,) distance [m] from each point to the nearest occupied cell (a closed box), inf beyond reach [m]."""
        g = self.checker.grid
        res = g.resolution
        lo, hi = xy.min(axis=0) - reach - res, xy.max(axis=0) + reach + res
        r0, c0 = (int(v) for v in g.cell_of(lo[0], lo[1]))
        r1, c1 = (int(v) for v in g.cell_of(hi[0], hi[1]))
        rows, cols = g.shape
        r0, c0, r1, c1 = max(r0, 0), max(c0, 0), min(r1 + 1, rows), min(c1 + 1, cols)
        if r0 >= r1 or c0 >= c1:
            return np.full(len(xy), math.inf)
        rr, cc = np.nonzero(g.occupied[r0:r1, c0:c1])
        rr, cc = rr + r0, cc + c0
        ox, oy = g.origin
        boxes = np.column_stack([ox + cc * res, ox + (cc + 1) * res, oy + rr * res, oy + (rr + 1) * res])
        return _box_distance(xy, boxes)

    # ---- a start too close to an obstacle: a first straight move that leaves it ----------------
    def _escape(self, q: PlanQuery) -> tuple[list[PathState], tuple[float, float, float], str] | None:
        """None when the start is clear of occupied cells (after _validate_request). Else the
        shortest straight move, at most START_ESCAPE long, from the start to a position valid for the search
        (clear by footprint radius + clearance + the search margin, explored, MAM >= lambda along it), along
        which the robot never gets nearer an occupied cell than it is at the start (the robot's axis, forward
        or backward, preferred: no turn, the camera keeps its view; else a turn in place first): (its states
        after the start, the pose it ends at, a sentence saying so). StartOccupied with the distances when there
        is none (deeper than START_ESCAPE, or every way out is blocked, unexplored or below lambda)."""
        ch = self.checker
        s = np.array([q.start], np.float64)
        if ch.occupied_clear(s)[0]:
            return None
        x, y, th = (float(v) for v in q.start)
        R = ch.config.occupied_radius
        d0 = float(self._occupied_distance(s[:, :2], R + START_ESCAPE)[0])
        deficit = R - d0
        where = (f"start ({x:.3f}, {y:.3f}) is {d0:.3f} m from an occupied cell, {deficit:.3f} m within footprint "
                 f"radius + clearance ({R:.3f} m)")
        if deficit > START_ESCAPE:
            raise StartOccupied(f"{where}: more than the {START_ESCAPE:.3f} m a start is moved out by")
        c = self.config
        lam = ch.config.min_map_points
        start_m = int(ch.mam(s)[0]) if ch.model is not None else -1
        turn_exempt = not ch.constrained or start_m < lam  # turning at the start: the rule of validate
        n = max(1, math.ceil(START_ESCAPE / c.certify_step - 1e-9))
        steps = np.arange(1, n + 1) * (START_ESCAPE / n)
        best = None  # (length, |turn|, k, phi, heading, backward, turn)
        for j in range(ESCAPE_DIRECTIONS):
            phi = th + 2.0 * math.pi * j / ESCAPE_DIRECTIONS
            t_fwd = wrap(phi - th)
            backward = abs(t_fwd) > math.pi / 2
            turn = wrap(phi + math.pi - th) if backward else t_fwd
            head = th + turn
            ray = np.column_stack([x + steps * math.cos(phi), y + steps * math.sin(phi), np.full(n, head)])
            near = self._occupied_distance(ray[:, :2], R + START_ESCAPE) < d0 - 1e-9
            ok = ch.grid_valid(ray, search=True)
            if not ok.any():
                continue
            k = int(np.argmax(ok))
            if near[: k + 1].any() or not ch.unknown_clear(ray[: k + 1]).all():
                continue
            if best is not None and (steps[k], abs(turn)) >= best[:2]:
                continue
            if ch.constrained:
                if (ch.mam(ray[: k + 1]) < lam).any():
                    continue
                if abs(turn) > 1e-9 and not turn_exempt:
                    ring = np.array([(x, y, th + turn * a) for a in np.linspace(0, 1, max(2, math.ceil(
                        abs(turn) / c.certify_angle_step) + 1))])
                    if (ch.mam(ring) < lam).any():
                        continue
            best = (float(steps[k]), abs(turn), k, phi, head, backward, turn)
        if best is None:
            raise StartOccupied(f"{where}, and no straight move of up to {START_ESCAPE:.3f} m reaches valid space "
                                f"without getting nearer the obstacle (every way out is blocked, unexplored"
                                f"{' or below lambda' if ch.constrained else ''})")
        L, _, k, phi, head, backward, turn = best
        ex, ey = x + L * math.cos(phi), y + L * math.sin(phi)
        states = []
        if abs(turn) > 1e-9:
            states.append(PathState(x, y, wrap(head), Motion.TURN, turn, start_m, start_m))
        line = np.array([(x + a * math.cos(phi), y + a * math.sin(phi), head) for a in steps[: k + 1]])
        m = ch.mam(line) if ch.model is not None else np.full(len(line), -1)
        states.append(PathState(ex, ey, wrap(head), Motion.BACKWARD if backward else Motion.FORWARD, 0.0,
                                int(m[-1]), int(m.min())))
        msg = (f"{where}: the path first drives {L:.3f} m {'backward' if backward else 'forward'}"
               f"{f' after a turn of {math.degrees(turn):.0f} deg' if abs(turn) > 1e-9 else ''} to "
               f"({ex:.3f}, {ey:.3f}), clear of it, never nearer it than the start")
        return states, (ex, ey, wrap(head)), msg

    def plan(self, q: PlanQuery) -> PlanResult:
        """Plan from q.start to q.goal; PlanResult (OK or PARTIAL) or a PlanFailure raised.

        A start too close to an obstacle (by at most START_ESCAPE) is planned from: the path begins with the
        straight move out of it (`_escape`), and the reply's message says so."""
        self._validate_request(q)
        esc = self._escape(q)
        if esc is None:
            return self._plan(q)
        prefix, pose, msg = esc
        try:
            res = self._plan(replace(q, start=pose))
        except PlanFailure as e:
            raise type(e)(f"{e} (planned from ({pose[0]:.3f}, {pose[1]:.3f}): {msg})", e.iterations,
                          e.planning_time) from None
        v = int(self.checker.mam(np.array([q.start], np.float64))[0]) if self.checker.model is not None else -1
        head = PathState(float(q.start[0]), float(q.start[1]), float(q.start[2]), Motion.START, 0.0, v, v)
        res.states = [head, *prefix, *res.states[1:]]
        res.length, res.rotation = path_length(res.states), path_rotation(res.states)
        res.message = f"{msg}; {res.message}" if res.message else msg
        res.stats["start_escape"] = path_length([head, *prefix])
        return res

    def _plan(self, q: PlanQuery) -> PlanResult:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou

        self.validate(q)
        released = self._goal_heading_below_lambda(q)
        if released is not None:
            q = replace(q, tolerance_theta=math.pi)
            self.validate(q)  # the goal's positions for a free heading
        _quiet_ompl()
        c = self.config
        t_start = time.perf_counter()
        ou.RNG.setSeed(int(q.seed) % 2_147_483_646 + 1)
        space = ob.SE2StateSpace()
        x0, y0, x1, y1 = self.checker.grid.extent
        xs = [x0, x1, q.start[0], q.goal[0]]
        ys = [y0, y1, q.start[1], q.goal[1]]
        b = ob.RealVectorBounds(2)
        b.setLow(0, min(xs))
        b.setHigh(0, max(xs))
        b.setLow(1, min(ys))
        b.setHigh(1, max(ys))
        space.setBounds(b)
        space.setSubspaceWeight(1, 0.0)  # distance = translation: turning in place is free
        si = ob.SpaceInformation(space)
        gx, gy, gth = (float(v) for v in q.goal)
        free_goal = q.goal_heading_free
        planner_self = self
        ends = self._goal_ends(q)  # the positions a goal sample has (the goal, or the valid ones within tolerance)

        def state_valid(s) -> bool:
            return bool(planner_self.checker.valid(np.array([[s.getX(), s.getY(), s.getYaw()]]),
                                                   exempt=planner_self.exempt))

        class _Validator(ob.MotionValidator):
            def checkMotion(self, s1, s2, *args):  # noqa: N802 (OMPL's name)
                a = (s1.getX(), s1.getY(), s1.getYaw())
                bb = (s2.getX(), s2.getY(), s2.getYaw())
                free = free_goal and (bb[0], bb[1]) in ends
                return planner_self._edge_valid(a, bb, free)

        si.setStateValidityChecker(state_valid)
        validator = _Validator(si)
        si.setMotionValidator(validator)
        si.setup()
        ss = og.SimpleSetup(si)
        st = space.allocState()
        st.setX(float(q.start[0]))
        st.setY(float(q.start[1]))
        st.setYaw(float(q.start[2]))
        ss.setStartState(st)
        tol_xy, tol_th = self.goal_threshold, float(q.tolerance_theta)

        samples = [(gx, gy)] if self.goal_xy is None else [(float(a), float(b)) for a, b in self.goal_xy]

        class _Goal(ob.GoalSampleableRegion):
            """Within tol_xy of the goal position and (unless free) tol_theta of its heading. Samples: the goal,
            or (a goal not in valid space) the valid positions within tol_xy of it, nearest first, in turn."""

            def __init__(self, si_):
                super().__init__(si_)
                self.setThreshold(tol_xy)
                self.next = 0

            def distanceGoal(self, s):  # noqa: N802 (OMPL's names)
                d = math.hypot(s.getX() - gx, s.getY() - gy)
                if not free_goal:
                    d += max(0.0, abs(wrap(s.getYaw() - gth)) - tol_th)
                return d

            def sampleGoal(self, s):  # noqa: N802
                px, py = samples[self.next % len(samples)]
                self.next += 1
                s.setX(px)
                s.setY(py)
                s.setYaw(gth)

            def maxSampleCount(self):  # noqa: N802
                return len(samples)

        goal_region = _Goal(si)
        ss.setGoal(goal_region)
        first = [-1.0]
        first_iter = [-1]
        deadline = t_start + q.time_budget if q.time_budget > 0 else math.inf
        iters = int(q.iteration_budget)
        done_iters = [0]  # iterations of the trees given up before the current one
        attempt_limit = [math.inf]

        def new_tree(limit: float):
            p = og.RRTstar(si)
            p.setRange(c.range)
            p.setGoalBias(c.goal_bias)
            p.setRewireFactor(c.rewire_factor)
            ss.setPlanner(p)
            ss.setup()
            attempt_limit[0] = limit
            return p

        # Restarts while there is no solution yet: a fresh tree (the RNG goes on) after restart_iterations, then
        # twice as many, ... The first solution's iteration count is heavy-tailed (a tree whose nearest node to the
        # goal cannot connect wastes every goal sample); once a tree has a solution it grows until the budget.
        rrt = new_tree(c.restart_iterations if c.restart_iterations > 0 else math.inf)

        def total() -> int:
            return done_iters[0] + int(rrt.numIterations())

        def stop() -> bool:
            if first[0] < 0 and math.isfinite(rrt.bestCost().value()):
                first[0] = time.perf_counter() - t_start
                first_iter[0] = total()
            if c.stop_at_first and first[0] >= 0:
                return True
            if iters > 0 and total() >= iters:
                return True
            if first[0] < 0 and rrt.numIterations() >= attempt_limit[0]:
                return True
            return time.perf_counter() >= deadline

        seed = self._grid_seed(q) if c.grid_seed else None
        if seed is not None:
            first[0] = time.perf_counter() - t_start
            first_iter[0] = 0
        restarts = 0
        while True:
            ss.solve(ob.PlannerTerminationCondition(stop))
            stop()
            if (first[0] >= 0 or rrt.numIterations() < attempt_limit[0] or time.perf_counter() >= deadline
                    or (iters > 0 and total() >= iters)):
                break
            done_iters[0] += int(rrt.numIterations())
            restarts += 1
            rrt = new_tree(attempt_limit[0] * 2)
        n_iter = total()
        pdef = ss.getProblemDefinition()
        exact = bool(pdef.hasExactSolution())
        d0 = math.hypot(q.start[0] - gx, q.start[1] - gy)
        straight = None  # the straight move toward the goal, when the tree has nothing nearer it
        if not pdef.hasSolution() and seed is None:
            straight = self._straight_toward(q, d0)
            if straight is None:
                raise NoValidPath("no valid motion from the start", n_iter, time.perf_counter() - t_start)

        def reaches_goal(sts: list[PathState]) -> bool:
            e = sts[-1]
            return (math.hypot(e.x - gx, e.y - gy) <= q.tolerance_xy
                    and (free_goal or abs(wrap(e.theta - gth)) <= q.tolerance_theta))

        if straight is not None:
            states, cut, seeded = straight, False, False
        elif pdef.hasSolution() and (exact or seed is None):
            path = ss.getSolutionPath()
            if c.simplify_time > 0 and path.getStateCount() > 2:
                # with an iteration budget alone (a deterministic run) every step runs, whatever the wall time:
                # a step skipped on a loaded machine gave another path, and another trial, for the same seed
                timed = q.time_budget > 0
                ps = og.PathSimplifier(si)
                t_simp = time.perf_counter() + c.simplify_time
                ps.reduceVertices(path)
                if not timed or time.perf_counter() < t_simp:
                    ps.partialShortcutPath(path)
                if not timed or time.perf_counter() < t_simp:
                    ps.reduceVertices(path)
            nodes = [(path.getState(i).getX(), path.getState(i).getY(), path.getState(i).getYaw())
                     for i in range(path.getStateCount())]
            states, cut = self._build_path(nodes, q)
            seeded = seed is not None and (not reaches_goal(states) or path_length(seed) < path_length(states))
        else:
            seeded = True
        if seeded:
            states, cut, exact = seed, False, True
        last = states[-1]
        if (straight is None and not reaches_goal(states)
                and (len(states) <= 1 or math.hypot(last.x - gx, last.y - gy) >= d0 - 1e-6)):
            straight = self._straight_toward(q, d0)
            if straight is not None:
                states, cut, exact = straight, False, False
        t_plan = time.perf_counter() - t_start
        last = states[-1]
        dist = math.hypot(last.x - gx, last.y - gy)
        reaches = reaches_goal(states)
        stats = dict(vars(self.checker.stats))
        stats["motion_checks"] = self.motion_checks
        stats["first_solution_iteration"] = first_iter[0]
        stats["restarts"] = restarts
        stats["grid_seed"] = "returned" if seeded else ("found" if seed is not None else "none")
        stats["straight_toward_goal"] = straight is not None
        res = PlanResult(
            code=PlanCode.OK if reaches else PlanCode.PARTIAL,
            states=states,
            length=path_length(states),
            rotation=path_rotation(states),
            reaches_goal=reaches,
            distance_to_goal=dist,
            planning_time=t_plan,
            first_solution_time=first[0],
            iterations=n_iter,
            min_map_points=self.checker.config.min_map_points,
            check_step=c.certify_step,
            check_angle_step=c.certify_angle_step,
            exact=exact,
            certified_cut=cut,
            stats=stats,
        )
        if reaches and released is not None:
            res.code, res.reaches_goal = PlanCode.PARTIAL, False
            res.stats["goal_heading_released"] = released
            res.message = (f"goal heading not reached: it predicts at most {released} associated map points within "
                           f"tolerance_theta at the goal's valid positions, below lambda = "
                           f"{self.checker.config.min_map_points}; the path ends at the goal's position "
                           f"({last.x:.3f}, {last.y:.3f}), {dist:.3f} m from it, with a free heading "
                           f"({last.theta:+.3f} rad): the turn to the goal heading is left to the executive")
            if q.allow_partial:
                return res
            raise NoValidPath(res.message, n_iter, t_plan)
        if reaches:
            if self.goal_xy is not None:
                res.message = (f"goal ({gx:.3f}, {gy:.3f}) is not in valid space ({self._goal_why(q)}): the path ends "
                               f"at ({last.x:.3f}, {last.y:.3f}), {dist:.3f} m from it, within tolerance_xy "
                               f"({q.tolerance_xy:.3f} m)")
            return res
        if len(states) <= 1 or dist >= d0 - 1e-6:
            raise NoValidPath(f"no valid motion brings the robot closer to the goal ({d0:.2f} m away)", n_iter, t_plan)
        res.message = (f"goal not reached: path ends {dist:.2f} m from it"
                       + (" (the goal is not in valid space)" if not self._goal_state_valid(q) else "")
                       + (f"; the tree had no state nearer it than the start ({d0:.2f} m): the straight move from the "
                          f"start that ends nearest it" if straight is not None else ""))
        if q.allow_partial:
            return res
        if self._goal_state_valid(q):
            raise Timeout(f"no path to the goal within the budget ({n_iter} iterations); {res.message}", n_iter, t_plan)
        raise NoValidPath(res.message, n_iter, t_plan)

    def _goal_heading_below_lambda(self, q: PlanQuery) -> int | None:
        """(after validate) The most associated map points the MAM predicts over the goal's region (its valid
        positions: the goal, or those within tolerance_xy; at the headings within tolerance_theta of the goal's)
        when that is below lambda, else None (also when the heading is free, the constraint off, the goal's
        position not valid on the grid, or RrtConfig.release_goal_heading off). Such a goal region holds no valid
        state: the search could only end short of it."""
        ch = self.checker
        if not (self.config.release_goal_heading and ch.constrained and not q.goal_heading_free):
            return None
        if self.goal_xy is not None:
            pos = np.asarray(self.goal_xy, np.float64).reshape(-1, 2)
        elif ch.grid_valid(np.array([q.goal], np.float64), search=True)[0]:
            pos = np.array([q.goal[:2]], np.float64)
        else:
            return None
        if len(pos) == 0:
            return None
        tol = float(q.tolerance_theta)
        k = max(1, math.ceil(2.0 * tol / self.config.check_angle_step))
        heads = float(q.goal[2]) + np.linspace(-tol, tol, k + 1)
        poses = np.column_stack([np.repeat(pos, len(heads), axis=0), np.tile(heads, len(pos))])
        best = int(ch.mam(poses).max())
        return best if best < ch.config.min_map_points else None

    def _grid_seed(self, q: PlanQuery) -> list[PathState] | None:
        """The grid A* path (planner.gridsearch, on the cost layer) as the motion the robot drives, certified
        like every returned path; the states if it reaches the goal under every constraint, else None."""
        from planner.gridsearch import GridSearch, RouteError

        ch = self.checker
        gs = getattr(ch, "_seed_search", None)
        if gs is None:
            gs = GridSearch(ch.grid, ch.config.occupied_radius, self.config.seed_cost_weight)
            ch._seed_search = gs  # one per checker: the checker belongs to one grid version
        tx, ty, tth = self.goal_target(q)
        try:
            r = gs.search(q.start[:2], (tx, ty))
        except RouteError:
            return None
        pts = r.points.copy()
        pts[0] = q.start[:2]
        pts[-1] = (tx, ty)
        nodes = [tuple(float(v) for v in q.start)] + [(float(x), float(y), 0.0) for x, y in pts[1:]]
        nodes[-1] = (tx, ty, tth)
        states, _cut = self._build_path(nodes, q)
        last = states[-1]
        if math.hypot(last.x - q.goal[0], last.y - q.goal[1]) > q.tolerance_xy:
            return None
        if not q.goal_heading_free and abs(wrap(last.theta - q.goal[2])) > q.tolerance_theta:
            return None
        return states

    def _straight_toward(self, q: PlanQuery, d0: float) -> list[PathState] | None:
        """The one straight move from the start (a turn in place first; forward or backward; the arrival heading
        kept) under every constraint that ends nearest the goal, at least STRAIGHT_GAIN nearer than the start;
        certified like every path; None when there is none. The tree's fallback: a valid region that only short
        moves at a few headings reach (a corridor whose walls have map points only at some headings) is almost
        never hit by samples steered a full `range` away with a random heading, so RRT* reports no state nearer
        the goal while a few cm at the right heading are valid (env1 seed 1: 0.48 m from the goal, 30 cm at 60..80
        deg keep 130..180 points, the tree's best state was farther than the start)."""
        c, ch = self.config, self.checker
        x, y, th = (float(v) for v in q.start)
        gx, gy = float(q.goal[0]), float(q.goal[1])
        n = max(1, math.ceil(c.range / c.check_step))
        steps = np.arange(1, n + 1) * (c.range / n)
        ring_h = th + np.arange(0.0, 2 * math.pi, c.check_angle_step)
        ring = np.column_stack([np.full(len(ring_h), x), np.full(len(ring_h), y), ring_h])
        lam = ch.config.min_map_points
        ring_ok = (ch.mam(ring) >= lam) if ch.constrained and self.exempt is None else np.ones(len(ring), bool)
        na = len(ring_h)
        best = None  # (distance to the goal, |turn|, end pose)
        for j in range(STRAIGHT_DIRECTIONS):
            phi = th + 2.0 * math.pi * j / STRAIGHT_DIRECTIONS
            for backward in ((False, True) if c.allow_backward else (False,)):
                head = phi + math.pi if backward else phi
                turn = wrap(head - th)
                k = int(round(abs(turn) / c.check_angle_step))
                arc = (np.arange(0, k + 1) if turn >= 0 else -np.arange(0, k + 1)) % na
                if not ring_ok[arc].all():
                    continue
                ray = np.column_stack([x + steps * math.cos(phi), y + steps * math.sin(phi), np.full(n, head)])
                ok = ch.grid_valid(ray, search=True)
                m = int(np.argmin(ok)) if not ok.all() else n  # poses before the first invalid one
                if m and ch.constrained:
                    v = ch.mam(ray[:m]) >= lam + c.lambda_margin
                    m = int(np.argmin(v)) if not v.all() else m
                if m == 0:
                    continue
                dg = np.hypot(ray[:m, 0] - gx, ray[:m, 1] - gy)
                i = int(np.argmin(dg))
                cand = (float(dg[i]), abs(turn), (float(ray[i, 0]), float(ray[i, 1]), float(head)))
                if best is None or cand[:2] < best[:2]:
                    best = cand
        if best is None or best[0] > d0 - STRAIGHT_GAIN:
            return None
        states, cut = self._build_path([(x, y, th), best[2]], q)
        last = states[-1]
        if len(states) <= 1 or math.hypot(last.x - gx, last.y - gy) > d0 - STRAIGHT_GAIN:
            return None
        return states

    def goal_target(self, q: PlanQuery) -> tuple[float, float, float]:
        """Where a grid route to the goal ends: the goal, or (not in valid space) the valid position within
        tolerance_xy nearest it (after validate)."""
        if self.goal_xy is None:
            return float(q.goal[0]), float(q.goal[1]), float(q.goal[2])
        return float(self.goal_xy[0, 0]), float(self.goal_xy[0, 1]), float(q.goal[2])

    def _goal_ends(self, q: PlanQuery) -> set[tuple[float, float]]:
        out = {(float(q.goal[0]), float(q.goal[1]))}
        if self.goal_xy is not None:
            out.update((float(a), float(b)) for a, b in self.goal_xy)
        return out

    def _goal_why(self, q: PlanQuery) -> str:
        ch = self.checker
        g = np.array([q.goal], np.float64)
        if not ch.occupied_clear(g)[0]:
            d = self._occupied_distance(g[:, :2], ch.config.occupied_radius)[0]
            return (f"{d:.3f} m from an occupied cell, within footprint radius + clearance "
                    f"({ch.config.occupied_radius:.3f} m)")
        if not ch.unknown_clear(g)[0]:
            return "unexplored or frontier"
        return "within the search margin of an occupied cell"

    def _goal_state_valid(self, q: PlanQuery) -> bool:
        return bool(self.checker.valid(np.array([q.goal], np.float64)))

    # ---- from OMPL's vertices to the motion the robot drives -----------------------------------
    def _build_path(self, nodes: list[tuple[float, float, float]], q: PlanQuery) -> tuple[list[PathState], bool]:
        """States along the vertices, intermediate headings dropped where valid, certified; (states, cut)."""
        c = self.config
        start_mam = int(self.checker.mam(np.array([q.start], np.float64))[0]) if self.checker.model is not None else -1
        out = [PathState(float(q.start[0]), float(q.start[1]), float(q.start[2]), Motion.START, 0.0, start_mam, start_mam)]
        gx, gy = float(q.goal[0]), float(q.goal[1])
        ends = self._goal_ends(q)
        n = len(nodes)
        begin = [0] * n  # begin[i]: index in out of the first state of edge i (vertex i-1 -> i)
        arrived_free = [False] * n  # edge i keeps its arrival heading at vertex i
        i = 1
        force_fixed = False  # redo edge i with vertex i's own heading
        while i < n:
            target = nodes[i]
            last = i == n - 1
            at_goal = last and (target[0], target[1]) in ends
            if last and at_goal:
                choices = [q.goal_heading_free]
            elif last:
                # the most advanced state of a partial path: its sampled heading means nothing, and turning to it
                # at the end only risks facing fewer features; keep the arrival heading where that is valid
                choices = [True, False]
            else:
                choices = [False] if force_fixed else [True, False]
            placed = None
            for free in choices:
                for em in edge_motions(out[-1].pose, target, c.allow_backward, free):
                    sts = edge_states(out[-1].pose, em, target[:2])
                    if not sts:
                        placed = []
                        break
                    good, mams, mins = self._certify(out[-1], sts)
                    if good:
                        placed = with_mam(sts, mams, mins)
                        break
                if placed is not None:
                    arrived_free[i] = free
                    break
            if placed is None:
                if i >= 2 and arrived_free[i - 1]:
                    # the free heading at vertex i-1 left no valid way on: redo edge i-1 with the vertex's own heading
                    del out[begin[i - 1]:]
                    force_fixed = True
                    i -= 1
                    continue
                return out, True
            begin[i] = len(out)
            out.extend(placed)
            force_fixed = False
            i += 1
        # a final turn to the goal heading when the last vertex is near the goal but not at its heading
        last = out[-1]
        if (not q.goal_heading_free and math.hypot(last.x - gx, last.y - gy) <= q.tolerance_xy
                and abs(wrap(q.goal[2] - last.theta)) > q.tolerance_theta):
            t = wrap(q.goal[2] - last.theta)
            turn = PathState(last.x, last.y, wrap(last.theta + t), Motion.TURN, t)
            good, mams, mins = self._certify(last, [turn])
            if good:
                out.extend(with_mam([turn], mams, mins))
        return self._merge_turns(out), False

    def _merge_turns(self, out: list[PathState]) -> list[PathState]:
        """Two turns in a row become one (the short way to the second's heading) where that is valid."""
        i = 1
        while i + 1 < len(out):
            a, b, c = out[i - 1], out[i], out[i + 1]
            if b.motion == Motion.TURN and c.motion == Motion.TURN:
                t = wrap(c.theta - a.theta)
                merged = PathState(a.x, a.y, c.theta, Motion.TURN, t)
                good, mams, mins = self._certify(a, [merged])
                if good and abs(t) > 1e-9:
                    out[i : i + 2] = with_mam([merged], mams, mins)
                    continue
            i += 1
        return out
