"""The exact footprint test (DiscClearance) against brute force, on random masks and points."""

from __future__ import annotations

import numpy as np
import pytest

from planner.grid import (
    CELL_FRONTIER,
    CELL_OCCUPIED,
    CELL_UNEXPLORED,
    DiscClearance,
    PlanningGrid,
    disc_clear_reference,
)


@pytest.mark.parametrize("radius", [0.0, 0.03, 0.05, 0.213, 0.3])
@pytest.mark.parametrize("outside", [False, True])
def test_disc_clearance_equals_brute_force(radius, outside):
    rng = np.random.default_rng(int(radius * 1000) + outside)
    res, origin = 0.05, (-0.4, 0.3)
    mask = rng.random((24, 30)) < 0.04
    dc = DiscClearance(mask, res, origin, radius, outside)
    x0, y0 = origin
    # random points, points on cell corners and edges, and points a hair off them, inside and around the grid
    pts = rng.uniform((x0 - 0.5, y0 - 0.5), (x0 + 30 * res + 0.5, y0 + 24 * res + 0.5), size=(1500, 2))
    lattice = np.stack(np.meshgrid(x0 + np.arange(-3, 34) * res, y0 + np.arange(-3, 28) * res), -1).reshape(-1, 2)
    pts = np.concatenate([pts, lattice, lattice + 1e-12, lattice + rng.uniform(-0.5, 0.5, lattice.shape) * res])
    got = dc.clear(pts[:, 0], pts[:, 1])
    want = np.array([disc_clear_reference(mask, res, origin, radius, outside, x, y) for x, y in pts])
    assert np.array_equal(got, want), np.flatnonzero(got != want)[:5]
    # the search's batch test: all clear exactly when every pose of the batch is
    poses = np.column_stack([pts, np.zeros(len(pts))])
    for k in range(0, len(pts), 37):
        batch = np.ascontiguousarray(poses[k:k + 5])
        assert dc.all_clear(batch) == bool(want[k:k + 5].all())


def test_touching_is_not_overlapping():
    mask = np.zeros((10, 10), bool)
    mask[5, 5] = True  # box [1.25, 1.5) x [1.25, 1.5): binary fractions, exact in floats
    dc = DiscClearance(mask, 0.25, (0.0, 0.0), 0.5)
    assert dc.clear(np.array([2.0]), np.array([1.375]))[0]  # exactly 0.5 m from the box
    assert not dc.clear(np.array([1.9999]), np.array([1.375]))[0]


def test_grid_states_and_validation():
    occ = np.full((4, 5), 1, np.uint8)
    occ[0, 0], occ[1, 1], occ[2, 2] = CELL_OCCUPIED, CELL_UNEXPLORED, CELL_FRONTIER
    g = PlanningGrid(occ, 0.1, (1.0, 2.0))
    assert g.extent == (1.0, 2.0, 1.5, 2.4)
    assert list(g.state_at([1.05, 1.15, 1.25, 0.0], [2.05, 2.15, 2.25, 0.0])) == [2, 0, 3, 0]
    assert g.unknown.sum() == 2
    with pytest.raises(ValueError, match="CellState"):
        PlanningGrid(np.full((2, 2), 7, np.uint8), 0.1, (0, 0))
    with pytest.raises(ValueError, match="resolution"):
        PlanningGrid(occ, 0.0, (0, 0))
