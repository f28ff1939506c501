"""Mapper node: depth frames, poses, IR ranges in; the versioned layered grid and frontier clusters out.

In: robot/camera/rgbd (depth), the pose source (`pose_source`: robot/vslam/pose with
robot/vslam/tracking, or wheel odometry robot/drive/odom), robot/drive/ir, and the executive's
robot/map/frontier_blacklist. Out: robot/map/grid (a full snapshot first and whenever the grid grows,
else deltas, reliable, every `publish_period` while something changed), robot/map/frontiers (every
period), and the robot/map/grid/snapshot queryable for receivers that saw a version gap.

Each depth frame is matched to the pose of its own instant (interpolated; a frame waits up to
`frame_wait` s for it). Skipped, counted by reason and never written into the map: frames without a
pose (`no_pose`), while tracking is LOST or not initialised (`tracking_lost`), with a pose that
jumped (`pose_jump`), a malformed pose (`bad_pose`), an unreadable frame (`bad_frame`,
`bad_depth_size`) or no valid depth at all (`no_valid_depth`); single NaN, zero or out-of-range
pixels are dropped (`depth_pixels_rejected`). With `level_pose` a VSLAM pose is levelled
(`core.level_camera_pose`): its x, y and heading kept, base_link on the floor, since the VSLAM map's height,
roll and pitch drift; on by default (`level_pose=false` maps with the VSLAM's full 6-DoF pose).
`LevelledMapperSettings` (level_pose on) is kept for commands written before it was the default.
"""

from __future__ import annotations

import math
import uuid
from collections import Counter, deque
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from mapper import convert, core
from mapper import frontiers as fr
from mapper import layers as ly
from mapper.laser import SliceConfig, scan, slice_geometry
from mapper.octo import OctoConfig
from mapper.poses import JumpGate, NoPose, PoseBuffer
from runtime.bus import Qos
from runtime.clock import from_timestamp
from runtime.msgs import common, drive, map, sensors, slam, system
from runtime.node import Node
from runtime.settings import ServiceSettings

State = system.ServiceState
TRUSTED = (slam.TRACKING_STATE_OK, slam.TRACKING_STATE_RELOCALIZED)


