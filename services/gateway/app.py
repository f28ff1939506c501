"""The REST API (FastAPI): /api/v1 goals, status, map, e-stop, events, healthz; OpenAPI at /docs.

`create_app(backend, settings)` builds the app around a backend (the gateway node) so that the same
app runs in uvicorn inside the node and under FastAPI's TestClient in tests. Writes need
`Authorization: Bearer <token>` (compared in constant time); reads too when `protect_reads` is set;
/healthz is always open (probes). Every bad input is a 4xx with a message (`detail`) and a code
(`error`), never a 5xx; request bodies beyond `max_body_bytes` are refused with 413; CORS is off unless
`cors_origins` names origins. Every write request and every refused request is logged in the database
with its outcome (a goal and the request that made it in one transaction).
"""

import asyncio
import json
import math
import time
from collections.abc import AsyncIterable
from typing import Annotated, Any, Protocol

from fastapi import Depends, FastAPI, Header, Path, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import JSONResponse, Response
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from fastapi.sse import EventSourceResponse, ServerSentEvent
from pydantic import Field, create_model
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException as StarletteHTTPException

from gateway import convert, models
from gateway.core import EStopState, GoalRecord, Refused, Workspace, token_matches
from gateway.events import EventHub
from gateway.mapimage import LAYERS
from gateway.store import Request as LogRow
from gateway.store import StoreError, body_text

PREFIX = "/api/v1"
STATUS_PATH = f"{PREFIX}/status"
JSON = b"application/json"
EVENT_KINDS = ("goal", "status", "estop", "health")
READ_METHODS = ("GET", "HEAD", "OPTIONS")
BEARER = HTTPBearer(auto_error=False, description="the API token (ROBOT_API_TOKEN)")
GoalId = Annotated[str, Path(description="the goal's id", max_length=200)]


class Backend(Protocol):
    """What the app needs from the gateway (GatewayNode implements it)."""

    workspace: Workspace
    events: EventHub
    mirror_revision: int
    status_generation: int  # moves after every change of what status_view() shows

    def submit(self, g: GoalRecord, req: LogRow) -> GoalRecord: ...
    def cancel(self, goal_id: str, req: LogRow) -> GoalRecord: ...
    def list_goals(self, state: str | None = None) -> list[GoalRecord]: ...
    def goal(self, goal_id: str) -> GoalRecord | None: ...
    def stop_now(self, source: str, reason: str) -> None: ...
    def set_estop(self, engaged: bool, source: str, reason: str, req: LogRow | None) -> EStopState: ...
    def status_view(self) -> dict: ...
    def map_info(self) -> dict | None: ...
    def map_png(self, layers: tuple[str, ...], scale: int, path: bool, robot: bool) -> bytes | None: ...
    def healthz(self) -> dict: ...
    def refused_request(self, req: LogRow) -> None: ...
    def count_request(self, status: int) -> None: ...

    @property
    def estop(self) -> EStopState: ...


class ApiError(StarletteHTTPException):
    def __init__(self, status: int, error: str, detail: str, headers: dict | None = None):
        super().__init__(status, detail, headers)
        self.error = error


ERRORS = {401: {"model": models.Error, "description": "missing or wrong token"},
          404: {"model": models.Error}, 409: {"model": models.Error}, 413: {"model": models.Error},
          422: {"description": "invalid input (the field is named)"}, 429: {"model": models.Error},
          503: {"model": models.Error, "description": "the executive is not reachable, or the database cannot be "
                                                          "written (an e-stop engage is in effect all the same)"}}


def _pick(*codes: int) -> dict:
    return {c: ERRORS[c] for c in codes}


def _client(request: Request) -> str:
    c = request.client
    return f"{c.host}:{c.port}" if c else "?"


def _row(request: Request, status: int, body: str = "") -> LogRow:
    return LogRow(request.method, request.url.path, _client(request), status, "", body=body)


