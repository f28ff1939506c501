"""A small constructed world for the planner tests: a 5 x 3 m room split by a partial wall.

Walls are mam.synthetic rectangles, map points come from mam.synthetic.room_map (600 points, so the
brute-force MAM reference re-checks a path in a few seconds), the grid is the walls' occupancy with
every other cell free (or part of it unexplored when a test asks).
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np

import mam
from mam import synthetic
from mam.reference import predict_reference
from planner.grid import CELL_FREE, CELL_OCCUPIED, CELL_UNEXPLORED, PlanningGrid
from planner.recheck import recheck
from planner.rrtstar import FeatureRrtStar, RrtConfig, search_margin_for
from planner.validity import StateChecker, ValidityConfig

ROBOT_YAML = Path(__file__).resolve().parents[2] / "deploy" / "robot.yaml"
WALLS = np.array([(-0.1, -0.1, 5.1, 0.0), (-0.1, 3.0, 5.1, 3.1), (-0.1, -0.1, 0.0, 3.1), (5.0, -0.1, 5.1, 3.1),
                  (2.4, 0.0, 2.5, 1.9)])
BOUNDS = (-0.3, -0.3, 5.3, 3.3)
RES = 0.05
RADIUS = 0.213  # footprint radius 0.163 + clearance 0.05 (deploy/robot.yaml)
LAMBDA = 8
#: the MAM the room was built for: the paper's code's model (the synthetic room's regions and ratios are not
#: our VSLAM's, so the calibrated default would only thin it out; the planner does not depend on which)
MAM = mam.PAPER_CODE


@functools.cache
def camera() -> mam.CameraModel:
    return mam.camera_from_robot_yaml(ROBOT_YAML)


@functools.cache
def world(n_points: int = 600, seed: int = 3):
    """(PlanningGrid, MapPointSet, mam.OccupancyGrid) of the room, everything explored."""
    g = synthetic.wall_grid(RES, WALLS, BOUNDS)
    pts = synthetic.room_map(n_points, np.random.default_rng(seed), g, WALLS)
    occ = np.where(g.occupied, CELL_OCCUPIED, CELL_FREE).astype(np.uint8)
    return PlanningGrid(occ, RES, g.origin, map_id="test", version=1), pts, g


def with_unexplored(grid: PlanningGrid, x_from: float) -> PlanningGrid:
    """The grid with every non-occupied cell at x >= x_from unexplored."""
    occ = grid.occupancy.copy()
    _, cols = grid.shape
    xc = grid.origin[0] + (np.arange(cols) + 0.5) * grid.resolution
    occ[:, xc >= x_from] = np.where(occ[:, xc >= x_from] == CELL_OCCUPIED, CELL_OCCUPIED, CELL_UNEXPLORED)
    return PlanningGrid(occ, grid.resolution, grid.origin, map_id=grid.map_id, version=grid.version + 1)


def planner(lam: int = LAMBDA, grid: PlanningGrid | None = None, config: RrtConfig | None = None,
            points=None, cache: bool = False) -> FeatureRrtStar:
    g, pts, _ = world()
    grid = grid or g
    config = config or RrtConfig()
    model = mam.MapPointAssociationModel(points if points is not None else pts, camera(), MAM)
    checker = StateChecker(grid, ValidityConfig(RADIUS, 0.0, True, lam), model, cache=cache,
                           search_margin=search_margin_for(config))
    return FeatureRrtStar(checker, config)


def reference_mam(points=None):
    pts = points if points is not None else world()[1]
    return lambda poses: predict_reference(pts, camera(), poses, MAM)


def violations(result, lam: int = LAMBDA, grid: PlanningGrid | None = None, points=None) -> list[str]:
    """The independent re-check at 1 cm / 1 degree with the brute-force MAM."""
    return recheck(result.states, grid or world()[0], RADIUS, lam, reference_mam(points),
                   step=0.01, angle_step=math.radians(1.0))
