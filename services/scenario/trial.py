"""One trial of the paper's experiment: the stack's nodes on the lockstep bus, driven with the simulator.

The services' own nodes (camera ingest, VSLAM, mapper, planner, motor bridge, executive) run unchanged on
`runtime.bus.lockstep` buses of one hub, on one manual clock that the simulator's time moves. The
simulator renders each camera frame at 640x480 (camera ingest downsamples it by 2 to the stack's
320x240, as `make run` does) and publishes it on hw/camera/raw; the wheels are driven by the firmware's
own core (the Arduino stand-in) behind an in-memory serial line paced at the board's baud rate
(scenario.seriallink), which the motor bridge opens as its port. After every physics step the hub runs
every callback that is due, in publication order, before time goes on: a frame is tracked, mapped and
acted on at the instant it was taken, and a plan takes no simulated time (the robot stands still while
planning). So a trial is deterministic for its seed on one machine (no wall clock, no thread timing); on
another CPU the floating-point paths of the numeric libraries differ in the last bits, and since a trial's
outcome is chaotic in such differences, one seed may end otherwise there: compare success rates over many
seeds across machines, single seeds only on one.

Ground truth never reaches a service: services' buses refuse sim/** and the truth is taken from the
simulator object by the scorer (`publish_truth` puts it on the bus too, for the test that shows it
changes nothing). Goals are converted once, at the start, from the world frame to `map` (base_link at
the start) with the true start pose.
"""

from __future__ import annotations

import dataclasses
import importlib
import logging
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

import mam
from runtime.bus import Qos, Role
from runtime.bus.lockstep import LockstepBus, LockstepHub
from runtime.clock import ManualClock, from_timestamp
from runtime.msgs import mission, slam
from runtime.robot import load_robot
from scenario.score import TrialRecord, frame_key, map_to_world, score, world_to_map

log = logging.getLogger("scenario")


@dataclass(frozen=True)
class TrialConfig:
    """Every parameter that shapes a trial's outcome (echoed in the JSON)."""

    world: str = "paper_env1"
    goal: str = "goal"
    seed: int = 0
    naive: bool = False
    time_limit: float = 240.0  # [s] of simulated time
    min_map_points: int = 60  # lambda of the feature constraint (0 in the naive mode)
    alpha_max_deg: float = 30.0  # viewing-angle limit of the MAM (planner)
    lost_threshold: int = 30  # VSLAM: LOST below this many associated map points
    proximity_floor: int = 100
    exploration_radius: float = 1.5  # r [m]
    tolerance_xy: float = 0.15  # [m]
    tolerance_theta: float = 0.5  # [rad]
    frontier_as_obstacles: bool = True
    resolution: float = 0.05  # grid cell [m]
    camera_rate: float = 10.0  # [Hz]
    # The images the stack's VSLAM and mapper get are 320x240. The simulator renders them at that size directly
    # (the robot description's camera scaled to it, for every node); render_width 640 with downsample 2 renders
    # 640x480 and lets camera ingest downsample, as `make run` does (about 3 times the rendering cost).
    render_width: int = 320
    render_height: int = 240
    downsample: int = 1
    physics_dt: float = 0.002  # [s]
    plan_iterations: int = 3000  # RRT* iterations per plan request (deterministic; no wall-time budget)
    start_jitter_xy: float = 0.03  # [m], uniform in +-
    start_jitter_theta_deg: float = 3.0  # [deg], uniform in +-
    max_pose_error: float = 0.2  # [m] VSLAM vs truth on every frame
    publish_truth: bool = False  # also put sim/** on the bus (nobody but evaluators may read it)
    services: tuple[str, ...] = ("camera_ingest", "vslam", "mapper", "planner", "motor_bridge", "executive")
    deviations: tuple[tuple[str, float], ...] = ()  # true robot deviations, e.g. (("drive.wheel_radius", 0.051),)
    # a service's own settings beyond the scenario's, e.g. (("executive", "route_progress", True),): the
    # `robotctl scenario run --set executive.route_progress=true` of an A/B (ROBOT_* variables never reach a trial)
    settings: tuple[tuple[str, str, object], ...] = ()

    @property
    def lam(self) -> int:
        return 0 if self.naive else self.min_map_points

    @property
    def image_size(self) -> tuple[int, int]:
        return self.render_width // self.downsample, self.render_height // self.downsample

    def params(self) -> dict:
        d = dataclasses.asdict(self)
        d.pop("seed")
        d["lambda"] = self.lam
        d["camera_width"], d["camera_height"] = self.image_size
        d["services"] = list(self.services)
        d["deviations"] = dict(self.deviations)
        d["settings"] = {f"{svc}.{k}": v for svc, k, v in self.settings}
        # the rest of the planner's MAM (its defaults; alpha_max above): the constraint counts with these
        from planner.node import PlannerSettings

        m = mam.DEFAULT_CONFIG
        d["mam"] = {"scale_near": m.scale_near, "scale_far": m.scale_far, "border_px": m.border_px,
                    "feature_width": m.feature_width, "ratio_prior": [m.ratio_prior_found, m.ratio_prior_visible],
                    "ratio_forget": PlannerSettings.model_fields["mam_ratio_forget"].default,
                    "forget_prior": [m.forget_prior_found, m.forget_prior_visible],
                    "occlusion": PlannerSettings.model_fields["occlusion"].default}  # the trial does not set it
        # settings of the services' own that shape the outcome, as the trial has them (its --set, else the default)
        from executive.node import ExecutiveSettings
        from mapper.node import MapperSettings

        given = {(svc, k): v for svc, k, v in self.settings}
        for svc, cls, name in (("mapper", MapperSettings, "level_pose"), ("executive", ExecutiveSettings, "goal_refine"),
                               ("executive", ExecutiveSettings, "features_lead"),
                               ("executive", ExecutiveSettings, "route_backtrack")):
            default = cls.model_fields[name].default
            d[name] = type(default)(given.get((svc, name), default))
        return d


