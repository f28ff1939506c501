"""Map and map-point snapshots along simulated runs, for `make bench-planner`.

Recording (`make planner-snapshots`, `python -m planner.snapshots record`): one lockstep scenario trial per
world (`scenario.trial.run_trial`: the whole stack, camera ingest, VSLAM, mapper, planner, motor bridge,
executive, on simulated time, deterministic for its seed), with an evaluator bus on the trial's hub that
writes `robot/map/grid`, `robot/vslam/map_points` and `robot/vslam/pose` as they travel into an MCAP file
(`replay.recorder.Recorder`, zstd chunks, no Foxglove views), log time = simulated time. The trial's start
and goal (world frame, and the goal in `map`) and its outcome are the file's `planner_snapshots` metadata.
Files go to `services/planner/snapshots/<world>.mcap`. `record --set SERVICE.FIELD=VALUE` records a trial with
a service's setting changed, as `robotctl scenario run --set` runs one (to look at an A/B's maps); each trial runs
in a spawned process with single-threaded math, as the scenario runner's, so it is the trial that command gives.

Inspecting (`mam FILE --t T --at X,Y ...`): what the planner's MAM predicts from the recorded map points at each
given place (map frame) for every heading (15 degree steps), as a table: where the planner can go, and facing which
way, on the map it had then (`mam_profile`).

Loading (`load`): the MCAP is replayed in log-time order into the planner's own stores
(`planner.mapstate`, the node's code path: full snapshots and deltas, version checked), and at each
requested time the store contents (grid, map points, last VSLAM pose) are taken as one `Snapshot`.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mam.types import MapPointSet
from planner.grid import PlanningGrid

KEYS = ("robot/map/grid", "robot/vslam/map_points", "robot/vslam/pose")
DIR = Path(__file__).resolve().parent / "snapshots"
WORLDS = ("paper_env1", "paper_env2")
META = "planner_snapshots"


@dataclass
class Snapshot:
    world: str
    t: float  # [s] simulated time of the snapshot
    grid: PlanningGrid
    points: MapPointSet
    source_map_id: str  # the VSLAM map the grid was built in
    points_map_id: str
    pose: tuple[float, float, float]  # last VSLAM pose of base_link in map
    goal_map: tuple[float, float, float]  # the trial's goal in map
    meta: dict = field(default_factory=dict)


def record(world: str, seed: int, out: Path, time_limit: float = 240.0, naive: bool = False,
           settings: tuple[tuple[str, str, object], ...] = ()) -> dict:
    """Run one trial and record the planner's map inputs into `out`; returns the trial's JSON record. `settings`:
    TrialConfig.settings (a service's own settings, as `robotctl scenario run --set` gives them). The trial is the
    one `robotctl scenario run` gives for the seed only in a process whose math libraries run one thread each
    (`runtime.threads.single_threaded_math` before numpy loads, as the scenario runner's trial processes have it):
    multi-threaded BLAS sums in another order, and the trial drifts apart (paper_env2 seed 3: no_progress at 88.1 s
    in-process against 87.55 s). `main` runs it so, in a spawned process."""
    from replay.recorder import Recorder
    from replay.world import load_world
    from runtime.bus import Role
    from runtime.bus.lockstep import LockstepBus
    from scenario.score import world_to_map
    from scenario.trial import TrialConfig, jittered_start, run_trial

    cfg = TrialConfig(world=world, seed=seed, time_limit=time_limit, naive=naive, settings=tuple(settings))
    w = load_world(world)
    start = jittered_start(w, seed, cfg)
    gx, gy, gth = w.goal(cfg.goal)
    goal_map = world_to_map(start, (gx, gy, gth if gth is not None else 0.0))
    tmp = out.with_suffix(".part")
    meta = {"world": world, "seed": str(seed), "start_world": json.dumps(list(start)),
            "goal_world": json.dumps([gx, gy, gth]), "goal_map": json.dumps(list(goal_map)),
            "goal_heading_free": str(gth is None), "naive": str(naive), "time_limit": str(time_limit)}
    rec = Recorder(tmp, foxglove=False, start_time_ns=0, metadata={META: meta})
    hubs = []

    def attach(hub) -> None:
        bus = LockstepBus("planner-snapshots", hub, Role.EVALUATOR)
        hubs.append(hub)
        for k in KEYS:
            bus.subscribe_raw(k, lambda key, enc, data, _h=hub: rec.write(key, enc, data, int(round(_h.time * 1e9))))

    res = run_trial(cfg, attach=attach)
    rec._w.add_metadata(f"{META}_result", {k: json.dumps(v) for k, v in res.json().items()})
    rec.close()
    tmp.replace(out)
    return res.json() | {"messages": rec.stats.as_dict()["per_key"], "wall_time_s": round(res.wall_time, 1)}


def metadata(path: Path) -> dict[str, dict[str, str]]:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}


def load(path: Path, times: list[float] | None = None, every: float = 10.0) -> list[Snapshot]:
    """Snapshots of the recording at `times` [s] (default: every `every` s of simulated time once a grid and
    map points exist), replayed through the planner's stores."""
    from mcap.reader import make_reader

    from planner.convert import apply_grid, apply_map_points
    from planner.mapstate import GridStore, MapPointStore
    from runtime import codec
    from runtime.msgs import map as map_msgs
    from runtime.msgs import slam

    meta = metadata(path)[META]
    goal_map = tuple(json.loads(meta["goal_map"]))
    grids, points = GridStore(), MapPointStore()
    pose = None
    out: list[Snapshot] = []
    wanted = sorted(times) if times is not None else None
    next_t = every if wanted is None else (wanted.pop(0) if wanted else math.inf)

    def take(t: float) -> None:
        if grids.empty or not points.received or pose is None:
            return
        out.append(Snapshot(meta["world"], t, grids.grid(), points.points(), grids.source_map_id, points.map_id,
                            pose, goal_map, meta))

    with open(path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages(topics=list(KEYS), log_time_order=True):
            t = message.log_time / 1e9
            while t > next_t:
                take(next_t)
                next_t = next_t + every if wanted is None else (wanted.pop(0) if wanted else math.inf)
            if channel.topic == "robot/map/grid":
                apply_grid(grids, codec.decode(message.data, map_msgs.OccupancyGrid), t)
            elif channel.topic == "robot/vslam/map_points":
                apply_map_points(points, codec.decode(message.data, slam.MapPoints))
            else:
                m = codec.decode(message.data, slam.VslamPose)
                pose = (m.pose2d_map_base.x, m.pose2d_map_base.y, m.pose2d_map_base.theta)
    return out


def mam_profile(snap: Snapshot, places, headings_deg=tuple(range(0, 360, 15)), camera=None, config=None) -> np.ndarray:
    """Predicted associated map points (int64, (len(places), len(headings_deg))) of the planner's MAM on the
    snapshot's map points, at each place (x, y in map) for each heading [deg]. camera / config: the planner
    node's (the robot description's camera, PlannerSettings' MAM configuration) unless given."""
    import mam
    from planner.node import PlannerSettings

    if camera is None or config is None:
        ps = PlannerSettings()
        camera = camera or mam.camera_from_robot_yaml(ps.robot_description)
        config = config or ps.mam_config()
    model = mam.MapPointAssociationModel(snap.points, camera, config,
                                         snap.grid.mam_grid() if config.occlusion else None)  # as PlannerCore's
    xy = np.asarray(places, dtype=np.float64).reshape(-1, 2)
    h = np.radians(np.asarray(headings_deg, dtype=np.float64))
    poses = np.column_stack([np.repeat(xy, h.size, axis=0), np.tile(h, len(xy))])
    return model.predict(poses).reshape(len(xy), h.size)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="verb", required=True)
    r = sub.add_parser("record", help="run one trial per world and record its map inputs")
    r.add_argument("--worlds", default=",".join(WORLDS))
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--time-limit", type=float, default=240.0)
    r.add_argument("--out", default=str(DIR))
    r.add_argument("--naive", action="store_true", help="the naive trial (lambda 0): the robot gets further")
    r.add_argument("--set", dest="settings", action="append", default=[], metavar="SERVICE.FIELD=VALUE",
                   help="a service's setting for the trial, as robotctl scenario run --set")
    m = sub.add_parser("mam", help="the MAM's prediction per heading at places of one snapshot")
    m.add_argument("file")
    m.add_argument("--t", type=float, required=True, help="simulated time of the snapshot [s]")
    m.add_argument("--at", action="append", default=[], metavar="X,Y",
                   help="a place in map [m] (default: the robot's pose then)")
    s = sub.add_parser("show", help="list the snapshots of recordings")
    s.add_argument("files", nargs="*")
    s.add_argument("--every", type=float, default=10.0)
    a = ap.parse_args(argv)
    if a.verb == "record":
        import logging

        from scenario.trial import SettingError, TrialConfig, check_settings, parse_setting

        logging.basicConfig(level=logging.ERROR, format="%(name)s: %(message)s")
        try:
            settings = tuple(parse_setting(t) for t in a.settings)
            check_settings(TrialConfig(settings=settings))
        except SettingError as e:
            print(f"planner.snapshots: {e}", file=sys.stderr)
            return 2
        d = Path(a.out)
        d.mkdir(parents=True, exist_ok=True)
        import multiprocessing as mp

        from runtime.threads import single_threaded_math

        single_threaded_math()  # the spawned trial process inherits it: numpy loads there with one BLAS thread
        for w in a.worlds.split(","):
            p = d / f"{w}{'-naive' if a.naive else ''}.mcap"
            with mp.get_context("spawn").Pool(1) as pool:  # a fresh process per trial, as the scenario runner
                res = pool.apply(record, (w, a.seed, p, a.time_limit, a.naive, settings))
            print(json.dumps({"file": str(p), "bytes": p.stat().st_size, **res}), flush=True)
        return 0
    if a.verb == "mam":
        snaps = load(Path(a.file), times=[a.t])
        if not snaps:
            print(f"planner.snapshots: no snapshot at t={a.t:g} s in {a.file} (no grid, map points or pose yet)",
                  file=sys.stderr)
            return 2
        sn = snaps[0]
        try:
            places = [tuple(float(v) for v in p.split(",")) for p in a.at] or [sn.pose[:2]]
            if any(len(p) != 2 for p in places):
                raise ValueError
        except ValueError:
            print(f"planner.snapshots: --at wants X,Y in metres, got {a.at}", file=sys.stderr)
            return 2
        heads = tuple(range(0, 360, 15))
        prof = mam_profile(sn, places, heads)
        print(f"{Path(a.file).name} t={sn.t:.1f}: {len(sn.points.ids)} map points, robot at ({sn.pose[0]:.2f}, "
              f"{sn.pose[1]:.2f}, {math.degrees(sn.pose[2]):.0f} deg); predicted associated map points per heading")
        print(f"{'place':>13} " + " ".join(f"{h:>4}" for h in heads))
        for (x, y), row in zip(places, prof, strict=True):
            print(f"{f'{x:.2f},{y:.2f}':>13} " + " ".join(f"{int(v):>4}" for v in row))
        return 0
    files = [Path(f) for f in a.files] or sorted(DIR.glob("*.mcap"))
    for p in files:
        for sn in load(p, every=a.every):
            g = sn.grid
            print(f"{p.name} t={sn.t:6.1f} grid {g.shape[1]}x{g.shape[0]} v{g.version} points {len(sn.points.ids)} "
                  f"pose ({sn.pose[0]:.2f}, {sn.pose[1]:.2f}, {sn.pose[2]:.2f}) ids {sn.source_map_id}/{sn.points_map_id}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
