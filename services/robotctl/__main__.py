"""robotctl: bus introspection, the stack, and (in later issues) goals, simulation and tools."""

from __future__ import annotations

import argparse
import sys

from robotctl import (
    bus_tools,
    calibrate,
    drive,
    estop,
    logs,
    map_tools,
    odom,
    rest,
    scenario,
    sim_tools,
    stack,
    tsp,
    vision_tools,
    vslam,
)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="robotctl", description=__doc__)
    sub = p.add_subparsers(dest="verb", metavar="VERB", required=True)
    bus_tools.register(sub)
    stack.register(sub)
    logs.register(sub)
    sim_tools.register(sub)
    odom.register(sub)
    drive.register(sub)
    estop.register(sub)
    rest.register(sub)
    map_tools.register(sub)
    scenario.register(sub)
    vslam.register(sub)
    tsp.register(sub)
    vision_tools.register(sub)
    calibrate.register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # `robotctl topics | head`
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
