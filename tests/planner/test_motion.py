"""The diff-drive motion model: the ways to drive an edge, the states that end each part, sampling."""

from __future__ import annotations

import math

import numpy as np

from planner.motion import Motion, PathState, edge_motions, edge_states, path_length, path_samples


def test_edge_prefers_least_rotation_and_marks_backward():
    # heading +x, target behind: backward needs no turn at all
    m = edge_motions((0.0, 0.0, 0.0), (-1.0, 0.0, 0.0))
    assert m[0].backward and m[0].rotation == 0.0 and m[0].length == 1.0
    sts = edge_states((0.0, 0.0, 0.0), m[0], (-1.0, 0.0))
    assert [s.motion for s in sts] == [Motion.BACKWARD]
    # forward only: turn by pi first
    f = edge_motions((0.0, 0.0, 0.0), (-1.0, 0.0, 0.0), allow_backward=False)
    assert len(f) == 1 and not f[0].backward and abs(abs(f[0].turn1) - math.pi) < 1e-12
    sts = edge_states((0.0, 0.0, 0.0), f[0], (-1.0, 0.0))
    assert [s.motion for s in sts] == [Motion.TURN, Motion.FORWARD, Motion.TURN]
    assert sts[0].x == 0.0 and sts[0].y == 0.0 and abs(sts[-1].theta) < 1e-12


def test_free_end_heading_has_no_final_turn():
    m = edge_motions((0.0, 0.0, 0.0), (1.0, 1.0, 2.0), free_end_heading=True)
    assert all(e.turn2 == 0.0 for e in m)
    sts = edge_states((0.0, 0.0, 0.0), m[0], (1.0, 1.0))
    assert [s.motion for s in sts] == [Motion.TURN, Motion.FORWARD]
    assert abs(sts[-1].theta - math.pi / 4) < 1e-12


def test_path_samples_cover_every_part_at_the_resolution():
    s = [PathState(0, 0, 0, Motion.START), PathState(0, 0, 1.0, Motion.TURN, 1.0),
         PathState(math.cos(1.0) * 0.5, math.sin(1.0) * 0.5, 1.0, Motion.FORWARD)]
    poses, seg = path_samples(s, 0.01, math.radians(1.0))
    turn = poses[seg == 1]
    assert np.max(np.diff(turn[:-1, 2])) <= math.radians(1.0) + 1e-12
    assert turn[0, 2] == 0.0 and abs(turn[-2, 2] - 1.0) < 1e-12
    straight = poses[seg == 2]
    assert np.max(np.hypot(*np.diff(straight[:-1, :2], axis=0).T)) <= 0.01 + 1e-12
    assert np.all(straight[:, 2] == 1.0)
    assert abs(path_length(s) - 0.5) < 1e-12


def test_compiled_edge_poses_equal_the_numpy_definition_bit_for_bit():
    from planner.motion import edge_poses, edge_poses_reference

    rng = np.random.default_rng(3)
    for _ in range(300):
        s0 = (*rng.uniform(-3, 3, 2), rng.uniform(-math.pi, math.pi))
        s1 = (*(s0[:2] + rng.normal(0, 1, 2) * rng.choice([0.0, 1e-12, 1.0])), rng.uniform(-math.pi, math.pi))
        for m in edge_motions(s0, s1, True, bool(rng.integers(2))):
            for stride in (1, 3):
                a, am = edge_poses(s0, m, s1[:2], 0.02, math.radians(2.0), stride)
                b, bm = edge_poses_reference(s0, m, s1[:2], 0.02, math.radians(2.0), stride)
                assert a.shape == b.shape and np.array_equal(a, b) and np.array_equal(am, bm)
