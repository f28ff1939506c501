"""Feature-constrained RRT*: every returned path re-checked independently; partial paths; error codes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from planner_helpers import LAMBDA, planner, violations, with_unexplored, world

from planner.motion import Motion
from planner.rrtstar import (
    GoalOccupied,
    InvalidRequest,
    NoValidPath,
    PlanCode,
    PlanQuery,
    RrtConfig,
    StartLowFeatures,
    StartOccupied,
)

START = (1.0, 0.8, 0.0)
GOAL = (4.0, 0.8, 1.5708)


def q(goal=GOAL, start=START, **kw):
    kw.setdefault("iteration_budget", 1500)
    kw.setdefault("time_budget", 0.0)
    return PlanQuery(start, goal, **kw)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1])
def test_constrained_path_reaches_goal_and_keeps_every_constraint(seed):
    r = planner().plan(q(seed=seed))
    assert r.code == PlanCode.OK and r.reaches_goal and r.exact
    last = r.states[-1]
    assert math.hypot(last.x - GOAL[0], last.y - GOAL[1]) <= 0.15
    assert abs(math.remainder(last.theta - GOAL[2], 2 * math.pi)) <= 0.5
    assert r.states[0].motion == Motion.START
    assert all(s.mam >= LAMBDA and s.segment_min_mam >= LAMBDA for s in r.states)
    # around the partial wall (x 2.4..2.5 up to y 1.9): longer than the straight line
    assert r.length > 3.0 + 0.5
    assert violations(r) == []


@pytest.mark.slow
def test_naive_path_is_collision_free_and_breaks_the_constraint_the_planner_keeps():
    naive = planner(lam=0).plan(q(seed=1))
    assert naive.code == PlanCode.OK
    assert violations(naive, lam=0) == []
    # the same path judged under lambda: the naive planner does not care, the constrained one does
    tight = 12
    broken = violations(naive, lam=tight)
    constrained = planner(lam=tight).plan(q(seed=1, iteration_budget=2500))
    assert violations(constrained, lam=tight) == []
    assert broken, "the naive path happened to keep lambda = 12; pick a tighter case"


def test_same_seed_same_path_with_an_iteration_budget():
    a = planner().plan(q(seed=7, iteration_budget=600))
    b = planner().plan(q(seed=7, iteration_budget=600))
    assert [s.pose for s in a.states] == [s.pose for s in b.states]
    assert a.iterations == b.iterations == 600


def test_an_iteration_budget_alone_shortens_the_same_whatever_the_wall_time():
    # a shortening budget every step overruns (a loaded machine) must not skip steps of a deterministic run
    a = planner().plan(q(seed=7, iteration_budget=600))
    b = planner(config=RrtConfig(simplify_time=1e-9)).plan(q(seed=7, iteration_budget=600))
    assert a.stats["grid_seed"] != "returned" and len(a.states) > 2
    assert [s.pose for s in a.states] == [s.pose for s in b.states]


@pytest.mark.slow
def test_goal_in_unexplored_space_gives_the_most_advanced_state():
    grid = with_unexplored(world()[0], 3.2)
    p = planner(grid=grid)
    r = p.plan(q(seed=1))
    assert r.code == PlanCode.PARTIAL and not r.reaches_goal
    last = r.states[-1]
    assert last.x < 3.2 and r.distance_to_goal < math.dist(START[:2], GOAL[:2])
    assert violations(r, grid=grid) == []
    with pytest.raises(NoValidPath, match="goal not reached"):
        p.plan(q(seed=1, allow_partial=False))


def test_goal_unreachable_under_the_constraint_is_partial():
    # without map points beyond x = 2.4 nothing there keeps lambda
    g, pts, _ = world()
    keep = pts.positions[:, 0] < 2.3
    from mam.types import MapPointSet

    few = MapPointSet(pts.ids[keep], pts.positions[keep], pts.normals[keep], pts.d_min[keep], pts.d_max[keep],
                      pts.n_visible[keep], pts.n_found[keep])
    r = planner(lam=6, points=few).plan(q(start=(1.0, 0.8, 1.5708), seed=1, iteration_budget=800))
    assert r.code == PlanCode.PARTIAL and not r.reaches_goal
    assert violations(r, lam=6, points=few) == []


def test_bad_requests_give_typed_errors():
    p = planner()
    with pytest.raises(InvalidRequest, match="finite"):
        p.plan(q(goal=(math.nan, 1.0, 0.0)))
    with pytest.raises(InvalidRequest, match="workspace"):
        p.plan(q(goal=(40.0, 1.0, 0.0)))
    with pytest.raises(StartOccupied, match="occupied"):
        p.plan(q(start=(2.45, 1.0, 0.0)))
    with pytest.raises(GoalOccupied):  # on the partial wall: nothing within tolerance_xy is clear of it
        p.plan(q(goal=(2.45, 1.0, 0.0)))
    with pytest.raises(InvalidRequest, match="budget"):
        p.plan(q(time_budget=0.0, iteration_budget=0))
    # a start whose camera faces a wall without points (lambda far above what it sees)
    with pytest.raises(StartLowFeatures, match="lambda"):
        planner(lam=10_000).plan(q())


def test_start_facing_too_few_points_is_planned_from_with_a_turn_in_place_first():
    # at START's position the heading -60 deg predicts 2 points (< lambda = 8), other headings up to 23: the
    # robot is there, so the path starts from it, turning in place, and keeps lambda from its first straight on
    start = (START[0], START[1], math.radians(-60.0))
    p = planner()
    assert int(p.checker.mam(np.array([start]))[0]) < LAMBDA
    r = p.plan(q(start=start, seed=2))
    assert r.code in (PlanCode.OK, PlanCode.PARTIAL) and len(r.states) > 2
    assert r.states[0].mam < LAMBDA and r.states[1].motion == Motion.TURN
    away = [s for s in r.states if math.hypot(s.x - start[0], s.y - start[1]) > 1e-6]
    assert away and all(s.mam >= LAMBDA and s.segment_min_mam >= LAMBDA for s in away[1:])
    assert all(s.mam >= LAMBDA for s in away)


def test_start_in_unexplored_space_is_refused():
    grid = with_unexplored(world()[0], 0.0)
    with pytest.raises(StartOccupied, match="unexplored"):
        planner(grid=grid).plan(q())


def test_cache_changes_nothing():
    a = planner(cache=True).plan(q(seed=3, iteration_budget=500))
    b = planner(cache=False).plan(q(seed=3, iteration_budget=500))
    assert [s.pose for s in a.states] == [s.pose for s in b.states]
    assert np.all([s.mam for s in a.states] == np.array([s.mam for s in b.states]))


def test_grid_seed_is_a_first_solution_that_keeps_every_constraint():
    r = planner().plan(q(goal=(2.0, 0.8, 0.0), iteration_budget=1, seed=3))
    assert r.code == PlanCode.OK and r.reaches_goal and r.exact
    assert r.stats["grid_seed"] in ("found", "returned") and r.stats["first_solution_iteration"] == 0
    assert violations(r) == []


def test_restarts_keep_a_seed_deterministic():
    from planner.rrtstar import RrtConfig

    cfg = RrtConfig(restart_iterations=50, grid_seed=False)
    a = planner(config=cfg).plan(q(seed=7, iteration_budget=600))
    b = planner(config=cfg).plan(q(seed=7, iteration_budget=600))
    assert [s.pose for s in a.states] == [s.pose for s in b.states]
    assert a.iterations == b.iterations == 600
    assert a.stats["restarts"] == b.stats["restarts"] >= 1 or a.stats["first_solution_iteration"] < 50
    assert violations(a) == []


def test_goal_behind_a_wall_in_unexplored_space_is_approached_the_way_round_it():
    """Beyond x = 2.55 nothing is explored; the goal lies there, behind the partial wall (x 2.4..2.5, y 0..1.9).
    From the dead end against the wall's lower part nothing valid leads nearer the goal in straight line; the
    optimistic route goes round the wall's end, so the path heads there."""
    from planner_helpers import MAM, RADIUS, camera

    from planner.core import CoreConfig, PlannerCore

    g, pts, _ = world()
    grid = with_unexplored(g, 2.55)
    core = PlannerCore(CoreConfig(RADIUS, LAMBDA, mam=MAM), camera())
    dead_end = (2.17, 0.6, 0.0)
    goal = (3.5, 0.6, 0.0)
    sub = core._subgoal(grid, q(start=dead_end, goal=goal)) if core.checker(grid, pts, ("test", 1), LAMBDA) else None
    assert sub is not None and sub[1] > 1.6, sub
    r = core.plan(q(start=dead_end, goal=goal, seed=1), grid, pts, ("test", 1))
    assert r.code == PlanCode.PARTIAL and not r.reaches_goal and "optimistic" in r.message, r.message
    last = r.states[-1]
    assert last.y > 1.6, f"ended at ({last.x:.2f}, {last.y:.2f}): not toward the wall's end"
    assert violations(r, grid=grid) == []
    straight = PlannerCore(CoreConfig(RADIUS, LAMBDA, optimistic=False, mam=MAM), camera())
    with pytest.raises(NoValidPath):
        straight.plan(q(start=dead_end, goal=goal, seed=1), grid, pts, ("test", 1))