def _clean(v: Any) -> Any:
    """JSON-safe: non-finite floats become their name (a 422 may echo them), bytes become text."""
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    if isinstance(v, bytes):
        return v.decode("utf-8", "replace")
    if isinstance(v, dict):
        return {str(k): _clean(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_clean(x) for x in v]
    if v is None or isinstance(v, str | int | float | bool):
        return v
    return str(v)


class StatusCache:
    """GET /status is the hot read (dashboards and fleet systems poll it): its JSON body is built once per change
    of what it shows (the backend's status_generation, moved by every bus input and e-stop change) and at most
    `max_age` seconds old otherwise (its ages and time-outs move with the clock alone), then served as the same
    bytes, without a lock, to every request until then. Two requests that both find it stale may both build it:
    harmless, the later one is kept."""

    def __init__(self, backend: Backend, max_age: float):
        self.backend, self.max_age = backend, max_age
        self._entry: tuple[int, float, bytes] = (-1, -math.inf, b"")
        self.builds = 0

    def body(self) -> bytes:
        gen = self.backend.status_generation  # before the view: a change after this moves it again
        now = time.monotonic()
        seen, built, body = self._entry
        if seen == gen and now - built < self.max_age:
            return body
        body = json.dumps(_clean(self.backend.status_view()), ensure_ascii=False, allow_nan=False,
                          separators=(",", ":")).encode()
        self._entry = (gen, now, body)
        self.builds += 1
        return body


def _validation_detail(errors) -> list[dict]:
    return [{"loc": [_clean(p) for p in e.get("loc", ())], "msg": str(e.get("msg", "")), "type": str(e.get("type", ""))}
            for e in errors]


def _where(d: dict) -> str:
    if d["type"] == "json_invalid":
        return f"body (character {d['loc'][-1]})" if len(d["loc"]) > 1 else "body"
    return ".".join(str(p) for p in d["loc"] if p != "body") or "body"


def _validation_response(detail: list[dict]) -> JSONResponse:
    summary = "; ".join(f"{_where(d)}: {d['msg']}" for d in detail)
    return JSONResponse({"detail": detail, "error": "invalid", "message": summary}, status_code=422)


def _list_pattern(names) -> str:
    one = "|".join(names)
    return rf"^({one})(,({one}))*$"


def _event_kinds(types: Annotated[str | None, Query(max_length=100, pattern=_list_pattern(EVENT_KINDS),
                                                   description="comma-separated of goal, status, estop, health "
                                                               "(default: all)")] = None) -> frozenset[str] | None:
    if not types:
        return None
    kinds = frozenset(x.strip() for x in types.split(",") if x.strip())
    bad = sorted(kinds - set(EVENT_KINDS))
    if bad:
        raise RequestValidationError([{"loc": ("query", "types"), "type": "value_error",
                                       "msg": f"unknown event type(s) {bad}; choose from {list(EVENT_KINDS)}"}])
    return kinds or None


def create_app(backend: Backend, settings) -> FastAPI:
    token: str = settings.token
    app = FastAPI(title="robotstack gateway", version="1",
                  description="Goals, status, map, e-stop and events of the robot. Goals are in the `map` frame "
                              "(metres, radians). Writes need `Authorization: Bearer <token>` (ROBOT_API_TOKEN).",
                  max_body_size=settings.max_body_bytes)
    def require_token(cred: Annotated[HTTPAuthorizationCredentials | None, Depends(BEARER)]) -> None:
        given = cred.credentials if cred is not None else None
        if given is None:
            raise ApiError(401, "unauthorized", "missing token: send Authorization: Bearer <token> "
                                                "(ROBOT_API_TOKEN)", {"WWW-Authenticate": "Bearer"})
        if not token_matches(given, token):
            raise ApiError(401, "unauthorized", "wrong token", {"WWW-Authenticate": 'Bearer error="invalid_token"'})

    # the workspace bounds (a setting) are part of the schema: a goal outside is a 422 naming the field
    ws = backend.workspace
    goal_body = create_model(
        "GoalRequest", __base__=models.GoalRequest, __doc__=models.GoalRequest.__doc__,
        x=(models.Finite, Field(ge=ws.x_min, le=ws.x_max, description="[m], map frame, within the workspace")),
        y=(models.Finite, Field(ge=ws.y_min, le=ws.y_max, description="[m], map frame, within the workspace")))
    write = [Depends(require_token)]
    read = write if settings.protect_reads else []
    status_cache = StatusCache(backend, settings.status_max_age)

    # ---- errors: a message and a code, never a 5xx for bad input; refused requests are logged ------------
    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError):
        return _validation_response(_validation_detail(exc.errors()))

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, exc: StarletteHTTPException):
        if exc.status_code == 400:  # a body that does not parse (bad bytes, bad encoding)
            return _validation_response([{"loc": ["body"], "msg": f"cannot parse the body: {exc.detail}",
                                          "type": "json_invalid"}])
        error = getattr(exc, "error", None) or {404: "not_found", 405: "method_not_allowed",
                                                413: "too_large"}.get(exc.status_code, "http_error")
        detail = exc.detail if isinstance(exc.detail, str) else str(exc.detail)
        headers = dict(exc.headers or {})
        if exc.status_code == 413:
            detail = f"request body larger than {settings.max_body_bytes} bytes"
        if exc.status_code == 405:
            allowed = sorted({m for r in app.routes if getattr(r, "path_regex", None) is not None
                              and r.path_regex.match(request.url.path) for m in (getattr(r, "methods", None) or ())})
            headers["Allow"] = ", ".join(allowed)
        return JSONResponse({"detail": detail, "error": error}, status_code=exc.status_code, headers=headers or None)

    @app.exception_handler(StoreError)
    async def _database(request: Request, exc: StoreError):  # the health says degraded, with the reason
        return JSONResponse({"detail": str(exc), "error": "database"}, status_code=503, headers={"Retry-After": "2"})

    @app.exception_handler(Refused)
    async def _refused(request: Request, exc: Refused):
        headers = {"Retry-After": "2"} if exc.http_status in (429, 503) else None
        return JSONResponse({"detail": exc.reason, "error": exc.error.value}, status_code=exc.http_status,
                            headers=headers)

    # ---- goals ---------------------------------------------------------------------------------------
    @app.post(f"{PREFIX}/goals", status_code=202, response_model=models.GoalAccepted, dependencies=write,
              responses=_pick(401, 409, 413, 422, 429, 503), tags=["goals"],
              summary="send a goal (map frame); the executive queues it")
    def post_goal(request: Request, body: goal_body):  # type: ignore[valid-type]
        problems = backend.workspace.problems(body.x, body.y)
        if problems:
            raise RequestValidationError([{"loc": ("body", f), "msg": m, "type": "value_error.workspace"}
                                          for f, m in problems])
        g = GoalRecord(id=body.id or "", x=body.x, y=body.y, theta=body.theta, tolerance_xy=body.tolerance_xy,
                       tolerance_theta=body.tolerance_theta,
                       min_map_points=body.constraint.min_map_points if body.constraint is not None else None)
        request.state.logged = True
        g = backend.submit(g, _row(request, 202, body.model_dump_json(exclude_none=True)))
        return JSONResponse({"id": g.id, "state": g.state.value}, status_code=202)

    @app.get(f"{PREFIX}/goals", response_model=models.GoalList, dependencies=read, responses=_pick(401, 422),
             tags=["goals"], summary="every goal the executive has (mirrored), in acceptance order")
    def get_goals(state: Annotated[models.StateName | None, Query(description="only goals in this state")] = None):
        return JSONResponse({"goals": [convert.goal_view(g) for g in backend.list_goals(state)],
                             "queue_revision": backend.mirror_revision})

    @app.get(f"{PREFIX}/goals/{{goal_id}}", response_model=models.Goal, dependencies=read,
             responses=_pick(401, 404, 422), tags=["goals"], summary="one goal")
    def get_goal(goal_id: GoalId):
        g = backend.goal(goal_id)
        if g is None:
            raise ApiError(404, "unknown_id", f"no goal {goal_id!r}")
        return JSONResponse(convert.goal_view(g))

    @app.delete(f"{PREFIX}/goals/{{goal_id}}", response_model=models.Goal, dependencies=write,
                responses=_pick(401, 404, 409, 422, 503), tags=["goals"],
                summary="cancel a goal (a queued one at once; the active one stops the robot)")
    def delete_goal(request: Request, goal_id: GoalId):
        request.state.logged = True
        return JSONResponse(convert.goal_view(backend.cancel(goal_id, _row(request, 200))))

    # ---- e-stop --------------------------------------------------------------------------------------
    @app.get(f"{PREFIX}/estop", response_model=models.EStop, dependencies=read, responses=_pick(401),
             tags=["e-stop"], summary="the latched e-stop")
    def get_estop():
        return JSONResponse(convert.estop_view(backend.estop))

    @app.post(f"{PREFIX}/estop", response_model=models.EStop, dependencies=write,
              responses=_pick(401, 413, 422, 503), tags=["e-stop"],
              summary="engage the e-stop (latched until DELETE /estop)")
    async def post_estop(request: Request, body: models.EStopRequest | None = None):
        request.state.logged = True
        reason = body.reason if body is not None else ""
        source = f"api {_client(request)}"
        backend.stop_now(source, reason)  # on the event loop, at once: in memory and on the bus, no disk
        e = await run_in_threadpool(backend.set_estop, True, source, reason,  # then recorded (the disk)
                                    _row(request, 200, body.model_dump_json() if body else ""))
        return JSONResponse(convert.estop_view(e))

    @app.delete(f"{PREFIX}/estop", response_model=models.EStop, dependencies=write, responses=_pick(401, 503),
                tags=["e-stop"], summary="release the e-stop (the robot waits for a new command)")
    def delete_estop(request: Request):
        request.state.logged = True
        return JSONResponse(convert.estop_view(backend.set_estop(False, f"api {_client(request)}", "released",
                                                                 _row(request, 200))))

    # ---- status, map, events, health ---------------------------------------------------------------------
    @app.get(f"{PREFIX}/status", response_model=models.Status, dependencies=read, responses=_pick(401),
             tags=["status"], summary="pose, tracking, path, mission, e-stop and services' health")
    async def get_status():  # on the event loop: no thread hop for a cached body (see StatusCache)
        return Response(status_cache.body(), media_type="application/json")

    @app.get(f"{PREFIX}/map", response_model=models.MapInfo, dependencies=read, responses=_pick(401, 404),
             tags=["map"], summary="the grid's geometry: turn a click on /map.png into a goal")
    def get_map():
        info = backend.map_info()
        if info is None:
            raise ApiError(404, "no_map", "no grid from the mapper yet")
        return JSONResponse(info)

    @app.get(f"{PREFIX}/map.png", response_class=Response, dependencies=read,
             responses={200: {"content": {"image/png": {}}, "description": "the grid as a picture"},
                        **_pick(401, 404, 422)}, tags=["map"],
             summary="the grid with the chosen layers, the path and the robot")
    def get_map_png(layers: Annotated[str, Query(description=f"comma-separated, of {', '.join(LAYERS)}",
                                                 max_length=100, pattern=_list_pattern(LAYERS))] = ",".join(LAYERS),
                    scale: Annotated[int, Query(ge=1, le=8, description="pixels per cell")] = 4,
                    path: bool = True, robot: bool = True):
        chosen = tuple(x.strip() for x in layers.split(",") if x.strip())
        bad = [x for x in chosen if x not in LAYERS]
        if bad or not chosen:
            raise RequestValidationError([{"loc": ("query", "layers"), "type": "value_error",
                                           "msg": f"unknown layer(s) {bad}; choose from {list(LAYERS)}" if bad
                                           else "no layer chosen"}])
        png = backend.map_png(chosen, scale, path, robot)
        if png is None:
            raise ApiError(404, "no_map", "no grid from the mapper yet")
        return Response(png, media_type="image/png")

    @app.get(f"{PREFIX}/events", response_class=EventSourceResponse, dependencies=read, responses=_pick(401, 422),
             tags=["events"], summary="server-sent events: goal, status, estop and health changes")
    async def get_events(kinds: Annotated[frozenset[str] | None, Depends(_event_kinds)],
                         duration: Annotated[float, Query(ge=0, le=86400, allow_inf_nan=False,
                                                          description="close after [s]; 0: stay open")] = 0,
                         last_event_id: Annotated[str | None, Header(max_length=40)] = None
                         ) -> AsyncIterable[ServerSentEvent]:
        last = int(last_event_id) if last_event_id and last_event_id.isdigit() else None
        limit = duration or settings.events_max_duration
        if settings.events_max_duration:
            limit = min(limit, settings.events_max_duration)
        loop = asyncio.get_running_loop()
        end = loop.time() + limit if limit else None
        stream = backend.events.open(kinds, last)
        try:
            if last is None:  # the state now, then the changes
                now_id = str(backend.events.last_id)
                if kinds is None or "estop" in kinds:
                    yield ServerSentEvent(event="estop", data=convert.estop_view(backend.estop), id=now_id,
                                          retry=2000)
                if kinds is None or "status" in kinds:
                    yield ServerSentEvent(event="status", data=_clean(backend.status_view()), id=now_id)
            while True:
                wait = 15.0 if end is None else end - loop.time()
                if wait <= 0:
                    break
                try:
                    ev = await asyncio.wait_for(stream.queue.get(), timeout=min(wait, 15.0))
                except TimeoutError:
                    continue
                yield ServerSentEvent(event=ev.kind, data=_clean(ev.data), id=str(ev.id))
        finally:
            backend.events.close(stream)

    @app.get(f"{PREFIX}/healthz", response_model=models.Healthz, tags=["status"],
             summary="is the gateway up (always open, for probes)")
    def healthz():
        return JSONResponse(backend.healthz())

    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=list(settings.cors_origins),
                           allow_methods=["GET", "POST", "DELETE"], allow_headers=["Authorization", "Content-Type"])
    # GET /status, open and without CORS, is answered by the outer middleware itself from the same cache: the
    # route's response bytes and headers, without FastAPI's routing, dependencies and middleware stack (a third
    # of the CPU per request; the route stays, for the schema and for protected reads or CORS)
    fast_status = status_cache if not (settings.protect_reads or settings.cors_origins) else None
    return RequestLog(app, backend, settings.max_body_bytes, fast_status)


