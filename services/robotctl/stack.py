"""`robotctl run`: start the router and every service of the stack as local processes.

Reads the stack description (deploy/stack.yaml), starts the router first, then each
service with its environment and CPU priority (its `nice`: runtime/priority.py), streams their output with a prefix per service, and on
Ctrl-C or SIGTERM stops them all (SIGTERM, then SIGKILL after the grace period) so that no
process is left behind.
"""

from __future__ import annotations

import getpass
import json
import os
import secrets
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from runtime.priority import Priority, apply_nice, parse_nice
from runtime.proc import die_with_parent
from runtime.robot import REPO_ROOT
from runtime.threads import single_threaded_math

DEFAULT_STACK = REPO_ROOT / "deploy" / "stack.yaml"
COLOURS = ["36", "33", "35", "32", "34", "31", "96", "93", "95", "92"]


@dataclass
class ServiceSpec:
    name: str
    module: str
    args: list[str] = field(default_factory=list)
    env: dict[str, str] = field(default_factory=dict)
    enabled: bool = True
    doc: str = ""
    nice: int = 0  # CPU priority relative to robotctl's own (runtime/priority.py): 0 first, higher waits


@dataclass
class Stack:
    router_port: int
    services: list[ServiceSpec]
    router_nice: int = 0


class StackError(ValueError):
    pass


def load_stack(path: Path) -> Stack:
    os.environ.setdefault("USER", getpass.getuser())  # ${USER} in the stack file, also under CI
    try:
        data = yaml.safe_load(Path(path).read_text()) or {}
    except FileNotFoundError:
        raise StackError(f"stack file not found: {path}") from None
    services = []
    for i, s in enumerate(data.get("services") or []):
        if not isinstance(s, dict) or "name" not in s or "module" not in s:
            raise StackError(f"{path}: services[{i}] needs at least 'name' and 'module'")
        unknown = set(s) - {"name", "module", "args", "env", "enabled", "doc", "nice"}
        if unknown:
            raise StackError(f"{path}: services[{i}] ({s['name']}): unknown field(s) {sorted(unknown)}")
        # values may use environment variables: ${USER}, ${HOME}, ...
        env = {k: os.path.expandvars(str(v)) for k, v in (s.get("env") or {}).items()}
        nice = _nice(s.get("nice", 0), f"{path}: services[{i}] ({s['name']})")
        services.append(ServiceSpec(s["name"], s["module"], [os.path.expandvars(str(a)) for a in s.get("args") or []],
                                    env, bool(s.get("enabled", True)), s.get("doc", ""), nice))
    names = [s.name for s in services]
    if len(set(names)) != len(names):
        raise StackError(f"{path}: duplicate service names in {names}")
    router = data.get("router") or {}
    unknown = set(router) - {"port", "nice"}
    if unknown:
        raise StackError(f"{path}: router: unknown field(s) {sorted(unknown)}")
    return Stack(int(router.get("port", 7447)), services, _nice(router.get("nice", 0), f"{path}: router"))


def _nice(value: object, where: str) -> int:
    try:
        return parse_nice(value, where)
    except ValueError as e:
        raise StackError(str(e)) from None


def priority_report(applied: dict[str, Priority]) -> list[str]:
    """Log lines for the priorities given to started services: one summary, then one line per problem."""
    if not applied:
        return []
    parts = [f"{name} {p.applied()}" for name, p in applied.items()]
    lines = ["CPU priority (nice of autogroup/process; see deploy/stack.yaml): " + ", ".join(parts)]
    by_problem: dict[str, list[str]] = {}  # one line per problem (a kernel without autogroups: all services)
    for name, p in applied.items():
        for msg in p.problems:
            by_problem.setdefault(msg, []).append(f"{name} (nice {p.asked:+d})")
    lines += [f"CPU priority not applied as asked for {', '.join(names)}: {msg}" for msg, names in by_problem.items()]
    return lines


def register(sub) -> None:
    p = sub.add_parser("run", help="start the router and every service of the stack; Ctrl-C stops them all")
    p.add_argument("--stack", type=Path, default=DEFAULT_STACK, help="stack description file")
    p.add_argument("--only", default="", help="comma-separated services to start (default: all enabled)")
    p.add_argument("--port", type=int, default=0, help="router port (default: the stack file's, 7447)")
    p.add_argument("--grace", type=float, default=1.5, help="seconds between SIGTERM and SIGKILL on stop")
    p.add_argument("--duration", type=float, default=0.0, help="stop by itself after S seconds (0: run until Ctrl-C)")
    p.add_argument("--list", action="store_true", help="print the services of the stack and exit")
    p.set_defaults(func=cmd_run)


