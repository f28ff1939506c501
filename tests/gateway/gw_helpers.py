"""Shared helpers of the gateway's tests: the gateway and a real executive on the in-process bus."""

from __future__ import annotations

import threading
import warnings

from executive.node import ExecutiveNode, ExecutiveSettings
from gateway.app import create_app
from gateway.node import GatewayNode, GatewaySettings
from runtime.bus import Hub, InProcBus, Qos, Role
from runtime.msgs import drive
from support.wait import wait_for

TOKEN = "test-token-0123456789abcdef"
AUTH = {"Authorization": f"Bearer {TOKEN}"}

with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    from fastapi.testclient import TestClient


class Collector:
    def __init__(self):
        self.lock = threading.Lock()
        self.items: list = []

    def __call__(self, m) -> None:
        with self.lock:
            self.items.append(m)

    def all(self) -> list:
        with self.lock:
            return list(self.items)

    def last(self):
        with self.lock:
            return self.items[-1] if self.items else None


class Rig:
    """The gateway (bus bridge + the app under TestClient) and, unless `executive=False`, the real executive
    (wall clock: the first mission becomes active and waits for a VSLAM pose that never comes)."""

    def __init__(self, tmp, executive: bool = True, **gw_settings):
        self.tmp = tmp
        self.hub = Hub()
        self.executive = None
        if executive:
            self.start_executive()
        gw_settings.setdefault("api_token", TOKEN)
        gw_settings.setdefault("db_path", tmp / "gateway.sqlite")
        self.settings = GatewaySettings(serve=False, health_period=0.2, executive_timeout=1.0, sync_period=0.2,
                                        events_status_period=0.2, **gw_settings)
        self.node = GatewayNode(InProcBus("gateway", self.hub, Role.SERVICE), self.settings)
        self.node.start()
        self.client = TestClient(create_app(self.node, self.settings), raise_server_exceptions=False)
        self.tool = InProcBus("robotctl", self.hub, Role.EVALUATOR)
        self.estops = Collector()
        self.tool.subscribe("robot/safety/estop", drive.EStop, self.estops, qos=Qos.RELIABLE)
        if executive:
            wait_for(lambda: self.node.executive_reachable, what="the executive's status at the gateway")

    def start_executive(self, **kw):
        kw.setdefault("pose_timeout", 600.0)
        s = ExecutiveSettings(state_dir=self.tmp / "executive", status_period=0.1, health_period=0.2, **kw)
        self.executive = ExecutiveNode(InProcBus("executive", self.hub), s)
        self.executive.start()
        return self.executive

    def stop_executive(self):
        self.executive.stop()
        self.executive = None

    def post(self, body, auth=True, **kw):
        return self.client.post("/api/v1/goals", json=body, headers=AUTH if auth else {}, **kw)

    def get(self, path, **kw):
        return self.client.get(f"/api/v1{path}", **kw)

    def delete(self, path, auth=True):
        return self.client.delete(f"/api/v1{path}", headers=AUTH if auth else {})

    def exec_state(self, goal_id):
        m = self.executive.queue.get(goal_id)
        return m.state.value if m else None

    def close(self):
        self.client.close()
        self.tool.close()
        self.node.stop()
        if self.executive is not None:
            self.executive.stop()


# ---- over HTTP (a real uvicorn: the gateway as a process) ---------------------------------------------------------

class Api:
    """A small HTTP client of the gateway (stdlib only): JSON in and out, the token on writes."""

    def __init__(self, port: int, token: str = TOKEN):
        self.base, self.token = f"http://127.0.0.1:{port}/api/v1", token

    def request(self, method: str, path: str, body=None, auth: bool = True, timeout: float = 10.0):
        import json
        import urllib.error
        import urllib.request

        data = None if body is None else (body if isinstance(body, bytes) else json.dumps(body).encode())
        req = urllib.request.Request(self.base + path, data=data, method=method)
        if data is not None:
            req.add_header("Content-Type", "application/json")
        if auth:
            req.add_header("Authorization", f"Bearer {self.token}")
        try:
            with urllib.request.urlopen(req, timeout=timeout) as r:
                raw, status, ctype = r.read(), r.status, r.headers.get("content-type", "")
        except urllib.error.HTTPError as e:
            raw, status, ctype = e.read(), e.code, e.headers.get("content-type", "")
        return status, (json.loads(raw) if "json" in ctype else raw)

    def up(self) -> bool:
        try:
            return self.request("GET", "/healthz", timeout=1.0)[0] == 200
        except OSError:
            return False

    def events(self, query: str = "", timeout: float = 30.0):
        """Iterate over (event, data) of /events until the server closes the stream."""
        import json
        import urllib.request

        with urllib.request.urlopen(f"{self.base}/events{query}", timeout=timeout) as r:
            kind, data = None, []
            for raw in r:
                line = raw.decode().rstrip("\r\n")
                if line.startswith("event:"):
                    kind = line[6:].strip()
                elif line.startswith("data:"):
                    data.append(line[5:].strip())
                elif not line and data:
                    yield kind, json.loads("\n".join(data))
                    kind, data = None, []


def start_gateway(stack, db, port: int, **env):
    e = {"ROBOT_PORT": str(port), "ROBOT_DB_PATH": str(db), "ROBOT_API_TOKEN": TOKEN, "ROBOT_HEALTH_PERIOD": "0.3",
         "ROBOT_SYNC_PERIOD": "0.3"}
    e.update(env)
    p = stack.start("gateway", ["-m", "gateway"], e, wait_alive=False)
    api = Api(port)
    wait_for(lambda: api.up() or p.popen.poll() is not None, timeout=60, what="the gateway's HTTP server")
    assert p.popen.poll() is None, p.output()
    return p, api


def start_executive(stack, state_dir, **env):
    e = {"ROBOT_STATE_DIR": str(state_dir), "ROBOT_STATUS_PERIOD": "0.2", "ROBOT_POSE_TIMEOUT": "600"}
    e.update(env)
    p = stack.start("executive", ["-m", "executive"], e, wait_alive=False)
    stack.wait_alive("executive", p, timeout=60)
    return p
