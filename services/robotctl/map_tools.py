"""`robotctl map save FILE.yaml` and `robotctl map render OUT.png [--from FILE.yaml]`.

save: asks the mapper for a full grid snapshot (robot/map/grid/snapshot) and writes it in the ROS
map_server convention (FILE.yaml + FILE.pgm) plus one PNG per layer (thick, cost, raw); the mapper can
be seeded from it at start (ROBOT_SEED_MAP=FILE.yaml). render: a colour picture of the live grid, or of
a saved map with --from (unexplored grey, free white shaded by cost, thick obstacles light red, occupied
black, frontier blue).
"""

from __future__ import annotations

import json

from robotctl.connect import add_connect_arg, open_tool_bus
from runtime.bus import Role


def register(sub) -> None:
    p = sub.add_parser("map", help="save or render the mapper's grid")
    verbs = p.add_subparsers(dest="map_verb", metavar="VERB", required=True)
    s = verbs.add_parser("save", help="save the live grid as map_server YAML + PGM and layer PNGs")
    s.add_argument("file", help="FILE.yaml")
    s.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for the mapper")
    s.add_argument("--json", action="store_true")
    add_connect_arg(s)
    s.set_defaults(func=cmd_save)
    r = verbs.add_parser("render", help="render the live grid (or a saved map) to a PNG")
    r.add_argument("out", help="OUT.png")
    r.add_argument("--from", dest="src", default=None, help="a saved map's YAML instead of the live grid")
    r.add_argument("--scale", type=int, default=4, help="pixels per cell")
    r.add_argument("--timeout", type=float, default=5.0)
    add_connect_arg(r)
    r.set_defaults(func=cmd_render)


def fetch(args):
    """The live grid as a mapper.convert.GridMirror (one snapshot query)."""
    from mapper.convert import GridMirror
    from runtime.msgs import common, map

    bus = open_tool_bus(args, Role.TOOL)
    try:
        msg = bus.query("robot/map/grid/snapshot", common.SnapshotRequest(), map.OccupancyGrid, timeout=args.timeout)
    finally:
        bus.close()
    g = GridMirror()
    g.apply(msg)
    return g


def cmd_save(args) -> int:
    from mapper import mapfile

    try:
        g = fetch(args)
    except Exception as e:  # noqa: BLE001 - no mapper, timeout: say so
        print(f"map save: no grid from the mapper: {e}")
        return 2
    path = mapfile.save(args.file, g.layers["occupancy"], g.origin, g.resolution, g.layers,
                        {"map_id": g.map_id, "source_map_id": g.source_map_id, "version": g.version})
    rec = {"file": str(path), "map_id": g.map_id, "version": g.version, "width": g.shape[1], "height": g.shape[0],
           "resolution": g.resolution, "origin": list(g.origin)}
    print(json.dumps(rec) if args.json else f"saved {path} ({g.shape[1]}x{g.shape[0]} cells of {g.resolution} m, "
                                            f"map {g.map_id} version {g.version})")
    return 0


def cmd_render(args) -> int:
    import cv2

    from mapper import mapfile

    if args.src:
        try:
            m = mapfile.load(args.src)
        except ValueError as e:
            print(f"map render: {e}")
            return 2
        img = mapfile.render(m.state, m.layers.get("thick"), m.layers.get("cost"), scale=args.scale)
    else:
        try:
            g = fetch(args)
        except Exception as e:  # noqa: BLE001
            print(f"map render: no grid from the mapper: {e}")
            return 2
        img = mapfile.render(g.layers["occupancy"], g.layers.get("thick"), g.layers.get("cost"),
                             g.thick_occupied_at or 7, scale=args.scale)
    if not cv2.imwrite(args.out, img):
        print(f"map render: cannot write {args.out}")
        return 2
    print(f"wrote {args.out} ({img.shape[1]}x{img.shape[0]} px)")
    return 0