class MapperSettings(ServiceSettings):
    service: str = "mapper"
    pose_source: Literal["vslam", "odom"] = Field("vslam", description="robot/vslam/pose or wheel odometry")
    resolution: float = Field(0.05, gt=0, le=0.5, description="grid cell and voxel edge [m]")
    band_min: float = Field(0.05, ge=0, description="lowest height projected onto the grid [m] (floor noise below)")
    band_max: float = Field(0.0, ge=0, description="highest height [m]; 0: the robot's height, rounded up to a voxel")
    level_pose: bool = Field(True, description="vslam: keep the pose's x, y and heading only, base_link on the "
                                               "floor (the VSLAM map's height, roll and pitch drift: a 1 deg tilt "
                                               "puts the floor 3 m ahead in the height band, a phantom wall)")
    max_range: float = Field(4.0, gt=0, description="rays are cut at this range [m] (free space only beyond)")
    ray_budget: int = Field(4000, ge=0, description="most rays per frame after one-per-voxel reduction (0: all)")
    prob_hit: float = Field(0.7, gt=0.5, lt=1)
    prob_miss: float = Field(0.4, gt=0, lt=0.5)
    thick_radius: float = Field(0.11, ge=0, description="report 5.3.2 [m]")
    thick_threshold: int = Field(7, ge=1, le=254, description="thick obstacle at >= this weighted count")
    thick_cap: int = Field(7, ge=1, le=127, description="most a raw-occupied cell weighs in the count")
    cost_model: Literal["report", "nav2"] = "report"
    cost_radius: float = Field(0.20, ge=0, description="report 5.3.3 / nav2 inflation radius [m]")
    cost_exponent: float = Field(1.5, gt=0)
    cost_base: int = Field(1, ge=0, le=252)
    cost_gain: float = Field(30.0, ge=0)
    nav2_scaling: float = Field(3.0, ge=0, description="nav2 cost_scaling_factor [1/m]")
    nav2_inscribed_radius: float = Field(0.0, ge=0, description="[m]")
    frontier_connectivity: Literal[4, 8] = 4
    frontier_min_size: int = Field(3, ge=1, description="clusters smaller than this many cells are left out")
    ir: bool = Field(True, description="IR beams into the raw map")
    ir_free_fraction: float = Field(0.9, gt=0, le=1, description="a TOO_FAR beam is free up to this share of its range")
    slice: bool = Field(True, description="the depth slice ('laser') into the raw map")
    slice_z_min: float = Field(0.05, ge=0)
    slice_z_max: float = Field(0.06, gt=0)
    slice_x_far: float = Field(0.8, gt=0)
    slice_half_width: float = Field(0.115, gt=0)
    slice_beam_width: float = Field(0.005, gt=0)
    publish_period: float = Field(0.25, gt=0, le=0.5, description="grid and frontiers every [s] (>= 2 Hz)")
    compression: Literal["", "zstd"] = "zstd"
    pose_tolerance: float = Field(0.03, gt=0, description="nearest pose within [s] when none brackets the frame")
    pose_max_gap: float = Field(0.2, gt=0, description="interpolate between poses at most this far apart [s]")
    frame_wait: float = Field(0.5, gt=0, description="a frame waits this long for its pose [s]")
    jump_speed: float = Field(1.0, gt=0, description="poses moving faster are jumps [m/s]")
    jump_turn_rate: float = Field(3.0, gt=0, description="[rad/s]")
    map_id_wait: float = Field(5.0, ge=0, description="vslam: wait this long for the VSLAM map id before mapping [s]")
    seed_map: str = Field("", description="a saved map's YAML (robotctl map save) to start from")
    state_dir: str = Field("", description="autosave here and reload after a restart if the VSLAM map id matches")
    autosave_period: float = Field(10.0, gt=0, description="[s] between autosaves while the map changes")

    @model_validator(mode="after")
    def _bands(self) -> MapperSettings:
        if self.band_max and self.band_max <= self.band_min:
            raise ValueError(f"band_max ({self.band_max}) must be above band_min ({self.band_min})")
        if self.slice_z_max <= self.slice_z_min:
            raise ValueError("slice_z_max must be above slice_z_min")
        return self


class LevelledMapperSettings(MapperSettings):
    """MapperSettings with level_pose on (the default since issue 12's A/B; kept for `--services
    mapper=...:LevelledMapperSettings` commands)."""

    level_pose: bool = True


def mapper_config(s: MapperSettings, robot) -> core.MapperConfig:
    """The core's configuration from settings and the robot description."""
    res = s.resolution
    band_max = s.band_max or math.ceil(robot.footprint.height / res - 1e-9) * res
    return core.MapperConfig(
        octo=OctoConfig(resolution=res, prob_hit=s.prob_hit, prob_miss=s.prob_miss, max_range=s.max_range,
                        ray_budget=s.ray_budget),
        band_min=s.band_min, band_max=band_max,
        thick=ly.ThickConfig(s.thick_radius, s.thick_threshold, s.thick_cap),
        cost=ly.CostConfig(s.cost_model, s.cost_radius, s.cost_exponent, s.cost_base, s.cost_gain, s.nav2_scaling,
                           s.nav2_inscribed_radius),
        frontier=fr.FrontierConfig(s.frontier_connectivity, s.frontier_min_size),
        footprint_length=robot.footprint.length, footprint_width=robot.footprint.width)


