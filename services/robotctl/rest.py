"""`robotctl goal X Y [THETA]`, `robotctl goals`, `robotctl status`: the robot through the REST gateway.

The gateway's address is `--api` (default $ROBOT_API_URL or http://127.0.0.1:8080); the token (for `goal`)
is `--token`, else $ROBOT_API_TOKEN, else the file $ROBOT_API_TOKEN_FILE or the one `make run` writes
(/tmp/robotstack-$USER/api-token). `--json` prints the gateway's JSON as it is.
"""

from __future__ import annotations

import getpass
import json
import os
import sys
import urllib.error
import urllib.request
from pathlib import Path

DEFAULT_API = "http://127.0.0.1:8080"


def default_token_file() -> Path:
    return Path(f"/tmp/robotstack-{os.environ.get('USER') or getpass.getuser()}") / "api-token"


class GatewayDown(OSError):
    """Nothing answers at the gateway's address."""


class ApiError(RuntimeError):
    def __init__(self, status: int, body):
        self.status, self.body = status, body
        detail = body.get("message") or body.get("detail") if isinstance(body, dict) else body
        super().__init__(f"HTTP {status}: {detail}")


def add_api_args(p, token: bool = False) -> None:
    p.add_argument("--api", default=None, metavar="URL", help=f"the gateway (default $ROBOT_API_URL or {DEFAULT_API})")
    if token:
        p.add_argument("--token", default=None, help="API token (default $ROBOT_API_TOKEN, $ROBOT_API_TOKEN_FILE "
                                                     "or the file `make run` writes)")


def api_url(args) -> str:
    return (getattr(args, "api", None) or os.environ.get("ROBOT_API_URL") or DEFAULT_API).rstrip("/")


def find_token(args) -> str | None:
    t = getattr(args, "token", None) or os.environ.get("ROBOT_API_TOKEN")
    if t:
        return t
    path = Path(os.environ.get("ROBOT_API_TOKEN_FILE") or default_token_file())
    try:
        return path.read_text().strip() or None
    except OSError:
        return None


def call(args, method: str, path: str, body=None, token: str | None = None, timeout: float = 5.0):
    """(status, JSON) of one request; GatewayDown when nothing listens; ApiError for a 4xx/5xx."""
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(f"{api_url(args)}/api/v1{path}", data=data, method=method)
    if data is not None:
        req.add_header("Content-Type", "application/json")
    if token:
        req.add_header("Authorization", f"Bearer {token}")
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return r.status, json.loads(r.read() or b"null")
    except urllib.error.HTTPError as e:
        raw = e.read()
        try:
            payload = json.loads(raw)
        except ValueError:
            payload = raw.decode(errors="replace")
        raise ApiError(e.code, payload) from None
    except (urllib.error.URLError, ConnectionError, TimeoutError) as e:
        raise GatewayDown(f"no gateway at {api_url(args)} ({getattr(e, 'reason', e)})") from None


def register(sub) -> None:
    g = sub.add_parser("goal", help="send a goal in the map frame through the REST gateway")
    g.add_argument("x", type=float, help="[m]")
    g.add_argument("y", type=float, help="[m]")
    g.add_argument("theta", type=float, nargs="?", default=None, help="[rad] (omitted: any heading)")
    g.add_argument("--tolerance-xy", type=float, default=None, help="[m] (default 0.15)")
    g.add_argument("--min-map-points", type=int, default=None, help="lambda (default the executive's; 0: off)")
    g.add_argument("--id", default=None, help="goal id (default: the gateway makes one)")
    g.add_argument("--json", action="store_true")
    add_api_args(g, token=True)
    g.set_defaults(func=cmd_goal)
    ls = sub.add_parser("goals", help="list the goals (the executive's queue, mirrored by the gateway)")
    ls.add_argument("--state", default=None, choices=["queued", "active", "succeeded", "failed", "canceled"])
    ls.add_argument("--json", action="store_true")
    add_api_args(ls, token=True)
    ls.set_defaults(func=cmd_goals)
    st = sub.add_parser("status", help="pose, tracking, mission, e-stop and services' health (REST gateway)")
    st.add_argument("--json", action="store_true")
    add_api_args(st, token=True)
    st.set_defaults(func=cmd_status)


def _fail(e: Exception) -> int:
    if isinstance(e, GatewayDown):
        print(f"robotctl: {e}. Is the stack running (`make run`)? Or pass --api URL.", file=sys.stderr)
        return 3
    print(f"robotctl: {e}", file=sys.stderr)
    return 2


def cmd_goal(args) -> int:
    body: dict = {"x": args.x, "y": args.y}
    if args.theta is not None:
        body["theta"] = args.theta
    if args.tolerance_xy is not None:
        body["tolerance_xy"] = args.tolerance_xy
    if args.min_map_points is not None:
        body["constraint"] = {"min_map_points": args.min_map_points}
    if args.id:
        body["id"] = args.id
    token = find_token(args)
    if not token:
        print("robotctl goal: no API token: pass --token or set ROBOT_API_TOKEN (`make run` prints it)",
              file=sys.stderr)
        return 2
    try:
        _, out = call(args, "POST", "/goals", body, token)
    except (GatewayDown, ApiError) as e:
        return _fail(e)
    print(json.dumps(out) if args.json else f"goal {out['id']}: {out['state']}")
    return 0


def cmd_goals(args) -> int:
    try:
        _, out = call(args, "GET", "/goals" + (f"?state={args.state}" if args.state else ""), token=find_token(args))
    except (GatewayDown, ApiError) as e:
        return _fail(e)
    if args.json:
        print(json.dumps(out))
        return 0
    if not out["goals"]:
        print("no goals")
    for g in out["goals"]:
        th = f", {g['theta']:.2f}" if g["theta"] is not None else ""
        print(f"{g['id']:<38} {g['state']:<10} ({g['x']:.2f}, {g['y']:.2f}{th})  {g['reason']}")
    return 0


def cmd_status(args) -> int:
    try:
        _, s = call(args, "GET", "/status", token=find_token(args))
    except (GatewayDown, ApiError) as e:
        return _fail(e)
    if args.json:
        print(json.dumps(s))
        return 0
    p, t, m, e = s["pose"], s["tracking"], s["mission"], s["estop"]
    pose = f"({p['x']:.2f}, {p['y']:.2f}, {p['theta']:.2f}) in map from {p['source']}" if p else "none"
    track = f"{t['state']}, {t['associated_map_points']} associated map points" if t else "none"
    stop = f"ENGAGED by {e['source']}: {e['reason']}" if e["engaged"] else "released"
    print(f"pose      {pose}")
    print(f"tracking  {track}")
    print(f"mission   {m['active_id'] or '(none active)'} {m['phase']}: {m['reason']}"
          f"{'' if m['executive_reachable'] else '  [executive not reachable]'}")
    print(f"path      {len(s['path'])} states")
    print(f"e-stop    {stop}")
    for name, h in s["services"].items():
        print(f"  {name:<14} {h['state']}{': ' + h['reason'] if h['reason'] else ''}")
    return 0
