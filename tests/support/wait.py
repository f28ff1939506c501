"""Waiting in tests: on a condition, with a deadline; never a fixed sleep followed by an assertion.

The suite runs with `-n 2` on 2 cores, often beside other load, so a test must not depend on how
much happened in a fixed time. `wait_for` polls a condition until it holds or the deadline passes;
`holds_for` checks that something stays true for a while (for what must *not* happen, where a
duration is the point).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")

#: Default deadline [s]: generous, since a passing test returns as soon as the condition holds.
DEFAULT_TIMEOUT = 10.0


def wait_for(pred: Callable[[], T], timeout: float = DEFAULT_TIMEOUT, what: str = "condition",
             period: float = 0.01) -> T:
    """Poll `pred` until it returns a truthy value, and return that value; AssertionError after `timeout` s.

    `what` names the condition in the failure message (include the values you are waiting on).
    """
    end = time.monotonic() + timeout
    while True:
        got = pred()
        if got:
            return got
        if time.monotonic() >= end:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(period)


def holds_for(pred: Callable[[], object], duration: float, what: str = "condition", period: float = 0.01) -> None:
    """Assert that `pred` stays truthy for `duration` seconds (checked every `period`)."""
    end = time.monotonic() + duration
    while time.monotonic() < end:
        if not pred():
            raise AssertionError(f"{what} stopped holding")
        time.sleep(period)
