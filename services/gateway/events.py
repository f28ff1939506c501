"""Server-sent events: a hub the gateway's threads publish to and each /events stream reads from.

Events are numbered; the last `history` are kept so that a client reconnecting with `Last-Event-ID`
gets what it missed (if it is still kept). A stream that falls `queue_size` events behind loses its
oldest ones (counted), never the server's memory.
"""

from __future__ import annotations

import asyncio
import threading
from collections import deque
from dataclasses import dataclass


@dataclass(frozen=True)
class Event:
    id: int
    kind: str  # "goal", "status", "estop", "health"
    data: dict


class Stream:
    """One client's queue (lives on the event loop that serves it)."""

    def __init__(self, loop: asyncio.AbstractEventLoop, kinds: frozenset[str] | None, size: int):
        self.loop, self.kinds = loop, kinds
        self.queue: asyncio.Queue[Event] = asyncio.Queue(maxsize=size)
        self.dropped = 0

    def offer(self, ev: Event) -> None:  # on the loop's thread
        if self.kinds is not None and ev.kind not in self.kinds:
            return
        if self.queue.full():
            self.queue.get_nowait()
            self.dropped += 1
        self.queue.put_nowait(ev)


class EventHub:
    def __init__(self, history: int = 512, queue_size: int = 1000):
        self._lock = threading.Lock()
        self._seq = 0
        self._history: deque[Event] = deque(maxlen=history)
        self._streams: set[Stream] = set()
        self.queue_size = queue_size
        self.published = 0

    def publish(self, kind: str, data: dict) -> Event:
        """From any thread: number the event, keep it, hand it to every open stream."""
        with self._lock:
            self._seq += 1
            ev = Event(self._seq, kind, data)
            self._history.append(ev)
            streams = list(self._streams)
            self.published += 1
        for s in streams:
            try:
                s.loop.call_soon_threadsafe(s.offer, ev)
            except RuntimeError:  # its loop has closed: the stream is gone
                self.close(s)
        return ev

    def open(self, kinds: frozenset[str] | None, last_id: int | None) -> Stream:
        """A stream on the running loop; with `last_id`, the kept events after it are queued first."""
        s = Stream(asyncio.get_running_loop(), kinds, self.queue_size)
        with self._lock:
            self._streams.add(s)
            backlog = [e for e in self._history if last_id is not None and e.id > last_id]
        for e in backlog:
            s.offer(e)
        return s

    def close(self, s: Stream) -> None:
        with self._lock:
            self._streams.discard(s)

    @property
    def streams(self) -> int:
        with self._lock:
            return len(self._streams)

    @property
    def last_id(self) -> int:
        with self._lock:
            return self._seq
