"""The REST API under FastAPI's TestClient, with the gateway node and the real executive on the in-process bus:
every endpoint, auth, the bad inputs (each a 4xx with a message, nothing half-written), the mirror, the
hand-over of goals accepted while the executive was down, and the latched e-stop."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest
from gw_helpers import AUTH, TOKEN, Rig, TestClient

from gateway.core import Workspace, bearer_token, token_matches
from gateway.node import GatewaySettings
from gateway.store import Store
from runtime import codec
from runtime.msgs import drive, map, slam
from runtime.settings import SettingsError, load_settings
from support.wait import wait_for


@pytest.fixture
def rig(tmp_path):
    r = Rig(tmp_path)
    yield r
    r.close()


def goal_state(rig, gid):
    r = rig.get(f"/goals/{gid}")
    return r.json()["state"] if r.status_code == 200 else None


def test_post_list_get_cancel(rig):
    r = rig.post({"x": 1.0, "y": 0.5})
    assert r.status_code == 202, r.text
    first = r.json()
    assert set(first) == {"id", "state"} and first["state"] in ("queued", "active")
    r2 = rig.post({"x": 2.0, "y": -1.0, "theta": 1.5, "tolerance_xy": 0.3, "constraint": {"min_map_points": 0},
                   "id": "second"})
    assert r2.status_code == 202 and r2.json() == {"id": "second", "state": "queued"}
    # the executive has both, in order, with what was asked
    m = rig.executive.queue.get("second")
    assert m.spec.has_theta and m.spec.theta == 1.5 and m.spec.tolerance_xy == 0.3 and m.spec.min_map_points == 0
    assert rig.executive.queue.get(first["id"]).spec.min_map_points is None  # the executive's default lambda
    wait_for(lambda: goal_state(rig, first["id"]) == "active", what="the first goal to become active")
    goals = rig.get("/goals").json()
    assert [g["id"] for g in goals["goals"]] == [first["id"], "second"]
    g = rig.get("/goals/second").json()
    assert g["state"] == "queued" and g["handed_over"] and g["origin"] == "api" and g["queue_position"] == 1
    assert g["created"].endswith("Z") and g["theta"] == 1.5 and g["min_map_points"] == 0
    assert rig.get("/goals?state=active").json()["goals"][0]["id"] == first["id"]

    c = rig.delete("/goals/second")
    assert c.status_code == 200 and c.json()["state"] == "canceled" and c.json()["cause"] == "canceled"
    assert rig.exec_state("second") == "canceled"
    again = rig.delete("/goals/second")
    assert again.status_code == 409 and again.json()["error"] == "finished" and "canceled" in again.json()["detail"]
    c = rig.delete(f"/goals/{first['id']}")  # the active one: the robot is stopped
    assert c.status_code == 200 and c.json()["state"] == "canceled"
    assert rig.delete("/goals/nope").status_code == 404
    assert rig.get("/goals/nope").json()["error"] == "unknown_id"


def test_idempotent_retry_and_duplicate_id(rig):
    a = rig.post({"x": 1.0, "y": 1.0, "id": "g-1"})
    b = rig.post({"x": 1.0, "y": 1.0, "id": "g-1"})
    assert a.status_code == b.status_code == 202 and a.json()["id"] == b.json()["id"] == "g-1"
    assert len(rig.executive.queue.missions(include_finished=True)) == 1
    c = rig.post({"x": 3.0, "y": 1.0, "id": "g-1"})
    assert c.status_code == 409 and c.json()["error"] == "duplicate_id"


BAD_GOALS = [
    (b'{"x": 1, "y": ', "body", 422),  # malformed JSON
    (b'[1, 2]', "body", 422),
    (b'{"x": "one", "y": 0}', "x", 422),  # wrong type
    (b'{"y": 0}', "x", 422),  # missing
    (b'{"x": NaN, "y": 0}', "x", 422),  # non-finite (Python's JSON reads NaN)
    (b'{"x": 0, "y": Infinity}', "y", 422),
    (b'{"x": 70, "y": 0}', "x", 422),  # outside the workspace (a setting)
    (b'{"x": 0, "y": -51}', "y", 422),
    (b'{"x": 0, "y": 0, "tolerance_xy": 0}', "tolerance_xy", 422),
    (b'{"x": 0, "y": 0, "tolerance_theta": 4}', "tolerance_theta", 422),
    (b'{"x": 0, "y": 0, "constraint": {"min_map_points": -1}}', "min_map_points", 422),
    (b'{"x": 0, "y": 0, "speed": 3}', "speed", 422),  # unknown field
    (b'{"x": 0, "y": 0, "id": "has space"}', "id", 422),
    (b'{"x": 0, "y": 0, "id": ""}', "id", 422),
    (b'\xff\xfe', "body", 422),
]


@pytest.mark.parametrize("body,field,status", BAD_GOALS)
def test_bad_goal_is_a_4xx_naming_the_field_and_writes_no_goal(rig, body, field, status):
    n0 = rig.node.store.request_count()
    r = rig.client.post("/api/v1/goals", content=body, headers={**AUTH, "Content-Type": "application/json"})
    assert r.status_code == status, r.text
    j = r.json()
    assert j["error"] == "invalid" and field in j["message"], j
    assert any(d["loc"][-1] == field or field == "body" for d in j["detail"]), j
    assert rig.node.store.goals() == [] and rig.executive.queue.missions(include_finished=True) == []
    wait_for(lambda: rig.node.store.request_count() == n0 + 1, what="the refused request in the log")
    assert rig.node.store.requests(1)[0]["status"] == status


def test_auth(rig, tmp_path):
    assert rig.post({"x": 0, "y": 0}, auth=False).status_code == 401
    r = rig.client.post("/api/v1/goals", json={"x": 0, "y": 0}, headers={"Authorization": "Bearer wrong-token"})
    assert r.status_code == 401 and r.json() == {"detail": "wrong token", "error": "unauthorized"}
    assert r.headers["www-authenticate"].startswith("Bearer")
    for h in ({"Authorization": f"Basic {TOKEN}"}, {"Authorization": TOKEN}, {"Authorization": "Bearer "}):
        assert rig.client.post("/api/v1/estop", headers=h).status_code == 401
    assert rig.delete("/estop", auth=False).status_code == 401
    assert rig.delete("/goals/x", auth=False).status_code == 401
    assert not rig.node.estop.engaged and rig.node.store.goals() == []
    assert rig.node.n["auth_failures"] >= 6
    for path in ("/goals", "/status", "/estop", "/healthz"):  # reads are open by default
        assert rig.get(path).status_code == 200, path
    # the comparison itself
    assert token_matches(TOKEN, TOKEN) and not token_matches(TOKEN[:-1], TOKEN)
    assert not token_matches("", TOKEN) and not token_matches(None, TOKEN) and not token_matches("é" * 30, TOKEN)
    assert bearer_token(f"Bearer {TOKEN}") == TOKEN and bearer_token(f"bearer  {TOKEN} ") == TOKEN
    assert bearer_token(f"Basic {TOKEN}") is None and bearer_token(None) is None


def test_reads_can_need_the_token(tmp_path):
    r = Rig(tmp_path, executive=False, protect_reads=True)
    try:
        for path in ("/goals", "/status", "/estop", "/map", "/goals/x", "/events"):
            assert r.get(path).status_code == 401, path
        assert r.get("/status", headers=AUTH).status_code == 200
        assert r.get("/healthz").status_code == 200  # probes
    finally:
        r.close()


def test_body_size_limit_and_cors(tmp_path):
    r = Rig(tmp_path, executive=False, max_body_bytes=1024)
    try:
        big = b'{"x": 0, "y": 0, "id": "' + b"a" * 5000 + b'"}'
        resp = r.client.post("/api/v1/goals", content=big, headers={**AUTH, "Content-Type": "application/json"})
        assert resp.status_code == 413 and "1024" in resp.json()["detail"]
        pre = r.client.options("/api/v1/goals", headers={"Origin": "http://evil.example",
                                                         "Access-Control-Request-Method": "POST"})
        assert "access-control-allow-origin" not in pre.headers  # CORS off
        assert "access-control-allow-origin" not in r.get("/status", headers={"Origin": "http://a.b"}).headers
    finally:
        r.close()
    r = Rig(tmp_path / "2", executive=False, cors_origins=["http://ui.local"])
    try:
        pre = r.client.options("/api/v1/goals", headers={"Origin": "http://ui.local",
                                                         "Access-Control-Request-Method": "POST"})
        assert pre.headers["access-control-allow-origin"] == "http://ui.local"
        pre = r.client.options("/api/v1/goals", headers={"Origin": "http://other",
                                                         "Access-Control-Request-Method": "POST"})
        assert "access-control-allow-origin" not in pre.headers
        # GET /status with CORS on goes through the route (and the CORS middleware), not the fast path
        got = r.get("/status", headers={"Origin": "http://ui.local"})
        assert got.status_code == 200 and got.headers["access-control-allow-origin"] == "http://ui.local"
    finally:
        r.close()


def test_unknown_routes_and_methods_are_4xx(rig):
    assert rig.get("/nothing").status_code == 404
    assert rig.client.put("/api/v1/goals", headers=AUTH).status_code == 405
    assert rig.get("/map.png?layers=bogus").status_code == 422
    assert rig.get("/map.png?scale=0").status_code == 422
    assert rig.get("/events?types=nope").status_code == 422
    assert rig.get("/goals?state=lost").status_code == 422
    assert rig.client.post("/api/v1/estop", content=b"{", headers={**AUTH, "Content-Type": "application/json"}
                           ).status_code == 422


def test_goal_waits_for_a_down_executive_and_is_handed_over(tmp_path):
    r = Rig(tmp_path, executive=False)
    try:
        a = r.post({"x": 1.0, "y": 0.0, "id": "early"})
        b = r.post({"x": 2.0, "y": 0.0, "id": "later"})
        assert a.status_code == b.status_code == 202 and a.json()["state"] == "queued"
        g = r.get("/goals/early").json()
        assert not g["handed_over"] and "executive" in g["reason"]
        assert [x.id for x in r.node.store.goals()] == ["early", "later"]  # durable before the reply
        r.start_executive()
        wait_for(lambda: r.get("/goals/later").json()["handed_over"], what="the hand-over")
        q = r.executive.queue
        assert [m.id for m in q.missions(include_finished=True)] == ["early", "later"]  # in acceptance order
        wait_for(lambda: goal_state(r, "early") == "active", what="the mirror of the active goal")
        # the executive goes away: a cancel cannot be carried out (the e-stop always can)
        r.stop_executive()
        wait_for(lambda: not r.node.executive_reachable, what="the executive to be seen gone")
        c = r.delete("/goals/later")
        assert c.status_code == 503 and c.json()["error"] == "executive_unreachable"
        assert r.post({"x": 0, "y": 0, "id": "x"}).status_code == 202
        assert r.delete("/goals/x").json()["state"] == "canceled"  # never handed over: canceled here
    finally:
        r.close()


def test_estop_latched_engage_from_any_operator_release_only_through_the_api(rig):
    gid = rig.post({"x": 1.0, "y": 0.0}).json()["id"]
    wait_for(lambda: goal_state(rig, gid) == "active", what="the goal to become active")
    queued = rig.post({"x": 2.0, "y": 0.0}).json()["id"]
    e = rig.client.post("/api/v1/estop", json={"reason": "test"}, headers=AUTH)
    assert e.status_code == 200 and e.json()["engaged"] and e.json()["reason"] == "test"
    wait_for(lambda: goal_state(rig, gid) == "failed" and goal_state(rig, queued) == "canceled",
             what="the e-stop to end the missions")
    assert rig.get(f"/goals/{gid}").json()["cause"] == "estop"
    r = rig.post({"x": 1.0, "y": 0.0})
    assert r.status_code == 409 and r.json()["error"] == "estop_engaged"
    # republished (latched) while engaged
    n = len(rig.estops.all())
    wait_for(lambda: len(rig.estops.all()) >= n + 2 and rig.estops.last().engaged, what="2 Hz republishing")
    # a release on the bus is not adopted: the gateway re-engages
    pub = rig.tool.publisher("robot/safety/estop", drive.EStop)
    pub.put(drive.EStop(engaged=False, source="robotctl:someone"))
    wait_for(lambda: rig.node.n["estop_foreign_release_ignored"] == 1, what="the foreign release")
    assert rig.node.estop.engaged and rig.get("/estop").json()["engaged"]
    wait_for(lambda: rig.estops.last().engaged and rig.estops.last().source.startswith("gateway"),
             what="the gateway to re-engage")
    d = rig.delete("/estop")
    assert d.status_code == 200 and not d.json()["engaged"]
    wait_for(lambda: not rig.estops.last().engaged, what="the release on the bus")
    assert rig.post({"x": 1.0, "y": 0.0}).status_code == 202
    # an engage from another operator on the bus is adopted, and persisted
    pub.put(drive.EStop(engaged=True, source="robotctl:someone", reason="hand on the button"))
    wait_for(lambda: rig.node.estop.engaged, what="the bus engage to be adopted")
    est = rig.get("/estop").json()
    assert est["source"] == "robotctl:someone" and est["reason"] == "hand on the button"
    assert Store(rig.settings.db_path).estop().engaged


def test_a_goal_right_after_a_release_waits_for_the_executive_to_see_the_release(rig):
    """The bus orders no two keys: a goal sent just after DELETE /estop can reach the executive before the release.
    Here the executive has not seen it (still engaged): the gateway tells it again and the goal is accepted."""
    rig.executive.queue.estop(True, 0.0, "an engage whose release is still on its way")
    assert not rig.node.estop.engaged
    r = rig.post({"x": 1.0, "y": 0.0})
    assert r.status_code == 202, r.json()
    assert not rig.executive.queue.estop_engaged


def test_an_engage_is_on_the_bus_before_it_is_on_disk_and_a_release_after(rig, monkeypatch):
    import threading

    from gateway.store import StoreError

    real_write, disk = rig.node.store.write, threading.Event()

    def slow_write(*a, **kw):  # a disk that takes its time
        assert disk.wait(10), "the test did not let the write go"
        return real_write(*a, **kw)

    monkeypatch.setattr(rig.node.store, "write", slow_write)
    replies = []
    t = threading.Thread(target=lambda: replies.append(rig.client.post("/api/v1/estop", json={"reason": "r"},
                                                                       headers=AUTH)))
    t.start()
    try:  # the wheels are told to stop while the database write has not even started
        wait_for(lambda: (m := rig.estops.last()) is not None and m.engaged and m.reason == "r",
                 what="the engage on the bus before the write")
        assert not replies and not Store(rig.settings.db_path).estop()
    finally:
        disk.set()
        t.join(10)
    assert replies[0].status_code == 200 and replies[0].json()["engaged"]
    assert Store(rig.settings.db_path).estop().engaged and rig.node.n["estop_engaged"] == 1

    def failing_write(*a, **kw):
        raise StoreError("cannot write the gateway database: disk I/O error")

    monkeypatch.setattr(rig.node.store, "write", failing_write)
    d = rig.delete("/estop")  # a release that cannot be recorded does not happen
    assert d.status_code == 503 and d.json()["error"] == "database"
    assert rig.node.estop.engaged and rig.get("/estop").json()["engaged"] and rig.estops.last().engaged
    monkeypatch.setattr(rig.node.store, "write", real_write)
    assert rig.delete("/estop").status_code == 200
    wait_for(lambda: not rig.estops.last().engaged, what="the release on the bus")
    monkeypatch.setattr(rig.node.store, "write", failing_write)
    e = rig.client.post("/api/v1/estop", json={"reason": "no disk"}, headers=AUTH)
    assert e.status_code == 503 and "disk I/O error" in e.json()["detail"]  # not recorded, and said so ...
    assert rig.node.estop.engaged and rig.estops.last().engaged  # ... but the robot is stopped all the same
    wait_for(lambda: rig.get("/status").json()["estop"]["engaged"], what="the engage in /status")


def test_status_and_map(rig):
    assert rig.get("/map").status_code == 404 and rig.get("/map.png").json()["error"] == "no_map"
    pubs = InputPubs(rig)
    pubs.pose(1.0, 2.0, 0.5)
    pubs.tracking(250)
    pubs.grid()
    st = wait_for(lambda: (s := rig.get("/status").json())["pose"] and s["tracking"] and "executive" in s["services"]
                  and s, what="status inputs")
    assert st["pose"] == {**st["pose"], "x": 1.0, "y": 2.0, "theta": 0.5, "frame": "map", "source": "vslam"}
    assert st["tracking"]["state"] == "ok" and st["tracking"]["associated_map_points"] == 250
    assert st["mission"]["executive_reachable"] and st["mission"]["phase"] == "idle"
    assert st["services"]["executive"]["state"] == "ok" and st["estop"]["engaged"] is False
    info = wait_for(lambda: (r := rig.get("/map")).status_code == 200 and r.json(), what="the grid")
    assert info == {"map_id": "m1", "version": 3, "frame": "map", "resolution": 0.05, "origin_x": -1.0,
                    "origin_y": -2.0, "width": 40, "height": 60, "layers": ["cost", "occupancy", "thick"]}
    r = rig.get("/map.png?scale=2")
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"
    img = cv2.imdecode(np.frombuffer(r.content, np.uint8), cv2.IMREAD_COLOR)
    assert img.shape == (120, 80, 3)
    # the robot is drawn at (1, 2): column (1 - -1) / 0.05 * 2 = 80 -> the right edge; row (60 - 80) * 2 < 0: off
    # the picture, so draw it inside: pose (0, 0) -> col 40, row (60 - 40) * 2 = 40
    pubs.pose(0.0, 0.0, 0.0)
    wait_for(lambda: rig.get("/status").json()["pose"]["x"] == 0.0, what="the new pose")
    img = cv2.imdecode(np.frombuffer(rig.get("/map.png?scale=2").content, np.uint8), cv2.IMREAD_COLOR)
    near = img[40 - 8:40 + 9, 40 - 8:40 + 9].reshape(-1, 3).astype(int)
    assert robot_pixels(near) > 5  # the robot's red near its cell
    plain = cv2.imdecode(np.frombuffer(rig.get("/map.png?scale=2&robot=false&layers=occupancy").content, np.uint8),
                         cv2.IMREAD_COLOR)
    assert robot_pixels(plain.reshape(-1, 3).astype(int)) == 0


class FakeStatus:
    """A backend with a status generation and a view that counts how often it was built."""

    def __init__(self):
        self.status_generation, self.builds = 0, 0

    def status_view(self):
        self.builds += 1
        return {"build": self.builds, "age": math.inf}


def test_status_body_is_built_once_per_change_and_at_most_max_age_old():
    from gateway.app import StatusCache

    b = FakeStatus()
    cache = StatusCache(b, max_age=60.0)
    first = cache.body()
    assert cache.body() is first and b.builds == 1  # nothing changed: the same bytes, not built again
    assert json.loads(first) == {"build": 1, "age": "inf"}  # JSON-safe as every response
    b.status_generation = 7  # a bus input
    assert json.loads(cache.body())["build"] == 2 and cache.body() is cache.body() and b.builds == 2
    fresh = StatusCache(b, max_age=0.0)  # ages and time-outs move with the clock alone: rebuilt when too old
    assert [json.loads(fresh.body())["build"] for _ in range(3)] == [3, 4, 5]


def test_open_status_is_served_before_the_router_with_the_routes_bytes_and_headers(rig):
    inner = TestClient(rig.client.app.app)  # the FastAPI app without the outer middleware: the route itself
    before = rig.node.counters()["requests"]
    fast, route = rig.get("/status"), inner.get("/api/v1/status")
    assert fast.status_code == route.status_code == 200
    assert fast.json().keys() == route.json().keys()  # the same cache (bus inputs may move it in between)
    assert fast.headers["content-type"] == route.headers["content-type"] == "application/json"
    assert int(fast.headers["content-length"]) == len(fast.content)
    assert rig.node.counters()["requests"] == before + 1  # counted (only the outer one passes the counter)
    assert rig.get("/status?anything=1").json().keys() == fast.json().keys()  # as the route: a query is ignored
    assert rig.client.post("/api/v1/status", headers=AUTH).status_code == 405  # other methods: the router


def test_status_shows_a_bus_input_at_once_however_long_the_cache_may_keep_it(tmp_path):
    r = Rig(tmp_path, executive=False, status_max_age=1.0)
    try:
        pubs = InputPubs(r)
        for x in (1.0, 2.0, 3.0):
            assert r.get("/status").status_code == 200  # a body in the cache now, kept up to 1 s
            pubs.pose(x, 0.0, 0.0)
            wait_for(lambda x=x: (r.node.status_view()["pose"] or {}).get("x") == x, what="the pose at the gateway")
            assert r.get("/status").json()["pose"]["x"] == x  # the first request after it, not a second later
    finally:
        r.close()


def test_status_never_waits_for_a_database_write(tmp_path):
    import threading

    r = Rig(tmp_path, executive=False)
    try:
        pubs = InputPubs(r)
        got, writing, done = [], threading.Event(), threading.Event()

        def slow_write():  # what a goal's or an e-stop's write does: the disk under the node's mutex
            with r.node._mutex:
                writing.set()
                done.wait(60)  # until the test has its answer (or gave up)

        w = threading.Thread(target=slow_write)
        w.start()
        try:
            assert writing.wait(5)
            pubs.pose(4.0, 0.0, 0.0)  # the bus inputs go on ...
            wait_for(lambda: (r.node._pose or ((None,),))[0][0] == 4.0, timeout=5.0,
                     what="the pose at the gateway during the write")
            t = threading.Thread(target=lambda: got.append(r.get("/status")), daemon=True)
            t.start()
            t.join(5)  # ... and /status is built and answered meanwhile
            assert got and got[0].json()["pose"]["x"] == 4.0, "GET /status waited for the database write"
        finally:
            done.set()
            w.join(5)
    finally:
        r.close()


def robot_pixels(px):
    b, g, r = px[:, 0], px[:, 1], px[:, 2]
    return int(((r > 150) & (g < 110) & (b < 110)).sum())


class InputPubs:
    """What VSLAM and the mapper would publish."""

    def __init__(self, rig):
        from runtime.bus import InProcBus

        self.vslam = InProcBus("vslam", rig.hub)
        self.mapper = InProcBus("mapper", rig.hub)
        self.p_pose = self.vslam.publisher("robot/vslam/pose", slam.VslamPose)
        self.p_tr = self.vslam.publisher("robot/vslam/tracking", slam.TrackingState)
        self.p_grid = self.mapper.publisher("robot/map/grid", map.OccupancyGrid)

    def pose(self, x, y, th):
        m = slam.VslamPose(state=slam.TRACKING_STATE_OK)
        m.pose2d_map_base.x, m.pose2d_map_base.y, m.pose2d_map_base.theta = x, y, th
        self.p_pose.put(m)

    def tracking(self, n):
        self.p_tr.put(slam.TrackingState(state=slam.TRACKING_STATE_OK, associated_map_points=n, map_points=900))

    def grid(self):
        h, w = 60, 40
        occ = np.ones((h, w), np.uint8)
        occ[:, :3] = 2
        m = map.OccupancyGrid(resolution=0.05, width=w, height=h, thick_occupied_at=7)
        m.version.map_id, m.version.version, m.version.full_snapshot = "m1", 3, True
        m.origin.x, m.origin.y = -1.0, -2.0
        for name, a in (("occupancy", occ), ("thick", np.zeros((h, w), np.uint8)),
                        ("cost", np.zeros((h, w), np.uint8))):
            ly = m.layers.add(name=name)
            ly.data.CopyFrom(codec.to_ndarray(a))
        self.p_grid.put(m)


def test_restart_keeps_goals_and_asks_the_executive(tmp_path):
    r = Rig(tmp_path)
    try:
        a = r.post({"x": 1.0, "y": 0.0, "id": "a"}).json()
        r.post({"x": 2.0, "y": 0.0, "id": "b"})
        wait_for(lambda: goal_state(r, "a") == "active", what="a active")
        r.node.stop()  # (kill -9 over HTTP is in test_http.py)
        r.executive.queue.cancel("b", 0.0)  # what happens while the gateway is away
        r.executive.publish_status()
        from gateway.app import create_app
        from gateway.node import GatewayNode
        from runtime.bus import InProcBus, Role

        r.node = GatewayNode(InProcBus("gateway", r.hub, Role.SERVICE), r.settings)
        r.node.start()
        r.client = type(r.client)(create_app(r.node, r.settings))
        assert {g.id for g in r.node.goals.values()} == {"a", "b"}  # from the database at once
        wait_for(lambda: goal_state(r, "b") == "canceled", what="the mirror after the restart")
        assert goal_state(r, "a") == "active" and a["id"] == "a"
        assert len(r.executive.queue.missions(include_finished=True)) == 2  # nothing submitted again
    finally:
        r.close()


def test_settings_need_a_token(tmp_path, monkeypatch):
    monkeypatch.delenv("ROBOT_API_TOKEN", raising=False)
    with pytest.raises(SettingsError, match="ROBOT_API_TOKEN"):
        load_settings(GatewaySettings)
    with pytest.raises(SettingsError, match="shorter than 16"):
        load_settings(GatewaySettings, api_token="short")
    f = tmp_path / "token"
    f.write_text(TOKEN + "\n")
    monkeypatch.setenv("ROBOT_API_TOKEN_FILE", str(f))
    assert load_settings(GatewaySettings).token == TOKEN
    made = tmp_path / "sub" / "made"  # absent: a new random token is written there, readable by its owner only
    monkeypatch.setenv("ROBOT_API_TOKEN_FILE", str(made))
    t = load_settings(GatewaySettings).token
    assert len(t) >= 16 and made.read_text().strip() == t and (made.stat().st_mode & 0o777) == 0o600
    assert load_settings(GatewaySettings).token == t  # the same next time
    monkeypatch.setenv("ROBOT_API_TOKEN", "")  # compose's default: the file decides
    assert load_settings(GatewaySettings).token == t
    monkeypatch.setenv("ROBOT_API_TOKEN_FILE", str(tmp_path))  # a directory
    with pytest.raises(SettingsError, match="api_token_file"):
        load_settings(GatewaySettings)
    monkeypatch.setenv("ROBOT_API_TOKEN", TOKEN)
    monkeypatch.setenv("ROBOT_WORKSPACE__X_MIN", "5")
    monkeypatch.setenv("ROBOT_WORKSPACE__X_MAX", "1")
    with pytest.raises(SettingsError, match="workspace"):
        load_settings(GatewaySettings, api_token_file=None)


def test_workspace_problems():
    w = Workspace(-1, 1, -2, 2)
    assert w.problems(0, 0) == [] and w.problems(1, 2) == []
    assert [f for f, _ in w.problems(1.01, -3)] == ["x", "y"]
    assert [f for f, _ in w.problems(math.nan, 0)] == ["x"]
