"""`robotctl estop [--release]`: engage or release the e-stop (robot/safety/estop).

The motor bridge stops the wheels at once while the e-stop is engaged, bypassing the executive, and
refuses motion until it is released (then it waits for a new velocity command).
"""

from __future__ import annotations

import getpass
import time

from robotctl.connect import add_connect_arg, open_tool_bus
from runtime.bus import Role
from runtime.msgs import drive


def register(sub) -> None:
    p = sub.add_parser("estop", help="engage the e-stop (wheels stop at once); --release to release it")
    p.add_argument("--release", action="store_true", help="release instead of engaging")
    p.add_argument("--reason", default="", help="why (logged by the motor bridge)")
    p.add_argument("--repeat", type=int, default=3, help="publish N times, 0.1 s apart (reliable, idempotent)")
    add_connect_arg(p)
    p.set_defaults(func=cmd_estop)


def cmd_estop(args) -> int:
    bus = open_tool_bus(args, Role.TOOL)
    try:
        pub = bus.publisher("robot/safety/estop", drive.EStop)
        time.sleep(0.3)  # let the publisher meet the bridge's subscription before the first put
        source = f"robotctl:{getpass.getuser()}"
        for _ in range(max(1, args.repeat)):
            pub.put(drive.EStop(engaged=not args.release, source=source, reason=args.reason))
            time.sleep(0.1)
    finally:
        bus.close()
    print("e-stop released" if args.release else "e-stop ENGAGED (robotctl estop --release to release)")
    return 0
