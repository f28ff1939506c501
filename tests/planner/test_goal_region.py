"""A goal or a start not in valid space by a little (a spurious occupied cell of the mapper's noise, a few cm of
pose error at the end of a path): the goal is any valid position within its tolerance, the start is left by a
short straight move; GOAL_OCCUPIED / START_OCCUPIED only when there is no such position or move. Real OMPL on
the constructed room of planner_helpers with cells added."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from planner_helpers import RADIUS, planner, violations, world

from planner.grid import CELL_OCCUPIED, PlanningGrid
from planner.motion import Motion, path_length
from planner.rrtstar import (
    GOAL_SLACK,
    START_ESCAPE,
    STRAIGHT_GAIN,
    GoalOccupied,
    NoValidPath,
    PlanCode,
    PlanQuery,
    RrtConfig,
    StartOccupied,
)

START = (1.0, 0.8, 0.0)
GOAL = (2.0, 1.5, 0.0)  # left of the partial wall (x 2.4 .. 2.5, y 0 .. 1.9), reached by the grid seed


def q(goal=GOAL, start=START, **kw):
    kw.setdefault("iteration_budget", 1500)
    kw.setdefault("time_budget", 0.0)
    return PlanQuery(start, goal, **kw)


def with_cells(xys, grid: PlanningGrid | None = None) -> PlanningGrid:
    """The room's grid with the cells holding these points occupied."""
    grid = grid or world()[0]
    occ = grid.occupancy.copy()
    for x, y in xys:
        r, c = grid.cell_of(x, y)
        occ[int(r), int(c)] = CELL_OCCUPIED
    return PlanningGrid(occ, grid.resolution, grid.origin, map_id="test", version=grid.version + 1)


def occupied_distance(grid: PlanningGrid, x: float, y: float) -> float:
    rows, cols = np.nonzero(grid.occupied)
    ox, oy = grid.origin
    r = grid.resolution
    dx = np.maximum(np.maximum(ox + cols * r - x, 0.0), x - (ox + (cols + 1) * r))
    dy = np.maximum(np.maximum(oy + rows * r - y, 0.0), y - (oy + (rows + 1) * r))
    return float(np.sqrt(np.min(dx * dx + dy * dy)))


def test_goal_near_a_spurious_cell_is_reached_at_the_nearest_valid_position_within_tolerance():
    grid = with_cells([(2.0, 1.66)])  # 0.15 m from the goal: its disc overlaps the cell
    assert occupied_distance(grid, *GOAL[:2]) < RADIUS
    p = planner(grid=grid)
    r = p.plan(q())
    assert r.code == PlanCode.OK and r.reaches_goal
    end = r.states[-1]
    assert math.hypot(end.x - GOAL[0], end.y - GOAL[1]) == pytest.approx(r.distance_to_goal)
    # the cell's box starts at y = 1.65: valid (for the search: 0.213 + 0.01 m clear) from y = 1.427 down, 0.073 m
    # below the goal; the path ends near there, not anywhere within the 0.15 m (no room left for the follower)
    assert 0.073 - 1e-9 <= r.distance_to_goal <= 0.073 + GOAL_SLACK and abs(wrap_deg(end.theta - GOAL[2])) <= math.degrees(0.5)
    assert violations(r, grid=grid) == []
    assert "not in valid space" in r.message and "within tolerance_xy" in r.message
    # the same goal, with a tolerance too small to leave the cell's reach: refused, saying why
    with pytest.raises(GoalOccupied, match=r"so is every position within tolerance_xy = 0\.050 m"):
        p.plan(q(tolerance_xy=0.05))


def test_goal_with_nothing_free_within_tolerance_is_goal_occupied():
    block = [(GOAL[0] + dx, GOAL[1] + dy) for dx in np.arange(-0.1, 0.11, 0.05) for dy in np.arange(-0.1, 0.11, 0.05)]
    with pytest.raises(GoalOccupied, match=r"goal \(2\.000, 1\.500\) is 0\.000 m from an occupied cell.*so is every"):
        planner(grid=with_cells(block)).plan(q())


