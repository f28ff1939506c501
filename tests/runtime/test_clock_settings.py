"""Clocks, settings sources and the in-process bus's edge cases."""

from __future__ import annotations

import threading
import time

import pytest

from runtime.bus import Hub, InProcBus, QueryError, QueryTimeout, Role
from runtime.clock import BusClock, ManualClock, from_timestamp, to_timestamp
from runtime.msgs import common, map, system
from runtime.robot import RobotDescriptionError, load_robot
from runtime.settings import ServiceSettings, SettingsError, load_settings


def test_timestamp_round_trip():
    for t in (0.0, 1.5, 1234567.000000001, 1e9 + 0.999999999):
        assert from_timestamp(to_timestamp(t)) == pytest.approx(t, abs=2e-9)


def test_manual_clock_sleep_wakes_when_advanced():
    c = ManualClock(10.0)
    woke = threading.Event()
    threading.Thread(target=lambda: (c.sleep(1.0, timeout=5), woke.set()), daemon=True).start()
    time.sleep(0.05)
    assert not woke.is_set()
    c.advance(0.5)
    time.sleep(0.05)
    assert not woke.is_set()
    c.advance(0.6)
    assert woke.wait(2)
    c.set(5.0)  # never goes back
    assert c.now() == pytest.approx(11.1)


def test_bus_clock_follows_robot_clock():
    hub = Hub()
    sim, svc = InProcBus("replay", hub), InProcBus("vslam", hub)
    clock = BusClock(svc)
    pub = sim.publisher("robot/clock", system.Clock)
    m = system.Clock(rate=1.0)
    to_timestamp(42.25, m.time)
    pub.put(m)
    assert clock.received.wait(2)
    assert clock.now() == pytest.approx(42.25)
    sim.close()
    svc.close()


def test_query_without_replier_and_self_query():
    hub = Hub()
    bus = InProcBus("mapper", hub)
    with pytest.raises(QueryError, match="no queryable"):
        bus.query("robot/map/grid/snapshot", common.SnapshotRequest(), map.OccupancyGrid, timeout=0.2)
    slow = threading.Event()

    def handler(req):
        slow.wait(2)
        return map.OccupancyGrid()

    bus.queryable("robot/map/grid/snapshot", common.SnapshotRequest, map.OccupancyGrid, handler)
    other = InProcBus("executive", hub)
    with pytest.raises(QueryTimeout):
        other.query("robot/map/grid/snapshot", common.SnapshotRequest(), map.OccupancyGrid, timeout=0.2)
    slow.set()
    errors = []

    def from_callback():
        try:
            bus.query("robot/map/grid/snapshot", common.SnapshotRequest(), map.OccupancyGrid, timeout=0.5)
        except QueryError as e:
            errors.append(str(e))

    bus.call_later(0.0, from_callback)
    time.sleep(0.3)
    assert errors and "own queryable" in errors[0]
    bus.close()
    other.close()


def test_latest_wins_counts_drops_and_reliable_keeps_all():
    hub = Hub()
    pub_bus = InProcBus("vslam", hub)
    sub_bus = InProcBus("observer", hub, Role.EVALUATOR)
    gate = threading.Event()
    latest, queued = [], []

    def slow_latest(m):
        gate.wait(2)
        latest.append(m.associated_map_points)

    from runtime.keys import Qos
    from runtime.msgs import slam

    sub_bus.subscribe("robot/vslam/tracking", slam.TrackingState, slow_latest)  # registry: latest
    sub2 = InProcBus("planner", hub)
    sub2.subscribe("robot/vslam/tracking", slam.TrackingState, lambda m: queued.append(m.associated_map_points),
                   qos=Qos.RELIABLE)
    pub = pub_bus.publisher("robot/vslam/tracking", slam.TrackingState)
    for i in range(1, 21):
        pub.put(slam.TrackingState(associated_map_points=i))
    time.sleep(0.1)
    gate.set()
    time.sleep(0.3)
    assert queued == list(range(1, 21))
    assert latest[-1] == 20 and len(latest) < 20
    assert sub_bus.stats()["dropped:robot/vslam/tracking"] == 20 - len(latest)
    for b in (pub_bus, sub_bus, sub2):
        b.close()


class _S(ServiceSettings):
    service: str = "planner"
    budget: float = 1.0


def test_settings_from_yaml_section_and_env(tmp_path, monkeypatch):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("seed: 7\nplanner:\n  budget: 2.5\nmapper:\n  budget: 9\n")
    monkeypatch.setenv("ROBOT_CONFIG", str(cfg))
    s = load_settings(_S)
    assert (s.seed, s.budget) == (7, 2.5)
    monkeypatch.setenv("ROBOT_BUDGET", "3.5")  # the environment wins over the file
    assert load_settings(_S).budget == 3.5
    monkeypatch.setenv("ROBOT_BUDGET", "lots")
    with pytest.raises(SettingsError, match="budget"):
        load_settings(_S)
    monkeypatch.setenv("ROBOT_CONFIG", str(tmp_path / "missing.yaml"))
    monkeypatch.delenv("ROBOT_BUDGET")
    with pytest.raises(Exception, match="does not exist"):
        load_settings(_S)


def test_robot_description_defaults_and_errors(tmp_path):
    r = load_robot()
    assert (r.drive.ticks_per_rev, r.footprint.length, r.camera.fx, r.drive.pwm_deadband_left) == (360, 0.23, 525.0, 45)
    assert len(r.ir_sensors) == 6 and {s.model for s in r.ir_sensors} == {"GP2D120", "GP2D12"}
    T = r.camera.T_base_camera()
    assert T[2, 3] == pytest.approx(0.29) and T[2, 2] < 0  # optical z looks forward and down
    bad = tmp_path / "r.yaml"
    bad.write_text("camera: {depth_min: 5.0, depth_max: 4.5}\nir_sensors: []\nwheels: 2\n")
    with pytest.raises(RobotDescriptionError) as e:
        load_robot(bad)
    assert "wheels" in str(e.value) and "depth_max" in str(e.value)
    with pytest.raises(RobotDescriptionError, match="not found"):
        load_robot(tmp_path / "nope.yaml")


def test_node_timers_follow_the_node_clock():
    """Periodic work on a manual (or simulator) clock runs only as that clock moves."""
    from runtime.node import Node
    from runtime.settings import ServiceSettings

    hub = Hub()
    clock = ManualClock(0.0)
    node = Node(InProcBus("mapper", hub), ServiceSettings(service="mapper"), clock)
    ticks = []
    node.every(0.1, lambda: ticks.append(clock.now()))
    time.sleep(0.3)
    assert ticks == []  # no robot time has passed
    for _ in range(10):
        clock.advance(0.05)
        time.sleep(0.01)
    time.sleep(0.1)
    assert len(ticks) == 5 and ticks[0] == pytest.approx(0.1)
    clock.advance(1.0)  # a jump: one late tick, not ten
    time.sleep(0.1)
    assert len(ticks) == 6
    node.bus.close()
