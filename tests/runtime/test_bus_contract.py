"""The same small node on the in-process bus and on Zenoh (separate processes), same assertions."""

from __future__ import annotations

import threading
import time

import pytest

from runtime.bus import Hub, InProcBus, QueryError, Role
from runtime.clock import ManualClock
from runtime.msgs import common, map, slam, system
from support.demo_node import DemoNode, DemoSettings
from support.wait import wait_for


class Observer:
    def __init__(self, bus):
        self.lock = threading.Lock()
        self.versions: list[int] = []
        self.health: list[system.HealthStatus] = []
        bus.subscribe("robot/map/grid", map.OccupancyGrid, self._on_grid)  # a reliable key
        bus.subscribe("robot/health/status/mapper", system.HealthStatus, self._on_health)

    def _on_grid(self, m):
        with self.lock:
            self.versions.append(m.version.version)

    def _on_health(self, m):
        with self.lock:
            self.health.append(m)

    def last_health(self):
        with self.lock:
            return self.health[-1] if self.health else None


def exercise(vslam_bus, observer_bus, settle: float) -> None:
    """The contract every bus implementation must meet, driven through a real node."""
    obs = Observer(observer_bus)
    points = vslam_bus.publisher("robot/vslam/map_points", slam.MapPoints)
    pub = vslam_bus.publisher("robot/vslam/tracking", slam.TrackingState)
    time.sleep(settle)  # subscriptions propagate (Zenoh only)
    assert "robot/health/mapper" in observer_bus.alive("robot/health/*")

    # reliable keys end to end: nothing lost, order kept
    for i in range(50):
        m = slam.MapPoints()
        m.version.map_id, m.version.version = "m1", i + 1
        points.put(m)
    wait_for(lambda: len(obs.versions) >= 50, what="50 grid messages")
    assert obs.versions == list(range(1, 51))

    # query / reply, and an error reply that names the failure
    rep = observer_bus.query("robot/map/grid/snapshot", common.SnapshotRequest(map_id="m1"), map.OccupancyGrid)
    assert (rep.version.map_id, rep.version.version, rep.version.full_snapshot) == ("m1", 50, True)
    with pytest.raises(QueryError, match="no such map"):
        observer_bus.query("robot/map/grid/snapshot", common.SnapshotRequest(map_id="boom"), map.OccupancyGrid)

    # an undecodable payload is counted and dropped; the node keeps working
    points.put_bytes(b"\xff\xff\xff\x07garbage")
    m = slam.MapPoints()
    m.version.version = 99
    points.put(m)
    wait_for(lambda: obs.versions[-1:] == [99], what="the message after the garbage")
    pub.put(slam.TrackingState(state=slam.TRACKING_STATE_LOST, associated_map_points=99))

    # health follows the node's state, with its counters
    wait_for(lambda: (h := obs.last_health()) is not None and h.state == system.SERVICE_DEGRADED, what="degraded")
    h = obs.last_health()
    assert h.reason == "tracking lost"
    wait_for(lambda: obs.last_health().counters.get("decode_error:robot/vslam/map_points") == 1,
             what="decode counter")
    assert obs.last_health().counters["map_point_messages"] == 51


def test_contract_on_inproc_bus():
    hub = Hub()
    node = DemoNode(InProcBus("mapper", hub), DemoSettings(health_period=0.2), ManualClock(5.0))
    node.start()
    vslam, observer = InProcBus("vslam", hub), InProcBus("observer", hub, Role.EVALUATOR)
    try:
        exercise(vslam, observer, settle=0.0)
    finally:
        for b in (vslam, observer):
            b.close()
        node.stop()


@pytest.mark.integration
def test_contract_on_zenoh_between_processes(stack):
    proc = stack.start("mapper", ["tests/support/demo_node.py"], {"ROBOT_HEALTH_PERIOD": "0.2",
                                                                  "PYTHONPATH": "tests"})
    exercise(stack.bus("vslam", Role.SERVICE), stack.bus("observer"), settle=0.5)
    took = proc.stop()
    assert proc.popen.returncode == 0, proc.output()
    assert took < 2.0
    out = proc.output()
    assert out.count("dropping undecodable payload on robot/vslam/map_points") == 1, out
