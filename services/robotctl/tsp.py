"""`robotctl tsp solve FILE.tsp [--solver auto|exact|lkh|ga] [--json]`: solve a TSPLIB95 instance offline.

Distances are TSPLIB's integers (EUC_2D, CEIL_2D, ATT, GEO, EXPLICIT; see planner.tsplib). Prints the
tour with the file's 1-based node ids, starting at node 1 (the file's first node) and not repeating
it, one id per line, then `length: N`. With --json one object: name, dimension, solver, optimal,
length, tour. Exit code 2 on a file that is not valid TSPLIB95 (the message names the line).
"""

from __future__ import annotations

import json
import sys
import time


def register(sub) -> None:
    p = sub.add_parser("tsp", help="visit-order tools (TSPLIB95 files)")
    tsub = p.add_subparsers(dest="tsp_cmd", required=True)
    s = tsub.add_parser("solve", help="solve a TSPLIB95 .tsp file; prints the tour and 'length: N'")
    s.add_argument("file", help="a TSPLIB95 .tsp file (EUC_2D, CEIL_2D, ATT, GEO or EXPLICIT)")
    s.add_argument("--solver", choices=["auto", "exact", "lkh", "ga"], default="auto",
                   help="auto: exact dynamic programming up to 12 nodes, LKH beyond (default)")
    s.add_argument("--seed", type=int, default=0, help="seed of the genetic algorithm")
    s.add_argument("--json", action="store_true", help="one JSON object instead of text")
    s.set_defaults(func=cmd_solve)


def cmd_solve(args) -> int:
    from planner import tsp, tsplib

    try:
        prob = tsplib.load(args.file)
    except (OSError, tsplib.TsplibError) as e:
        print(f"robotctl tsp solve: {e}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    try:
        res = tsp.solve(prob.distances.astype(float), 0, True, args.solver, seed=args.seed)
    except tsp.TspError as e:
        print(f"robotctl tsp solve: {e}", file=sys.stderr)
        return 2
    dt = time.perf_counter() - t0
    tour = [prob.ids[i] for i in res.order]
    length = int(round(res.length))
    if args.json:
        print(json.dumps({"name": prob.name, "dimension": prob.dimension, "edge_weight_type": prob.edge_weight_type,
                          "solver": res.solver, "optimal": res.optimal, "length": length, "time_s": round(dt, 6),
                          "tour": tour}))
    else:
        for nid in tour:
            print(nid)
        print(f"length: {length}")
    return 0
