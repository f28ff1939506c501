"""The log player: republish an MCAP recording on the bus with its recorded timing.

`open_recording` validates a file (readable, MCAP, finished: footer, summary, statistics)
and lists its channels; anything wrong is a `RecordingError` with a message for a person.
`Player` republishes our channels (never the `foxglove/...` views) as their owners would,
byte for byte with the recorded bus encoding, at `rate` times real time, from `start`
seconds after the first message, optionally looped, and publishes the recorded time on
`robot/clock` (source "player") at each message and at least `clock_hz` times a second.

Every key is checked against the registry before anything is sent: unregistered keys, a
type other than the registered one, queryables, `sim/**` (unless `allow_sim`), the recorded
`robot/clock` (the player is the clock) and services' health are not replayed; `refused`
says which and why. Publishing goes through a `Sink` (`ZenohSink`: a Zenoh session with the
registry's QoS), not the typed bus, because the player speaks for many publishers.
"""

from __future__ import annotations

import logging
import os
import queue
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from mcap.reader import make_reader

from replay.recorder import FOXGLOVE_PREFIX, META_ENCODING
from runtime import codec, keys
from runtime.keyexpr import intersects
from runtime.keys import Kind, Qos, RegistryError
from runtime.msgs import system

log = logging.getLogger("replay.player")

CLOCK_KEY = "robot/clock"
CLOCK_ENCODING = codec.encoding_for(system.Clock)
# Keys a recording may hold that the player does not republish, and why.
NOT_REPLAYED = (
    (CLOCK_KEY, "the player publishes robot/clock itself"),
    ("robot/health/**", "health of the recorded services is not replayed"),
)


class RecordingError(RuntimeError):
    """The recording cannot be played: missing, not MCAP, truncated or corrupt."""


@dataclass(frozen=True)
class ChannelInfo:
    topic: str
    schema: str
    encoding: str  # bus encoding to publish with
    messages: int


