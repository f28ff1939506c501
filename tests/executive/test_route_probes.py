"""route_viewpoint and watched_advance: a round that goes toward where the optimistic route enters unexplored space
when the planner cannot (a doorway hidden by its jamb; views the MAM has no points of)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from executive.gridview import FREE, OCCUPIED, GridView
from executive.navigator import Goal, NavConfig, Navigator, Phase, PlanResult, PlanStatus, Route
from executive.viewpoint import choose_viewpoint

from .test_navigator import World, direct, tft

RES = 0.05
ORIGIN = (-2.0, -2.0)


def _doorway_grid() -> GridView:
    """Free space y < 1.0; a wall along y = 1.0 .. 1.1 with a doorway at x = 1.0 .. 1.5; unexplored beyond it."""
    occ = np.full((80, 100), FREE, np.uint8)  # x -2 .. 3, y -2 .. 2

    def row(y):
        return int((y - ORIGIN[1]) / RES)

    def col(x):
        return int((x - ORIGIN[0]) / RES)

    occ[row(1.0):row(1.1) + 1, :] = OCCUPIED
    occ[row(1.0):row(1.1) + 1, col(1.0):col(1.5)] = FREE
    occ[row(1.1) + 1:, :] = 0  # unexplored
    occ[row(1.1) + 1:, col(1.0):col(1.5)] = 0
    return GridView(occ, RES, ORIGIN)


ENTRY = (1.25, 1.2)
BESIDE_WALL = (0.2, 0.75)


def test_the_viewpoint_sees_the_entry_clear_of_walls_and_is_the_nearest_such_place():
    g = _doorway_grid()
    assert not g.line_of_sight(BESIDE_WALL, ENTRY, through_unknown=True)  # the jamb hides it
    vp = choose_viewpoint(g, BESIDE_WALL, ENTRY, reach=2.0, clearance=0.3)
    assert vp is not None
    assert 0.6 <= math.dist(vp, ENTRY) <= 2.0
    assert g.line_of_sight(vp, ENTRY, through_unknown=True) and g.clearance(*vp, within=1.0) >= 0.3
    # nothing nearer the robot on the lattice qualifies
    for dx in np.arange(-2.0, 2.01, 0.1):
        for dy in np.arange(-2.0, 2.01, 0.1):
            c = (ENTRY[0] + dx, ENTRY[1] + dy)
            if math.dist(c, BESIDE_WALL) < math.dist(vp, BESIDE_WALL) - 1e-6 and 0.6 <= math.dist(c, ENTRY) <= 2.0 \
                    and g.state_at(np.array([c[0]]), np.array([c[1]]))[0] == FREE \
                    and g.clearance(*c, within=0.35) >= 0.3:
                side = [(ENTRY[0] + s * 0.15 * (c[1] - ENTRY[1]) / math.dist(c, ENTRY),
                         ENTRY[1] - s * 0.15 * (c[0] - ENTRY[0]) / math.dist(c, ENTRY)) for s in (1, -1)]
                assert not all(g.line_of_sight(c, e, through_unknown=True) for e in [ENTRY, *side]), (c, vp)


def test_no_viewpoint_when_walls_hide_the_entry_from_everywhere_within_reach():
    g = _doorway_grid()
    occ = g.occupancy.copy()
    occ[int((1.0 - ORIGIN[1]) / RES):int((1.1 - ORIGIN[1]) / RES) + 1, :] = OCCUPIED  # the doorway closed
    assert choose_viewpoint(GridView(occ, RES, ORIGIN), BESIDE_WALL, ENTRY, reach=2.0, clearance=0.3) is None
    with pytest.raises(ValueError):
        choose_viewpoint(g, BESIDE_WALL, ENTRY, reach=0.5, clearance=0.3)


@pytest.mark.parametrize("on", [True, False])
def test_a_round_beside_the_wall_plans_to_the_viewpoint_then_faces_the_hidden_entry(on):
    """The first plan ends beside the wall, where the route's entry (the doorway) is hidden by the jamb; with
    route_viewpoint the next request's goal is a place that sees it, and the round's first turn there faces it."""
    g = _doorway_grid()

    def planner(world, start, goal):
        if len(world.plans) == 1:
            return PlanResult(PlanStatus.PARTIAL, tft(start, *BESIDE_WALL), False, "", Route(9.0, ENTRY),
                              Route(8.0, ENTRY))
        if abs(goal.x - 1.25) > 1e-9 or abs(goal.y - 4.0) > 1e-9:  # a viewpoint
            return direct(world, start, goal)
        return PlanResult(PlanStatus.NO_VALID_PATH, message="still unknown", route_start=Route(8.0, ENTRY))

    w = World(planner, start=(-1.0, 0.0, 0.0), grid=g)
    nav = Navigator(Goal(1.25, 4.0), NavConfig(no_progress_iterations=2, look_around=False,
                                                route_viewpoint=2.0 if on else 0.0))
    w.run(nav)
    asked = [(p.goal.x, p.goal.y) for p in w.plans]
    vps = [a for a in asked if a != (1.25, 4.0)]
    if not on:
        assert vps == []
        return
    assert len(vps) == 1, asked
    assert g.line_of_sight(vps[0], ENTRY, through_unknown=True)
    at_vp = next(i for i, e in enumerate(w.log) if math.dist(e[1][:2], vps[0]) < 0.05)
    turns = [e for e in w.log[at_vp:] if e[4] is Phase.EXPLORING and abs(e[3]) > 0]
    assert turns, "no exploring turn at the viewpoint"
    heading = math.atan2(ENTRY[1] - vps[0][1], ENTRY[0] - vps[0][0])
    end_of_first = next(i for i, e in enumerate(turns[1:], 1) if math.copysign(1, e[3]) != math.copysign(1, turns[0][3]))
    assert turns[end_of_first - 1][1][2] == pytest.approx(heading, abs=0.1)


def _open_corridor() -> GridView:
    occ = np.full((80, 120), FREE, np.uint8)  # x -2 .. 4, y -2 .. 2
    occ[0, :] = occ[-1, :] = OCCUPIED
    return GridView(occ, RES, ORIGIN)


def _advance_world(points) -> World:
    """The planner never finds a motion; the optimistic route enters unexplored space 3 m east."""
    def planner(world, start, goal):
        return PlanResult(PlanStatus.NO_VALID_PATH, message="no valid motion", route_start=Route(8.0, (3.0, 0.0)))
    return World(planner, points, grid=_open_corridor())


@pytest.mark.parametrize("advance", [0.75, 0.0])
def test_watched_advances_drive_toward_the_route_entry_a_stretch_per_round(advance):
    """Each round advances at most `advance` m, slowly, and the last stops 0.4 m short of the entry (3 m east)."""
    w = _advance_world(lambda p: 300)
    nav = Navigator(Goal(3.0, 3.0), NavConfig(no_progress_iterations=8, look_around=False, watched_advance=advance))
    w.run(nav)
    xs = [e[1][0] for e in w.log]
    if advance == 0.0:
        assert max(xs) < 0.01
        return
    first_round_end = next(e for e in w.log if e[4] is Phase.EXPLORING)
    assert first_round_end[1][0] == pytest.approx(0.75, abs=0.03)
    assert 2.5 <= max(xs) <= 2.61
    assert max(e[2] for e in w.log) <= 0.1 + 1e-9  # at advance_speed


def test_a_watched_advance_stops_at_the_floor_on_the_live_count():
    w = _advance_world(lambda p: 300 if p[0] < 0.4 else 90)
    nav = Navigator(Goal(3.0, 3.0), NavConfig(no_progress_iterations=1, look_around=False, watched_advance=0.75))
    out = w.run(nav)
    xs = [e[1][0] for e in w.log]
    assert 0.4 <= max(xs) < 0.45, max(xs)
    assert out.cause.value == "no_progress"
