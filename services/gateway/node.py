"""Gateway node: the REST API (FastAPI on uvicorn, in this process) bridged to the bus.

Out: robot/safety/estop (the latched e-stop, republished every `estop_period`), robot/mission/command
queries (submit, cancel). In: robot/mission/status (the executive's queue revision: when it moves, the
whole queue is read from robot/mission/queue and mirrored), robot/vslam/pose and robot/vslam/tracking,
robot/map/grid (versioned; a snapshot query on a gap), robot/health/status/* and the liveliness tokens,
and robot/safety/estop itself (an engage from any operator is adopted; a release only through the API).

The executive owns the queue; the gateway keeps a durable mirror in SQLite (`db_path`): every goal with
its state and every write request with its outcome. A goal accepted while the executive is not reachable
is kept (`handed_over` false) and handed over, in acceptance order, when it returns. After a restart the
gateway never submits a goal it had handed over again: it asks the executive what became of it.
"""

from __future__ import annotations

import itertools
import math
import os
import threading
import time
import uuid
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, SecretStr, model_validator

from gateway import convert, gcwatch
from gateway.core import EStopState, GoalRecord, GoalState, Refusal, Refused, ServiceHealth, Workspace, apply_mirror
from gateway.events import EventHub
from gateway.gcwatch import GcWatch
from gateway.store import Request, Store, StoreError
from runtime import codec
from runtime.bus import Qos, QueryError
from runtime.msgs import common, drive, mission, slam, system
from runtime.msgs import map as map_pb
from runtime.node import Node
from runtime.settings import ServiceSettings

State = system.ServiceState


def default_db_path() -> Path:
    base = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(base) / "robotstack" / "gateway" / "gateway.sqlite"


class WorkspaceSettings(BaseModel):
    model_config = ConfigDict(extra="forbid")
    x_min: float = Field(-50.0, allow_inf_nan=False)
    x_max: float = Field(50.0, allow_inf_nan=False)
    y_min: float = Field(-50.0, allow_inf_nan=False)
    y_max: float = Field(50.0, allow_inf_nan=False)

    @model_validator(mode="after")
    def _ordered(self):
        if not (self.x_min < self.x_max and self.y_min < self.y_max):
            raise ValueError("workspace needs x_min < x_max and y_min < y_max")
        return self


def read_or_make_token(path: Path) -> str:
    """The token in `path`; when the file does not exist, a new random one written there (mode 0600)."""
    import secrets

    try:
        return path.read_text().strip()
    except FileNotFoundError:
        pass
    except OSError as e:
        raise ValueError(f"api_token_file {path}: {e.strerror}") from None
    token = secrets.token_urlsafe(24)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w") as f:
            f.write(token + "\n")
    except FileExistsError:  # another process made it first
        return path.read_text().strip()
    except OSError as e:
        raise ValueError(f"api_token_file {path}: cannot write a new token: {e.strerror}") from None
    return token


