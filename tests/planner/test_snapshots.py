"""The committed map snapshots of bench-planner (planner.snapshots): replayed through the planner's stores."""

from __future__ import annotations

import math

import numpy as np
import pytest
from planner_helpers import planner

from planner import snapshots
from planner.rrtstar import PlanQuery, RrtConfig

FILES = sorted(snapshots.DIR.glob("*.mcap"))


def test_one_recording_per_world_and_mode_is_committed():
    names = {p.stem for p in FILES}
    for w in snapshots.WORLDS:
        assert {w, f"{w}-naive"} <= names
    assert sum(p.stat().st_size for p in FILES) < 8e6  # small files only


@pytest.mark.parametrize("path", FILES[:1], ids=lambda p: p.stem)
def test_snapshots_replay_into_consistent_maps(path):
    meta = snapshots.metadata(path)[snapshots.META]
    snaps = snapshots.load(path, every=5.0)
    assert len(snaps) >= 2
    assert [s.t for s in snaps] == sorted(s.t for s in snaps)
    for s in snaps:
        assert s.world == meta["world"]
        assert s.source_map_id == s.points_map_id  # the grid was built in the VSLAM map of the points
        assert len(s.points.ids) > 0 and len(np.unique(s.points.ids)) == len(s.points.ids)
        x0, y0, x1, y1 = s.grid.extent
        assert x0 <= s.pose[0] <= x1 and y0 <= s.pose[1] <= y1
        assert not s.grid.unknown.all()
    # the map grows along the run
    assert snaps[-1].grid.version > snaps[0].grid.version
    # exact times: the stores as they were then
    one = snapshots.load(path, times=[snaps[1].t])
    assert len(one) == 1 and one[0].grid.version == snaps[1].grid.version


def test_stop_at_first_ends_the_search_at_the_first_exact_solution():
    q = PlanQuery((1.0, 0.8, 0.0), (4.0, 0.8, 1.5708), time_budget=0.0, iteration_budget=1500, seed=1)
    r = planner(config=RrtConfig(stop_at_first=True, simplify_time=0.0)).plan(q)
    assert r.exact and r.first_solution_time >= 0 and math.isfinite(r.length)
    assert r.iterations <= r.stats["first_solution_iteration"] + 1 < 1500


def test_the_mam_profile_of_a_snapshot_predicts_the_views_the_robot_took_not_the_ones_behind_it(capsys):
    """paper_env2's recording at 20 s: the robot drove east facing east; the MAM on its map points predicts well over
    lambda facing the way it looks, and next to nothing facing back (a view never taken)."""
    path = snapshots.DIR / "paper_env2.mcap"
    sn = snapshots.load(path, times=[20.0])[0]
    heads = tuple(range(0, 360, 15))
    prof = snapshots.mam_profile(sn, [sn.pose[:2]], heads)
    assert prof.shape == (1, len(heads)) and prof.dtype == np.int64
    ahead = int(round(math.degrees(sn.pose[2]) / 15.0)) % len(heads)
    behind = (ahead + len(heads) // 2) % len(heads)
    assert prof[0, ahead] >= 60 and prof[0, behind] < prof[0, ahead] / 4, prof
    assert snapshots.main(["mam", str(path), "--t", "20", "--at", f"{sn.pose[0]},{sn.pose[1]}"]) == 0
    out = capsys.readouterr().out
    assert "predicted associated map points per heading" in out and str(int(prof[0, ahead])) in out
    assert snapshots.main(["mam", str(path), "--t", "20", "--at", "2"]) == 2  # a clear error, not a traceback
    assert snapshots.main(["record", "--set", "executive.no_such_field=1"]) == 2