def test_goal_with_nothing_free_within_tolerance_is_approached_with_approach_occupied_goal():
    """The same blocked goal with approach_occupied_goal: a PARTIAL path toward it (every state valid, clear of the
    block), not GOAL_OCCUPIED; without partial paths allowed it is still refused."""
    block = [(GOAL[0] + dx, GOAL[1] + dy) for dx in np.arange(-0.1, 0.11, 0.05) for dy in np.arange(-0.1, 0.11, 0.05)]
    grid = with_cells(block)
    p = planner(grid=grid, config=RrtConfig(approach_occupied_goal=True))
    r = p.plan(q())
    assert r.code == PlanCode.PARTIAL and not r.reaches_goal
    d0 = math.hypot(START[0] - GOAL[0], START[1] - GOAL[1])
    assert r.distance_to_goal < d0 - 0.3 and "not in valid space" in r.message
    assert violations(r, grid=grid) == []
    assert min(occupied_distance(grid, s.x, s.y) for s in r.states) >= RADIUS - 1e-9
    with pytest.raises(GoalOccupied):
        p.plan(q(allow_partial=False))


def test_start_grazing_an_obstacle_backs_straight_out_of_it_first():
    # facing the wall at x = 2.4, 0.19 m from it: 0.023 m closer than footprint radius + clearance
    start = (2.4 - 0.19, 1.0, 0.0)
    grid = world()[0]
    r = planner().plan(q(start=start))
    assert r.code == PlanCode.OK and r.reaches_goal
    assert "first drives" in r.message and "backward" in r.message
    s0, s1 = r.states[0], r.states[1]
    assert s0.pose == start and s1.motion == Motion.BACKWARD  # along the robot's axis: no turn, the view kept
    out = math.hypot(s1.x - s0.x, s1.y - s0.y)
    assert 0 < out <= START_ESCAPE + 1e-9 and r.stats["start_escape"] == pytest.approx(out)
    # the move never gets nearer the wall than the start, and ends clear of it
    d0 = occupied_distance(grid, *start[:2])
    ds = [occupied_distance(grid, s0.x + (s1.x - s0.x) * t, s0.y + (s1.y - s0.y) * t) for t in np.linspace(0, 1, 11)]
    assert min(ds) >= d0 - 1e-9 and ds[-1] >= RADIUS
    # from its end on, the path keeps every constraint (the independent re-check)
    rest = replace(r, states=[replace(s1, motion=Motion.START), *r.states[2:]])
    assert violations(rest) == []
    assert r.length == pytest.approx(out + path_length(rest.states))


def test_start_too_deep_or_without_a_way_out_is_start_occupied_with_the_distances():
    with pytest.raises(StartOccupied, match=r"0\.100 m from an occupied cell, 0\.113 m within .* more than the 0\.060 m"):
        planner().plan(q(start=(2.3, 1.0, 0.0)))
    # a corridor 0.38 m wide (cells 0.2 m either side of the start) for 1 m: no move of 6 cm gets out
    walls = [(x, y) for x in np.arange(0.5, 1.5, 0.05) for y in (1.0 - 0.19 - 0.025, 1.0 + 0.19 + 0.025)]
    grid = with_cells(walls)
    with pytest.raises(StartOccupied, match="no straight move of up to 0.060 m reaches valid space"):
        planner(lam=0, grid=grid).plan(q(start=(1.0, 1.0, 0.0)))


def wrap_deg(a: float) -> float:
    return math.degrees(math.remainder(a, 2 * math.pi))


def test_a_tree_with_nothing_nearer_the_goal_falls_back_on_the_best_straight_move():
    # one iteration and no grid seed: the tree holds only the start (as a tree that never hits the few valid
    # short moves toward the goal does); the answer is the valid straight move from the start ending nearest it
    cfg = RrtConfig(grid_seed=False)
    r = planner(config=cfg).plan(q(goal=(4.0, 2.5, 0.0), iteration_budget=1))
    d0 = math.hypot(4.0 - START[0], 2.5 - START[1])
    assert r.code == PlanCode.PARTIAL and r.stats["straight_toward_goal"]
    assert r.distance_to_goal <= d0 - STRAIGHT_GAIN and "straight move from the start" in r.message
    assert [s.motion for s in r.states[1:]] in ([Motion.TURN, Motion.FORWARD], [Motion.TURN, Motion.BACKWARD],
                                                [Motion.FORWARD], [Motion.BACKWARD])
    assert violations(r) == []
    # no straight move gains 5 cm: next to the partial wall with the goal right behind it -> still refused
    with pytest.raises(NoValidPath, match="closer to the goal|from the start"):
        planner(config=cfg).plan(q(start=(2.15, 1.0, 0.0), goal=(2.8, 1.0, 0.0), iteration_budget=1))