class GatewaySettings(ServiceSettings):
    service: str = "gateway"
    host: str = Field("127.0.0.1", description="address uvicorn listens on (0.0.0.0 in a container)")
    port: int = Field(8080, ge=1, le=65535, description="HTTP port")
    api_token: SecretStr | None = Field(None, description="bearer token for writes (ROBOT_API_TOKEN)")
    api_token_file: Path | None = Field(None, description="file holding the token instead (ROBOT_API_TOKEN_FILE); "
                                        "made with a new random token (mode 0600) when it does not exist")
    protect_reads: bool = Field(False, description="reads need the token too (they are open by default)")
    db_path: Path = Field(default_factory=default_db_path, description="SQLite database of goals and requests")
    max_body_bytes: int = Field(16384, ge=256, le=1 << 20, description="larger request bodies get 413")
    cors_origins: list[str] = Field(default_factory=list, description="allowed CORS origins; empty: CORS off")
    workspace: WorkspaceSettings = Field(default_factory=WorkspaceSettings,
                                         description="goals outside these bounds (map frame, m) are refused")
    estop_period: float = Field(0.5, gt=0, le=1.0, description="republish the latched e-stop every [s]")
    command_timeout: float = Field(2.0, gt=0, description="wait this long for the executive's reply [s]")
    executive_timeout: float = Field(2.0, gt=0, description="no mission status this long: executive unreachable [s]")
    sync_period: float = Field(1.0, gt=0, description="hand-over and mirror check at least every [s]")
    health_stale: float = Field(3.5, gt=0, description="a service without health this long is reported gone [s]")
    events_status_period: float = Field(1.0, gt=0, description="a status event on /events every [s]")
    events_max_duration: float = Field(0.0, ge=0, description="close /events streams after [s]; 0: never")
    status_max_age: float = Field(0.05, ge=0, le=1.0, description="GET /status serves a body built at most this "
                                  "long ago when no bus input changed it since [s] (its ages and time-outs)")
    serve: bool = Field(True, description="run the HTTP server (off: the bus bridge alone, tests)")
    gc_freeze: bool = Field(True, description="with serve: after start-up, freeze the objects made so far (gc.freeze) "
                            "so that a full collection, which stops every thread, stays short")

    @model_validator(mode="after")
    def _token(self):
        if self.api_token is not None and not self.api_token.get_secret_value():
            self.api_token = None  # ROBOT_API_TOKEN="" (compose's default): the file decides
        if self.api_token is None and self.api_token_file is not None:
            self.api_token = SecretStr(read_or_make_token(self.api_token_file))
        if self.api_token is None:
            raise ValueError("no API token: set ROBOT_API_TOKEN or ROBOT_API_TOKEN_FILE (`make run` makes one)")
        if len(self.api_token.get_secret_value()) < 16:
            raise ValueError("the API token is shorter than 16 characters")
        return self

    @property
    def token(self) -> str:
        assert self.api_token is not None
        return self.api_token.get_secret_value()


