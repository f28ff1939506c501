"""The lockstep bus: one FIFO in publication order, latest-wins replacement, timers on simulated time, inline
queries, and a foreign thread's publications waited for through `quiet`."""

from __future__ import annotations

import threading

import pytest

from runtime.bus import Qos, QueryError, Role
from runtime.bus.lockstep import LockstepBus, LockstepHub
from runtime.msgs import drive, mission, system


def test_callbacks_run_in_publication_order_on_the_caller_thread():
    hub = LockstepHub()
    ex, br, obs = LockstepBus("executive", hub), LockstepBus("motor_bridge", hub), LockstepBus("o", hub, Role.EVALUATOR)
    got = []
    obs.subscribe("robot/drive/cmd_vel", drive.VelocityCommand, lambda m: got.append(("cmd", m.linear,
                                                                                      threading.current_thread())),
                  qos=Qos.RELIABLE)
    obs.subscribe("robot/drive/odom", drive.Odometry, lambda m: got.append(("odom", m.linear, None)),
                  qos=Qos.RELIABLE)
    cmd = ex.publisher("robot/drive/cmd_vel", drive.VelocityCommand)
    odom = br.publisher("robot/drive/odom", drive.Odometry)
    cmd.put(drive.VelocityCommand(linear=1))
    odom.put(drive.Odometry(linear=2))
    cmd.put(drive.VelocityCommand(linear=3))
    assert got == []  # nothing runs by itself
    assert hub.drain() == 3
    assert [(k, v) for k, v, _ in got] == [("cmd", 1), ("odom", 2), ("cmd", 3)]
    assert got[0][2] is threading.current_thread()


def test_latest_wins_keeps_only_the_newest_unread_sample():
    hub = LockstepHub()
    br, obs = LockstepBus("motor_bridge", hub), LockstepBus("o", hub, Role.EVALUATOR)
    got = []
    sub = obs.subscribe("robot/drive/odom", drive.Odometry, lambda m: got.append(m.linear))  # latest, depth 1
    pub = br.publisher("robot/drive/odom", drive.Odometry)
    for v in (1, 2, 3):
        pub.put(drive.Odometry(linear=v))
    hub.drain()
    assert got == [3] and sub.dropped == 2


def test_timers_and_call_later_follow_simulated_time():
    hub = LockstepHub()
    bus = LockstepBus("executive", hub)
    ticks = []
    bus.timer(0.5, lambda: ticks.append(("t", hub.time)))
    bus.call_later(0.2, lambda: ticks.append(("once", hub.time)))
    bus.call_later(0.0, lambda: ticks.append(("now", hub.time)))
    hub.drain()
    assert ticks == [("now", 0.0)]
    for k in range(1, 13):
        hub.advance(k * 0.1)
        hub.drain()
    assert ticks == [("now", 0.0), ("once", pytest.approx(0.2)), ("t", pytest.approx(0.5)), ("t", pytest.approx(1.0))]
    with pytest.raises(ValueError):
        hub.advance(0.5)


def test_queries_are_answered_inline_and_errors_are_clear():
    hub = LockstepHub()
    ex, tool = LockstepBus("executive", hub), LockstepBus("gateway", hub, Role.TOOL)
    ex.queryable("robot/mission/state", mission.MissionStateRequest, mission.MissionStateReply,
                 lambda r: mission.MissionStateReply(id=r.id, found=True))
    assert tool.query("robot/mission/state", mission.MissionStateRequest(id="a"), mission.MissionStateReply).found
    with pytest.raises(QueryError, match="no queryable"):
        tool.query("robot/mission/queue", mission.MissionQueueRequest(), mission.MissionQueue)
    ex.queryable("robot/mission/queue", mission.MissionQueueRequest, mission.MissionQueue,
                 lambda r: 1 / 0)
    with pytest.raises(QueryError, match="ZeroDivisionError"):
        tool.query("robot/mission/queue", mission.MissionQueueRequest(), mission.MissionQueue)


def test_drain_waits_for_a_foreign_thread_through_quiet():
    hub = LockstepHub()
    br, obs = LockstepBus("motor_bridge", hub), LockstepBus("o", hub, Role.EVALUATOR)
    got = []
    obs.subscribe("robot/health/status/motor_bridge", system.HealthStatus, lambda m: got.append(m.reason),
                  qos=Qos.RELIABLE)
    pub = br.publisher("robot/health/status/motor_bridge", system.HealthStatus)
    done = threading.Event()

    def worker():
        pub.put(system.HealthStatus(reason="from a thread"))
        done.set()

    threading.Thread(target=worker).start()
    hub.drain(quiet=lambda: done.wait(5.0))
    assert got == ["from a thread"]
