"""The garbage collector's pauses in the gateway: a collection stops every thread of the process (the HTTP event
loop and the bus callbacks), so a full one is a latency spike for every request in flight and for an e-stop.

`freeze()` after start-up moves what the imports and the set-up made (about 115 000 objects: FastAPI, pydantic,
zenoh, numpy) to the permanent generation, which collections never walk again: a full collection went from about
50 ms of CPU to well under 1 ms. `GcWatch` counts collections and keeps the longest pause per generation, for the
health counters.
"""

from __future__ import annotations

import gc
import time


def freeze() -> int:
    """Collect once, then freeze every object alive; the number frozen."""
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


class GcWatch:
    def __init__(self):
        self.reset()
        self._t0 = 0.0
        gc.callbacks.append(self._cb)

    def reset(self) -> None:
        """Count from now (after the start-up, whose imports and freeze collect too)."""
        self.collections = [0, 0, 0]
        self.max_pause_ms = [0.0, 0.0, 0.0]

    def _cb(self, phase: str, info: dict) -> None:
        if phase == "start":
            self._t0 = time.perf_counter()
            return
        g = info["generation"]
        ms = (time.perf_counter() - self._t0) * 1000
        self.collections[g] += 1
        if ms > self.max_pause_ms[g]:
            self.max_pause_ms[g] = ms

    def counters(self) -> dict[str, int]:
        return {"gc_full_collections": self.collections[2], "gc_full_pause_max_us": int(self.max_pause_ms[2] * 1000),
                "gc_young_pause_max_us": int(max(self.max_pause_ms[:2]) * 1000)}

    def close(self) -> None:
        try:
            gc.callbacks.remove(self._cb)
        except ValueError:
            pass
