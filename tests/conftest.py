"""Shared fixtures: a unique port per test, a real Zenoh router, services as subprocesses."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

from robotctl.stack import wait_port
from runtime.proc import die_with_parent
from runtime.threads import single_threaded_math
from support.paths import REPO, free_port  # noqa: F401  (REPO for the fixtures and older imports)

# Property tests never fail on time: a loaded 2-core machine makes any per-example deadline or
# "too slow" health check fail by chance. (A test's own @settings still sets what it names.)
settings.register_profile("robotstack", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("robotstack")


class Proc:
    """A service subprocess: output captured to a file, stopped with SIGTERM on teardown."""

    def __init__(self, name: str, argv: list[str], env: dict[str, str], log_dir: Path):
        self.name = name
        self.log_path = log_dir / f"{name}.log"
        self._log = open(self.log_path, "w")  # noqa: SIM115
        self.popen = subprocess.Popen(argv, env=env, stdout=self._log, stderr=subprocess.STDOUT,
                                      start_new_session=True, cwd=REPO, preexec_fn=die_with_parent)

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text()

    def terminate(self) -> None:
        """SIGTERM without waiting (stop() then waits)."""
        if self.popen.poll() is None:
            self.popen.send_signal(signal.SIGTERM)

    def stop(self, timeout: float = 3.0) -> float:
        """SIGTERM and wait; returns seconds taken. Kills the group if it overstays."""
        t0 = time.monotonic()
        if self.popen.poll() is None:
            self.popen.send_signal(signal.SIGTERM)
            try:
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.popen.pid, signal.SIGKILL)
                self.popen.wait(2)
        if not self._log.closed:
            self._log.close()
        return time.monotonic() - t0


class Stack:
    """A router on a unique port plus services started against it."""

    def __init__(self, tmp: Path):
        self.port = free_port()
        self.endpoint = f"tcp/127.0.0.1:{self.port}"
        self.tmp = tmp
        self.procs: list[Proc] = []
        self._buses: list = []

    def env(self, service: str, extra: dict[str, str] | None = None) -> dict[str, str]:
        env = single_threaded_math(dict(os.environ))  # as robotctl run starts them
        env.update({"ROBOT_SERVICE": service, "ROBOT_BUS__CONNECT": json.dumps([self.endpoint]),
                    "PYTHONUNBUFFERED": "1"})
        env.update(extra or {})
        return env

    def start_router(self) -> Proc:
        env = self.env("router", {"ROBOT_BUS__LISTEN": json.dumps([self.endpoint])})
        env.pop("ROBOT_BUS__CONNECT")
        p = Proc("router", [sys.executable, "-m", "router"], env, self.tmp)
        self.procs.append(p)
        assert wait_port(self.port, 10.0), f"router did not listen on {self.port}:\n{p.output()}"
        return p

    def start(self, name: str, argv: list[str], env: dict[str, str] | None = None, wait_alive: bool = True) -> Proc:
        p = Proc(name, [sys.executable, *argv], self.env(name, env), self.tmp)
        self.procs.append(p)
        if wait_alive:
            self.wait_alive(name, p)
        return p

    def bus(self, service: str = "test", role=None):
        from runtime.bus import Role
        from runtime.bus.zenoh_bus import ZenohBus, zenoh_config

        b = ZenohBus(service, zenoh_config("client", [], [self.endpoint]), role or Role.EVALUATOR)
        self._buses.append(b)
        return b

    def wait_alive(self, name: str, proc: Proc | None = None, timeout: float = 15.0) -> None:
        b = self.bus("probe")
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if f"robot/health/{name}" in b.alive(f"robot/health/{name}", timeout=0.5):
                return
            if proc is not None and proc.popen.poll() is not None:
                break
            time.sleep(0.1)
        out = proc.output() if proc else ""
        raise AssertionError(f"{name} did not become alive within {timeout} s:\n{out}")

    def close(self) -> None:
        for b in self._buses:
            b.close()
        self._buses.clear()
        # every service at once (each takes up to 2 s to stop: in turn, a stack of nine took 10 s), then the router
        for p in self.procs:
            if p.name != "router":
                p.terminate()
        for p in reversed(self.procs):
            p.stop()


@pytest.fixture
def stack(tmp_path):
    """A real Zenoh router on a unique port; start services with stack.start(...)."""
    s = Stack(tmp_path)
    s.start_router()
    yield s
    s.close()


# ---- per-suite time budget -------------------------------------------------------------------------
# Each service's tests should take about 2 minutes at most on a 2-core machine (so the whole suite stays
# under about 10). The summary at the end of a run shows each suite's share, summed over its tests'
# setup, call and teardown (with `-n 2` the wall time is about half the total).
SUITE_BUDGET_S = 120.0
_suite_seconds: dict[str, float] = {}


def pytest_runtest_logreport(report):
    parts = Path(report.nodeid.split("::", 1)[0]).parts
    suite = parts[1] if len(parts) > 2 and parts[0] == "tests" else (parts[0] if parts else "?")
    _suite_seconds[suite] = _suite_seconds.get(suite, 0.0) + report.duration


def pytest_terminal_summary(terminalreporter):
    if not _suite_seconds:
        return
    total = sum(_suite_seconds.values())
    rows = sorted(_suite_seconds.items(), key=lambda kv: -kv[1])
    terminalreporter.write_sep("-", f"test time per suite (budget {SUITE_BUDGET_S:.0f} s each), total {total:.0f} s")
    for suite, secs in rows:
        flag = "  OVER BUDGET" if secs > SUITE_BUDGET_S else ""
        terminalreporter.write_line(f"  {suite:<16} {secs:7.1f} s{flag}")
