"""Simulation verbs: `sim` (run the simulator, or snapshot a world, or write a TUM sequence) and `world`."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from robotctl.connect import add_connect_arg, default_endpoint


def register(sub) -> None:
    p = sub.add_parser("sim", help="run the simulator against the stack's router, or snapshot a world")
    p.add_argument("--world", required=True, help="shipped world name (see `robotctl world list`) or a YAML path")
    p.add_argument("--snapshot", type=Path, metavar="DIR",
                   help="write a top-down map, the start RGB and depth images into DIR and exit")
    p.add_argument("--tum", type=Path, metavar="DIR",
                   help="render the shortest route (or --waypoints) as a TUM RGB-D folder and exit")
    p.add_argument("--waypoints", default="", help='"x,y,theta;x,y,theta;..." in the world frame (with --tum)')
    p.add_argument("--path", default="", metavar="NAME", help="a named path from the world file's waypoints (with --tum)")
    p.add_argument("--speed", type=float, default=0.3, help="m/s along the waypoints (with --tum)")
    p.add_argument("--rate", type=float, default=1.0, help="real-time factor (0: as fast as possible)")
    p.add_argument("--camera-rate", type=float, default=20.0, help="frames per sim second")
    p.add_argument("--paused", action="store_true", help="start paused (resume with sim/control)")
    p.add_argument("--lockstep", nargs="*", default=[], metavar="KEY", help="wait for these consumer keys per frame")
    p.add_argument("--seed", type=int, default=0)
    add_connect_arg(p)
    p.set_defaults(func=cmd_sim)

    w = sub.add_parser("world", help="shipped worlds and their true geometry")
    wsub = w.add_subparsers(dest="world_verb", metavar="VERB", required=True)
    r = wsub.add_parser("route", help="shortest collision-free route for the robot's disc (radius + clearance)")
    r.add_argument("world")
    r.add_argument("--goal", default="goal")
    r.add_argument("--json", action="store_true")
    r.set_defaults(func=cmd_route)
    ls = wsub.add_parser("list", help="list the shipped worlds")
    ls.set_defaults(func=cmd_list)


def _load(name: str):
    from replay.world import WorldError, load_world

    try:
        return load_world(name)
    except (WorldError, FileNotFoundError) as e:
        print(f"robotctl: {e}", file=sys.stderr)
        raise SystemExit(2) from None


def _parse_waypoints(text: str) -> list[tuple[float, float, float]]:
    out = []
    for i, part in enumerate(p for p in text.split(";") if p.strip()):
        try:
            x, y, th = (float(v) for v in part.split(","))
        except ValueError:
            print(f"robotctl sim: waypoint {i + 1} {part!r} is not x,y,theta", file=sys.stderr)
            raise SystemExit(2) from None
        out.append((x, y, th))
    return out


def cmd_sim(args) -> int:
    world = _load(args.world)
    if args.snapshot:
        from replay.snapshot import write_snapshot

        summary = write_snapshot(world, args.snapshot, seed=args.seed)
        print(json.dumps(summary))
        return 0
    if args.tum:
        import numpy as np

        from replay.tum import render_sequence, write_tum
        from runtime.robot import load_robot

        if args.path:
            if args.path not in world.waypoints:
                print(f"robotctl sim: world {world.name} has no path {args.path!r}; paths: {sorted(world.waypoints)}",
                      file=sys.stderr)
                return 2
            wps = world.waypoints[args.path]
        else:
            wps = _parse_waypoints(args.waypoints) if args.waypoints else None
        n = write_tum(args.tum, render_sequence(world, load_robot(), wps, args.speed, args.camera_rate,
                                                np.random.default_rng(args.seed)), name=world.name)
        print(json.dumps({"world": world.name, "frames": n, "out": str(args.tum)}))
        return 0
    env = dict(os.environ, ROBOT_SERVICE="replay", ROBOT_WORLD=str(args.world),
               ROBOT_REAL_TIME_FACTOR=str(args.rate), ROBOT_CAMERA_RATE=str(args.camera_rate),
               ROBOT_START_PAUSED=str(args.paused).lower(), ROBOT_SEED=str(args.seed),
               ROBOT_LOCKSTEP_KEYS=json.dumps(args.lockstep),
               ROBOT_BUS__CONNECT=json.dumps([args.connect or default_endpoint()]))
    os.execvpe(sys.executable, [sys.executable, "-m", "replay"], env)
    return 0  # not reached


def cmd_route(args) -> int:
    from replay.route import NoRoute, robot_route_radius, shortest_route

    world = _load(args.world)
    radius = robot_route_radius()
    try:
        goal = world.goal(args.goal)
    except KeyError as e:
        print(f"robotctl world route: {e}; goals: {sorted(world.goals)}", file=sys.stderr)
        return 2
    try:
        length, poly = shortest_route(world, radius, goal=goal[:2])
    except NoRoute as e:
        print(f"robotctl world route: {e}", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps({"world": world.name, "goal": args.goal, "length_m": round(length, 4),
                          "radius_m": round(radius, 4), "polyline": [[round(x, 4), round(y, 4)] for x, y in poly]}))
        return 0
    print(f"world {world.name}: start {tuple(round(v, 3) for v in world.start)} -> goal {args.goal!r} "
          f"{tuple(round(v, 3) for v in goal[:2])}")
    print(f"robot disc radius {radius:.3f} m (footprint radius + clearance)")
    print("route: " + " -> ".join(f"({x:.2f}, {y:.2f})" for x, y in poly))
    print(f"length: {length:.3f} m")
    return 0


def cmd_list(args) -> int:
    from replay.world import shipped_worlds

    for name in shipped_worlds():
        w = _load(name)
        print(f"{name:<14} {len(w.walls):>3} walls {len(w.objects):>3} objects  goals: {', '.join(sorted(w.goals))}")
    return 0
