"""The compose files as data (no Docker needed): every service healthy-checked, restarted, non-root, only the
router and the gateway published, and in step with deploy/stack.yaml. `make compose-test` runs them for real."""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import pytest
import yaml

from robotctl.stack import load_stack
from runtime.priority import cpu_weight

ROOT = Path(__file__).resolve().parents[2]
COMPOSE = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
SECOND = yaml.safe_load((ROOT / "deploy" / "compose.second-host.yml").read_text())
PUBLISHING = {"router", "gateway"}
HOW_TO_ADD = """
    <<: *service
    command: [python, -m, {module}]
    environment: {{<<: *env, ROBOT_SERVICE: {name}}}"""


def services(doc: dict) -> dict[str, dict]:
    return doc["services"]


def in_profile(svc: dict, profile: str) -> bool:
    return not svc.get("profiles") or profile in svc["profiles"]


def test_every_service_is_checked_restarted_and_named():
    for doc in (COMPOSE, SECOND):
        for name, s in services(doc).items():
            assert s["restart"] == "unless-stopped", name
            assert s["healthcheck"]["test"] == ["CMD", "python", "-m", "runtime.healthcheck"], name
            assert s["environment"].get("ROBOT_SERVICE"), f"{name}: ROBOT_SERVICE names it on the bus"
            cmd = s["command"]
            assert cmd[:2] == ["python", "-m"] and importlib.util.find_spec(cmd[2]) is not None, (name, cmd)
            assert "user" not in s, f"{name}: the image's non-root user, not another"
            assert s["logging"]["driver"] == "json-file" and s["logging"]["options"]["max-size"], name


def test_only_the_router_and_the_gateway_publish_ports():
    for name, s in services(COMPOSE).items():
        if name in PUBLISHING:
            assert len(s["ports"]) == 1, name
        else:
            assert "ports" not in s, f"{name} publishes {s['ports']}: only {sorted(PUBLISHING)} may"
    assert all("ports" not in s for s in services(SECOND).values())


def test_everything_but_the_router_is_a_client_that_waits_for_it():
    for name, s in services(COMPOSE).items():
        env = s["environment"]
        if name == "router":
            assert env["ROBOT_BUS__MODE"] == "router" and not s.get("depends_on")
            continue
        assert env["ROBOT_BUS__MODE"] == "client", name
        assert json.loads(env["ROBOT_BUS__CONNECT"]) == ["tcp/router:7447"], name
        assert s["depends_on"]["router"] == {"condition": "service_healthy"}, name
        for dep in s["depends_on"]:  # a dependency must exist in every profile the service runs in
            for prof in s.get("profiles") or ["sim", "robot"]:
                assert in_profile(services(COMPOSE)[dep], prof), f"{name} needs {dep}, absent in profile {prof}"


def test_sim_has_replay_and_the_robot_has_the_hardware_not_replay():
    sim = {n for n, s in services(COMPOSE).items() if in_profile(s, "sim")}
    robot = {n for n, s in services(COMPOSE).items() if in_profile(s, "robot")}
    assert "replay" in sim and "replay" not in robot
    hw = services(COMPOSE)
    assert hw["motor_bridge"]["environment"]["ROBOT_PORT"] == "/dev/arduino" and hw["motor_bridge"]["devices"]
    assert hw["motor_bridge_sim"]["environment"]["ROBOT_PORT"] == "socket://replay:5760"
    assert hw["replay"]["environment"]["ROBOT_SERIAL_TCP"].endswith(":5760")
    assert "/dev/bus/usb:/dev/bus/usb" in hw["camera_ingest"]["volumes"]


@pytest.mark.parametrize("profile", ["sim", "robot"])
def test_every_service_of_the_stack_file_is_in_compose(profile):
    """deploy/stack.yaml (`make run`) and docker-compose.yml list the same services: adding one to the stack file
    means adding it to compose too (a few lines; see the head of docker-compose.yml)."""
    in_compose = {s["environment"]["ROBOT_SERVICE"] for s in services(COMPOSE).values() if in_profile(s, profile)}
    stack = load_stack(ROOT / "deploy" / "stack.yaml")
    hardware_only = {"replay"} if profile == "robot" else set()
    missing = [s for s in stack.services if s.enabled and s.name not in in_compose and s.name not in hardware_only]
    assert not missing, "add to docker-compose.yml under services:\n" + "\n".join(
        f"  {s.name}:{HOW_TO_ADD.format(module=s.module, name=s.name)}" for s in missing)


