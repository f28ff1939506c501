"""`python -m runtime.healthcheck [SERVICE]`: exit 0 when SERVICE is alive and ok, 1 when it is not.

The container health check of every compose service (docker-compose.yml): it asks the bus, as any client
would, so it fails whenever the service is not doing its job, not merely when its process exists:
- no liveliness token `robot/health/<service>` (the process died, hung before start-up, or lost the router);
- no fresh `robot/health/status/<service>` within `--timeout` (statuses come every health period, 1 s by
  default, from the node's dispatcher thread: a stuck dispatcher stops them);
- a state outside `--accept` (default `ok`; `starting`, `degraded: no device`, `error` fail).
Only statuses from this host count (`HealthStatus.host` is the sender's host name; in a container, the
container's), so a check never passes on a same-named service elsewhere on the bus; `--any-host` lifts that.

SERVICE defaults to $ROBOT_SERVICE. The router comes from `--connect`, else the service's own settings
($ROBOT_BUS__CONNECT, default tcp/127.0.0.1:7447; for the router itself, ROBOT_BUS__MODE=router, its
$ROBOT_BUS__LISTEN endpoint on loopback). Prints one line (Docker keeps
it in `docker inspect`'s health log): `ok: replay alive, state ok, pid 1, up 12 s` or what is wrong.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import sys
import threading
import time
from dataclasses import dataclass

from runtime.msgs import system

State = system.ServiceState
STATE_NAMES = {n.removeprefix("SERVICE_").lower(): v for n, v in State.items()}


@dataclass(frozen=True)
class Verdict:
    ok: bool
    message: str


def judge(service: str, alive: bool, status: system.HealthStatus | None, accept: frozenset[int],
          waited: float) -> Verdict:
    """Pure: the verdict from what the bus said (liveliness, the latest status from this host, or None)."""
    state = State.Name(status.state).removeprefix("SERVICE_").lower() if status is not None else ""
    if not alive:
        why = f" (last state {state})" if status is not None else ""
        return Verdict(False, f"unhealthy: {service} has no liveliness token on the bus{why}")
    if status is None:
        return Verdict(False, f"unhealthy: no health status from {service} on this host within {waited:.1f} s")
    where = f"pid {status.pid}, up {status.uptime:.0f} s"
    if status.state not in accept:
        reason = f": {status.reason}" if status.reason else ""
        return Verdict(False, f"unhealthy: {service} is {state}{reason} ({where})")
    reason = f" ({status.reason})" if status.reason else ""
    return Verdict(True, f"ok: {service} alive, state {state}{reason}, {where}")


def parse_accept(text: str) -> frozenset[int]:
    out = set()
    for name in (s.strip().lower() for s in text.split(",") if s.strip()):
        if name not in STATE_NAMES:
            raise ValueError(f"unknown state {name!r} (one of {', '.join(STATE_NAMES)})")
        out.add(STATE_NAMES[name])
    if not out:
        raise ValueError("--accept needs at least one state")
    return frozenset(out)


def router_endpoint(env: dict[str, str]) -> str:
    """The endpoint a client uses to reach the router that a service's ROBOT_BUS__* settings connect to (or, for
    the router itself, listen on). Read from the environment directly: pydantic would triple the check's cost."""
    def endpoints(name: str) -> list[str]:
        raw = env.get(name, "").strip()
        if not raw:
            return []
        try:
            v = json.loads(raw)
        except json.JSONDecodeError:
            return [raw]
        return [str(e) for e in (v if isinstance(v, list) else [v])]

    if env.get("ROBOT_BUS__MODE", "").strip() == "router":
        listen = endpoints("ROBOT_BUS__LISTEN") or ["tcp/127.0.0.1:7447"]
        proto, _, hostport = listen[0].partition("/")
        host, _, port = hostport.rpartition(":")
        if host in ("0.0.0.0", "[::]", "::", ""):
            host = "127.0.0.1"
        return f"{proto}/{host}:{port}"
    connect = endpoints("ROBOT_BUS__CONNECT") if "ROBOT_BUS__CONNECT" in env else ["tcp/127.0.0.1:7447"]
    if not connect:
        raise ValueError("no router endpoint: ROBOT_BUS__CONNECT is empty (pass --connect)")
    return connect[0]


def check(service: str, endpoint: str, timeout: float, accept: frozenset[int], any_host: bool) -> Verdict:
    """Ask the bus. Plain zenoh here, not runtime.bus: a check runs every few seconds in every container, and
    the typed bus's imports (numpy) would double its CPU cost."""
    import zenoh

    from runtime import keys

    t0 = time.monotonic()
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    try:
        session = zenoh.open(conf)
    except Exception as e:  # noqa: BLE001 - zenoh raises its own ZError
        return Verdict(False, f"unhealthy: cannot reach the router at {endpoint} ({e})")
    host = socket.gethostname()
    got = threading.Event()
    latest: list[system.HealthStatus] = []

    def on_status(sample) -> None:
        try:
            msg = system.HealthStatus.FromString(sample.payload.to_bytes())
        except Exception:  # noqa: BLE001 - not a status: ignored, the check then times out
            return
        if any_host or msg.host == host:
            latest[:] = [msg]
            got.set()

    try:
        session.declare_subscriber(keys.health_status_key(service), on_status)
        alive = any(r.ok is not None for r in
                    session.liveliness().get(keys.health_key(service), timeout=min(1.0, timeout)))
        got.wait(max(0.0, timeout - (time.monotonic() - t0)))
        status = latest[0] if latest else None
        return judge(service, alive, status, accept, time.monotonic() - t0)
    finally:
        session.close()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m runtime.healthcheck", description=__doc__.split("\n\n")[0])
    p.add_argument("service", nargs="?", default=os.environ.get("ROBOT_SERVICE", ""),
                   help="service name (default $ROBOT_SERVICE)")
    p.add_argument("--connect", default="", metavar="ENDPOINT", help="router endpoint (default: from the settings)")
    p.add_argument("--timeout", type=float, default=4.0, help="seconds to wait for a status (default 4)")
    p.add_argument("--accept", default=os.environ.get("ROBOT_HEALTHY_STATES", "ok"),
                   help="comma-separated states that count as healthy (default $ROBOT_HEALTHY_STATES or ok)")
    p.add_argument("--any-host", action="store_true", help="accept a status from any host, not only this one")
    args = p.parse_args(argv)
    if not args.service:
        print("healthcheck: no service named (argument or $ROBOT_SERVICE)", file=sys.stderr)
        return 2
    try:
        accept = parse_accept(args.accept)
    except ValueError as e:
        print(f"healthcheck: {e}", file=sys.stderr)
        return 2
    try:
        endpoint = args.connect or router_endpoint(dict(os.environ))
    except ValueError as e:
        print(f"healthcheck: {e}", file=sys.stderr)
        return 2
    v = check(args.service, endpoint, args.timeout, accept, args.any_host)
    print(v.message, flush=True)
    return 0 if v.ok else 1


if __name__ == "__main__":
    sys.exit(main())
