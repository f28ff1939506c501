"""`make compose-test`: the container deployment as a user runs it, end to end, on this machine's Docker.

1. builds the images (`make images`: base, wheelhouse, image; from scratch on a clean machine), and with
   --rebuild-probe times a rebuild after a one-line code change (a probe file, removed again);
2. starts the `sim` profile as its own compose project (unique name, the router published on a free port)
   and waits until every container of the profile is healthy (their health checks ask the bus);
3. drives with `robotctl drive` over the bus and sees the odometry move;
4. kills one service's main process with `kill -9` (its pid from `docker inspect`; a `docker kill` would
   count as a manual stop and not be restarted), sees Docker restart it and the stack healthy again, and
   drives again; then sends a goal through the REST gateway as a user does (the token from the gateway's
   volume, POST /api/v1/goals on the published port; without the token: 401) and follows it with
   GET /api/v1/goals/{id}: active, the robot moving, an end state (or canceled with DELETE); success reported;
5. a second project on its own network runs the planner, which joins through the first project's published
   router port only (deploy/compose.second-host.yml); the first project's executive gets a goal and its plans
   come from the second project's planner;
6. takes everything down and checks that no container, volume or network of either project is left.
Everything it created is removed however it ends. The last line is one JSON object with the figures.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
COMPOSE_FILE = ROOT / "docker-compose.yml"
SECOND_FILE = ROOT / "deploy" / "compose.second-host.yml"
PROFILE = "sim"


class Failed(AssertionError):
    pass


def log(msg: str) -> None:
    print(f"compose-test {time.strftime('%H:%M:%S')} | {msg}", flush=True)


def run(argv: list[str], *, env: dict | None = None, timeout: float = 600, check: bool = True,
        quiet: bool = False, stdin: str | None = None) -> subprocess.CompletedProcess:
    r = subprocess.run(argv, capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT, input=stdin)
    if check and r.returncode != 0:
        raise Failed(f"{' '.join(argv)} exited {r.returncode}:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
    if not quiet and r.stdout.strip():
        for line in r.stdout.strip().splitlines()[-5:]:
            log(f"  {line}")
    return r


def compose_cmd() -> list[str]:
    if subprocess.run(["docker", "compose", "version"], capture_output=True).returncode == 0:
        return ["docker", "compose"]
    if shutil.which("docker-compose"):
        return ["docker-compose"]
    raise Failed("neither `docker compose` nor `docker-compose` is installed")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("", 0))
        return s.getsockname()[1]


def git_rev() -> str:
    r = subprocess.run(["git", "describe", "--always", "--dirty", "--abbrev=12"], capture_output=True, text=True,
                       cwd=ROOT)
    return r.stdout.strip() or "unknown"


def profile_services(path: Path, profile: str) -> list[str]:
    """The compose services that `--profile profile` starts: those with no profiles, or with it."""
    data = yaml.safe_load(path.read_text())
    return sorted(n for n, s in data["services"].items() if not s.get("profiles") or profile in s["profiles"])


class Project:
    """One compose project: its name, files, environment; `docker inspect` of its containers."""

    def __init__(self, name: str, files: list[Path], env: dict[str, str]):
        self.name, self.files = name, files
        self.env = {**os.environ, **env}
        self.compose = compose_cmd()

    def __call__(self, *args: str, timeout: float = 600, check: bool = True, quiet: bool = False,
                 stdin: str | None = None):
        argv = [*self.compose, "-p", self.name]
        for f in self.files:
            argv += ["-f", str(f)]
        return run([*argv, *args], env=self.env, timeout=timeout, check=check, quiet=quiet, stdin=stdin)

    def containers(self) -> dict[str, dict]:
        """service name -> docker inspect of its container (all states)."""
        ids = run(["docker", "ps", "-aq", "--filter", f"label=com.docker.compose.project={self.name}"],
                  quiet=True).stdout.split()
        if not ids:
            return {}
        out = {}
        for c in json.loads(run(["docker", "inspect", *ids], quiet=True).stdout):
            out[c["Config"]["Labels"]["com.docker.compose.service"]] = c
        return out

    def container(self, service: str) -> dict:
        c = self.containers().get(service)
        if c is None:
            raise Failed(f"{self.name}: no container for service {service}")
        return c

    def leftovers(self) -> dict[str, list[str]]:
        label = f"label=com.docker.compose.project={self.name}"
        return {
            "containers": run(["docker", "ps", "-aq", "--filter", label], quiet=True).stdout.split(),
            "volumes": run(["docker", "volume", "ls", "-q", "--filter", label], quiet=True).stdout.split(),
            "networks": run(["docker", "network", "ls", "-q", "--filter", label], quiet=True).stdout.split(),
        }

    def down(self) -> None:
        self("down", "-v", "--remove-orphans", "--timeout", "10", check=False, quiet=True, timeout=180)

    def logs(self, tail: int = 40) -> str:
        return self("logs", "--no-color", "--tail", str(tail), check=False, quiet=True, timeout=60).stdout


def health_of(c: dict) -> str:
    st = c["State"]
    if st.get("Health"):
        return st["Health"]["Status"]
    return st["Status"]


def last_health_output(c: dict) -> str:
    h = c["State"].get("Health") or {}
    logs = h.get("Log") or []
    return logs[-1]["Output"].strip() if logs else ""


def wait_healthy(p: Project, services: list[str], timeout: float, what: str) -> float:
    t0 = time.monotonic()
    last = ""
    while time.monotonic() - t0 < timeout:
        cs = p.containers()
        states = {s: (health_of(cs[s]) if s in cs else "absent") for s in services}
        line = ", ".join(f"{s}={v}" for s, v in states.items())
        if line != last:
            log(f"  {time.monotonic() - t0:5.1f} s: {line}")
            last = line
        if all(v == "healthy" for v in states.values()):
            return time.monotonic() - t0
        time.sleep(1.0)
    cs = p.containers()
    detail = "\n".join(f"  {s}: {health_of(cs[s]) if s in cs else 'absent'}: "
                       f"{last_health_output(cs[s]) if s in cs else ''}" for s in services)
    raise Failed(f"{what}: not every service healthy within {timeout:.0f} s:\n{detail}\n{p.logs()}")


def odom(p: Project, service: str) -> dict:
    r = p("exec", "-T", service, "robotctl", "echo", "robot/drive/odom", "-n", "1", "--timeout", "10", "--json",
          quiet=True, timeout=60)
    msg = json.loads(r.stdout.strip().splitlines()[-1])["msg"]
    pose = msg.get("pose_odom_base", {})
    return {"x": pose.get("x", 0.0), "y": pose.get("y", 0.0), "theta": pose.get("theta", 0.0),
            "stamp": msg["header"]["stamp"]}


def step_drive(p: Project) -> float:
    """robotctl over the bus (inside the stack's network), odometry must move; returns metres moved."""
    before = odom(p, "router")
    p("exec", "-T", "router", "robotctl", "drive", "--linear", "0.15", "--angular", "0.0", "--duration", "2",
      timeout=60)
    deadline = time.monotonic() + 20
    moved = 0.0
    while time.monotonic() < deadline:
        after = odom(p, "router")
        moved = math.hypot(after["x"] - before["x"], after["y"] - before["y"])
        if moved > 0.15:
            break
        time.sleep(0.5)
    log(f"  odometry moved {moved:.3f} m (0.15 m/s for 2 s commanded: ~0.3 m less the ramp)")
    if not 0.15 < moved < 0.6:
        raise Failed(f"odometry moved {moved:.3f} m after driving 0.15 m/s for 2 s (expected 0.15-0.6 m)")
    return moved


def step_kill(p: Project, service: str, everyone: list[str]) -> float:
    c = p.container(service)
    pid, restarts, started = c["State"]["Pid"], c["RestartCount"], c["State"]["StartedAt"]
    if not pid:
        raise Failed(f"{service} has no main process")
    log(f"  kill -9 {pid} ({service}'s main process, from docker inspect; restart count {restarts})")
    t0 = time.monotonic()
    os.kill(pid, signal.SIGKILL)
    deadline = t0 + 120
    while time.monotonic() < deadline:
        c = p.container(service)
        if c["RestartCount"] > restarts and c["State"]["StartedAt"] != started and c["State"]["Running"]:
            break
        time.sleep(0.5)
    else:
        raise Failed(f"{service} was not restarted within 120 s after kill -9:\n{p.logs()}")
    log(f"  restarted by Docker after {time.monotonic() - t0:.1f} s (restart count {c['RestartCount']}), "
        f"new pid {c['State']['Pid']}")
    # it must go through a real health check again (a restarted container's status is `starting` until then)
    wait_healthy(p, everyone, 300, f"after kill -9 of {service}")
    return time.monotonic() - t0


AHEAD = 0.6  # [m] the REST goal lies this far ahead of the robot along corridor 1 of paper_env1 (+x, map frame)
TERMINAL = ("succeeded", "failed", "canceled")


def http(port: int, method: str, path: str, body: dict | None = None, token: str | None = None,
         timeout: float = 10.0) -> tuple[int, dict]:
    """One request to the gateway's published port on the host, JSON in and out."""
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(f"http://127.0.0.1:{port}/api/v1{path}", data=data, method=method)
    if data is not None:
        req.add_header("Content-Type", "application/json")
    if token is not None:
        req.add_header("Authorization", f"Bearer {token}")
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return r.status, json.loads(r.read() or b"null")
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read() or b"null")