# ---- the services of a trial: their nodes and the settings the scenario gives them ------------------------

def _settings_camera_ingest(c: TrialConfig) -> dict:
    return {"driver": "replay", "downsample": c.downsample}


def _settings_vslam(c: TrialConfig) -> dict:
    return {"width": c.image_size[0], "lost_threshold": c.lost_threshold,
            "local_ba": "inline"}  # a worker process would make the map depend on the machine's timing


def _settings_mapper(c: TrialConfig) -> dict:
    return {"resolution": c.resolution}


def _settings_planner(c: TrialConfig) -> dict:
    return {"alpha_max_deg": c.alpha_max_deg, "unknown_blocked": c.frontier_as_obstacles,
            "min_map_points": c.min_map_points}


def _settings_motor_bridge(c: TrialConfig) -> dict:
    return {"port": "lockstep-memory-line"}


def _settings_executive(c: TrialConfig) -> dict:
    return {"persist": False, "min_map_points": c.min_map_points, "time_limit": c.time_limit,
            "proximity_floor": c.proximity_floor, "exploration_radius": c.exploration_radius,
            "plan_iterations": c.plan_iterations}


# name -> (module of the node, node class, settings class, settings from the config)
SERVICES: dict[str, tuple[str, str, str, Callable[[TrialConfig], dict]]] = {
    "camera_ingest": ("camera_ingest.node", "CameraIngestNode", "CameraIngestSettings", _settings_camera_ingest),
    "vslam": ("vslam.node", "VslamNode", "VslamSettings", _settings_vslam),
    "mapper": ("mapper.node", "MapperNode", "MapperSettings", _settings_mapper),
    "planner": ("planner.node", "PlannerNode", "PlannerSettings", _settings_planner),
    "motor_bridge": ("motor_bridge.node", "MotorBridgeNode", "MotorBridgeSettings", _settings_motor_bridge),
    "executive": ("executive.node", "ExecutiveNode", "ExecutiveSettings", _settings_executive),
}


class ServiceMissing(RuntimeError):
    pass


def service_name(spec: str) -> str:
    return spec.split("=", 1)[0]


def _node_classes(spec: str):
    """A service's node and settings classes. `spec` is a name of SERVICES, or NAME=MODULE:NODE:SETTINGS for
    another implementation of that service (given the scenario's settings of NAME)."""
    name, _, impl = spec.partition("=")
    if name not in SERVICES:
        raise ServiceMissing(f"unknown service {name!r} (known: {', '.join(SERVICES)})")
    mod_name, node_cls, settings_cls, fn = SERVICES[name]
    if impl:
        mod_name, node_cls, settings_cls = impl.split(":")
    try:
        mod = importlib.import_module(mod_name)
    except ModuleNotFoundError as e:
        raise ServiceMissing(f"service {name} is not available ({e})") from None
    return getattr(mod, node_cls), getattr(mod, settings_cls), fn


