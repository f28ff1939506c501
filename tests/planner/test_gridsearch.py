"""Grid search: A* optimal (against scipy's Dijkstra), greedy best-first valid, the two-stage search to unexplored space."""

from __future__ import annotations

import numpy as np
import pytest
from planner_helpers import RADIUS, with_unexplored, world

from planner.gridsearch import GridSearch, RouteError


def _valid(gs: GridSearch, route) -> bool:
    cells = route.cells
    steps_ok = all(max(abs(a[0] - b[0]), abs(a[1] - b[1])) == 1 for a, b in zip(cells, cells[1:], strict=False))
    return steps_ok and all(gs.passable[c] for c in cells)


def test_astar_is_optimal_and_greedy_is_valid():
    grid = world()[0]
    gs = GridSearch(grid, RADIUS)
    a = gs.search((1.0, 0.8), (4.0, 0.8))
    g = gs.search((1.0, 0.8), (4.0, 0.8), greedy=True)
    assert _valid(gs, a) and _valid(gs, g)
    D = gs.travel_costs([(1.0, 0.8), (4.0, 0.8), (1.0, 2.5)])
    assert a.length == pytest.approx(D[0, 1])
    assert g.length >= a.length - 1e-9
    assert a.length > 3.0 + 1.0  # around the partial wall
    assert np.allclose(D, D.T) and np.all(np.diag(D) == 0)


def test_cost_layer_keeps_routes_off_the_walls():
    grid = world()[0]
    from planner.grid import PlanningGrid

    cost = np.zeros(grid.shape, np.uint8)
    cost[:, :] = 0
    rows, cols = grid.shape
    # a band of high cost right above the partial wall's top: the route should avoid it when it can
    r0, c0 = grid.cell_of(2.45, 2.05)
    cost[r0 - 2 : r0 + 3, c0 - 6 : c0 + 7] = 254
    g2 = PlanningGrid(grid.occupancy, grid.resolution, grid.origin, cost)
    plain = GridSearch(grid, RADIUS).search((1.0, 0.8), (4.0, 0.8))
    costly = GridSearch(g2, RADIUS, cost_weight=4.0).search((1.0, 0.8), (4.0, 0.8))
    assert costly.length > plain.length
    assert not any(cost[c] for c in costly.cells)


def test_two_stage_search_reaches_unexplored_space():
    grid = with_unexplored(world()[0], 3.2)
    gs = GridSearch(grid, RADIUS)
    r = gs.to_unexplored((1.0, 0.8, 0.0))
    last = r.cells[-1]
    neighbours = grid.occupancy[last[0] - 1 : last[0] + 2, last[1] - 1 : last[1] + 2]
    assert (neighbours == 0).any() and _valid(gs, r)
    assert r.cells[0] == gs.cell(1.0, 0.8)
    with pytest.raises(RouteError) as e:
        GridSearch(world()[0], RADIUS).to_unexplored((1.0, 0.8, 0.0))
    assert e.value.code == "no_unexplored"


def test_blocked_ends_are_typed():
    gs = GridSearch(world()[0], RADIUS)
    with pytest.raises(RouteError) as e:
        gs.search((2.45, 1.0), (4.0, 0.8))
    assert e.value.code == "start_blocked"
    with pytest.raises(RouteError) as e:
        gs.search((1.0, 0.8), (2.45, 1.0))
    assert e.value.code == "goal_blocked"
