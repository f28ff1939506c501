"""Executive node: the mission queue on the bus.

In: robot/mission/command (queryable: submit, cancel), robot/mission/queue and robot/mission/state
(queryables: the whole queue, one mission), robot/safety/estop. Out: robot/mission/status (on change
and every `status_period`). The queue is persisted in `state_dir` after every change; a restarted
executive fails the mission that was active and cancels the queued ones (it never drives on by
itself) and says so in its status.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

from pydantic import Field

from executive import convert
from executive.missions import (
    CommandError,
    MissionQueue,
    QueueLimits,
    Rejected,
)
from executive.store import StateStore
from runtime.bus import Qos
from runtime.msgs import drive, mission, system
from runtime.node import Node
from runtime.settings import ServiceSettings

State = system.ServiceState


def default_state_dir() -> Path:
    base = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(base) / "robotstack" / "executive"


class ExecutiveSettings(ServiceSettings):
    service: str = "executive"
    state_dir: Path = Field(default_factory=default_state_dir,
                            description="where the mission queue is kept across restarts (missions.json)")
    persist: bool = Field(True, description="keep the queue in state_dir (off: in memory only, e.g. scenario runs)")
    status_period: float = Field(0.5, gt=0, description="robot/mission/status at least this often [s]")
    status_history: int = Field(5, ge=0, description="finished missions also listed in the status")
    max_queued: int = Field(100, ge=1, description="queued missions beyond this are refused (BUSY)")
    history: int = Field(200, ge=0, description="finished missions kept in the queue's history")
    min_map_points: int = Field(60, ge=0, description="default feature threshold lambda of a goal (0: off)")


class ExecutiveNode(Node):
    name = "executive"

    def setup(self) -> None:
        s: ExecutiveSettings = self.settings  # type: ignore[assignment]
        self.limits = QueueLimits(max_queued=s.max_queued, history=s.history)
        self.n = {k: 0 for k in ("commands", "accepted", "rejected", "state_writes", "state_write_errors")}
        self.store = StateStore(s.state_dir) if s.persist else None
        self.reason = "idle"
        self.queue = MissionQueue(self.limits)
        if self.store is not None:
            loaded, problem = self.store.load(self.limits)
            if problem:
                self.log.error("%s", problem)
                self.set_health(State.SERVICE_DEGRADED, problem)
            if loaded is not None:
                self.queue = loaded
                ended = self.queue.recover(self.clock.now())
                if ended:
                    self.reason = "restarted: " + "; ".join(f"mission {m.id} {m.state.value}" for m in ended)
                    self.log.warning("%s", self.reason)
        self.pub_status = self.bus.publisher("robot/mission/status", mission.MissionStatus)
        self.bus.subscribe("robot/safety/estop", drive.EStop, self.on_estop, qos=Qos.RELIABLE)
        self.bus.queryable("robot/mission/command", mission.MissionCommand, mission.MissionCommandReply,
                           self.on_command)
        self.bus.queryable("robot/mission/queue", mission.MissionQueueRequest, mission.MissionQueue, self.on_queue)
        self.bus.queryable("robot/mission/state", mission.MissionStateRequest, mission.MissionStateReply,
                           self.on_state)
        self._save()
        self.every(s.status_period, self.publish_status)
        self.publish_status()

    def counters(self) -> dict[str, int]:
        return dict(self.n)

    # ---- commands ---------------------------------------------------------------------------------
    def on_command(self, cmd: mission.MissionCommand) -> mission.MissionCommandReply:
        self.n["commands"] += 1
        now = self.clock.now()
        reply = mission.MissionCommandReply(header=self.header(""), id=cmd.id)
        try:
            if cmd.action == mission.COMMAND_SUBMIT:
                m, created = self.queue.submit(cmd.id, convert.spec_from_command(cmd), now)
                reply.reason = "accepted" if created else "already accepted (same id and goal)"
                if created:
                    self.log.info("mission %s accepted: goal (%.2f, %.2f%s) in map, place %d in the queue", m.id,
                                  m.spec.x, m.spec.y, f", {m.spec.theta:.2f}" if m.spec.has_theta else "",
                                  self.queue.queue_position(m))
            elif cmd.action == mission.COMMAND_CANCEL:
                was_active = self.queue.active is not None and self.queue.active.id == cmd.id
                m = self.queue.cancel(cmd.id, now)
                if was_active:
                    self.on_active_ended(m)
                reply.reason = m.reason
                self.log.info("mission %s canceled%s", m.id, " (it was active)" if was_active else "")
            else:
                raise Rejected(CommandError.INVALID, f"unknown action {cmd.action} (COMMAND_SUBMIT, COMMAND_CANCEL)")
        except Rejected as e:
            self.n["rejected"] += 1
            self.log.info("command %s on %r refused: %s", mission.CommandAction.Name(cmd.action), cmd.id, e.reason)
            reply.accepted, reply.error, reply.reason = False, convert.ERROR_TO_PB[e.error], e.reason
            known = self.queue.get(cmd.id) if cmd.id else None
            if known is not None:
                reply.state = convert.STATE_TO_PB[known.state]
                reply.mission.CopyFrom(self._record(known))
            return reply
        self.n["accepted"] += 1
        reply.id, reply.accepted, reply.error = m.id, True, mission.COMMAND_OK
        reply.state = convert.STATE_TO_PB[m.state]
        self._changed()
        reply.mission.CopyFrom(self._record(m))
        return reply

    def on_queue(self, req: mission.MissionQueueRequest) -> mission.MissionQueue:
        active = self.queue.active
        out = mission.MissionQueue(header=self.header(""), active_id=active.id if active else "",
                                   revision=self.queue.revision, estop_engaged=self.queue.estop_engaged)
        for m in self.queue.missions(include_finished=req.include_finished):
            out.missions.append(self._record(m))
        return out

    def on_state(self, req: mission.MissionStateRequest) -> mission.MissionStateReply:
        out = mission.MissionStateReply(header=self.header(""), id=req.id, revision=self.queue.revision)
        m = self.queue.get(req.id) if req.id else None
        if not req.id:
            out.error, out.reason = mission.COMMAND_INVALID, "id is empty"
        elif m is None:
            out.error, out.reason = mission.COMMAND_UNKNOWN_ID, f"no mission {req.id!r}"
        else:
            out.found, out.error, out.reason = True, mission.COMMAND_OK, m.reason
            out.mission.CopyFrom(self._record(m))
        return out

    def on_estop(self, msg: drive.EStop) -> None:
        engaged = bool(msg.engaged)
        if engaged == self.queue.estop_engaged:
            return
        why = f"e-stop engaged by {msg.source or '?'}" + (f": {msg.reason}" if msg.reason else "")
        active = self.queue.active
        ended = self.queue.estop(engaged, self.clock.now(), why)
        if active is not None and active in ended:
            self.on_active_ended(active)
        self.reason = why if engaged else "e-stop released; idle until a new mission is submitted"
        self.log.log(logging.WARNING if engaged else logging.INFO, "%s", self.reason)
        self._changed()

    def on_active_ended(self, m) -> None:
        """The active mission ended from outside (cancel, e-stop): stop what drives it."""

    # ---- status and persistence -------------------------------------------------------------------
    def _record(self, m) -> mission.MissionRecord:
        return convert.record(m, self.queue, self.settings.min_map_points)

    def status(self) -> mission.MissionStatus:
        q = self.queue
        active = q.active
        st = mission.MissionStatus(header=self.header("map"), active_id=active.id if active else "",
                                   phase=active.phase if active else "idle", estop_engaged=q.estop_engaged,
                                   queue_revision=q.revision, reason=active.reason if active else self.reason)
        shown = q.missions(include_finished=False)
        done = q.finished()
        k = self.settings.status_history
        for m in shown + (done[-k:] if k else []):
            st.missions.append(self._record(m))
        return st

    def publish_status(self) -> None:
        self.pub_status.put(self.status())

    def _changed(self) -> None:
        self._save()
        self.publish_status()

    def _save(self) -> None:
        if self.store is None:
            return
        try:
            self.store.save(self.queue)
            self.n["state_writes"] += 1
            if self.health[0] != State.SERVICE_OK and self.health[1].startswith("cannot write"):
                self.set_health(State.SERVICE_OK)
        except OSError as e:
            self.n["state_write_errors"] += 1
            self.set_health(State.SERVICE_DEGRADED, f"cannot write {self.store.path}: {e}")