def compose_default(value: str) -> str:
    """`${VAR:-default}` -> default (what compose gives when VAR is unset); anything else as it is."""
    m = re.fullmatch(r"\$\{\w+:-(.*)\}", value)
    return m.group(1) if m else value


def test_the_stack_files_settings_are_the_sims():
    """Each setting deploy/stack.yaml gives a service is the same in its sim container, but for host paths
    (the pty link, state folders: the containers have their own) and the clock (set for all in compose)."""
    by_name = {s["environment"]["ROBOT_SERVICE"]: s for s in services(COMPOSE).values() if in_profile(s, "sim")}
    for spec in load_stack(ROOT / "deploy" / "stack.yaml").services:
        if not spec.enabled:
            continue
        if spec.name not in by_name:
            continue  # test_every_service_of_the_stack_file_is_in_compose says how to add it
        env = {k: compose_default(str(v)) for k, v in by_name[spec.name]["environment"].items()}
        for key, value in spec.env.items():
            if value.startswith("/") or key == "ROBOT_CLOCK":
                continue
            assert env.get(key) == value, f"{spec.name}: {key} is {value!r} in stack.yaml, {env.get(key)!r} in compose"


def test_the_containers_cpu_shares_are_the_stack_files_nice():
    """cpu_shares of each container is the kernel's weight of the service's `nice` in deploy/stack.yaml, so that
    the safety path has the same priority over the heavy compute in containers as under `robotctl run`."""
    stack = load_stack(ROOT / "deploy" / "stack.yaml")
    nice = {s.name: s.nice for s in stack.services} | {"router": stack.router_nice}
    for name, s in services(COMPOSE).items():
        service = s["environment"]["ROBOT_SERVICE"]
        if service in nice:
            assert s.get("cpu_shares") == cpu_weight(nice[service]), \
                f"{name}: cpu_shares {s.get('cpu_shares')}, stack.yaml's nice {nice[service]} is {cpu_weight(nice[service])}"
    assert services(COMPOSE)["motor_bridge"]["cpu_shares"] > services(COMPOSE)["vslam"]["cpu_shares"]


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def test_the_images_wheelhouse_is_complete():
    """The wheelhouse is requirements.lock less deploy/docker/dev-only.txt, and the image's offline `pip install`
    resolves every requirement of what it installs: so no package that goes into the image may require a
    dev-only one (schemathesis' dependencies once broke `make images` this way: hypothesis-graphql needs
    hypothesis). Checked on the installed distributions' metadata, without Docker."""
    import importlib.metadata as md

    from packaging.requirements import Requirement

    lock = [line.split("==")[0] for line in (ROOT / "requirements.lock").read_text().splitlines()
            if "==" in line and not line.startswith("#")]
    dev = {_norm(line.strip()) for line in (ROOT / "deploy" / "docker" / "dev-only.txt").read_text().splitlines()
           if line.strip() and not line.startswith("#")}
    pinned = {_norm(n) for n in lock}
    assert dev <= pinned, f"dev-only.txt names packages not in requirements.lock: {sorted(dev - pinned)}"
    broken = []
    for name in lock:
        if _norm(name) in dev:
            continue
        for r in md.distribution(name).requires or []:
            req = Requirement(r)
            if req.marker is not None and not req.marker.evaluate({"extra": ""}):
                continue  # an extra, or another platform's
            if _norm(req.name) in dev:
                broken.append(f"{name} requires {req.name}")
            elif _norm(req.name) not in pinned:
                broken.append(f"{name} requires {req.name}, which requirements.lock does not pin")
    assert not broken, "the image's pip install would fail: " + "; ".join(broken)