def step_rest_goal(p: Project, port: int, timeout: float = 150) -> dict:
    """A goal through the REST gateway from the host, as the README's curl line sends it, with the token the
    gateway made on its volume at first start (without it, or with a wrong one: 401). Required: 202, the goal
    active, the robot moving under it (its pose in GET /api/v1/status), and an end state mirrored from the
    executive within `timeout`; if it has not ended by then, DELETE /api/v1/goals/{id} must cancel it. Whether it
    succeeds is reported, not required: in containers the simulator runs on the wall clock and VSLAM, unlike in
    the lockstep end-to-end test (tests/gateway), drops most frames on a loaded machine (a goal failed once at
    load 30 on a false obstacle near it). Everything but reading the token over the published port."""
    token = p("exec", "-T", "gateway", "cat", "/var/lib/robot/gateway/api-token", quiet=True, timeout=60).stdout.strip()
    if len(token) < 16:
        raise Failed(f"no API token on the gateway's volume (read {len(token)} characters)")
    deadline = time.monotonic() + 120
    st: dict = {}
    while time.monotonic() < deadline:  # the services are healthy; VSLAM tracking is what a goal needs
        st = http(port, "GET", "/status")[1]
        if st["mission"]["executive_reachable"] and (st.get("tracking") or {}).get("state") == "ok" and st["pose"]:
            break
        time.sleep(1.0)
    else:
        raise Failed(f"GET /api/v1/status: no VSLAM tracking, pose or executive within 120 s: {st}")
    start = st["pose"]
    goal = {"x": round(start["x"] + AHEAD, 2), "y": round(start["y"], 2)}
    for bad in (None, "wrong-" + token):
        code, body = http(port, "POST", "/goals", goal, token=bad)
        if code != 401:
            raise Failed(f"POST /api/v1/goals {'without the' if bad is None else 'with a wrong'} token: {code} {body}")
    gid = f"compose-test-{os.getpid()}"
    t0 = time.monotonic()
    code, body = http(port, "POST", "/goals", {**goal, "id": gid}, token=token)
    if code != 202 or body.get("id") != gid:
        raise Failed(f"POST /api/v1/goals with the token: {code} {body} (expected 202)")
    log(f"  POST /api/v1/goals ({goal['x']}, {goal['y']}) (the robot at ({start['x']:.2f}, {start['y']:.2f})) with "
        f"the token from the gateway's volume: 202 {body['state']} (without the token, and with a wrong one: 401)")
    seen: dict[str, float] = {body["state"]: 0.0}
    g: dict = body
    moved = 0.0
    canceled_by_test = False
    while True:
        code, g = http(port, "GET", f"/goals/{gid}")
        if code != 200:
            raise Failed(f"GET /api/v1/goals/{gid}: {code} {g}")
        if g["state"] not in seen:
            seen[g["state"]] = round(time.monotonic() - t0, 1)
            log(f"  {seen[g['state']]:6.1f} s: {g['state']} {g.get('reason') or ''}")
        pose = http(port, "GET", "/status")[1]["pose"]
        if pose is not None:
            moved = max(moved, math.hypot(pose["x"] - start["x"], pose["y"] - start["y"]))
        if g["state"] in TERMINAL:
            break
        if time.monotonic() - t0 > timeout and not canceled_by_test:
            code, body = http(port, "DELETE", f"/goals/{gid}", token=token)
            log(f"  not ended after {timeout:.0f} s: DELETE /api/v1/goals/{gid}: {code} {body.get('state')}")
            if code != 200:
                raise Failed(f"DELETE /api/v1/goals/{gid}: {code} {body}")
            canceled_by_test = True
        if time.monotonic() - t0 > timeout + 30:
            raise Failed(f"the goal did not end within {timeout + 30:.0f} s, though canceled: {g}\n{p.logs()}")
        time.sleep(0.5)
    log(f"  {g['state']} after {seen[g['state']]} s ({g.get('cause')}: {g.get('reason')}); the robot's pose in "
        f"/status moved up to {moved:.3f} m from where it was")
    if "active" not in seen:
        raise Failed(f"the goal never became active: states {seen}, {g}")
    if canceled_by_test and g["state"] != "canceled":
        raise Failed(f"canceled through the API, but the goal {g['state']}: {g}")
    if moved < 0.1:
        raise Failed(f"the goal was active but the robot's pose moved only {moved:.3f} m: {g}\n{p.logs()}")
    if g["state"] != "succeeded":
        log(f"  NOTE: the goal {g['state']}, not succeeded (reported, not required: see step_rest_goal)")
    return {"states_s": seen, "moved_m": round(moved, 3), "outcome": g["state"],
            "reason": g.get("reason") or "", "canceled_by_test": canceled_by_test}


