"""`robotctl estop [--release]`: engage or release the e-stop.

Through the REST gateway when it runs (it latches the e-stop and republishes it at 2 Hz; a release needs
its token); when no gateway answers, straight on the bus (robot/safety/estop) with a warning: the motor
bridge stops the wheels at once while the e-stop is engaged, bypassing the executive, and refuses motion
until it is released (then it waits for a new velocity command). An engage the gateway refuses (no or a
wrong token) still goes on the bus, which the gateway adopts: stopping never waits for a password.
"""

from __future__ import annotations

import getpass
import json
import sys
import time

from robotctl.connect import add_connect_arg, open_tool_bus
from robotctl.rest import ApiError, GatewayDown, add_api_args, call, find_token
from runtime.bus import Role
from runtime.msgs import drive


def register(sub) -> None:
    p = sub.add_parser("estop", help="engage the e-stop (wheels stop at once); --release to release it")
    p.add_argument("--release", action="store_true", help="release instead of engaging (through the gateway)")
    p.add_argument("--reason", default="", help="why (logged by the gateway and the motor bridge)")
    p.add_argument("--repeat", type=int, default=3, help="on the bus: publish N times, 0.1 s apart")
    p.add_argument("--bus", action="store_true", help="skip the gateway, publish on the bus")
    p.add_argument("--json", action="store_true")
    add_api_args(p, token=True)
    add_connect_arg(p)
    p.set_defaults(func=cmd_estop)


def cmd_estop(args) -> int:
    if not getattr(args, "bus", False):
        token = find_token(args)
        try:
            if args.release:
                _, out = call(args, "DELETE", "/estop", token=token)
            else:
                _, out = call(args, "POST", "/estop", {"reason": args.reason}, token=token)
        except GatewayDown as e:
            print(f"robotctl estop: warning: {e}; publishing on the bus instead (not latched: a motor bridge "
                  f"that restarts will not know)", file=sys.stderr)
        except ApiError as e:
            if args.release or e.status not in (401, 403):
                print(f"robotctl estop: the gateway refused: {e}", file=sys.stderr)
                return 2
            print(f"robotctl estop: warning: the gateway refused ({e}); engaging on the bus (the gateway adopts it)",
                  file=sys.stderr)
        else:
            if getattr(args, "json", False):
                print(json.dumps(out))
            else:
                print("e-stop released (through the gateway)" if not out["engaged"] else
                      "e-stop ENGAGED, latched by the gateway (robotctl estop --release to release)")
            return 0
    bus = open_tool_bus(args, Role.TOOL)
    try:
        pub = bus.publisher("robot/safety/estop", drive.EStop)
        end = time.monotonic() + 1.0  # let the publisher meet the bridge's subscription before the first put
        while not pub.matched() and time.monotonic() < end:
            time.sleep(0.02)
        source = f"robotctl:{getpass.getuser()}"
        for _ in range(max(1, args.repeat)):
            pub.put(drive.EStop(engaged=not args.release, source=source, reason=args.reason))
            time.sleep(0.1)
    finally:
        bus.close()
    if getattr(args, "json", False):
        print(json.dumps({"engaged": not args.release, "source": source, "reason": args.reason, "via": "bus"}))
    else:
        print("e-stop released (on the bus)" if args.release else
              "e-stop ENGAGED on the bus (robotctl estop --release to release)")
    return 0