class MapperNode(Node):
    name = "mapper"

    def setup(self) -> None:
        s: MapperSettings = self.settings
        self.cfg = mapper_config(s, self.robot)
        self.slice_cfg = SliceConfig(s.slice_z_min, s.slice_z_max, s.slice_half_width, s.slice_beam_width, s.slice_x_far)
        self.T_bc = self.robot.camera.T_base_camera()
        self.skipped: Counter[str] = Counter()
        self.n = Counter()
        self._cams: dict = {}
        self._slice_geo: dict = {}
        self.poses = PoseBuffer(tolerance=s.pose_tolerance, max_gap=s.pose_max_gap)
        self.gate = JumpGate(s.jump_speed, 0.10, s.jump_turn_rate, 0.30)
        self._frames: deque = deque()  # (stamp, received monotonic, msg) waiting for their pose
        self._ir: deque = deque()
        self.blacklist: tuple[tuple[float, float], ...] = ()
        self.blacklist_radius = 0.0
        self.source_map_id = "odom" if s.pose_source == "odom" else ""
        self._started = self.monotonic()
        self._robot_xy: tuple[float, float] | None = None
        self._new_map("start")

        self.pub_grid = self.bus.publisher("robot/map/grid", map.OccupancyGrid)
        self.pub_frontiers = self.bus.publisher("robot/map/frontiers", map.FrontierClusters)
        self.bus.queryable("robot/map/grid/snapshot", common.SnapshotRequest, map.OccupancyGrid, self.on_snapshot)
        self.bus.subscribe("robot/camera/rgbd", sensors.RgbdFrame, self.on_frame, depth=4)
        if s.pose_source == "vslam":
            self.bus.subscribe("robot/vslam/pose", slam.VslamPose, self.on_vslam_pose, qos=Qos.RELIABLE)
            self.bus.subscribe("robot/vslam/tracking", slam.TrackingState, self.on_tracking, qos=Qos.RELIABLE)
        else:
            self.bus.subscribe("robot/drive/odom", drive.Odometry, self.on_odom, qos=Qos.RELIABLE)
        if s.ir:
            self.bus.subscribe("robot/drive/ir", sensors.IrRanges, self.on_ir, qos=Qos.RELIABLE)
        self.bus.subscribe("robot/map/frontier_blacklist", map.FrontierBlacklist, self.on_blacklist, qos=Qos.RELIABLE)
        self.bus.timer(s.publish_period, self.publish, first=s.publish_period)
        self.bus.timer(1.0, self._watch)
        self._saved_version = 0
        self._reload_checked = False
        if s.seed_map:
            self._seed(s.seed_map)
        if s.state_dir:
            self.bus.timer(s.autosave_period, self.autosave)
            if s.pose_source == "odom":
                self._check_reload()
        self._last_integrated = 0.0
        self._last_skip = ""
        self.set_health(State.SERVICE_DEGRADED, "no depth frame yet")
        self.log.info("pose source %s, grid %.3f m, band %.2f-%.2f m, cost model %s, publishing every %.2f s",
                      s.pose_source, self.cfg.resolution, self.cfg.band_min, self.cfg.band_max, s.cost_model,
                      s.publish_period)

    def _new_map(self, why: str) -> None:
        self.mapper = core.Mapper(self.cfg)
        self.map_id = f"{self.settings.pose_source}-{uuid.uuid4().hex[:12]}"
        self.version = 0
        self._pending = core.Change(grown=True)  # the first message is a snapshot
        self.poses.clear()
        self.gate.reset()
        self.log.info("new grid %s (%s)", self.map_id, why)

    # ---- poses ------------------------------------------------------------------------------------
    def on_vslam_pose(self, msg: slam.VslamPose) -> None:
        t = from_timestamp(msg.header.stamp)
        trusted = msg.state in TRUSTED
        try:
            T = convert.vslam_T_map_camera(msg, self.T_bc) if trusted else None
            if T is not None and self.settings.level_pose:
                T = core.level_camera_pose(T, self.T_bc)
        except core.BadInput as e:
            self._skip("bad_pose_msg", str(e))
            return
        self.poses.add(t, T, trusted)
        self._drain()

    def on_tracking(self, msg: slam.TrackingState) -> None:
        if msg.map_id and msg.map_id != self.source_map_id:
            if self.source_map_id:
                self.n["map_resets"] += 1
                self.log.warning("VSLAM map changed from %s to %s: starting a new grid", self.source_map_id, msg.map_id)
                self.source_map_id = msg.map_id
                self._new_map(f"VSLAM map {msg.map_id}")
            else:
                self.source_map_id = msg.map_id
                self.log.info("VSLAM map id %s", msg.map_id)
                self._check_reload()
        if msg.state not in TRUSTED:
            self.poses.add(from_timestamp(msg.header.stamp), None, False)

    def on_odom(self, msg: drive.Odometry) -> None:
        p = msg.pose_odom_base
        try:
            T = convert.planar_T(p.x, p.y, p.theta) @ self.T_bc
        except core.BadInput as e:
            self._skip("bad_pose_msg", str(e))
            return
        self.poses.add(from_timestamp(msg.header.stamp), T, True)
        self._drain()

    # ---- inputs -------------------------------------------------------------------------------------
    def on_frame(self, msg: sensors.RgbdFrame) -> None:
        self.n["frames_in"] += 1
        self._frames.append((from_timestamp(msg.header.stamp), self.monotonic(), msg))
        self._drain()

    def on_ir(self, msg: sensors.IrRanges) -> None:
        self._ir.append((from_timestamp(msg.header.stamp), self.monotonic(), msg))
        self._drain()

    def on_blacklist(self, msg: map.FrontierBlacklist) -> None:
        pts = tuple((p.x, p.y) for p in msg.points if math.isfinite(p.x) and math.isfinite(p.y))
        if len(pts) != len(msg.points) or not (math.isfinite(msg.radius) and msg.radius >= 0):
            self._skip("bad_blacklist", "frontier blacklist with non-finite points or radius")
        self.blacklist = pts
        self.blacklist_radius = msg.radius if math.isfinite(msg.radius) and msg.radius >= 0 else 0.0

    def _waiting_for_map_id(self) -> bool:
        s: MapperSettings = self.settings
        return s.pose_source == "vslam" and not self.source_map_id and self.monotonic() - self._started < s.map_id_wait

    def _drain(self) -> None:
        """Integrate the queued frames and IR readings whose pose is known (or will never be)."""
        now = self.monotonic()
        wait = self.settings.frame_wait
        for q, fn in ((self._frames, self._integrate_frame), (self._ir, self._integrate_ir)):
            while q:
                t, received, msg = q[0]
                if self._waiting_for_map_id():
                    if now - received > wait:
                        q.popleft()
                        self._skip("no_map_id", "no VSLAM map id yet", ir=fn is self._integrate_ir)
                        continue
                    break
                try:
                    T = self.poses.at(t)
                except NoPose as e:
                    q.popleft()
                    self._skip(e.reason, str(e), ir=fn is self._integrate_ir)
                    continue
                if T is None:
                    if now - received > wait:
                        q.popleft()
                        self._skip("no_pose", f"no pose for t={t:.3f} within {wait} s", ir=fn is self._integrate_ir)
                        continue
                    break
                q.popleft()
                fn(t, T, msg)

    def _integrate_frame(self, t: float, T: np.ndarray, msg: sensors.RgbdFrame) -> None:
        try:
            depth = convert.depth_m(msg)
            cam = convert.camera_for(depth.shape[1], depth.shape[0], self.robot, self._cams)
            scan_ = self.mapper.prepare_depth(depth, cam, T)
            if not self.gate.check(t, T):
                raise core.BadInput("pose_jump", f"pose at t={t:.3f} jumped since the last frame")
            self.mapper.insert_scan(scan_)
        except core.BadInput as e:
            self._skip(e.reason, str(e))
            return
        x, y, th = convert.base_pose2d(T, self.T_bc)
        self._robot_xy = (x, y)
        self.mapper.sweep_footprint(x, y, th)
        if self.settings.slice:
            geo = self._slice_geo.get(cam)
            if geo is None:
                geo = self._slice_geo[cam] = slice_geometry(cam, self.slice_cfg)
                self.log.info("depth slice %.2f-%.2f m high: %s", self.slice_cfg.z_min, self.slice_cfg.z_max, geo.blind)
            self.mapper.integrate_slice(scan(depth, cam, geo, self.slice_cfg), (x, y, th))
        self.n["frames_integrated"] += 1
        self._last_integrated = self.monotonic()
        if self.health[0] != State.SERVICE_OK:
            self.set_health(State.SERVICE_OK)

    def _integrate_ir(self, t: float, T: np.ndarray, msg: sensors.IrRanges) -> None:
        readings, left_out = convert.ir_readings(msg, self.robot, self.settings.ir_free_fraction)
        self.n["ir_readings_left_out"] += left_out
        if readings:
            self.mapper.integrate_ir(readings, convert.base_pose2d(T, self.T_bc))
        self.n["ir_integrated"] += 1

    def _watch(self) -> None:
        idle = self.monotonic() - self._last_integrated
        if self._last_integrated and idle < 2.0:
            return
        if self.n["frames_in"] == 0:
            reason = "no depth frame yet"
        else:
            reason = f"no frame integrated for {idle:.0f} s" if self._last_integrated else "no frame integrated yet"
            if self._last_skip:
                reason += f" (last skipped: {self._last_skip})"
        self.set_health(State.SERVICE_DEGRADED, reason)

    def _skip(self, reason: str, message: str, ir: bool = False) -> None:
        key = f"ir_{reason}" if ir else reason
        if not ir:
            self._last_skip = reason
        self.skipped[key] += 1
        if self.skipped[key] == 1:
            self.log.warning("skipping %s: %s (further ones only counted as skipped_%s)", "IR" if ir else "frame",
                             message, key)

    # ---- saved maps ------------------------------------------------------------------------------------
    def _seed(self, path: str, octree=None) -> bool:
        from mapper import mapfile
        from mapper.octo import OctoMap3D

        try:
            m = mapfile.load(path)
            if abs(m.resolution - self.cfg.resolution) > 1e-9:
                raise ValueError(f"{path}: resolution {m.resolution} m, the mapper uses {self.cfg.resolution} m")
            if octree is not None:
                self.mapper.octo = OctoMap3D.read(str(octree), self.cfg.octo)
            self.mapper.seed(m.state, m.origin)
            self.mapper.refresh_all()
        except (ValueError, OSError) as e:
            self.n["seed_errors"] += 1
            self.log.error("cannot seed from %s: %s", path, e)
            self.set_health(State.SERVICE_DEGRADED, f"seed map not loaded: {e}")
            return False
        self._pending = core.Change(grown=True)
        self.log.info("seeded from %s (%dx%d cells%s)", path, m.state.shape[1], m.state.shape[0],
                      ", with its octree" if octree is not None else "")
        return True

    def _autosave_path(self):
        import getpass
        import os
        import string
        from pathlib import Path

        env = dict(os.environ)
        env.setdefault("USER", getpass.getuser())  # the stack's paths use ${USER}
        return Path(string.Template(self.settings.state_dir).safe_substitute(env)) / "last.yaml"

    def _check_reload(self) -> None:
        """After a restart: reload the last autosave if it belongs to the VSLAM map we are given."""
        if self._reload_checked or not self.settings.state_dir:
            return
        self._reload_checked = True
        from mapper import mapfile

        path = self._autosave_path()
        if not path.exists():
            self.log.info("no saved map in %s: starting empty", path.parent)
            return
        try:
            saved = mapfile.load(path)
        except ValueError as e:
            self.log.warning("saved map %s unreadable (%s): starting empty", path, e)
            return
        sid = saved.meta.get("source_map_id", "")
        if sid and sid == self.source_map_id:
            if self._seed(str(path), saved.octree if saved.octree and saved.octree.exists() else None):
                self.n["reloaded"] += 1
                self.log.info("reloaded the saved map of VSLAM map %s (grid %s version %s)", sid,
                              saved.meta.get("map_id", "?"), saved.meta.get("version", "?"))
        else:
            self.log.info("saved map %s belongs to VSLAM map %r, this one is %r: not reloaded, starting empty", path,
                          sid, self.source_map_id)

    def autosave(self) -> None:
        """Save the map (map_server files, layers, the octree) to state_dir when it changed."""
        if self.version == self._saved_version or not self.source_map_id:
            return
        if not (self.mapper.counts["frames"] or self.mapper.counts["ir_beams"] or self.n["reloaded"] or self.settings.seed_map):
            return  # nothing of our own yet: do not overwrite the last map with an empty one
        from mapper import mapfile

        path = self._autosave_path()
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            ot = path.with_suffix(".ot")
            tmp = path.with_name(".last.ot.tmp")
            self.mapper.octo.write(str(tmp))
            import os

            os.replace(tmp, ot)
            m = self.mapper
            mapfile.save(path, m.state, m.origin, m.res, {k: m.layer(k) for k in core.LAYERS},
                         {"map_id": self.map_id, "source_map_id": self.source_map_id, "version": self.version},
                         octree=str(ot))
        except OSError as e:
            self.n["autosave_errors"] += 1
            self.log.warning("autosave to %s failed: %s", path, e)
            return
        self._saved_version = self.version
        self.n["autosaves"] += 1

    def shutdown(self) -> None:
        if self.settings.state_dir:
            self.autosave()

    # ---- outputs ------------------------------------------------------------------------------------
    def publish(self) -> None:
        try:
            self._drain()
            ch = self.mapper.update()
        except Exception:  # noqa: BLE001 - a bug must not stop the service; it is logged and counted
            self.n["update_errors"] += 1
            self.log.exception("map update failed")
            return
        self._pending = self._pending.union(ch)
        s: MapperSettings = self.settings
        stamp = self.clock.now()
        if self._pending.grown or not self._pending.empty:
            self.version += 1
            if self._pending.grown:
                msg = convert.snapshot(self.mapper, self.header(convert.GRID_FRAME, stamp), self.map_id, self.version,
                                       self.source_map_id, s.compression)
                self.n["snapshots"] += 1
            else:
                p = self._pending
                msg = convert.delta(self.mapper, p.r0, p.r1, p.c0, p.c1, self.header(convert.GRID_FRAME, stamp),
                                    self.map_id, self.version, self.source_map_id, s.compression)
                self.n["deltas"] += 1
            self.pub_grid.put(msg)
            self._pending = core.Change()
        kept, dropped = fr.apply_blacklist(self.mapper.frontier_clusters(self._robot_xy), self.blacklist,
                                           self.blacklist_radius)
        self.pub_frontiers.put(convert.clusters_msg(kept, self.header(convert.GRID_FRAME, stamp), self.map_id,
                                                    self.version, dropped))

    def on_snapshot(self, req: common.SnapshotRequest) -> map.OccupancyGrid:
        self.n["snapshot_queries"] += 1
        return convert.snapshot(self.mapper, self.header(convert.GRID_FRAME), self.map_id, self.version,
                                self.source_map_id, self.settings.compression)

    def counters(self) -> dict[str, int]:
        out = {k: int(v) for k, v in self.n.items()}
        out.update({f"skipped_{k}": int(v) for k, v in self.skipped.items()})
        out.update({k: int(v) for k, v in self.mapper.counts.items()})
        out["grid_version"] = self.version
        out["octree_nodes"] = len(self.mapper.octo)
        return out