# Run inside the first project (python - in its router container): submit a goal to the executive over the bus,
# wait until the executive has asked for a plan, cancel the mission; prints one JSON line.
SUBMIT_GOAL = """
import json, time, uuid
from runtime.bus import Role
from runtime.bus.zenoh_bus import ZenohBus, zenoh_config
from runtime.msgs import mission
bus = ZenohBus("compose-test", zenoh_config("client", [], ["tcp/127.0.0.1:7447"]), Role.TOOL)
mid = str(uuid.uuid4())
cmd = mission.MissionCommand(id=mid, action=mission.COMMAND_SUBMIT, kind=mission.MISSION_GOAL, tolerance_xy=0.15)
cmd.goal.x, cmd.goal.y = 0.0, 0.0  # back to the start: the drive steps left the robot ~0.5 m ahead of it
reply = bus.query("robot/mission/command", cmd, mission.MissionCommandReply, timeout=10)
print(json.dumps({"accepted": reply.accepted, "reply": str(reply).replace(chr(10), " ")}))
bus.close()
"""

CANCEL = """
import sys, uuid
from runtime.bus import Role
from runtime.bus.zenoh_bus import ZenohBus, zenoh_config
from runtime.msgs import mission
bus = ZenohBus("compose-test", zenoh_config("client", [], ["tcp/127.0.0.1:7447"]), Role.TOOL)
q = bus.query("robot/mission/queue", mission.MissionQueueRequest(), mission.MissionQueue, timeout=10)
for m in q.missions:
    if m.state in (mission.GOAL_QUEUED, mission.GOAL_ACTIVE):
        bus.query("robot/mission/command", mission.MissionCommand(id=m.id, action=mission.COMMAND_CANCEL),
                  mission.MissionCommandReply, timeout=10)
bus.close()
"""