class RequestLog:
    """ASGI middleware: log every write and every refused request the handlers did not log themselves;
    refuse a declared body beyond the limit with a JSON 413 at once (a chunked one is cut off by FastAPI's
    own limit of the same size)."""

    def __init__(self, app: FastAPI, backend: Backend, max_body: int, status_cache: StatusCache | None = None):
        self.app, self.backend, self.max_body = app, backend, max_body
        self.status_cache = status_cache

    def __getattr__(self, name):  # openapi(), routes, ... of the wrapped app
        return getattr(self.app, name)

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        if self.status_cache is not None and scope["path"] == STATUS_PATH and scope["method"] == "GET":
            body = self.status_cache.body()
            await send({"type": "http.response.start", "status": 200,
                        "headers": [(b"content-length", str(len(body)).encode()), (b"content-type", JSON)]})
            await send({"type": "http.response.body", "body": body})
            self.backend.count_request(200)
            return
        state = scope.setdefault("state", {})
        body = bytearray()
        status = [0]

        async def rx():
            msg = await receive()
            if msg["type"] == "http.request" and len(body) < 4096:
                body.extend(msg.get("body", b"")[:4096 - len(body)])
            return msg

        async def tx(msg):
            if msg["type"] == "http.response.start":
                status[0] = msg["status"]
            await send(msg)

        try:
            length = dict(scope.get("headers") or ()).get(b"content-length", b"0")
            if not length.isdigit() or int(length) > self.max_body:
                resp = JSONResponse({"detail": f"request body larger than {self.max_body} bytes",
                                     "error": "too_large"}, status_code=413)
                await resp(scope, receive, tx)
                return
            await self.app(scope, rx, tx)
        finally:
            code = status[0] or 500
            self.backend.count_request(code)
            if not state.get("logged") and (scope["method"] not in READ_METHODS or code >= 400):
                client = scope.get("client")
                row = LogRow(scope["method"], scope.get("path", ""), f"{client[0]}:{client[1]}" if client else "?",
                             code, "refused" if code >= 400 else "done", body=body_text(bytes(body)))
                await asyncio.get_running_loop().run_in_executor(None, self.backend.refused_request, row)
