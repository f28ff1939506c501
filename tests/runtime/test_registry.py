"""Key registry: the bus refuses unregistered keys, wrong types, foreign publishers, sim/**."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from runtime import keys, msgs
from runtime.bus import Hub, InProcBus, RegistryError, Role

SERVICES = Path(__file__).resolve().parents[2] / "services"


@pytest.fixture
def hub():
    return Hub()


def test_registry_is_consistent():
    patterns = [s.pattern for s in keys.REGISTRY]
    assert len(patterns) == len(set(patterns))
    for s in keys.REGISTRY:
        if s.kind is keys.Kind.QUERYABLE:
            assert s.reply_type is not None, s.pattern
        if s.kind is keys.Kind.TOPIC:
            assert s.msg_type is not None and "header" in s.msg_type.DESCRIPTOR.fields_by_name or \
                s.msg_type is msgs.system.Clock, s.pattern
    # every key docs/interfaces.md names is registered
    for k in ["hw/camera/raw", "robot/camera/rgbd", "robot/camera/info", "robot/vslam/pose", "robot/vslam/tracking",
              "robot/vslam/map_points", "robot/map/grid", "robot/map/frontiers", "robot/map/frontier_blacklist",
              "robot/planner/plan", "robot/planner/route", "robot/planner/tsp", "robot/drive/cmd_vel",
              "robot/drive/odom", "robot/drive/ir", "robot/drive/imu", "robot/safety/estop",
              "robot/vision/detections", "robot/mission/command", "robot/mission/status", "robot/health/vslam",
              "robot/health/status/vslam", "robot/clock"]:
        keys.lookup(k)


def test_unregistered_key_is_refused(hub):
    bus = InProcBus("vslam", hub)
    with pytest.raises(RegistryError, match="not registered"):
        bus.publisher("robot/vslam/secret", msgs.slam.TrackingState)
    with pytest.raises(RegistryError, match="not registered"):
        bus.subscribe("robot/nothing", msgs.slam.TrackingState, lambda m: None)
    bus.close()


def test_wrong_type_is_refused(hub):
    bus = InProcBus("vslam", hub)
    with pytest.raises(RegistryError, match="carries robot.slam.v1.TrackingState"):
        bus.publisher("robot/vslam/tracking", msgs.drive.Odometry)
    with pytest.raises(RegistryError, match="carries"):
        bus.subscribe("robot/drive/odom", msgs.slam.TrackingState, lambda m: None)
    pub = bus.publisher("robot/vslam/tracking", msgs.slam.TrackingState)
    with pytest.raises(TypeError):
        pub.put(msgs.drive.Odometry())
    bus.close()


def test_only_the_registered_publisher_may_publish(hub):
    bus = InProcBus("planner", hub)
    with pytest.raises(RegistryError, match="its publisher is vslam"):
        bus.publisher("robot/vslam/tracking", msgs.slam.TrackingState)
    with pytest.raises(RegistryError, match="its publisher is executive"):
        bus.queryable("robot/mission/command", msgs.mission.MissionCommand, msgs.mission.MissionCommandReply,
                      lambda r: msgs.mission.MissionCommandReply())
    # per-service keys: a service publishes its own health only
    bus.publisher("robot/health/status/planner", msgs.system.HealthStatus)
    with pytest.raises(RegistryError):
        bus.publisher("robot/health/status/vslam", msgs.system.HealthStatus)
    bus.close()


def test_operator_keys_are_open_to_tools_only(hub):
    svc = InProcBus("vslam", hub)
    with pytest.raises(RegistryError):
        svc.publisher("robot/safety/estop", msgs.drive.EStop)
    tool = InProcBus("robotctl", hub, Role.TOOL)
    tool.publisher("robot/safety/estop", msgs.drive.EStop)
    tool.publisher("robot/drive/cmd_vel", msgs.drive.VelocityCommand)
    with pytest.raises(RegistryError):
        tool.publisher("robot/vslam/pose", msgs.slam.VslamPose)
    svc.close()
    tool.close()


def test_services_may_not_subscribe_to_sim(hub):
    svc = InProcBus("vslam", hub)
    with pytest.raises(RegistryError, match="evaluation only"):
        svc.subscribe("sim/truth/pose", msgs.sim.TruePose, lambda m: None)
    with pytest.raises(RegistryError):
        svc.subscribe_raw("**", lambda *a: None)
    ev = InProcBus("scenario", hub, Role.EVALUATOR)
    ev.subscribe("sim/truth/pose", msgs.sim.TruePose, lambda m: None)
    tool = InProcBus("robotctl", hub, Role.TOOL)
    with pytest.raises(RegistryError):
        tool.subscribe_raw("sim/**", lambda *a: None)
    for b in (svc, ev, tool):
        b.close()


def test_query_checks_request_and_reply_types(hub):
    bus = InProcBus("executive", hub)
    with pytest.raises(RegistryError, match="replies robot.planning.v1.PlanReply"):
        bus.query("robot/planner/plan", msgs.planning.PlanRequest(), msgs.planning.RouteReply)
    with pytest.raises(RegistryError, match="carries"):
        bus.query("robot/planner/plan", msgs.planning.RouteRequest(), msgs.planning.PlanReply)
    bus.close()


# ---- static check over the source of every service ----------------------------------------

BUS_CALLS = {"publisher", "subscribe", "queryable", "query"}


def _bus_calls(tree: ast.AST):
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr in BUS_CALLS:
            if node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str):
                yield node, node.func.attr, node.args[0].value


def _type_name(node: ast.AST) -> str | None:
    if isinstance(node, ast.Attribute):
        return node.attr
    if isinstance(node, ast.Name):
        return node.id
    return None


def test_service_code_uses_only_registered_keys_and_types():
    problems, checked = [], 0
    for path in sorted(SERVICES.rglob("*.py")):
        tree = ast.parse(path.read_text(), str(path))
        for node, verb, key in _bus_calls(tree):
            if "/" not in key:
                continue
            checked += 1
            where = f"{path.relative_to(SERVICES)}:{node.lineno}"
            try:
                spec, _ = keys.lookup(key)
            except keys.RegistryError:
                problems.append(f"{where}: {verb}({key!r}) is not registered")
                continue
            if verb == "subscribe" and key.startswith("sim/"):
                problems.append(f"{where}: a service subscribes to {key!r}")
            if len(node.args) > 1 and spec.msg_type is not None:
                tname = _type_name(node.args[1])
                if tname and tname != spec.msg_type.DESCRIPTOR.name:
                    problems.append(f"{where}: {key!r} carries {spec.msg_type.DESCRIPTOR.name}, code uses {tname}")
    assert not problems, "\n".join(problems)
    assert checked >= 1, "the scan found no bus calls: is it looking in the right place?"


def test_static_scan_catches_a_bad_key(tmp_path):
    bad = "bus.subscribe('robot/made/up', msgs.slam.TrackingState, cb)\nbus.publisher('robot/vslam/pose', X.Odometry)\n"
    found = list(_bus_calls(ast.parse(bad)))
    assert [k for _, _, k in found] == ["robot/made/up", "robot/vslam/pose"]
    with pytest.raises(keys.RegistryError):
        keys.lookup("robot/made/up")
    assert _type_name(found[1][0].args[1]) != keys.lookup("robot/vslam/pose")[0].msg_type.DESCRIPTOR.name