def test_the_footprint_keeps_off_unexplored_space_where_a_wall_may_not_be_mapped_yet():
    from planner_helpers import LAMBDA, MAM, camera, with_unexplored

    from planner.core import CoreConfig, PlannerCore
    from planner.recheck import recheck

    grid = with_unexplored(world()[0], 3.0)  # everything at x >= 3.0 unexplored (walls not mapped there, say)
    pts = world()[1]
    goal = (2.9, 2.5, 0.0)  # 0.1 m from the unexplored part: the footprint would reach 6 cm into it
    core = PlannerCore(CoreConfig(occupied_radius=RADIUS, lambda_default=LAMBDA, unknown_radius=0.163, mam=MAM),
                       camera())
    r = core.plan(q(goal=goal), grid, pts, "k", 0, "rrtstar")
    assert r.code == PlanCode.OK and r.reaches_goal and r.distance_to_goal >= 0.073 - 1e-9
    kept = recheck(r.states, grid, RADIUS, 0, None, unknown_radius=0.163)
    assert kept == []
    # (the grid rule alone: the naive planner) the centre-only rule (unknown_radius 0) ends where the footprint overlaps the unexplored cells
    old = PlannerCore(CoreConfig(occupied_radius=RADIUS, lambda_default=LAMBDA, unknown_radius=0.0, mam=MAM), camera())
    r0 = old.plan(q(goal=goal), grid, pts, "k", 0, "rrtstar")
    assert recheck(r0.states, grid, RADIUS, 0, None, unknown_radius=0.163) != []
    # a robot standing within the radius of unexplored space (its own cell explored) still gets a path away
    back = core.plan(q(start=(2.9, 2.5, math.pi), goal=(1.0, 2.5, math.pi)), grid, pts, "k", 0, "rrtstar")
    assert back.code in (PlanCode.OK, PlanCode.PARTIAL) and len(back.states) > 1


def _without_points_above(y: float):
    from mam.types import MapPointSet

    pts = world()[1]
    keep = pts.positions[:, 1] < y
    return MapPointSet(*(getattr(pts, f)[keep] for f in ("ids", "positions", "normals", "d_min", "d_max",
                                                          "n_visible", "n_found")))


def test_a_goal_heading_never_seen_is_released_the_path_ends_at_the_goal_position_certified():
    """The room's north wall without map points (a view never taken): facing it from (1.0, 2.2) the MAM predicts 0
    within tolerance_theta of the goal heading, facing south it predicts 10-16. The goal region holds no valid state;
    the path goes to the goal's position with a free heading, PARTIAL (the heading is not reached), every state
    above lambda. Without the release the search ends 1.3 m short of the position."""
    pts, lam, goal = _without_points_above(2.5), 5, (1.0, 2.2, math.pi / 2)
    p = planner(lam=lam, points=pts)
    r = p.plan(q(goal=goal, start=(1.0, 0.8, 0.0)))
    end = r.states[-1]
    assert r.code == PlanCode.PARTIAL and not r.reaches_goal
    assert math.hypot(end.x - goal[0], end.y - goal[1]) <= 0.15 and r.distance_to_goal <= 0.15
    assert abs(wrap_deg(end.theta - goal[2])) > math.degrees(0.5)  # the heading is the executive's turn
    assert r.stats["goal_heading_released"] == 0
    assert "goal heading not reached" in r.message and "left to the executive" in r.message
    assert violations(r, lam=lam, points=pts) == []
    assert min(s.segment_min_mam for s in r.states[1:]) >= lam
    off = planner(lam=lam, points=pts, config=RrtConfig(release_goal_heading=False)).plan(q(goal=goal, start=(1.0, 0.8, 0.0)))
    assert off.code == PlanCode.PARTIAL and off.distance_to_goal > 1.0 and "goal_heading_released" not in off.stats
    # facing south there keeps lambda: planned to with its heading, as before
    south = p.plan(q(goal=(1.0, 2.2, -math.pi / 2), start=(1.0, 0.8, 0.0)))
    assert south.code == PlanCode.OK and south.reaches_goal and "goal_heading_released" not in south.stats
    # not without allow_partial: the request wants the goal pose itself
    with pytest.raises(NoValidPath, match="goal heading not reached"):
        p.plan(q(goal=goal, start=(1.0, 0.8, 0.0), allow_partial=False))
