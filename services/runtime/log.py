"""Structured logging: one line per event, `text` for people or `json` for machines."""

from __future__ import annotations

import json
import logging
import sys
import time


class _Text(logging.Formatter):
    def format(self, r: logging.LogRecord) -> str:
        t = time.strftime("%H:%M:%S", time.localtime(r.created)) + f".{int(r.msecs):03d}"
        s = f"{t} {r.levelname:<7} {r.name}: {r.getMessage()}"
        if r.exc_info:
            s += "\n" + self.formatException(r.exc_info)
        return s


class _Json(logging.Formatter):
    def __init__(self, service: str):
        super().__init__()
        self.service = service

    def format(self, r: logging.LogRecord) -> str:
        d = {"t": round(r.created, 3), "level": r.levelname, "service": self.service, "logger": r.name,
             "msg": r.getMessage()}
        for k, v in getattr(r, "fields", {}).items():
            d[k] = v
        if r.exc_info:
            d["exc"] = self.formatException(r.exc_info)
        return json.dumps(d)


def setup_logging(service: str, level: str = "INFO", fmt: str = "text") -> logging.Logger:
    """Configure the root logger once for a service process; returns the service's logger."""
    h = logging.StreamHandler(sys.stderr)
    h.setFormatter(_Json(service) if fmt == "json" else _Text())
    root = logging.getLogger()
    root.handlers[:] = [h]
    root.setLevel(level)
    return logging.getLogger(service)