@dataclass
class Recording:
    path: Path
    start_ns: int
    end_ns: int
    messages: int
    channels: dict[str, ChannelInfo]
    metadata: dict[str, dict[str, str]]

    @property
    def duration(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9


def open_recording(path: str | os.PathLike[str]) -> Recording:
    """Validate an MCAP recording and describe it; RecordingError naming what is wrong."""
    p = Path(path)
    if not p.exists():
        raise RecordingError(f"{p}: no such file")
    if not p.is_file():
        raise RecordingError(f"{p}: not a file")
    if p.stat().st_size == 0:
        raise RecordingError(f"{p}: empty file (not an MCAP recording)")
    try:
        with p.open("rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()} if summary else {}
    except RecordingError:
        raise
    except Exception as e:
        raise RecordingError(_explain(p, e)) from None
    if summary is None:
        raise RecordingError(f"{p}: no summary section (the recording was not finished cleanly)")
    stats = summary.statistics
    counts = dict(stats.channel_message_counts) if stats else {}
    channels: dict[str, ChannelInfo] = {}
    for cid, ch in summary.channels.items():
        schema = summary.schemas.get(ch.schema_id)
        name = schema.name if schema else ""
        enc = ch.metadata.get(META_ENCODING) or (codec.ENCODING_PREFIX + name if name else "")
        channels[ch.topic] = ChannelInfo(ch.topic, name, enc, counts.get(cid, 0))
    if stats is not None and stats.message_count:
        start, end, n = stats.message_start_time, stats.message_end_time, stats.message_count
    elif summary.chunk_indexes:
        start = min(c.message_start_time for c in summary.chunk_indexes)
        end = max(c.message_end_time for c in summary.chunk_indexes)
        n = sum(counts.values())
    else:
        start = end = n = 0
    return Recording(p, start, end, n, channels, metadata)


def _explain(p: Path, e: Exception) -> str:
    from mcap.exceptions import InvalidMagic

    if isinstance(e, InvalidMagic):
        return f"{p}: not an MCAP file (bad magic bytes)"
    return f"{p}: truncated or corrupt MCAP file ({type(e).__name__}: {e})"


class Sink(Protocol):
    def publish(self, key: str, encoding: str, payload: bytes, qos: Qos) -> None: ...

    def close(self) -> None: ...


class ZenohSink:
    """Publish raw payloads on a Zenoh session, one declared publisher per key, as the bus does."""

    def __init__(self, session):
        import zenoh

        self._zenoh = zenoh
        self._session = session
        self._pubs: dict[tuple[str, str], Any] = {}

    def declare(self, key: str, encoding: str, qos: Qos) -> Any:
        """Declare the publisher for `key` ahead of time (the first message is then not late).

        Only registered topics: RegistryError otherwise, whatever the caller checked before.
        """
        pub = self._pubs.get((key, encoding))
        if pub is None:
            keys.check(key, None, Kind.TOPIC)
            z = self._zenoh
            # A log is replayed whole, whatever the key's live QoS (`qos` is kept for callers): latest-wins
            # keys too go reliable and blocking, so a loaded machine slows the replay rather than
            # silently losing recorded samples (the live camera drops; its recording should not).
            pub = self._session.declare_publisher(
                key, encoding=z.Encoding(encoding), congestion_control=z.CongestionControl.BLOCK,
                reliability=z.Reliability.RELIABLE, express=True)
            self._pubs[(key, encoding)] = pub
        return pub

    def wait_matched(self, timeout: float) -> bool:
        """Until every declared publisher knows a subscriber, or `timeout` [s].

        A freshly opened client session learns the router's subscribers asynchronously; a
        sample put before that is not sent, so the first messages of a replay would be lost.
        """
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                if all(p.matching_status.matching for p in self._pubs.values()):
                    return True
            except Exception:
                return False
            time.sleep(0.01)
        return False

    def publish(self, key: str, encoding: str, payload: bytes, qos: Qos) -> None:
        pub = self._pubs.get((key, encoding)) or self.declare(key, encoding, qos)
        pub.put(payload)

    def close(self) -> None:
        for pub in self._pubs.values():
            try:
                pub.undeclare()
            except Exception:
                pass
        self._pubs.clear()


@dataclass
class PlayStats:
    sent: int = 0
    bytes: int = 0
    clock: int = 0
    loops: int = 0
    position_s: float = 0.0  # recorded seconds since the first message
    per_key: Counter = field(default_factory=Counter)

    def as_dict(self) -> dict[str, Any]:
        return {"sent": self.sent, "bytes": self.bytes, "clock": self.clock, "loops": self.loops,
                "position_s": round(self.position_s, 3), "per_key": dict(sorted(self.per_key.items()))}


def replay_plan(rec: Recording, allow_sim: bool = False) -> tuple[dict[str, tuple[ChannelInfo, Qos]], dict[str, str]]:
    """Which channels to republish (with their QoS), and why the others are refused."""
    plan: dict[str, tuple[ChannelInfo, Qos]] = {}
    refused: dict[str, str] = {}
    for topic, ch in sorted(rec.channels.items()):
        if topic.startswith(FOXGLOVE_PREFIX):
            continue  # converted views for Foxglove, not bus traffic
        reason = next((why for expr, why in NOT_REPLAYED if intersects(expr, topic)), None)
        if reason is None and topic.startswith("sim/") and not allow_sim:
            reason = "sim/** (ground truth) is replayed only for evaluation"
        if reason is None:
            try:
                spec = keys.check(topic, None, Kind.TOPIC)
                want = codec.type_name(spec.msg_type) if spec.msg_type else ""
                if want != ch.schema:
                    raise RegistryError(f"key {topic!r} carries {want}, the recording has {ch.schema or 'no schema'}")
                if codec.schema_of(ch.encoding) not in (None, want):
                    raise RegistryError(f"recorded encoding {ch.encoding!r} does not match {want}")
            except RegistryError as e:
                reason = str(e)
        if reason is None:
            plan[topic] = (ch, spec.qos)
        else:
            refused[topic] = reason
    return plan, refused


class _ReadAhead:
    """Messages of a recording read on a thread, a bounded queue ahead of the player."""

    _DONE = object()

    def __init__(self, path: Path, topics: list[str], begin_ns: int, depth: int = 512):
        self._path, self._topics, self._begin = path, topics, begin_ns
        self._q: queue.Queue = queue.Queue(maxsize=depth)
        self._halt = threading.Event()
        self._finished = threading.Event()
        self._thread = threading.Thread(target=self._read, name="player-read", daemon=True)
        self._thread.start()

    def _put(self, item) -> bool:
        while not self._halt.is_set():
            try:
                self._q.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def _read(self) -> None:
        try:
            with self._path.open("rb") as f:
                for _schema, ch, m in make_reader(f, validate_crcs=True).iter_messages(
                        topics=self._topics, starting_at=self._begin):
                    if not self._put((ch.topic, m.log_time, m.data)):
                        return
            self._put(self._DONE)
        except Exception as e:
            self._put(RecordingError(_explain(self._path, e)))
        finally:
            self._finished.set()

    def wait_primed(self, timeout: float, tick: Callable[[], None], period: float) -> None:
        """Until the queue is full or the file is read (bounded by `timeout`), `tick()` every `period` s."""
        now = time.monotonic()
        end, next_tick = now + timeout, now + period
        while not self._q.full() and not self._finished.is_set() and now < end:
            time.sleep(0.002)
            now = time.monotonic()
            if now >= next_tick:
                tick()
                next_tick = now + period

    def __iter__(self) -> Iterator[tuple[str, int, bytes]]:
        try:
            while True:
                item = self._q.get()
                if item is self._DONE:
                    return
                if isinstance(item, Exception):
                    raise item
                yield item
        finally:
            self.close()

    def close(self) -> None:
        self._halt.set()
        self._thread.join(timeout=2.0)


class Player:
    """Republish a recording; `play()` blocks until the end (or forever with `loop`) or `stop()`."""

    # how long play() waits at the start for the recorded keys' subscribers to be known (a key
    # nobody listens to costs this once)
    MATCH_TIMEOUT_S = 2.0
    READ_AHEAD_BYTES = 64e6

    def __init__(self, path: str | os.PathLike[str], sink: Sink, *, rate: float = 1.0, loop: bool = False,
                 start: float = 0.0, clock_hz: float = 50.0, allow_sim: bool = False,
                 on_progress: Callable[[dict[str, Any]], None] | None = None, progress_period: float = 1.0):
        if not rate > 0:
            raise ValueError(f"rate must be > 0, got {rate}")
        if start < 0:
            raise ValueError(f"start must be >= 0 s, got {start}")
        if not clock_hz > 0:
            raise ValueError(f"clock_hz must be > 0, got {clock_hz}")
        self.recording = open_recording(path)
        self.plan, self.refused = replay_plan(self.recording, allow_sim)
        if not self.plan:
            why = "; ".join(f"{k}: {r}" for k, r in self.refused.items()) or "it holds no messages"
            raise RecordingError(f"{self.recording.path}: nothing to replay ({why})")
        if start > self.recording.duration:
            raise RecordingError(f"--start {start:g} s is past the end of the recording "
                                 f"({self.recording.duration:.3f} s)")
        self.sink, self.rate, self.loop, self.start = sink, float(rate), loop, float(start)
        self.clock_period = 1.0 / clock_hz
        self.on_progress, self.progress_period = on_progress, progress_period
        self.stats = PlayStats()
        self._stop = threading.Event()

    def stop(self) -> None:
        self._stop.set()

    def _messages(self, begin_ns: int) -> _ReadAhead:
        # read ahead about READ_AHEAD_BYTES (a few RGB-D frames, or hundreds of small messages)
        rec = self.recording
        mean_size = rec.path.stat().st_size / max(1, rec.messages)
        depth = int(min(512, max(8, self.READ_AHEAD_BYTES / max(1.0, mean_size))))
        return _ReadAhead(rec.path, list(self.plan), begin_ns, depth)

    def _clock(self, t_ns: int) -> None:
        msg = system.Clock(rate=self.rate, paused=False, source="player")
        msg.time.FromNanoseconds(int(t_ns))
        self.sink.publish(CLOCK_KEY, CLOCK_ENCODING, msg.SerializeToString(), Qos.LATEST)
        self.stats.clock += 1

    def play(self) -> PlayStats:
        """Play (each loop from `start`); returns the statistics."""
        declare = getattr(self.sink, "declare", None)
        if declare is not None:
            declare(CLOCK_KEY, CLOCK_ENCODING, Qos.LATEST)
            for ch, qos in self.plan.values():
                declare(ch.topic, ch.encoding, qos)
        wait_matched = getattr(self.sink, "wait_matched", None)
        if wait_matched is not None:
            wait_matched(self.MATCH_TIMEOUT_S)
        next_progress = time.monotonic() + self.progress_period
        while not self._stop.is_set():
            next_progress = self._play_once(next_progress)
            if not self.loop or self._stop.is_set():
                break
            self.stats.loops += 1
        if self.on_progress:
            self.on_progress(self.stats.as_dict())
        return self.stats

    def _play_once(self, next_progress: float) -> float:
        rec, st = self.recording, self.stats
        begin_ns = rec.start_ns + int(round(self.start * 1e9))
        messages = self._messages(begin_ns)
        self._clock(begin_ns)  # the recorded time we start from
        # the clock starts when the read-ahead is full: opening the file and parsing the
        # first chunk (Python, holding the GIL) must not make the first messages late
        messages.wait_primed(2.0, lambda: self._clock(begin_ns), self.clock_period)
        wall0 = time.monotonic()
        next_clock = wall0
        sent_any = False

        def rec_time(now: float) -> int:
            return begin_ns + int((now - wall0) * self.rate * 1e9)

        def wait_until(due: float, cap_ns: int) -> bool:
            """Sleep until `due` (monotonic), publishing the clock; False if stopped."""
            nonlocal next_clock, next_progress
            while True:
                now = time.monotonic()
                if self._stop.is_set():
                    return False
                if now >= next_progress:
                    st.position_s = (min(rec_time(now), cap_ns) - rec.start_ns) / 1e9
                    if self.on_progress:
                        self.on_progress(st.as_dict())
                    next_progress = now + self.progress_period
                if now >= due:
                    return True
                if now >= next_clock:
                    self._clock(min(rec_time(now), cap_ns))
                    next_clock = max(next_clock + self.clock_period, now + self.clock_period / 2)
                time.sleep(max(0.0, min(due, next_clock, next_progress) - time.monotonic()))

        for topic, log_ns, data in messages:
            due = wall0 + (log_ns - begin_ns) / 1e9 / self.rate
            if not wait_until(due, log_ns):
                messages.close()
                return next_progress
            ch, qos = self.plan[topic]
            self._clock(log_ns)
            self.sink.publish(topic, ch.encoding, data, qos)
            sent_any = True
            st.sent += 1
            st.bytes += len(data)
            st.per_key[topic] += 1
            st.position_s = (log_ns - rec.start_ns) / 1e9
        if sent_any or rec.end_ns >= begin_ns:
            # run the clock to the recording's end (its last message may be on a channel not replayed)
            end_due = wall0 + (rec.end_ns - begin_ns) / 1e9 / self.rate
            if wait_until(end_due, rec.end_ns):
                self._clock(rec.end_ns)
                st.position_s = rec.duration
        return next_progress
