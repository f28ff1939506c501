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
