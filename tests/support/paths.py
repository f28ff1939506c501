"""Where the repository is, and a free loopback port: shared by tests and fixtures.

(Import these from here, never `from conftest import ...`: each suite may have a conftest of its own,
and the one first on the path would win.)
"""

from __future__ import annotations

import socket
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
