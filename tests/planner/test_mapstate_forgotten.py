"""The planner's map-point store keeps the forgotten found/visible counts through snapshots and deltas."""

from __future__ import annotations

import numpy as np

from mam.types import MapPointSet
from planner.mapstate import MapPointStore


def _pts(ids, decayed: bool) -> MapPointSet:
    ids = np.asarray(ids, np.uint64)
    n = len(ids)
    v = ids.astype(np.float64) + 1.0
    return MapPointSet(ids, np.zeros((n, 3)), np.tile([0.0, 0.0, 1.0], (n, 1)), np.full(n, 0.5), np.full(n, 2.0),
                       np.full(n, 4), np.full(n, 2), *((v, v / 2) if decayed else ()))


def test_snapshot_and_delta_keep_the_forgotten_counts():
    s = MapPointStore()
    s.apply("m", 1, True, 0, _pts([0, 1, 2], True), [])
    assert s.points().visible_decayed.tolist() == [1.0, 2.0, 3.0]
    s.apply("m", 2, False, 1, _pts([2, 5], True), [0])
    p = s.points()
    assert p.ids.tolist() == [1, 2, 5]
    assert p.visible_decayed.tolist() == [2.0, 3.0, 6.0] and p.found_decayed.tolist() == [1.0, 1.5, 3.0]


def test_a_delta_without_them_falls_back_to_the_cumulative_counts():
    s = MapPointStore()
    s.apply("m", 1, True, 0, _pts([0, 1], True), [])
    s.apply("m", 2, False, 1, _pts([3], False), [])
    assert not s.points().has_decayed and len(s.points()) == 3
    s.apply("m", 3, True, 0, _pts([0], False), [])
    assert not s.points().has_decayed
    s.apply("m", 4, False, 3, _pts([4], True), [])  # held none: still none
    assert not s.points().has_decayed and len(s.points()) == 2