def wait_port(port: int, timeout: float) -> bool:
    """True once something accepts TCP connections on 127.0.0.1:port (within timeout [s])."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with socket.socket() as s:
            s.settimeout(0.2)
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return True
        time.sleep(0.05)
    return False


class Supervisor:
    def __init__(self, stack: Stack, port: int, grace: float):
        self.stack, self.port, self.grace = stack, port, grace
        self.procs: dict[str, subprocess.Popen] = {}
        self.priorities: dict[str, Priority] = {}
        self._print_lock = threading.Lock()
        self._tty = sys.stdout.isatty()
        self.width = max([len(s.name) for s in stack.services] + [len("router"), len("run")])

    def say(self, name: str, line: str, colour: str = "1") -> None:
        tag = name.ljust(self.width)
        with self._print_lock:
            if self._tty:
                sys.stdout.write(f"\033[{colour}m{tag} |\033[0m {line}\n")
            else:
                sys.stdout.write(f"{tag} | {line}\n")
            sys.stdout.flush()

    def _pump(self, name: str, proc: subprocess.Popen, colour: str) -> None:
        assert proc.stdout is not None
        for raw in proc.stdout:
            self.say(name, raw.rstrip("\n"), colour)

    def start(self, name: str, module: str, args: list[str], env: dict[str, str], colour: str,
              nice: int = 0) -> None:
        full_env = single_threaded_math(dict(os.environ))
        full_env.update({
            "ROBOT_SERVICE": name,
            "ROBOT_BUS__CONNECT": json.dumps([f"tcp/127.0.0.1:{self.port}"]),
            "PYTHONUNBUFFERED": "1",
        })
        if name == "router":
            full_env["ROBOT_BUS__LISTEN"] = json.dumps([f"tcp/127.0.0.1:{self.port}"])
            full_env.pop("ROBOT_BUS__CONNECT")
        full_env.update(env)
        proc = subprocess.Popen([sys.executable, "-m", module, *args], env=full_env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, bufsize=1, start_new_session=True,
                                preexec_fn=die_with_parent)
        self.procs[name] = proc
        try:
            self.priorities[name] = apply_nice(proc.pid, nice)
        except Exception as e:  # noqa: BLE001 - a priority is an optimisation: never the supervisor's end
            self.priorities[name] = Priority(proc.pid, nice, problems=[f"priority not applied: {e!r}"])
        threading.Thread(target=self._pump, args=(name, proc, colour), daemon=True).start()

    def stop_all(self) -> None:
        t0 = time.monotonic()
        for p in reversed(list(self.procs.values())):
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
        end = t0 + self.grace
        for name, p in self.procs.items():
            try:
                p.wait(timeout=max(0.0, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                self.say("run", f"{name} did not stop within {self.grace:.1f} s: killing it")
        for p in self.procs.values():
            try:
                os.killpg(p.pid, signal.SIGKILL)  # the whole group: no orphan is left behind
            except (ProcessLookupError, PermissionError):
                pass
            try:
                p.wait(timeout=1.0)
            except subprocess.TimeoutExpired:
                pass
        self.say("run", f"all stopped in {time.monotonic() - t0:.2f} s")


def write_token_file(token: str) -> Path | None:
    """The development token where robotctl looks for it (/tmp/robotstack-$USER/api-token, mode 0600)."""
    path = Path(f"/tmp/robotstack-{os.environ.get('USER') or getpass.getuser()}") / "api-token"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w") as f:
            f.write(token + "\n")
        os.replace(tmp, path)
        return path
    except OSError:
        return None


def cmd_run(args) -> int:
    try:
        stack = load_stack(args.stack)
    except StackError as e:
        print(f"robotctl run: {e}", file=sys.stderr)
        return 2
    only = {s for s in args.only.split(",") if s}
    unknown = only - {s.name for s in stack.services}
    if unknown:
        print(f"robotctl run: unknown service(s) {sorted(unknown)}; the stack has "
              f"{[s.name for s in stack.services]}", file=sys.stderr)
        return 2
    chosen = [s for s in stack.services if (s.name in only if only else s.enabled)]
    if args.list:
        for s in stack.services:
            mark = "*" if s in chosen else " "
            print(f"{mark} {s.name:<14} nice {s.nice:<3} python -m {s.module} {' '.join(s.args)}  {s.doc}")
        return 0
    port = args.port or stack.router_port
    if wait_port(port, 0.05):
        print(f"robotctl run: port {port} is already in use (another stack running?). Stop it or pass --port.",
              file=sys.stderr)
        return 2
    sup = Supervisor(stack, port, args.grace)
    stop = threading.Event()
    token = os.environ.get("ROBOT_API_TOKEN") or secrets.token_urlsafe(24)
    os.environ["ROBOT_API_TOKEN"] = token
    token_file = write_token_file(token)

    def on_signal(signum, _frame) -> None:
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    sup.say("run", f"stack {args.stack.name}: router on tcp/127.0.0.1:{port}, services: "
                   f"{', '.join(s.name for s in chosen) or '(none)'}")
    api = "http://127.0.0.1:8080/api/v1"
    sup.say("run", f"development API token: {token}   (ROBOT_API_TOKEN; also in {token_file} for robotctl)")
    if any(s.module == "gateway" for s in chosen):
        sup.say("run", f"  send a goal:  curl -X POST {api}/goals -H 'Authorization: Bearer {token}' "
                       "-H 'Content-Type: application/json' -d '{\"x\": 1.0, \"y\": 0.0}'")
        sup.say("run", f"  watch events: curl -N {api}/events      (OpenAPI: http://127.0.0.1:8080/docs; "
                       "robotctl goal 1 0, robotctl goals, robotctl status)")
    sup.start("router", "router", [], {}, "1", stack.router_nice)
    if not wait_port(port, 10.0):
        sup.say("run", f"router did not open port {port} within 10 s")
        sup.stop_all()
        return 1
    for i, s in enumerate(chosen):
        sup.start(s.name, s.module, s.args, s.env, COLOURS[i % len(COLOURS)], s.nice)
    for line in priority_report(sup.priorities):
        sup.say("run", line)
    sup.say("run", "all started; `robotctl health` lists them; Ctrl-C stops everything")
    t_end = time.monotonic() + args.duration if args.duration else float("inf")
    failed = False
    reported: set[str] = set()
    while not stop.wait(0.2) and time.monotonic() < t_end:
        for name, p in sup.procs.items():
            if p.poll() is not None and name not in reported:
                reported.add(name)
                failed = failed or p.returncode != 0
                sup.say("run", f"{name} exited with code {p.returncode}")
    sup.say("run", "stopping")
    sup.stop_all()
    return 1 if failed else 0
