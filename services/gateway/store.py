"""The gateway's SQLite store: every goal with its state, every request with its outcome, the e-stop.

Each change is one transaction (a goal and the request that made it are written together or not at all),
in WAL mode with synchronous=FULL, so a `kill -9` at any moment leaves the last committed state and no
half-written row. One connection shared by the gateway's threads behind a lock.
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from pathlib import Path

from gateway.core import EStopState, GoalRecord, GoalState

SCHEMA_VERSION = 1
BODY_LIMIT = 2048  # characters of a request body kept in the request log

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS goals (
    n INTEGER PRIMARY KEY AUTOINCREMENT,
    id TEXT NOT NULL UNIQUE,
    x REAL NOT NULL, y REAL NOT NULL, theta REAL,
    tolerance_xy REAL NOT NULL, tolerance_theta REAL NOT NULL, min_map_points INTEGER,
    state TEXT NOT NULL CHECK (state IN ('queued', 'active', 'succeeded', 'failed', 'canceled')),
    reason TEXT NOT NULL, cause TEXT NOT NULL,
    created REAL NOT NULL, updated REAL NOT NULL,
    handed_over INTEGER NOT NULL, origin TEXT NOT NULL,
    sequence INTEGER NOT NULL, queue_position INTEGER NOT NULL, phase TEXT NOT NULL,
    replans INTEGER NOT NULL, travelled REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS requests (
    n INTEGER PRIMARY KEY AUTOINCREMENT,
    t REAL NOT NULL, method TEXT NOT NULL, path TEXT NOT NULL, client TEXT NOT NULL,
    status INTEGER NOT NULL, outcome TEXT NOT NULL, goal_id TEXT, body TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS estop (
    k INTEGER PRIMARY KEY CHECK (k = 1),
    engaged INTEGER NOT NULL, source TEXT NOT NULL, reason TEXT NOT NULL, since REAL NOT NULL
);
"""

_GOAL_COLS = ("id", "x", "y", "theta", "tolerance_xy", "tolerance_theta", "min_map_points", "state", "reason",
              "cause", "created", "updated", "handed_over", "origin", "sequence", "queue_position", "phase",
              "replans", "travelled")


class StoreError(RuntimeError):
    """The database cannot be opened or written (named, with the reason)."""


class Request:
    """One request's log row (written with the change it made, or alone)."""

    __slots__ = ("method", "path", "client", "status", "outcome", "goal_id", "body", "t")

    def __init__(self, method: str, path: str, client: str, status: int, outcome: str, goal_id: str | None = None,
                 body: str = "", t: float | None = None):
        self.method, self.path, self.client, self.status, self.outcome = method, path, client, status, outcome
        self.goal_id, self.body, self.t = goal_id, body[:BODY_LIMIT], time.time() if t is None else t


class Store:
    def __init__(self, path: Path | str):
        self.path = Path(path)
        try:
            if str(path) != ":memory:":
                self.path.parent.mkdir(parents=True, exist_ok=True)
            self._db = sqlite3.connect(str(path), check_same_thread=False, isolation_level=None, timeout=5.0)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=FULL")
            self._db.executescript(_SCHEMA)
            self._check_version()
        except sqlite3.Error as e:
            raise StoreError(f"cannot open the gateway database {path}: {e}") from None
        self._lock = threading.Lock()
        self.writes = 0

    def _check_version(self) -> None:
        row = self._db.execute("SELECT value FROM meta WHERE key = 'schema'").fetchone()
        if row is None:
            self._db.execute("INSERT INTO meta VALUES ('schema', ?)", (str(SCHEMA_VERSION),))
        elif int(row[0]) != SCHEMA_VERSION:
            raise sqlite3.DatabaseError(f"schema version {row[0]}, this gateway reads {SCHEMA_VERSION}")

    def close(self) -> None:
        with self._lock:
            self._db.close()

    # ---- writes: each one transaction -----------------------------------------------------------------
    def write(self, goals: list[GoalRecord] = (), request: Request | None = None,
              estop: EStopState | None = None) -> None:
        """Upsert `goals`, append `request`, set `estop`: all in one transaction, or nothing."""
        with self._lock:
            try:
                self._db.execute("BEGIN IMMEDIATE")
                for g in goals:
                    row = _goal_row(g)
                    self._db.execute(
                        f"INSERT INTO goals ({', '.join(_GOAL_COLS)}) VALUES ({', '.join('?' * len(_GOAL_COLS))}) "
                        f"ON CONFLICT(id) DO UPDATE SET "
                        + ", ".join(f"{c} = excluded.{c}" for c in _GOAL_COLS if c != "id"), row)
                if request is not None:
                    r = request
                    self._db.execute("INSERT INTO requests (t, method, path, client, status, outcome, goal_id, body) "
                                     "VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                                     (r.t, r.method, r.path, r.client, r.status, r.outcome, r.goal_id, r.body))
                if estop is not None:
                    self._db.execute("INSERT INTO estop VALUES (1, ?, ?, ?, ?) ON CONFLICT(k) DO UPDATE SET "
                                     "engaged = excluded.engaged, source = excluded.source, "
                                     "reason = excluded.reason, since = excluded.since",
                                     (int(estop.engaged), estop.source, estop.reason, estop.since))
                self._db.execute("COMMIT")
                self.writes += 1
            except sqlite3.Error as e:
                try:
                    self._db.execute("ROLLBACK")
                except sqlite3.Error:
                    pass
                raise StoreError(f"cannot write the gateway database {self.path}: {e}") from None

    # ---- reads -----------------------------------------------------------------------------------------
    def goals(self) -> list[GoalRecord]:
        """Every goal, in acceptance order."""
        with self._lock:
            rows = self._db.execute(f"SELECT {', '.join(_GOAL_COLS)} FROM goals ORDER BY n").fetchall()
        return [_goal_from_row(r) for r in rows]

    def estop(self) -> EStopState | None:
        with self._lock:
            row = self._db.execute("SELECT engaged, source, reason, since FROM estop WHERE k = 1").fetchone()
        return None if row is None else EStopState(bool(row[0]), row[1], row[2], row[3])

    def requests(self, limit: int = 1000) -> list[dict]:
        """The last `limit` logged requests, oldest first."""
        with self._lock:
            rows = self._db.execute("SELECT t, method, path, client, status, outcome, goal_id, body FROM requests "
                                    "ORDER BY n DESC LIMIT ?", (limit,)).fetchall()
        keys = ("t", "method", "path", "client", "status", "outcome", "goal_id", "body")
        return [dict(zip(keys, r, strict=True)) for r in reversed(rows)]

    def request_count(self) -> int:
        with self._lock:
            return self._db.execute("SELECT COUNT(*) FROM requests").fetchone()[0]


def _goal_row(g: GoalRecord) -> tuple:
    d = g.as_dict()
    d["handed_over"] = int(g.handed_over)
    return tuple(d[c] for c in _GOAL_COLS)


def _goal_from_row(r: tuple) -> GoalRecord:
    d = dict(zip(_GOAL_COLS, r, strict=True))
    d["state"] = GoalState(d["state"])
    d["handed_over"] = bool(d["handed_over"])
    return GoalRecord(**d)


def body_text(body: bytes) -> str:
    """A request body as kept in the log: text (invalid UTF-8 replaced), compact JSON when it parses."""
    text = body[:BODY_LIMIT * 2].decode("utf-8", "replace")
    try:
        return json.dumps(json.loads(text), separators=(",", ":"))[:BODY_LIMIT]
    except ValueError:
        return text[:BODY_LIMIT]