def health_rows(p: Project) -> dict[str, dict]:
    r = p("exec", "-T", "router", "robotctl", "health", "--json", "--wait", "3", quiet=True, timeout=60)
    return {row["service"]: row for row in json.loads(r.stdout)["services"]}


def step_second_host(p: Project, second: Project, router_port: int) -> dict:
    """The planner in the second project (own network), joining through the published port only; the first
    project's own planner is stopped, so the plans its executive gets for a goal come from the second."""
    p("stop", "planner", timeout=120)
    second("up", "-d", "planner", timeout=300)
    c = second.container("planner")
    nets = set(c["NetworkSettings"]["Networks"])
    first_nets = {n for fc in p.containers().values() for n in fc["NetworkSettings"]["Networks"]}
    if nets & first_nets:
        raise Failed(f"the second project shares a network with the first: {sorted(nets & first_nets)}")
    r = second("exec", "-T", "planner", "python", "-c",
               "import socket\ntry:\n socket.gethostbyname('router'); print('resolved')\nexcept OSError: print('no')",
               quiet=True, timeout=60)
    if r.stdout.strip() != "no":
        raise Failed("the second project can resolve the first project's `router`: not isolated")
    log(f"  second project on network {', '.join(sorted(nets))}, the first's router reached only at host port "
        f"{router_port}")
    wait_healthy(second, ["planner"], 300, "second project")
    before = health_rows(p)
    plans0 = before.get("executive", {}).get("counters", {}).get("plans", 0)
    r = p("exec", "-T", "router", "python", "-", stdin=SUBMIT_GOAL, quiet=True, timeout=60)
    sub = json.loads(r.stdout.strip().splitlines()[-1])
    if not sub["accepted"]:
        raise Failed(f"the executive refused the goal: {sub['reply']}")
    log("  goal (0, 0), the start, submitted to the first project's executive")
    deadline = time.monotonic() + 120
    rows: dict[str, dict] = {}
    while time.monotonic() < deadline:
        rows = health_rows(p)
        ex = rows.get("executive", {}).get("counters", {})
        pl = rows.get("planner", {}).get("counters", {})
        served = sum(v for k, v in pl.items() if k.startswith("plans_"))
        if ex.get("plans", 0) > plans0 and served > 0:
            break
        time.sleep(2)
    else:
        raise Failed(f"the executive did not get a plan from the second project's planner within 120 s: "
                     f"executive {rows.get('executive')}, planner {rows.get('planner')}\n{second.logs()}")
    served = {k: v for k, v in rows["planner"]["counters"].items() if k.startswith("plans_") and v}
    log(f"  the first project's executive asked for {rows['executive']['counters']['plans'] - plans0} plan(s); "
        f"the second project's planner served {served}")
    p("exec", "-T", "router", "python", "-", stdin=CANCEL, quiet=True, timeout=60)
    second.down()
    p("start", "planner", timeout=120)
    return served


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--no-build", action="store_true", help="use the images as they are (robotstack:latest)")
    ap.add_argument("--rebuild-probe", action="store_true", help="also time a rebuild after a one-line change")
    ap.add_argument("--keep", action="store_true", help="leave the stack up at the end (debugging)")
    ap.add_argument("--clean-images", action="store_true", help="remove the images at the end (make clean-images)")
    args = ap.parse_args(argv)
    t_start = time.monotonic()
    figures: dict[str, object] = {"profile": PROFILE}
    run(["docker", "info", "--format", "{{.ServerVersion}}"], quiet=True)
    compose = compose_cmd()
    figures["compose"] = run([*compose, "version", "--short"], check=False, quiet=True).stdout.strip()
    tag = "latest"
    if not args.no_build:
        tag = git_rev()  # once: the tree may change while the test runs
        log("building the images (make images)")
        t0 = time.monotonic()
        run(["make", "--no-print-directory", "images"], env={**os.environ, "REV": tag}, timeout=1800)
        figures["build_s"] = round(time.monotonic() - t0, 1)
        if args.rebuild_probe:
            probe = ROOT / "services" / "runtime" / "_rebuild_probe.py"
            try:
                probe.write_text(f"# a one-line change, timed by compose-test ({time.time()})\n")
                t0 = time.monotonic()
                run(["bash", "deploy/docker/build-images.sh"],
                    env={**os.environ, "IMAGE": "robotstack-probe", "REV": tag}, timeout=1800)
                figures["rebuild_after_one_line_change_s"] = round(time.monotonic() - t0, 1)
            finally:
                probe.unlink(missing_ok=True)
                for t in ("latest", tag):
                    run(["docker", "rmi", "-f", f"robotstack-probe:{t}"], check=False, quiet=True)
    image = f"robotstack:{tag}"
    figures["image"] = image
    figures["image_size_mb"] = round(int(run(["docker", "image", "inspect", "-f", "{{.Size}}", image],
                                             quiet=True).stdout) / 1e6)
    name = f"robotstack-ci{os.getpid()}"
    router_port = free_port()
    gateway_port = free_port()
    env = {"ROBOT_TAG": tag, "ROBOT_ROUTER_PUBLISH": str(router_port), "COMPOSE_PROFILES": PROFILE,
           "ROBOT_GATEWAY_PUBLISH": f"127.0.0.1:{gateway_port}", "ROBOT_API_TOKEN": ""}
    first = Project(name, [COMPOSE_FILE], env)
    second = Project(f"{name}-second", [SECOND_FILE],
                     {"ROBOT_TAG": tag, "ROBOT_ROUTER": f"tcp/host.docker.internal:{router_port}"})
    services = profile_services(COMPOSE_FILE, PROFILE)
    ok = False
    try:
        log(f"up: project {name}, profile {PROFILE}, services {', '.join(services)}, router on host port {router_port}")
        t0 = time.monotonic()
        first("--profile", PROFILE, "up", "-d", timeout=600, quiet=True)
        up_returned = time.monotonic() - t0
        figures["up_to_healthy_s"] = round(up_returned + wait_healthy(first, services, 600, "up"), 1)
        log(f"all {len(services)} services healthy {figures['up_to_healthy_s']} s after `up`")
        created = set(first.containers())
        if created != set(services):
            raise Failed(f"the profile's services {services} but containers for {sorted(created)}")
        for s, c in first.containers().items():
            user = c["Config"]["User"] or "root"
            if user in ("root", "0"):
                raise Failed(f"{s} runs as root")
            ports = {k: v for k, v in (c["HostConfig"]["PortBindings"] or {}).items() if v}
            if s != "router" and s != "gateway" and ports:
                raise Failed(f"{s} publishes ports {ports}: only the router and the gateway may")
            if c["HostConfig"]["RestartPolicy"]["Name"] != "unless-stopped":
                raise Failed(f"{s}: restart policy {c['HostConfig']['RestartPolicy']}")

        log("drive: robotctl over the bus")
        figures["drive_moved_m"] = round(step_drive(first), 3)

        log("kill -9 of motor_bridge_sim's main process")
        figures["kill_to_healthy_s"] = round(step_kill(first, "motor_bridge_sim", services), 1)
        step_drive(first)  # and it drives again

        log(f"goal through the REST gateway (host port {gateway_port})")
        t0 = time.monotonic()
        rest = step_rest_goal(first, gateway_port)
        figures["rest_goal"] = {**rest, "step_s": round(time.monotonic() - t0, 1)}

        log("second project: a service on another network joins through the published router port")
        figures["second_host_plans"] = step_second_host(first, second, router_port)
        wait_healthy(first, services, 300, "after the second project left")
        ok = True
    finally:
        if args.keep and ok:
            log(f"--keep: project {name} left up; `{' '.join(compose)} -p {name} down -v` removes it")
        else:
            log("down")
            second.down()
            first.down()
            left = {k: v for p in (first, second) for k, v in p.leftovers().items() if v}
            if left:
                raise Failed(f"left behind after down: {left}")
            log("nothing left behind (containers, volumes, networks of both projects)")
            if args.clean_images:
                run(["bash", "deploy/docker/clean-images.sh"], timeout=300)
    figures["total_s"] = round(time.monotonic() - t_start, 1)
    print("compose-test: 1 passed, 0 failed")
    print(json.dumps(figures))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except Failed as e:
        print(f"compose-test: FAILED: {e}", file=sys.stderr)
        print("compose-test: 0 passed, 1 failed")
        sys.exit(1)