def _settings_for(settings_cls, overrides: dict):
    """The service's settings from its defaults and the scenario's values only: fields the settings class does
    not have are left out (so a service that names a parameter differently fails loudly in the echo, not here)."""
    known = {k: v for k, v in overrides.items() if k in settings_cls.model_fields}
    missing = sorted(set(overrides) - set(known))
    return settings_cls(health_period=1.0, **known), missing


class SettingError(ValueError):
    """A `--set SERVICE.FIELD=VALUE` that names no service of the trial or no field of its settings."""


def parse_setting(text: str) -> tuple[str, str, object]:
    """`SERVICE.FIELD=VALUE` (VALUE read as a YAML scalar: true, 3, 0.5, text) -> (service, field, value)."""
    import yaml

    key, eq, raw = text.partition("=")
    svc, dot, name = key.strip().partition(".")
    if not eq or not dot or not svc or not name or not raw.strip():
        raise SettingError(f"--set {text!r}: expected SERVICE.FIELD=VALUE, e.g. executive.route_progress=true")
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError as e:
        raise SettingError(f"--set {text!r}: the value is not a YAML scalar ({e})") from None
    if isinstance(value, dict | list):
        raise SettingError(f"--set {text!r}: the value must be a scalar (true, 3, 0.5, text), not {type(value).__name__}")
    return svc, name, value


def check_settings(cfg: TrialConfig) -> None:
    """SettingError unless every entry of cfg.settings names a service of the trial and a field of its settings
    (checked before any trial starts, so a typo is not a silent A/B of the defaults)."""
    specs = {service_name(s): s for s in cfg.services}
    for svc, name, _value in cfg.settings:
        if svc not in specs:
            raise SettingError(f"--set {svc}.{name}: no service {svc!r} in this trial (services: {', '.join(specs)})")
        _, settings_cls, _ = _node_classes(specs[svc])
        if name not in settings_cls.model_fields:
            near = sorted(f for f in settings_cls.model_fields if name.split("_")[0] in f)[:8]
            raise SettingError(f"--set {svc}.{name}: {settings_cls.__name__} has no field {name!r}"
                               + (f" (did you mean one of: {', '.join(near)}?)" if near else ""))


def service_settings(cfg: TrialConfig, spec: str, seed: int):
    """The node class, the settings and the scenario values the settings class lacks, of one service of a trial:
    its defaults, the scenario's values, then the trial's own `settings` for it (those win)."""
    name = service_name(spec)
    node_cls, settings_cls, fn = _node_classes(spec)
    own = {k: v for svc, k, v in cfg.settings if svc == name}
    settings, missing = _settings_for(settings_cls, fn(cfg) | {"seed": seed} | own)
    return node_cls, settings, missing


# ---- the trial ---------------------------------------------------------------------------------------------

@dataclass
class TrialResult:
    seed: int
    fields: dict
    record: TrialRecord
    wall_time: float
    world: object = None
    ignored_settings: dict = field(default_factory=dict)

    def json(self) -> dict:
        return {"seed": self.seed, **self.fields}


def jittered_start(world, seed: int, cfg: TrialConfig) -> tuple[float, float, float]:
    rng = np.random.default_rng([seed, 7919])
    x, y, th = world.start
    dx, dy = rng.uniform(-cfg.start_jitter_xy, cfg.start_jitter_xy, 2)
    dth = math.radians(rng.uniform(-cfg.start_jitter_theta_deg, cfg.start_jitter_theta_deg))
    return x + dx, y + dy, math.remainder(th + dth, 2 * math.pi)


class _SimTimeStamp(logging.Filter):
    """Stamps every log record with the trial's simulated time (`%(sim_time)s` in the runner's format)."""

    def __init__(self, clock: ManualClock):
        super().__init__()
        self.clock = clock

    def filter(self, record: logging.LogRecord) -> bool:
        record.sim_time = f"{self.clock.now():.2f}"
        return True


