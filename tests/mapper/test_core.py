"""The mapper's pure core: cell states and frontiers on constructed scans, thick and cost layers against
hand-computed values, IR and depth-slice evidence, incremental updates equal to a full recompute, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from mapper_helpers import CAM, T_BC, box_scan, planar  # noqa: I001 (tests/mapper on sys.path)

from mapper import frontiers as fr
from mapper import layers as ly
from mapper.core import BadInput, CellState, IrReading, Mapper, MapperConfig, RawFlag, level_camera_pose
from mapper.laser import Beams, SliceConfig, scan, slice_geometry
from mapper.octo import OctoConfig, OctoMap3D, _first_per_key
from runtime.camera import CameraModel
from runtime.robot import load_robot

ROBOT = load_robot()
RES = 0.05


def mapped(wall_x=1.5, frames=((0.0, 0.0, 0.0),), **cfg) -> Mapper:
    m = Mapper(MapperConfig(**cfg))
    for x, y, th in frames:
        Tc = planar(x, y, th) @ T_BC
        m.integrate_depth(box_scan(CAM, Tc, wall_x), CAM, Tc)
        m.sweep_footprint(x, y, th)
    m.update()
    return m


def state_at(m: Mapper, x: float, y: float) -> int:
    r, c = m.cell_of(x, y)
    return int(m.state[r, c])


# ---- cell states and frontiers ------------------------------------------------------------------
def test_a_wall_ahead_is_occupied_the_floor_before_it_free_and_behind_it_unexplored():
    m = mapped(wall_x=1.52)
    for y in (-0.3, 0.0, 0.3):
        assert state_at(m, 1.53, y) == CellState.OCCUPIED, y
        assert state_at(m, 1.0, y) in (CellState.FREE, CellState.FRONTIER), y
        assert state_at(m, 1.8, y) == CellState.UNEXPLORED, y
    # the robot stands on swept cells: never in "unexplored"
    assert state_at(m, 0.0, 0.0) in (CellState.FREE, CellState.FRONTIER)
    assert m.raw[m.cell_of(0.0, 0.0)] & RawFlag.SWEPT
    assert m.raw[m.cell_of(1.53, 0.0)] & RawFlag.DEPTH_OCCUPIED
    # outside the field of view nothing is known
    assert state_at(m, 1.0, 1.5) == CellState.UNEXPLORED


def test_frontier_cells_are_exactly_the_free_cells_with_an_unexplored_neighbour():
    m = mapped(wall_x=2.5)
    st = m.state
    free = (st == CellState.FREE) | (st == CellState.FRONTIER)
    unexp = np.pad(st == CellState.UNEXPLORED, 1, constant_values=True)
    H, W = st.shape
    n4 = unexp[:-2, 1:-1] | unexp[2:, 1:-1] | unexp[1:-1, :-2] | unexp[1:-1, 2:]
    assert (st == CellState.FRONTIER).sum() > 10
    np.testing.assert_array_equal(st == CellState.FRONTIER, free & n4)


def test_frontier_mask_on_a_hand_drawn_grid():
    U, F, X = CellState.UNEXPLORED, CellState.FREE, CellState.OCCUPIED
    st = np.array([[U, U, U, U],
                   [U, F, F, X],
                   [U, F, F, X],
                   [X, X, X, U]])
    free, unexp = st == F, st == U
    m4 = fr.frontier_mask(free, unexp, 4)
    np.testing.assert_array_equal(m4, [[0, 0, 0, 0], [0, 1, 1, 0], [0, 1, 0, 0], [0, 0, 0, 0]])
    m8 = fr.frontier_mask(free, unexp, 8)
    np.testing.assert_array_equal(m8, [[0, 0, 0, 0], [0, 1, 1, 0], [0, 1, 1, 0], [0, 0, 0, 0]])
    # the border of the array counts as unexplored
    np.testing.assert_array_equal(fr.frontier_mask(np.ones((2, 2), bool), np.zeros((2, 2), bool)), np.ones((2, 2)))
    # a window sees its true neighbours outside the window
    np.testing.assert_array_equal(fr.frontier_window(free, unexp, 1, 3, 1, 3, 4), m4[1:3, 1:3])


def test_clusters_have_centroid_size_and_a_reachable_target_and_the_blacklist_leaves_them_out():
    m = mapped(wall_x=2.5)
    robot = (0.0, 0.0)
    found = m.frontier_clusters(robot)
    assert found and all(c.size >= 3 for c in found)
    fm = m.state == CellState.FRONTIER
    assert sum(c.size for c in found) <= int(fm.sum())
    trav = m.traversable()
    for c in found:
        r, col = c.cells[:, 0], c.cells[:, 1]
        assert fm[r, col].all()
        ox, oy = m.origin
        assert c.centroid == pytest.approx((ox + (col.mean() + 0.5) * RES, oy + (r.mean() + 0.5) * RES))
        if c.reachable:
            assert trav[c.target_cell]
    assert any(c.reachable for c in found)
    kept, dropped = fr.apply_blacklist(found, (found[0].centroid,), 0.2)
    assert dropped >= 1 and found[0] not in kept
    assert fr.apply_blacklist(found, (), 0.2) == (found, 0)


# ---- thick and cost layers -----------------------------------------------------------------------
def test_thick_layer_counts_weighted_raw_cells_within_the_radius():
    w = np.zeros((9, 9), np.float32)
    w[4, 4] = 7
    t = ly.thick_layer(w, ly.ThickConfig(0.11, 7, 7), RES)
    # cell centres within 0.11 m of (4, 4): offsets with dx^2 + dy^2 <= 4.84 cells^2: 13 cells
    disc = np.zeros((9, 9), bool)
    for dr in range(-2, 3):
        for dc in range(-2, 3):
            if dr * dr + dc * dc <= 4.84:
                disc[4 + dr, 4 + dc] = True
    assert disc.sum() == 13
    np.testing.assert_array_equal(t, np.where(disc, 7, 0))
    # cap 1: literally the number of raw-occupied cells within 0.11 m; a straight one-cell wall gives
    # 5 on the wall, 3 beside it, 1 two cells away
    w = np.zeros((9, 9), np.float32)
    w[4, :] = 1
    t = ly.thick_layer(w, ly.ThickConfig(0.11, 7, 1), RES)
    assert (t[4, 2:7] == 5).all() and (t[3, 2:7] == 3).all() and (t[2, 2:7] == 1).all() and (t[1] == 0).all()
    # weights above the cap count as the cap
    w = np.zeros((5, 5), np.float32)
    w[2, 2] = 50
    assert ly.thick_layer(w, ly.ThickConfig(0.0, 7, 7), RES)[2, 2] == 7


def test_report_cost_is_base_plus_gain_times_the_summed_potential():
    obs = np.zeros((11, 11), bool)
    obs[5, 5] = True
    cfg = ly.CostConfig("report", 0.20, 1.5, 1, 30.0)
    c = ly.cost_layer(obs, np.zeros_like(obs), cfg, RES)
    assert c[5, 5] == ly.LETHAL
    # by hand: floor(1 + 30 ((0.2 - d) / 0.2) ** 1.5)
    assert c[5, 6] == math.floor(1 + 30 * (0.15 / 0.2) ** 1.5) == 20
    assert c[6, 6] == math.floor(1 + 30 * ((0.2 - math.hypot(0.05, 0.05)) / 0.2) ** 1.5) == 16
    assert c[5, 7] == 11 and c[5, 8] == 4
    assert c[5, 9] == 1 and c[0, 0] == 1  # at 0.20 m and beyond: the base cost
    # two obstacles add up (a potential field), capped at 252
    obs2 = obs.copy()
    obs2[5, 7] = True
    assert ly.cost_layer(obs2, np.zeros_like(obs), cfg, RES)[5, 6] == math.floor(1 + 30 * 2 * 0.75 ** 1.5)
    big = ly.cost_layer(np.ones((5, 5), bool) & ~np.eye(5, dtype=bool), np.zeros((5, 5), bool),
                        ly.CostConfig(gain=1000.0), RES)
    assert big[0, 0] == ly.MAX_FREE_COST
    # raw-occupied cells are lethal too
    raw = np.zeros_like(obs)
    raw[0, 0] = True
    assert ly.cost_layer(obs, raw, cfg, RES)[0, 0] == ly.LETHAL


def test_nav2_cost_is_nav2s_inflation_formula():
    obs = np.zeros((11, 11), bool)
    obs[5, 5] = True
    cfg = ly.CostConfig("nav2", 0.20, base=0, nav2_scaling=3.0, nav2_inscribed_radius=0.05)
    c = ly.cost_layer(obs, np.zeros_like(obs), cfg, RES)
    assert c[5, 5] == 254 and c[5, 6] == 253  # within the inscribed radius
    assert c[5, 7] == math.floor(252 * math.exp(-3.0 * (0.10 - 0.05)))
    assert c[6, 7] == math.floor(252 * math.exp(-3.0 * (math.hypot(0.05, 0.10) - 0.05)))
    assert c[5, 9] == math.floor(252 * math.exp(-3.0 * (0.20 - 0.05)))
    assert c[5, 10] == 0 and c[0, 0] == 0


def test_thick_and_cost_layers_of_the_mapper_follow_its_raw_map():
    m = mapped(wall_x=1.52)
    r, c = m.cell_of(1.53, 0.0)
    assert m.thick[r, c] >= 7
    # OctoMap cells weigh the cap: the two cells in front of the wall are thick, the third is not
    # (unless another wall cell is within reach)
    assert m.thick[r, c - 2] >= 7
    assert m.thick[r, c - 3] < 7
    assert m.cost[r, c] == ly.LETHAL and m.cost[r, c - 2] == ly.LETHAL
    assert ly.MAX_FREE_COST >= m.cost[r, c - 3] > m.cost[r, c - 6] >= m.config.cost.base


def test_incremental_updates_equal_a_full_recompute():
    poses = [(0.0, 0.0, 0.0), (0.2, 0.05, 0.2), (0.4, 0.1, -0.3), (0.5, -0.2, 0.6), (0.3, 0.3, 1.2)]
    m = Mapper(MapperConfig())
    for i, (x, y, th) in enumerate(poses):
        Tc = planar(x, y, th) @ T_BC
        m.integrate_depth(box_scan(CAM, Tc, 1.8), CAM, Tc)
        m.sweep_footprint(x, y, th)
        m.integrate_ir([IrReading(0.07, 0.10, math.pi / 2, 0.2 + 0.02 * i, True, 0.3)], (x, y, th))
        m.update()
    layers = {k: m.layer(k).copy() for k in ("occupancy", "raw", "thick", "cost")}
    m.refresh_all()
    for k, a in layers.items():
        np.testing.assert_array_equal(m.layer(k), a, err_msg=k)


def test_the_grid_grows_and_keeps_what_it_held():
    m = mapped(wall_x=1.52)
    before = m.state[m.cell_of(1.53, 0.0)]
    o = m.origin
    m.sweep_footprint(6.0, -5.0, 0.0)
    ch = m.update()
    assert ch.grown and m.origin != o
    assert m.state[m.cell_of(1.53, 0.0)] == before
    assert state_at(m, 6.0, -5.0) == CellState.FREE or state_at(m, 6.0, -5.0) == CellState.FRONTIER
    assert m.origin[0] / RES == pytest.approx(round(m.origin[0] / RES))


# ---- IR ------------------------------------------------------------------------------------------
def test_ir_beams_free_along_the_beam_occupied_at_the_hit_and_misses_clear_it():
    m = Mapper(MapperConfig())
    left_front = IrReading(0.07, 0.10, math.pi / 2, 0.22, True, 0.30)
    m.integrate_ir([left_front], (1.0, 1.0, 0.0))
    m.update()
    assert state_at(m, 1.07, 1.0 + 0.10 + 0.22) == CellState.OCCUPIED
    assert m.raw[m.cell_of(1.07, 1.32)] & RawFlag.IR_OCCUPIED
    for d in (0.03, 0.10, 0.17):
        assert state_at(m, 1.07, 1.10 + d) in (CellState.FREE, CellState.FRONTIER)
    # one hit weighs one: not a thick obstacle
    assert m.thick[m.cell_of(1.07, 1.32)] == 1
    # seven hits: thick; then the beam reaches further (the obstacle went): the cell is cleared
    for _ in range(6):
        m.integrate_ir([left_front], (1.0, 1.0, 0.0))
    m.update()
    assert m.thick[m.cell_of(1.07, 1.32)] == 7
    far = IrReading(0.07, 0.10, math.pi / 2, math.nan, False, 0.27)
    for _ in range(9):
        m.integrate_ir([far], (1.0, 1.0, 0.0))
    m.update()
    assert state_at(m, 1.07, 1.32) in (CellState.FREE, CellState.FRONTIER)
    assert m.thick[m.cell_of(1.07, 1.32)] == 0


# ---- the depth slice -------------------------------------------------------------------------------
def test_slice_geometry_follows_from_the_camera_mount():
    g = slice_geometry(CameraModel.from_robot(ROBOT.camera, 640))
    # bottom image row: 0.263 + atan(240/525) below the horizon from 0.29 m; the 0.35 m minimum depth
    # along the optical axis then pushes the near limit to about 0.38 m ahead of base_link
    assert 0.36 < g.x_near < 0.40
    assert g.x_far == pytest.approx(0.8, abs=0.003)
    assert "blind nearer than" in g.blind
    # a camera mounted higher sees the slice only further ahead
    high = load_robot(overrides={"camera": {"pose_base": {"x": 0.08, "z": 0.45, "pitch": 0.263}}})
    assert slice_geometry(CameraModel.from_robot(high.camera, 640)).x_near > g.x_near + 0.1
    with pytest.raises(ValueError):
        slice_geometry(CameraModel.from_robot(ROBOT.camera, 640), SliceConfig(x_far=0.3))


def test_a_low_box_ahead_is_seen_by_the_slice_and_missed_by_the_ir_beams():
    from replay.ir import IrArray
    from replay.render import RgbdCamera, camera_pose
    from replay.world import parse_world

    world = parse_world("""