class GatewayNode(Node):
    name = "gateway"

    # ---- lifecycle ------------------------------------------------------------------------------
    def setup(self) -> None:
        s: GatewaySettings = self.settings  # type: ignore[assignment]
        self.workspace = Workspace(s.workspace.x_min, s.workspace.x_max, s.workspace.y_min, s.workspace.y_max)
        self.store = Store(s.db_path)
        self.events = EventHub()
        self.n = {k: 0 for k in ("submits", "accepted", "refused", "pending", "handed_over", "cancels", "syncs",
                                 "sync_errors", "auth_failures", "bad_requests", "estop_engaged", "estop_released",
                                 "estop_foreign_release_ignored", "grid_gaps", "bad_inputs", "db_errors", "requests",
                                 "server_errors")}
        self._mutex = threading.RLock()  # goals and the e-stop's record (held across database writes)
        self._inputs = threading.Lock()  # the latest bus inputs /status shows; never held across the disk, so
        # GET /status, answered on the HTTP event loop, never waits for a database write
        self._grid_lock = threading.Lock()  # the grid mirror (apart: applying a grid must not hold up /status)
        self._status_counter = itertools.count(1)
        self.status_generation = 0  # moves after every change of what /status shows (GET /status caches on it)
        self._cmd_lock = threading.Lock()  # one conversation with the executive at a time
        self.goals: dict[str, GoalRecord] = {g.id: g for g in self.store.goals()}
        self.estop = self.store.estop() or EStopState()
        self._estop_lock = threading.Lock()  # self.estop and its publication; never held across the disk
        self._estop_recorded = True  # self.estop is in the database (an engage is published first)
        self.mirror_revision = 0
        self._need_sync = True  # after a (re)start: ask the executive about every goal once
        self._status: mission.MissionStatus | None = None
        self._status_seen = -1e9
        self._pose: tuple[tuple[float, float, float], float, bool] | None = None
        self._tracking: tuple[slam.TrackingState, float] | None = None
        self.health_by_service: dict[str, ServiceHealth] = {}
        self._alive: dict[str, bool] = {}
        from mapper.convert import GridMirror

        self.grid = GridMirror()
        self._grid_gap = False
        unsettled = [g.id for g in self.goals.values() if not g.state.finished]
        if self.goals:
            self.log.info("loaded %d goals from %s (%d not finished: %s)", len(self.goals), s.db_path, len(unsettled),
                          ", ".join(unsettled[:10]) or "none")
        if self.estop.engaged:
            self.log.warning("e-stop is ENGAGED (latched: %s, by %s); release with DELETE /api/v1/estop",
                             self.estop.reason or "no reason", self.estop.source)

        self.estop_pub = self.bus.publisher("robot/safety/estop", drive.EStop)
        self.bus.subscribe("robot/safety/estop", drive.EStop, self.on_estop, qos=Qos.RELIABLE)
        self.bus.subscribe("robot/mission/status", mission.MissionStatus, self.on_mission_status)
        self.bus.subscribe("robot/vslam/pose", slam.VslamPose, self.on_pose)
        self.bus.subscribe("robot/vslam/tracking", slam.TrackingState, self.on_tracking)
        self.bus.subscribe("robot/map/grid", map_pb.OccupancyGrid, self.on_grid, qos=Qos.RELIABLE)
        self.bus.subscribe("robot/health/status/*", system.HealthStatus, self.on_health, qos=Qos.RELIABLE)
        if hasattr(self.bus, "subscribe_liveliness"):
            self.bus.subscribe_liveliness("robot/health/*", self.on_liveliness)
        self.bus.timer(s.estop_period, self.publish_estop, first=0.0)
        self.bus.timer(s.events_status_period, self._status_event)

        self._running = True
        self._wake = threading.Event()
        self._worker = threading.Thread(target=self._sync_loop, name="gateway-sync", daemon=True)
        self._worker.start()
        self.server = None
        self.gc = GcWatch()
        if s.serve:
            self._start_http()
            if s.gc_freeze:
                self.log.info("%d objects of the start-up frozen (gc.freeze)", gcwatch.freeze())
        self.gc.reset()  # the counters count what came after the start-up

    def _start_http(self) -> None:
        import uvicorn

        from gateway.app import create_app

        s: GatewaySettings = self.settings  # type: ignore[assignment]
        app = create_app(self, s)
        config = uvicorn.Config(app, host=s.host, port=s.port, log_level="warning", access_log=False, http="httptools",
                                lifespan="off", timeout_graceful_shutdown=1, server_header=False)
        self.server = uvicorn.Server(config)
        self._http = threading.Thread(target=self.server.run, name="gateway-http", daemon=True)
        self._http.start()
        end = time.monotonic() + 10.0
        while not self.server.started and self._http.is_alive() and time.monotonic() < end:
            time.sleep(0.02)
        if not self.server.started:
            raise RuntimeError(f"the HTTP server did not start on {s.host}:{s.port} (port in use?)")
        self.log.info("REST API on http://%s:%d/api/v1 (OpenAPI at /docs); reads %s, writes need the token",
                      s.host, s.port, "need the token" if s.protect_reads else "open")

    def shutdown(self) -> None:
        self._running = False
        self._wake.set()
        if self.server is not None:
            self.server.should_exit = True
            self._http.join(3.0)
        self._worker.join(3.0)
        self.store.close()
        self.gc.close()

    def counters(self) -> dict[str, int]:
        out = dict(self.n)
        with self._mutex:
            out["goals"] = len(self.goals)
            out["goals_waiting_handover"] = sum(1 for g in self.goals.values() if not g.handed_over
                                                and not g.state.finished)
        out["db_writes"] = self.store.writes
        out["event_streams"] = self.events.streams
        out.update(self.gc.counters())
        return out

    # ---- the executive ---------------------------------------------------------------------------
    @property
    def executive_reachable(self) -> bool:
        s: GatewaySettings = self.settings  # type: ignore[assignment]
        if self._alive.get("executive") is False:
            return False
        return time.monotonic() - self._status_seen < s.executive_timeout

    def _command(self, cmd: mission.MissionCommand) -> mission.MissionCommandReply:
        s: GatewaySettings = self.settings  # type: ignore[assignment]
        return self.bus.query("robot/mission/command", request=cmd, reply_type=mission.MissionCommandReply,
                              timeout=s.command_timeout)

    def _write(self, goals: list[GoalRecord] = (), request: Request | None = None,
               estop: EStopState | None = None) -> None:
        try:
            self.store.write(list(goals), request, estop)
        except StoreError as e:
            self.n["db_errors"] += 1
            self.set_health(State.SERVICE_DEGRADED, str(e))
            raise

    def _status_changed(self) -> None:
        """After (never before) a change of what status_view shows, in the same hold of the lock where there is
        one (whoever sees the change in status_view then sees the generation moved); next() of a count is atomic."""
        self.status_generation = next(self._status_counter)

    def _goal_event(self, g: GoalRecord) -> None:
        self.events.publish("goal", convert.goal_view(g))

    # ---- REST: goals -----------------------------------------------------------------------------
    def submit(self, g: GoalRecord, req: Request) -> GoalRecord:
        """Accept a goal: forward it to the executive, or keep it for the hand-over when it is not reachable.

        Raises Refused (nothing written but the request's log row)."""
        self.n["submits"] += 1
        now = time.time()
        g.id = g.id or str(uuid.uuid4())
        g.created = g.updated = now
        with self._cmd_lock:
            try:
                with self._mutex:
                    known = self.goals.get(g.id)
                    if known is not None:
                        if known.same_goal(g):
                            req.goal_id, req.outcome = g.id, "already accepted (same id and goal)"
                            self._write(request=req)
                            return known
                        raise Refused(Refusal.DUPLICATE_ID, f"goal id {g.id!r} is taken by another goal", known)
                    if self.estop.engaged:
                        raise Refused(Refusal.ESTOP_ENGAGED, f"the e-stop is engaged ({self.estop.reason or 'no reason'},"
                                                             f" by {self.estop.source}); release it first")
                if self.executive_reachable:
                    try:
                        rep = self._command(convert.submit_command(g))
                        deadline = time.monotonic() + self.settings.executive_timeout
                        while (not rep.accepted and convert.refusal(rep.error) is Refusal.ESTOP_ENGAGED
                               and not self.estop.engaged and time.monotonic() < deadline):
                            # released here, not yet at the executive (the bus orders no two keys, and a release
                            # just made races the goal that follows it): tell it again, ask again
                            self.publish_estop()
                            time.sleep(0.02)
                            rep = self._command(convert.submit_command(g))
                    except QueryError as e:
                        self.log.warning("executive did not answer the submit of %s (%s): keeping it for the "
                                         "hand-over", g.id, e)
                    else:
                        if not rep.accepted:
                            raise Refused(convert.refusal(rep.error), f"refused by the executive: {rep.reason}")
                        apply_mirror(g, convert.mirrored(rep.mission), now)
                        g.handed_over, g.updated = True, now
                        req.goal_id, req.outcome = g.id, f"accepted, {g.state.value}"
                        with self._mutex:
                            self._write([g], req)
                            self.goals[g.id] = g
                        self.n["accepted"] += 1
                        self.log.info("goal %s (%.2f, %.2f) accepted by the executive: %s", g.id, g.x, g.y,
                                      g.state.value)
                        self._goal_event(g)
                        return g
                g.reason = "waiting for the executive (not reachable): handed over when it returns"
                req.goal_id, req.outcome = g.id, "accepted, waiting for the executive"
                with self._mutex:
                    self._write([g], req)
                    self.goals[g.id] = g
                self.n["accepted"] += 1
                self.n["pending"] += 1
                self.log.warning("goal %s (%.2f, %.2f) kept: the executive is not reachable", g.id, g.x, g.y)
                self._goal_event(g)
                self._wake.set()
                return g
            except Refused as r:
                self.n["refused"] += 1
                req.outcome, req.status = f"refused: {r.error.value}: {r.reason}", r.http_status
                req.goal_id = g.id
                self._write(request=req)
                raise

    def cancel(self, goal_id: str, req: Request) -> GoalRecord:
        self.n["cancels"] += 1
        req.goal_id = goal_id
        now = time.time()
        with self._cmd_lock:
            try:
                with self._mutex:
                    g = self.goals.get(goal_id)
                    if g is None:
                        raise Refused(Refusal.UNKNOWN_ID, f"no goal {goal_id!r}")
                    if g.state.finished:
                        raise Refused(Refusal.FINISHED, f"goal {goal_id!r} has already {g.state.value}: "
                                                        f"{g.reason or 'no reason'}", g)
                    if not g.handed_over:
                        g.state, g.reason, g.cause, g.updated = GoalState.CANCELED, \
                            "canceled before it was handed over to the executive", "canceled", now
                        req.outcome = "canceled (not handed over yet)"
                        self._write([g], req)
                        self._goal_event(g)
                        return g
                if not self.executive_reachable:
                    raise Refused(Refusal.EXECUTIVE_UNREACHABLE, "the executive is not reachable: the goal was not "
                                                                 "canceled (try again; the e-stop always works)")
                try:
                    rep = self._command(convert.cancel_command(goal_id))
                except QueryError as e:
                    raise Refused(Refusal.EXECUTIVE_UNREACHABLE, f"the executive did not answer: {e}") from None
                with self._mutex:
                    if rep.HasField("mission"):
                        changed = apply_mirror(g, convert.mirrored(rep.mission), now)
                    else:
                        changed = False
                    if not rep.accepted:
                        err = convert.refusal(rep.error)
                        if err is Refusal.UNKNOWN_ID and not g.state.finished:
                            g.state, g.cause, g.updated = GoalState.FAILED, "unknown", now
                            g.reason = "the executive does not know this goal (its state was lost)"
                            changed = True
                        if changed:
                            self._write([g])
                            self._goal_event(g)
                        raise Refused(err, f"refused by the executive: {rep.reason}", g)
                    req.outcome = f"canceled: {g.reason}"
                    self._write([g], req)
                self._goal_event(g)
                return g
            except Refused as r:
                req.outcome, req.status = f"refused: {r.error.value}: {r.reason}", r.http_status
                self._write(request=req)
                raise

    def list_goals(self, state: str | None = None) -> list[GoalRecord]:
        with self._mutex:
            gs = list(self.goals.values())
        return [g for g in gs if state is None or g.state.value == state]

    def goal(self, goal_id: str) -> GoalRecord | None:
        with self._mutex:
            return self.goals.get(goal_id)

    # ---- REST: e-stop ----------------------------------------------------------------------------
    def stop_now(self, source: str, reason: str) -> None:
        """An engage's first half, from any thread (the HTTP event loop): the e-stop engaged in memory and on the
        bus at once, without the disk and without the mutex a database write may hold; set_estop(True, ...) then
        records it, cancels what it cancels and tells."""
        with self._estop_lock:
            if self.estop.engaged:
                return
            self.estop = EStopState(True, source, reason, time.time())
            self._estop_recorded = False
            self._publish_estop_locked()
        self._status_changed()

    def set_estop(self, engaged: bool, source: str, reason: str, req: Request | None) -> EStopState:
        """Engage or release (the API; an engage also from the bus). An engage is published before it is
        persisted (stopping never waits for the disk, and a database that cannot be written does not keep the
        robot moving); a release is persisted before it is published."""
        now = time.time()
        with self._mutex:
            with self._estop_lock:
                cur = self.estop
                fresh = engaged and cur.engaged and not self._estop_recorded  # stop_now() took it just now
                changed = fresh or engaged != cur.engaged
                new = cur if fresh or not changed else EStopState(engaged, source, reason, now)
                if changed and not engaged:
                    new.reason = reason or "released"
                if engaged and changed and not fresh:  # stop first (an engage from the bus, or without stop_now)
                    self.estop, self._estop_recorded = new, False
                    self._publish_estop_locked()
            if engaged and changed:
                self._status_changed()
            dropped = []
            if engaged and changed:
                for g in self.goals.values():  # as the executive does with its queued missions
                    if not g.handed_over and not g.state.finished:
                        g.state, g.cause, g.updated = GoalState.CANCELED, "estop", now
                        g.reason = f"e-stop engaged before the hand-over ({source})"
                        dropped.append(g)
            if req is not None:
                req.outcome = ("engaged" if engaged else "released") + ("" if changed else " (already)")
            self._write(dropped, req, new if changed else None)
            with self._estop_lock:
                self.estop, self._estop_recorded = new, True
                if changed and not engaged:
                    self._publish_estop_locked()
            self._status_changed()
        if changed:
            self.n["estop_engaged" if engaged else "estop_released"] += 1
            self.log.warning("e-stop %s by %s%s", "ENGAGED" if engaged else "released", source,
                             f": {reason}" if reason else "")
            self.events.publish("estop", convert.estop_view(new))
            for g in dropped:
                self._goal_event(g)
        return new

    def publish_estop(self) -> None:
        """The latched state on robot/safety/estop (every estop_period, and at once on a change)."""
        with self._estop_lock:
            self._publish_estop_locked()

    def _publish_estop_locked(self) -> None:
        # under _estop_lock: the periodic republication never sends a state older than one already sent
        e = self.estop
        if not self.bus.closed:
            src = f"gateway ({e.source})" if e.source else "gateway"
            self.estop_pub.put(convert.estop_msg(EStopState(e.engaged, src, e.reason, e.since), self.header("")))

    def on_estop(self, msg: drive.EStop) -> None:
        if msg.source.startswith("gateway"):
            return  # our own
        if msg.engaged:
            if not self.estop.engaged:
                self.set_estop(True, msg.source or "bus", msg.reason or "engaged on the bus", None)
        elif self.estop.engaged:
            self.n["estop_foreign_release_ignored"] += 1
            self.log.warning("release by %s on the bus ignored: the e-stop is latched, release it with "
                             "DELETE /api/v1/estop", msg.source or "?")
            self.publish_estop()  # re-engage at once, not at the next period

    # ---- bus inputs ------------------------------------------------------------------------------
    def on_mission_status(self, msg: mission.MissionStatus) -> None:
        with self._inputs:
            self._status, self._status_seen = msg, time.monotonic()
            self._status_changed()
        if msg.queue_revision != self.mirror_revision or self._need_sync or self._has_pending():
            self._wake.set()

    def on_pose(self, msg: slam.VslamPose) -> None:
        p = msg.pose2d_map_base
        if not all(map(math.isfinite, (p.x, p.y, p.theta))):
            self.n["bad_inputs"] += 1
            return
        trusted = msg.state in (slam.TRACKING_STATE_OK, slam.TRACKING_STATE_RELOCALIZED)
        with self._inputs:
            self._pose = ((p.x, p.y, p.theta), time.monotonic(), trusted)
            self._status_changed()

    def on_tracking(self, msg: slam.TrackingState) -> None:
        with self._inputs:
            self._tracking = (msg, time.monotonic())
            self._status_changed()

    def on_grid(self, msg: map_pb.OccupancyGrid) -> None:
        try:
            with self._grid_lock:
                ok = self.grid.apply(msg)
        except (codec.DecodeError, ValueError) as e:
            self.n["bad_inputs"] += 1
            self.log.warning("grid message dropped: %s", e)
            return
        if not ok:
            self.n["grid_gaps"] += 1
            self._grid_gap = True
            self._wake.set()

    def on_health(self, msg: system.HealthStatus) -> None:
        name = msg.service
        if not name:
            return
        h = ServiceHealth(name, convert.health_state(msg.state), msg.reason, time.monotonic(), dict(msg.counters))
        with self._inputs:
            old = self.health_by_service.get(name)
            self.health_by_service[name] = h
            self._status_changed()
        if old is None or (old.state, old.reason) != (h.state, h.reason):
            self.events.publish("health", {"service": name, "state": h.state, "reason": h.reason})

    def on_liveliness(self, key: str, alive: bool) -> None:
        name = key.rsplit("/", 1)[-1]
        with self._inputs:
            was = self._alive.get(name)
            self._alive[name] = alive
            self._status_changed()
        if was is not None and was != alive:
            self.events.publish("health", {"service": name, "state": "ok" if alive else "gone",
                                           "reason": "" if alive else "its liveliness token went away"})
        if name == "executive" and alive:
            self._wake.set()

    def _has_pending(self) -> bool:
        with self._mutex:
            return any(not g.handed_over and not g.state.finished for g in self.goals.values())

    # ---- the mirror and the hand-over (worker thread) --------------------------------------------------
    def _sync_loop(self) -> None:
        s: GatewaySettings = self.settings  # type: ignore[assignment]
        while self._running:
            self._wake.wait(s.sync_period)
            self._wake.clear()
            if not self._running:
                break
            try:
                if self._grid_gap:
                    self._grid_snapshot()
                if self.executive_reachable:
                    self.sync_once()
            except StoreError:
                pass  # counted and reported in health by _write
            except Exception:
                self.n["sync_errors"] += 1
                self.log.exception("mirror sync failed")

    def _grid_snapshot(self) -> None:
        self._grid_gap = False
        try:
            snap = self.bus.query("robot/map/grid/snapshot", common.SnapshotRequest(map_id=self.grid.map_id),
                                  map_pb.OccupancyGrid, timeout=2.0)
            with self._grid_lock:
                self.grid.apply(snap)
        except (QueryError, codec.DecodeError, ValueError) as e:
            self.log.info("grid snapshot failed: %s (the next snapshot will tell)", e)

    def sync_once(self) -> None:
        """Hand over waiting goals, then mirror the executive's queue if its revision moved."""
        with self._cmd_lock:
            self._hand_over()
            with self._inputs:
                st = self._status
            if not self._need_sync and st is not None and st.queue_revision == self.mirror_revision:
                return
            try:
                q = self.bus.query("robot/mission/queue", mission.MissionQueueRequest(include_finished=True),
                                   mission.MissionQueue, timeout=self.settings.command_timeout)
            except QueryError as e:
                self.n["sync_errors"] += 1
                self.log.info("queue query failed: %s", e)
                return
            self._apply_queue(q)

    def _apply_queue(self, q: mission.MissionQueue) -> None:
        now = time.time()
        changed: list[GoalRecord] = []
        seen = set()
        with self._mutex:
            for r in q.missions:
                seen.add(r.id)
                g = self.goals.get(r.id)
                if g is None:
                    g = convert.goal_from_record(r, now)
                    self.goals[g.id] = g
                    changed.append(g)
                elif apply_mirror(g, convert.mirrored(r), now):
                    changed.append(g)
            lost = [g for g in self.goals.values() if g.handed_over and not g.state.finished and g.id not in seen]
        for g in lost:  # not in the queue (nor its bounded history): ask about it alone
            try:
                rep = self.bus.query("robot/mission/state", mission.MissionStateRequest(id=g.id),
                                     mission.MissionStateReply, timeout=self.settings.command_timeout)
            except QueryError:
                continue
            with self._mutex:
                if rep.found:
                    if apply_mirror(g, convert.mirrored(rep.mission), now):
                        changed.append(g)
                elif rep.error == mission.COMMAND_UNKNOWN_ID:
                    g.state, g.cause, g.updated = GoalState.FAILED, "unknown", now
                    g.reason = "the executive does not know this goal (its state was lost)"
                    changed.append(g)
        if changed:
            self._write(changed)
        self.mirror_revision = q.revision
        self._need_sync = False
        self.n["syncs"] += 1
        for g in changed:
            self._goal_event(g)

    def _hand_over(self) -> None:
        with self._mutex:
            waiting = [g for g in self.goals.values() if not g.handed_over and not g.state.finished]
        for g in waiting:
            try:
                rep = self._command(convert.submit_command(g))
            except QueryError as e:
                self.log.info("hand-over of %s failed: %s (retried)", g.id, e)
                return
            now = time.time()
            with self._mutex:
                if rep.accepted:
                    apply_mirror(g, convert.mirrored(rep.mission), now)
                    self.n["handed_over"] += 1
                    self.log.info("goal %s handed over to the executive: %s", g.id, g.state.value)
                else:
                    err = convert.refusal(rep.error)
                    if err is Refusal.BUSY:
                        return  # the queue is full: later
                    g.state, g.cause, g.updated = GoalState.FAILED, err.value, now
                    g.handed_over = True
                    g.reason = f"refused by the executive at the hand-over: {rep.reason}"
                    self.log.warning("goal %s: %s", g.id, g.reason)
                self._write([g])
            self._goal_event(g)
            self._need_sync = True

    # ---- REST: status, map, health ---------------------------------------------------------------
    def status_view(self) -> dict:
        s: GatewaySettings = self.settings  # type: ignore[assignment]
        now = time.monotonic()
        with self._inputs:
            st, pose, tr, est = self._status, self._pose, self._tracking, self.estop
            health = dict(self.health_by_service)
            alive = dict(self._alive)
        out: dict = {"time": convert.iso(time.time()), "pose": None, "tracking": None, "path": []}
        if pose is not None and pose[2]:
            (x, y, th), t, _ = pose
            out["pose"] = {"x": x, "y": y, "theta": th, "frame": "map", "source": "vslam", "age": round(now - t, 3)}
        elif st is not None and st.HasField("pose_map_base"):
            p = st.pose_map_base
            out["pose"] = {"x": p.x, "y": p.y, "theta": p.theta, "frame": "map", "source": "executive",
                           "age": round(now - self._status_seen, 3)}
        if tr is not None:
            m, t = tr
            out["tracking"] = {"state": convert.TRACKING_NAMES.get(m.state, "not_initialized"),
                               "associated_map_points": m.associated_map_points, "map_points": m.map_points,
                               "keyframes": m.keyframes, "frames_lost": m.frames_lost, "age": round(now - t, 3)}
        reachable = self.executive_reachable
        if st is not None:
            out["path"] = [{"x": ps.pose.x, "y": ps.pose.y, "theta": ps.pose.theta} for ps in st.path.states]
            out["mission"] = {"executive_reachable": reachable, "active_id": st.active_id, "phase": st.phase,
                              "reason": st.reason, "queue_revision": st.queue_revision}
        else:
            out["mission"] = {"executive_reachable": False, "active_id": "", "phase": "unknown",
                              "reason": "no status from the executive yet", "queue_revision": 0}
        out["estop"] = convert.estop_view(est)
        services = {}
        for name, h in sorted(health.items()):
            age = now - h.seen
            gone = alive.get(name) is False or age > s.health_stale
            services[name] = {"state": "gone" if gone else h.state,
                              "reason": (h.reason if not gone else f"no health for {age:.1f} s"), "age": round(age, 3)}
        out["services"] = services
        return out

    def _status_event(self) -> None:
        if self.events.streams:
            self.events.publish("status", self.status_view())

    def map_info(self) -> dict | None:
        with self._grid_lock:
            g = self.grid
            if not g.layers:
                return None
            h, w = g.shape
            return {"map_id": g.map_id, "version": g.version, "frame": "map", "resolution": g.resolution,
                    "origin_x": g.origin[0], "origin_y": g.origin[1], "width": w, "height": h,
                    "layers": sorted(g.layers)}

    def map_png(self, layers: tuple[str, ...], scale: int, path: bool, robot: bool) -> bytes | None:
        from gateway.mapimage import render_png

        with self._grid_lock:
            g = self.grid
            if not g.layers:
                return None
            snapshot = {k: v.copy() for k, v in g.layers.items() if k in ("occupancy", "thick", "cost")}
            origin, res, thick_at = g.origin, g.resolution, g.thick_occupied_at
        with self._inputs:
            st, pose = self._status, self._pose
        pts = [(p.pose.x, p.pose.y) for p in st.path.states] if (path and st is not None) else []
        rob = None
        if robot:
            if pose is not None:
                rob = pose[0]
            elif st is not None and st.HasField("pose_map_base"):
                rob = (st.pose_map_base.x, st.pose_map_base.y, st.pose_map_base.theta)
        return render_png(snapshot, origin, res, thick_at, layers, scale, pts, rob, self.robot.footprint.radius)

    def healthz(self) -> dict:
        state, reason = self.health
        return {"status": "ok" if state == State.SERVICE_OK else "degraded", "reason": reason,
                "executive_reachable": self.executive_reachable, "database": str(self.settings.db_path)}

    def count_request(self, status: int) -> None:
        self.n["requests"] += 1
        if status >= 500:
            self.n["server_errors"] += 1

    def refused_request(self, req: Request) -> None:
        """Log a request refused before any handler ran (auth, validation, size)."""
        if req.status in (401, 403):
            self.n["auth_failures"] += 1
        else:
            self.n["bad_requests"] += 1
        try:
            self._write(request=req)
        except StoreError:
            pass