def run_trial(cfg: TrialConfig, progress: Callable[[float], None] | None = None,
              attach: Callable[[LockstepHub], None] | None = None) -> TrialResult:
    """Run one trial in this process and score it. `attach(hub)`, when given, runs once the nodes are up
    (before the goal is sent), e.g. to put an evaluator's recorder on the hub (planner.snapshots)."""
    from boardproto.boardcore import DEFAULT_LIB, BoardCore, load
    from replay.node import collision_msg, raw_frame_msg, true_pose_msg
    from replay.sim import SimConfig, Simulator
    from replay.standin import StandIn
    from replay.world import load_world
    from scenario.seriallink import MemorySerial

    check_settings(cfg)
    for k in [k for k in os.environ if k.startswith("ROBOT_")]:  # the config (with its `settings`) is the whole truth
        del os.environ[k]
    wall0 = time.monotonic()
    robot = load_robot()
    if (cfg.render_width, cfg.render_height) != (robot.camera.width, robot.camera.height):
        from runtime.camera import CameraModel

        k = CameraModel.from_robot(robot.camera).scaled(cfg.render_width, cfg.render_height)
        robot = load_robot(overrides={"camera": {"width": k.width, "height": k.height, "fx": k.fx, "fy": k.fy,
                                                 "cx": k.cx, "cy": k.cy}})
    world0 = load_world(cfg.world)
    start = jittered_start(world0, cfg.seed, cfg)
    world = dataclasses.replace(world0, start=start)
    gx, gy, gth = world.goal(cfg.goal)
    rng = np.random.default_rng(cfg.seed)
    sim_rng, *node_seeds = rng.spawn(1 + len(cfg.services))
    deviations: dict = {}
    for path, v in cfg.deviations:
        a, b = path.split(".")
        deviations.setdefault(a, {})[b] = v
    simulator = Simulator(world, robot, SimConfig(cfg.physics_dt, cfg.camera_rate, cfg.render_width,
                                                  cfg.render_height), sim_rng, deviations=deviations or None)
    link = MemorySerial()
    core = BoardCore(load(os.environ.get("BOARDCORE_LIB", DEFAULT_LIB)))
    standin = StandIn(simulator.physics, core, baud=robot.serial.baud, link=link)
    simulator.driver = standin

    hub = LockstepHub(0.0)
    clock = ManualClock(0.0)
    stamp = _SimTimeStamp(clock)
    for h in logging.getLogger().handlers:
        h.addFilter(stamp)
    replay_bus = LockstepBus("replay", hub)
    pub_raw = replay_bus.publisher("hw/camera/raw", _raw_type())
    truth_pubs = None
    if cfg.publish_truth:
        truth_pubs = (replay_bus.publisher("sim/truth/pose", _sim().TruePose),
                      replay_bus.publisher("sim/truth/collision", _sim().Collision))
    nodes = []
    ignored: dict[str, list[str]] = {}
    for spec, nseed in zip(cfg.services, node_seeds, strict=True):
        name = service_name(spec)
        node_cls, settings, missing = service_settings(cfg, spec, int(nseed.integers(2**31)))
        if missing:
            ignored[name] = missing
        kw = {}
        if name == "motor_bridge":
            kw = {"port_factory": link.port_factory, "monotonic": clock.now}
        node = node_cls(LockstepBus(name, hub), settings, clock=clock, rng=np.random.default_rng(nseed),
                        log=logging.getLogger(f"scenario.{name}"), robot=robot, **kw)
        node.start()
        nodes.append(node)
    names = [service_name(s) for s in cfg.services]
    if "motor_bridge" in names:
        link.wait_reader()
    quiet = link.quiet if "motor_bridge" in names else None

    rec = TrialRecord(start_world=start, goal_world=(gx, gy, gth))
    ev = LockstepBus("scenario", hub, Role.EVALUATOR)
    ev.subscribe("robot/vslam/pose", slam.VslamPose, lambda m: rec.vslam.append(
        (from_timestamp(m.header.stamp), (m.pose2d_map_base.x, m.pose2d_map_base.y, m.pose2d_map_base.theta))),
        qos=Qos.RELIABLE)
    phase = [""]  # the executive's, from its last status

    def on_tracking(m: slam.TrackingState) -> None:
        t = from_timestamp(m.header.stamp)
        rec.tracking.append((t, slam.TrackingStateCode.Name(m.state).removeprefix("TRACKING_STATE_").lower(),
                             int(m.associated_map_points)))
        rec.frame_details.append((t, int(m.features), bool(m.keyframe), phase[0]))

    ev.subscribe("robot/vslam/tracking", slam.TrackingState, on_tracking, qos=Qos.RELIABLE)
    seen_paths: set = set()

    def on_status(m: mission.MissionStatus) -> None:
        phase[0] = m.phase
        if m.path.states:
            key = tuple((round(s.pose.x, 3), round(s.pose.y, 3)) for s in m.path.states)
            if key not in seen_paths:
                seen_paths.add(key)
                rec.planned_paths.append([(s.pose.x, s.pose.y, s.pose.theta) for s in m.path.states])

    ev.subscribe("robot/mission/status", mission.MissionStatus, on_status, qos=Qos.RELIABLE)
    if attach is not None:
        attach(hub)
    hub.drain(quiet)

    goal_map = world_to_map(start, (gx, gy, gth if gth is not None else 0.0))
    mid = f"trial-{cfg.seed}"
    executive = next((n for n in nodes if n.name == "executive"), None)
    if executive is not None:
        cmd = mission.MissionCommand(id=mid, action=mission.COMMAND_SUBMIT, kind=mission.MISSION_GOAL,
                                     has_goal_theta=gth is not None, tolerance_xy=cfg.tolerance_xy,
                                     tolerance_theta=cfg.tolerance_theta, time_limit=cfg.time_limit)
        cmd.goal.x, cmd.goal.y, cmd.goal.theta = goal_map
        cmd.constraint.min_map_points = cfg.lam
        reply = ev.query("robot/mission/command", request=cmd, reply_type=mission.MissionCommandReply)
        if not reply.accepted:
            raise RuntimeError(f"the executive refused the goal: {reply.reason}")

    truth_every = max(1, int(round(0.02 / cfg.physics_dt)))
    steps = 0
    next_progress = 10.0
    end_time = cfg.time_limit + 2.0  # the executive's own limit ends the mission first
    rec.truth.append((0.0, simulator.physics.true_pose()))
    while simulator.t < end_time:
        collisions = simulator.step()
        steps += 1
        t = simulator.t
        clock.set(t)
        hub.advance(t)
        for c in collisions:
            rec.collisions.append((c.t, c.what))
            if truth_pubs is not None:
                truth_pubs[1].put(collision_msg(_header(c.t), c))
        if steps % truth_every == 0:
            rec.truth.append((t, simulator.physics.true_pose()))
            if truth_pubs is not None:
                truth_pubs[0].put(true_pose_msg(_header(t), simulator.physics))
        if simulator.frame_due():
            shot_t, shot_pose = simulator.take_shot()
            frame = simulator.render(shot_t, shot_pose)
            rec.frame_truth[frame_key(shot_t)] = shot_pose
            pub_raw.put(raw_frame_msg(_header(shot_t, "camera"), frame))
        hub.drain(quiet)
        if executive is not None:
            m = executive.queue.get(mid)
            if m is not None and m.state.finished:
                break
        if progress is not None and t >= next_progress:
            next_progress += 10.0
            progress(t)
    rec.end_time = simulator.t
    if executive is not None:
        m = executive.queue.get(mid)
        rec.mission_state, rec.mission_cause, rec.mission_reason = m.state.value, m.cause.value, m.reason
        rec.replans, rec.proximity_explorations = m.replans, m.proximity_explorations
    fields = score(rec, cfg.tolerance_xy, cfg.tolerance_theta, cfg.max_pose_error, cfg.time_limit)
    fields["callbacks"] = hub.callbacks
    for n in reversed(nodes):
        n.stop()
    link.close()
    standin.close()
    core.close()
    for h in logging.getLogger().handlers:
        h.removeFilter(stamp)
    return TrialResult(cfg.seed, fields, rec, time.monotonic() - wall0, world, ignored)


def _header(t: float, frame: str = "world"):
    from runtime.clock import to_timestamp
    from runtime.msgs import common

    h = common.Header(frame_id=frame)
    to_timestamp(t, h.stamp)
    return h


def _raw_type():
    from runtime.msgs import sensors

    return sensors.RawRgbdFrame


def _sim():
    from runtime.msgs import sim

    return sim


def planned_paths_world(rec: TrialRecord) -> list[np.ndarray]:
    return [np.array([map_to_world(rec.start_world, p)[:2] for p in path]) for path in rec.planned_paths]


__all__ = ["SERVICES", "ServiceMissing", "TrialConfig", "TrialResult", "jittered_start", "planned_paths_world",
           "run_trial"]