bounds: [-1, -1, 3, 1]
walls:
  - {from: [2.5, -1], to: [2.5, 1], thickness: 0.1, height: 1.0, texture: paint_white}
objects:
  - {kind: cube, colour: red, size: 0.07, x: 0.535, y: 0.0, theta: 0.0}
robot: {start: {x: 0.0, y: 0.0, theta: 0.0}}
goals: {goal: {x: 2.0, y: 0.0}}
""")
    cam = CameraModel.from_robot(ROBOT.camera, 320)
    depth = RgbdCamera(world, cam).ideal(camera_pose(0.0, 0.0, 0.0, T_BC)).depth
    geo = slice_geometry(cam)
    beams = scan(depth, cam, geo)
    hit = np.isfinite(beams.x_hit)
    # the box's face at x = 0.50 spans |y| <= 0.035: those beams hit it, the others see nothing
    assert hit[np.abs(beams.y) < 0.03].all()
    assert not hit[np.abs(beams.y) > 0.045].any()
    assert np.allclose(beams.x_hit[hit], 0.50, atol=0.01)
    # the IR beams pass over it (front at 0.12 m) or point elsewhere
    ir = IrArray(ROBOT.ir_sensors, world.wall_polygons(), world.objects)
    ranges = ir.ranges(0.0, 0.0, 0.0)
    front = [s.name for s in ROBOT.ir_sensors].index("front")
    assert not ranges[front] < 0.6
    m = Mapper(MapperConfig())
    readings = [IrReading(s.x, s.y, s.yaw, float(r), True, s.max_range) if r <= s.max_range
                else IrReading(s.x, s.y, s.yaw, math.nan, False, 0.9 * s.max_range)
                for s, r in zip(ROBOT.ir_sensors, ranges, strict=True)]
    m.integrate_ir(readings, (0.0, 0.0, 0.0))
    m.update()
    box = m.cell_of(0.51, 0.0)
    assert m.state[box] != CellState.OCCUPIED
    m.integrate_slice(beams, (0.0, 0.0, 0.0))
    m.update()
    assert m.state[box] == CellState.OCCUPIED and m.raw[box] & RawFlag.SLICE_OCCUPIED


def test_slice_beams_land_in_map_cells():
    m = Mapper(MapperConfig())
    b = Beams(np.array([0.0]), np.array([0.6]), 0.38, 0.8)
    m.integrate_slice(b, (1.0, 2.0, math.pi / 2))
    m.update()
    assert state_at(m, 1.0, 2.6) == CellState.OCCUPIED
    assert state_at(m, 1.0, 2.45) in (CellState.FREE, CellState.FRONTIER)


# ---- bad input -----------------------------------------------------------------------------------------
def test_bad_depth_and_poses_are_refused_and_change_nothing():
    m = mapped(wall_x=1.52)
    before = {k: m.layer(k).copy() for k in ("occupancy", "raw", "thick", "cost")}
    nodes = len(m.octo)
    Tc = planar(0, 0, 0) @ T_BC
    good = box_scan(CAM, Tc, 1.52)
    with pytest.raises(BadInput) as e:
        m.integrate_depth(np.full_like(good, np.nan), CAM, Tc)
    assert e.value.reason == "no_valid_depth"
    with pytest.raises(BadInput) as e:
        m.integrate_depth(np.zeros_like(good), CAM, Tc)
    assert e.value.reason == "no_valid_depth"
    with pytest.raises(BadInput) as e:
        m.integrate_depth(np.full_like(good, 50.0), CAM, Tc)  # all beyond the sensor's range
    assert e.value.reason == "no_valid_depth"
    with pytest.raises(BadInput) as e:
        m.integrate_depth(good[:10], CAM, Tc)
    assert e.value.reason == "bad_depth_size"
    bad = Tc.copy()
    bad[0, 3] = np.nan
    with pytest.raises(BadInput) as e:
        m.integrate_depth(good, CAM, bad)
    assert e.value.reason == "bad_pose"
    skew = Tc.copy()
    skew[:3, :3] *= 2
    with pytest.raises(BadInput):
        m.integrate_depth(good, CAM, skew)
    m.update()
    assert len(m.octo) == nodes
    for k, a in before.items():
        np.testing.assert_array_equal(m.layer(k), a, err_msg=k)


def _drifted(x, y, th, pitch, lift):
    """The camera pose a drifting VSLAM reports: base_link at (x, y, th), pitched nose-up by `pitch` [rad]
    and raised by `lift` [m]."""
    c, s = math.cos(-pitch), math.sin(-pitch)  # nose-up: a negative rotation about base_link's y axis (left)
    D = np.eye(4)
    D[:3, :3] = [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
    D[2, 3] = lift
    return planar(x, y, th) @ D @ T_BC


def test_level_camera_pose_keeps_x_y_and_heading_and_puts_base_link_on_the_floor():
    T = _drifted(1.2, -0.4, 0.7, math.radians(9.0), 0.45)  # the drift docs/vslam.md reports after a corner
    L = level_camera_pose(T, T_BC)
    np.testing.assert_allclose(L, planar(1.2, -0.4, 0.7) @ T_BC, atol=1e-12)
    # a roll too, and a pose that is already level is left as it is
    R = np.eye(4)
    R[1:3, 1:3] = [[math.cos(0.1), -math.sin(0.1)], [math.sin(0.1), math.cos(0.1)]]
    np.testing.assert_allclose(level_camera_pose(planar(3.0, 2.0, -2.5) @ R @ T_BC, T_BC),
                               planar(3.0, 2.0, -2.5) @ T_BC, atol=1e-12)
    np.testing.assert_allclose(level_camera_pose(planar(-1.0, 0.5, 3.0) @ T_BC, T_BC), planar(-1.0, 0.5, 3.0) @ T_BC,
                               atol=1e-12)
    with pytest.raises(BadInput):
        level_camera_pose(np.full((4, 4), np.nan), T_BC)


def test_a_drifted_pitch_draws_the_open_floor_as_a_wall_unless_the_pose_is_levelled():
    # open floor only (the wall beyond the depth range) seen from the true pose; the pose given to the mapper
    # is pitched nose-up by 2 deg and 5 cm high, as a drifting VSLAM's: the far floor rises into the band
    depth = box_scan(CAM, planar(0.0, 0.0, 0.0) @ T_BC, wall_x=50.0)
    T = _drifted(0.0, 0.0, 0.0, math.radians(2.0), 0.05)
    raw = Mapper(MapperConfig())
    raw.integrate_depth(depth, CAM, T)
    raw.update()
    assert (raw.state == CellState.OCCUPIED).sum() > 20  # the phantom wall the drift draws
    m = Mapper(MapperConfig())
    m.integrate_depth(depth, CAM, level_camera_pose(T, T_BC))
    m.update()
    assert (m.state == CellState.OCCUPIED).sum() == 0
    assert state_at(m, 2.0, 0.0) == CellState.FREE


def test_nan_and_out_of_range_pixels_are_dropped_and_counted():
    Tc = planar(0, 0, 0) @ T_BC
    depth = box_scan(CAM, Tc, 1.52)
    noisy = depth.copy()
    noisy[::7, ::5] = np.nan
    noisy[1::9, ::3] = 99.0
    noisy[2::11, ::4] = -1.0
    a = Mapper(MapperConfig())
    a.integrate_depth(noisy, CAM, Tc)
    assert a.counts["depth_pixels_rejected"] == int((np.isnan(noisy) | (noisy == 99.0) | (noisy == -1.0)).sum())
    a.update()
    # nothing at 99 m or behind the camera got into the map
    assert state_at(a, 1.53, 0.0) == CellState.OCCUPIED
    assert not (a.state[:, a.cell_of(1.6, 0.0)[1]:] == CellState.OCCUPIED).any()


# ---- save and load ---------------------------------------------------------------------------------------
def test_save_load_round_trip_in_the_map_server_convention(tmp_path):
    import yaml

    from mapper import mapfile

    m = mapped(wall_x=1.52)
    m.integrate_ir([IrReading(0.07, 0.10, math.pi / 2, 0.22, True, 0.30)], (0.0, 0.0, 0.0))
    m.update()
    layers = {k: m.layer(k) for k in ("occupancy", "raw", "thick", "cost")}
    path = mapfile.save(tmp_path / "lab.yaml", m.state, m.origin, m.res, layers, {"map_id": "g1", "source_map_id": "A"})
    doc = yaml.safe_load(path.read_text())
    assert doc["image"] == "lab.pgm" and doc["mode"] == "trinary" and doc["resolution"] == RES
    assert doc["origin"] == [m.origin[0], m.origin[1], 0.0] and doc["negate"] == 0
    import cv2

    pgm = cv2.imread(str(tmp_path / "lab.pgm"), cv2.IMREAD_UNCHANGED)
    r, c = m.cell_of(1.53, 0.0)
    assert pgm[m.shape[0] - 1 - r, c] == 0  # occupied is black, the top row is the largest y
    back = mapfile.load(path)
    assert back.origin == m.origin and back.resolution == RES and back.meta["source_map_id"] == "A"
    expect = np.where(m.state == CellState.FRONTIER, CellState.FREE, m.state)
    np.testing.assert_array_equal(back.state, expect)
    for k in ("raw", "thick", "cost"):
        np.testing.assert_array_equal(back.layers[k], layers[k], err_msg=k)
    # a saved map seeds a new mapper: the same states (frontiers recomputed), thick obstacles included
    fresh = Mapper(MapperConfig())
    fresh.seed(back.state, back.origin)
    fresh.refresh_all()
    r0, c0 = fresh.cell_of(m.origin[0] + 1e-6, m.origin[1] + 1e-6)
    sub = fresh.state[r0:r0 + m.shape[0], c0:c0 + m.shape[1]]
    np.testing.assert_array_equal(np.where(sub == CellState.FRONTIER, 1, sub), expect)
    assert fresh.thick[fresh.cell_of(1.53, 0.0)] >= 7
    # live evidence replaces the seed where it arrives
    fresh.integrate_ir([IrReading(0.0, 0.0, 0.0, math.nan, False, 3.0)], (0.0, 0.0, 0.0))
    fresh.update()
    assert not fresh.raw[fresh.cell_of(1.0, 0.0)] & RawFlag.PRIOR
    with pytest.raises(ValueError, match="missing 'image'"):
        (tmp_path / "bad.yaml").write_text("resolution: 0.05\norigin: [0, 0, 0]\n")
        mapfile.load(tmp_path / "bad.yaml")


def test_free_rule_floor_leaves_the_blind_strip_ahead_unexplored():
    any_ = mapped(wall_x=1.52)
    floor = mapped(wall_x=1.52, free_rule="floor")
    assert state_at(any_, 0.25, 0.0) in (CellState.FREE, CellState.FRONTIER)
    assert state_at(floor, 0.25, 0.0) == CellState.UNEXPLORED
    assert state_at(floor, 1.0, 0.0) in (CellState.FREE, CellState.FRONTIER)


@pytest.mark.parametrize("n, spread, stride", [(0, 1, 1), (1, 1, 1), (7, 3, 1), (5000, 900, 1), (70000, 20000, 1 << 21),
                                                (70000, 60000, 1 << 42), (4096, 4096, 1)])
def test_one_endpoint_per_voxel_keeps_the_first_in_order(n, spread, stride):
    # the hash-set reduction must give exactly what sorting gives, also for keys differing only in high bits
    keys = np.random.default_rng(n).integers(0, spread, n).astype(np.int64) * stride
    want = np.sort(np.unique(keys, return_index=True)[1])
    assert np.array_equal(_first_per_key(keys), want)
    P = np.random.default_rng(1).uniform(-3, 3, (3000, 3))
    P[1500:] = P[:1500]  # every point twice: the first copies are kept
    got = OctoMap3D(OctoConfig(ray_budget=0)).reduce(P, 10.0)
    k = np.floor(P[:1500] / 0.05).astype(np.int64)
    assert len(got) == len({tuple(r) for r in k}) and np.all(np.isin(got, P[:1500]).all(axis=1))
