"""The executive's state directory: the mission queue as one JSON file, replaced atomically.

`missions.json` is written to a temporary file in the same directory, flushed to disk and renamed
over the old one, so a crash leaves either the old or the new queue, never half of one. A file that
does not parse is moved aside (`missions.json.corrupt-N`) and reported, never silently overwritten.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from executive.missions import MissionQueue, QueueLimits

FILE_NAME = "missions.json"


class StateStore:
    def __init__(self, state_dir: Path):
        self.dir = Path(state_dir)
        self.path = self.dir / FILE_NAME
        self.writes = 0
        self.write_errors = 0

    def load(self, limits: QueueLimits) -> tuple[MissionQueue | None, str]:
        """(queue, problem): the persisted queue or None if there is none; a problem in words if the file
        was unreadable (it is then moved aside and None returned)."""
        try:
            text = self.path.read_text()
        except FileNotFoundError:
            return None, ""
        try:
            return MissionQueue.from_dict(json.loads(text), limits), ""
        except (ValueError, TypeError) as e:
            aside = self._aside()
            os.replace(self.path, aside)
            return None, f"{self.path} is unreadable ({e}); moved to {aside.name}, starting with an empty queue"

    def save(self, queue: MissionQueue) -> None:
        """Write the queue atomically; OSError propagates (the caller counts and reports it)."""
        self.dir.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(f".{FILE_NAME}.{os.getpid()}.tmp")
        data = json.dumps(queue.to_dict(), indent=1, sort_keys=True)
        try:
            with open(tmp, "w") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.path)
        except OSError:
            self.write_errors += 1
            tmp.unlink(missing_ok=True)
            raise
        self.writes += 1

    def _aside(self) -> Path:
        n = 1
        while (p := self.path.with_name(f"{FILE_NAME}.corrupt-{n}")).exists():
            n += 1
        return p
