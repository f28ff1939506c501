"""Child processes that never outlive their supervisor."""

from __future__ import annotations

import ctypes
import signal
import sys

PR_SET_PDEATHSIG = 1


def die_with_parent() -> None:
    """In a child (subprocess preexec_fn): get SIGTERM when the parent dies, however it dies.

    `robotctl run` and the test fixtures start services in sessions of their own (so a Ctrl-C is
    handled once, by the supervisor); this makes a SIGKILLed supervisor take its services with it.
    Linux only; elsewhere a no-op.
    """
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
