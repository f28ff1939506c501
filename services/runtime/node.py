"""The service node: lifecycle, health and liveliness, and the process entry point.

A service subclasses `Node`, declares its publishers and subscriptions in `setup()`, and
its `__main__` calls `run_service(MyNode, MySettings)`. The same node runs unchanged on
the Zenoh bus (the product) or the in-process bus (tests, lockstep scenarios).
"""

from __future__ import annotations

import logging
import os
import signal
import socket
import sys
import threading
import time
from typing import ClassVar

import numpy as np

from runtime import keys
from runtime.bus import Bus, Role, open_bus
from runtime.clock import BusClock, Clock, ManualClock, WallClock, to_timestamp
from runtime.log import setup_logging
from runtime.msgs import common, system
from runtime.robot import RobotDescription, RobotDescriptionError, load_robot
from runtime.settings import ServiceSettings, SettingsError, load_settings

State = system.ServiceState


class Node:
    """Base of every service. Subclasses set `name` and implement `setup()`."""

    name: ClassVar[str] = ""

    def __init__(self, bus: Bus, settings: ServiceSettings, clock: Clock | None = None,
                 rng: np.random.Generator | None = None, log: logging.Logger | None = None,
                 robot: RobotDescription | None = None):
        self.bus = bus
        self.settings = settings
        self.clock = clock or WallClock()
        self.rng = rng if rng is not None else np.random.default_rng(settings.seed)
        self.log = log or logging.getLogger(self.name or type(self).__name__)
        self.robot = robot or load_robot(settings.robot_description)
        self._state, self._reason = State.SERVICE_STARTING, ""
        self._started = time.monotonic()
        self._health_pub = None
        self._token = None
        self._seq = 0
        self._lock = threading.Lock()

    # ---- to override ------------------------------------------------------------------
    def setup(self) -> None:
        """Declare publishers, subscriptions, queryables and timers."""

    def shutdown(self) -> None:
        """Release devices and files; called once on stop."""

    def counters(self) -> dict[str, int]:
        """Service counters reported in the health status (bus counters are added)."""
        return {}

    # ---- lifecycle ----------------------------------------------------------------------
    def start(self) -> None:
        name = self.bus.service
        self._health_pub = self.bus.publisher(keys.health_status_key(name), system.HealthStatus)
        self._publish_health(with_counters=False)  # "starting", before setup() made the counters
        self.setup()
        if self._state == State.SERVICE_STARTING:
            self._state = State.SERVICE_OK
        self._token = self.bus.declare_liveliness(keys.health_key(name))
        self._publish_health()
        self.bus.timer(self.settings.health_period, self._publish_health)
        self.log.info("started (%s)", "ok" if self._state == State.SERVICE_OK else self._reason)

    def stop(self) -> None:
        self._state, self._reason = State.SERVICE_STOPPING, "shutting down"
        try:
            self.shutdown()
        except Exception:
            self.log.exception("shutdown failed")
        try:
            self._publish_health()
        except Exception:
            pass
        self.bus.close()

    def set_health(self, state: int, reason: str = "") -> None:
        """Report a state (SERVICE_OK, SERVICE_DEGRADED + reason, ...); published on change."""
        with self._lock:
            changed = (state, reason) != (self._state, self._reason)
            self._state, self._reason = state, reason
        if changed:
            lvl = logging.INFO if state == State.SERVICE_OK else logging.WARNING
            self.log.log(lvl, "health: %s%s", State.Name(state).removeprefix("SERVICE_").lower(),
                         f": {reason}" if reason else "")
            if self._health_pub is not None and not self.bus.closed:
                self._publish_health()

    def every(self, period: float, fn) -> None:
        """Run `fn` every `period` seconds of robot time (this node's clock) on the dispatcher thread.

        On the wall clock this is a bus timer; on the simulator's or a manual clock it follows that
        clock, so a paused or lockstepped simulation pauses the node's periodic work too.
        """
        if isinstance(self.clock, ManualClock):
            self.clock.schedule(period, lambda: self.bus.call_later(0.0, fn))
        else:
            self.bus.timer(period, fn)

    def monotonic(self) -> float:
        """Seconds for measuring waits and timeouts: the wall's monotonic clock on the robot; on the simulator's
        or a manual clock that clock's time (a paused or lockstepped simulation does not time out)."""
        if isinstance(self.clock, ManualClock):
            return self.clock.now()
        return time.monotonic()

    @property
    def health(self) -> tuple[int, str]:
        return self._state, self._reason

    def header(self, frame_id: str, stamp: float | None = None) -> common.Header:
        """A header stamped now (or at `stamp`) with this node's next sequence number; thread-safe."""
        with self._lock:
            self._seq += 1
            seq = self._seq
        h = common.Header(frame_id=frame_id, seq=seq)
        to_timestamp(self.clock.now() if stamp is None else stamp, h.stamp)
        return h

    def _publish_health(self, with_counters: bool = True) -> None:
        msg = system.HealthStatus(
            header=self.header(""), service=self.bus.service, state=self._state, reason=self._reason,
            pid=os.getpid(), host=socket.gethostname(), uptime=time.monotonic() - self._started, version="1",
        )
        for k, v in {**self.bus.stats(), **(self.counters() if with_counters else {})}.items():
            msg.counters[k] = int(v)
        self._health_pub.put(msg)


def run_service(node_cls: type[Node], settings_cls: type[ServiceSettings], role: Role = Role.SERVICE) -> int:
    """Process entry point: settings, logging, bus, node; stops cleanly on SIGTERM/SIGINT."""
    try:
        settings = load_settings(settings_cls)
    except SettingsError as e:
        print(f"{node_cls.name}: {e}", file=sys.stderr)
        return 2
    name = settings.service or node_cls.name
    log = setup_logging(name, settings.log_level, settings.log_format)
    try:
        robot = load_robot(settings.robot_description)
    except RobotDescriptionError as e:
        log.error("%s", e)
        return 2
    stop = threading.Event()

    def on_signal(signum, _frame) -> None:
        log.info("received %s, stopping", signal.Signals(signum).name)
        stop.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    bus = open_bus(name, settings.bus, role, log=logging.getLogger(f"{name}.bus"))
    clock: Clock = BusClock(bus) if settings.clock == "bus" else WallClock()
    node = node_cls(bus, settings, clock, np.random.default_rng(settings.seed), log, robot)
    try:
        node.start()
    except Exception:
        log.exception("start-up failed")
        node.stop()
        return 1
    while not stop.wait(0.5):
        pass
    t0 = time.monotonic()
    node.stop()
    log.info("stopped in %.2f s", time.monotonic() - t0)
    logging.shutdown()
    return 0