def test_the_optimistic_route_when_asked_for_instead_of_the_state_nearest_the_goal():
    """From further back the state nearest the goal in straight line is the dead end against the wall (what the
    plan gives by default); prefer_optimistic heads for the wall's end straight away. Without the constraint
    (lambda 0): from back there the fixture's map points keep lambda for no motion."""
    from planner_helpers import RADIUS, camera

    from planner.core import CoreConfig, PlannerCore

    g, pts, _ = world()
    grid = with_unexplored(g, 2.55)
    core = PlannerCore(CoreConfig(RADIUS, LAMBDA), camera())
    back, goal = (1.2, 0.6, 0.0), (3.5, 0.6, 0.0)
    plain = core.plan(q(start=back, goal=goal, seed=1), grid, pts, ("test", 1), lam=0)
    assert plain.code == PlanCode.PARTIAL and "optimistic" not in plain.message and plain.states[-1].y < 1.0
    r = core.plan(q(start=back, goal=goal, seed=1, prefer_optimistic=True), grid, pts, ("test", 1),
                  lam=0)
    assert r.code == PlanCode.PARTIAL and not r.reaches_goal and "optimistic" in r.message, r.message
    assert r.states[-1].y > 1.4, f"ended at ({r.states[-1].x:.2f}, {r.states[-1].y:.2f}): not toward the wall's end"
    assert violations(r, lam=0, grid=grid) == []


def test_warm_up_leaves_the_maps_alone_and_plans_the_same_afterwards():
    from planner_helpers import MAM, RADIUS, camera

    from planner.core import CoreConfig, PlannerCore

    g, pts, _ = world()
    core = PlannerCore(CoreConfig(RADIUS, LAMBDA, mam=MAM), camera())
    before = core.plan(q(seed=4, iteration_budget=100), g, pts, ("test", 1))
    checker = core._checker
    assert core.warm_up() > 0
    assert core._checker is checker and core._checker_key == (g.map_id, g.version, ("test", 1), LAMBDA, 0.0)
    after = core.plan(q(seed=4, iteration_budget=100), g, pts, ("test", 1))
    assert [(s.x, s.y, s.theta) for s in after.states] == [(s.x, s.y, s.theta) for s in before.states]
