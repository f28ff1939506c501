"""How robotctl reaches the bus: a Zenoh client of the stack's router."""

from __future__ import annotations

import json
import os
import sys

from runtime.bus import Role
from runtime.bus.zenoh_bus import ZenohBus, zenoh_config
from runtime.settings import DEFAULT_ROUTER


def default_endpoint() -> str:
    env = os.environ.get("ROBOT_BUS__CONNECT")
    if env:
        try:
            v = json.loads(env)
            if isinstance(v, list):
                return str(v[0]) if v else DEFAULT_ROUTER  # an empty list (the router's own settings)
            return str(v)
        except json.JSONDecodeError:
            return env
    return DEFAULT_ROUTER


def add_connect_arg(p) -> None:
    p.add_argument("--connect", default=None, metavar="ENDPOINT",
                   help=f"router endpoint (default $ROBOT_BUS__CONNECT or {DEFAULT_ROUTER})")


def open_tool_bus(args, role: Role = Role.TOOL) -> ZenohBus:
    endpoint = args.connect or default_endpoint()
    try:
        return ZenohBus("robotctl", zenoh_config("client", [], [endpoint]), role)
    except Exception as e:
        print(f"robotctl: cannot reach the router at {endpoint} ({e}).\n"
              f"  Is the stack running (`make run`)? Or pass --connect tcp/HOST:PORT.", file=sys.stderr)
        raise SystemExit(3) from None
