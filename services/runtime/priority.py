"""CPU priority of a service process: the safety path (router, motor bridge, gateway) before the heavy compute.

The stack file (deploy/stack.yaml) gives each service a `nice` value: 0 for what must answer at once, higher for
what may wait (VSLAM, mapper, vision, the simulator), like `nice -n`. `robotctl run` and the benchmarks start every
service in a session of its own; on Linux with `kernel.sched_autogroup_enabled=1` (the default of most
distributions) each session is an *autogroup*, and the scheduler shares the cores between autogroups first and
only then between the threads inside one. A process's nice value alone therefore changes nothing against the
other services: what counts is the nice value of its autogroup (`/proc/<pid>/autogroup`). So `apply_nice` sets
both, on the child that was just started:

- the autogroup's nice: this process's own autogroup nice + `nice` (a new session starts at 0);
- the process nice of each of its threads: this process's own nice + `nice` (what counts without autogroups,
  e.g. `sched_autogroup_enabled=0`, or inside a container's cgroup, where compose's `cpu_shares` does the job).

Raising a nice value needs no privilege (for one's own processes); a value below 0 needs CAP_SYS_NICE (root, or
systemd's `AmbientCapabilities=CAP_SYS_NICE`). What cannot be applied is reported in `Priority.problems`, never
raised: a service that runs at the default priority still runs. The kernel also accepts at most one autogroup
change every 100 ms from an unprivileged user (EAGAIN): that is retried for up to a second.

`cpu_weight(nice)` is the scheduler's weight for a nice value (1024 at 0, ~1.25x per step): docker-compose.yml's
`cpu_shares` use it, so that the containers get the same shares as the native processes.
"""

from __future__ import annotations

import errno
import os
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

NICE_MIN, NICE_MAX = -20, 19
AUTOGROUP_SYSCTL = Path("/proc/sys/kernel/sched_autogroup_enabled")
# the kernel's sched_prio_to_weight, nice -20 .. 19
_WEIGHTS = [88761, 71755, 56483, 46273, 36291, 29154, 23254, 18705, 14949, 11916,
            9548, 7620, 6100, 4904, 3906, 3121, 2501, 1991, 1586, 1277,
            1024, 820, 655, 526, 423, 335, 272, 215, 172, 137,
            110, 87, 70, 56, 45, 36, 29, 23, 18, 15]


def parse_nice(value: object, where: str) -> int:
    """A stack file's `nice` value: an integer from -20 to 19 (ValueError naming `where` otherwise)."""
    if isinstance(value, bool) or not isinstance(value, int) or not NICE_MIN <= value <= NICE_MAX:
        raise ValueError(f"{where}: nice must be an integer from {NICE_MIN} to {NICE_MAX}, not {value!r}")
    return value


def cpu_weight(nice: int) -> int:
    """The CFS weight of a nice value (what compose's cpu_shares / cgroup cpu.weight express): 1024 at 0."""
    return _WEIGHTS[parse_nice(nice, "cpu_weight") - NICE_MIN]


def clamp(nice: int) -> int:
    return max(NICE_MIN, min(NICE_MAX, nice))


@dataclass
class Priority:
    """What `apply_nice` did to one process: the values now in effect (None: unknown / not there) and why not
    the asked ones."""

    pid: int
    asked: int
    autogroup: int | None = None
    process: int | None = None
    problems: list[str] = field(default_factory=list)

    def applied(self, sep: str = "/") -> str:
        """The values in effect, "autogroup/process" ("-" for one that is not known)."""
        return sep.join("-" if v is None else str(v) for v in (self.autogroup, self.process))

    def as_dict(self) -> dict:
        return {"nice": self.asked, "autogroup": self.autogroup, "process": self.process,
                "problems": list(self.problems)}


_AUTOGROUP_LINE = re.compile(r"(\S+)\s+nice\s+(-?\d+)")


def parse_autogroup(text: str) -> tuple[str, int] | None:
    """(autogroup id, its nice) from the text of /proc/<pid>/autogroup ("/autogroup-778 nice 0"); None for any
    other text: some kernels and sandboxes (gVisor, some container runtimes) give an empty or different file."""
    m = _AUTOGROUP_LINE.fullmatch(text.strip())
    return (m.group(1), int(m.group(2))) if m else None


def autogroup_of(pid: int | str = "self") -> tuple[str, int] | None:
    """(autogroup id, its nice) of a process, None where the kernel has no autogroups it tells of in the usual
    form (or the process is gone)."""
    try:
        return parse_autogroup(Path(f"/proc/{pid}/autogroup").read_text())
    except (OSError, UnicodeDecodeError):
        return None


def autogroups_enabled() -> bool:
    try:
        return AUTOGROUP_SYSCTL.read_text().strip() == "1"
    except OSError:
        return False


def _why(e: OSError, privileged: str | None) -> str:
    """The reason of a refusal; `privileged`: what needed CAP_SYS_NICE, if that was the cause."""
    if e.errno in (errno.EPERM, errno.EACCES) and privileged:
        return f"{os.strerror(e.errno)}: {privileged} needs CAP_SYS_NICE"
    return os.strerror(e.errno or 0) or str(e)


def _set_autogroup(pid: int, value: int, retry_s: float) -> None:
    end = time.monotonic() + retry_s
    while True:
        try:
            Path(f"/proc/{pid}/autogroup").write_text(str(value))
            return
        except OSError as e:
            # the kernel rate-limits autogroup changes to one per 100 ms for unprivileged writers
            if e.errno != errno.EAGAIN or time.monotonic() >= end:
                raise
            time.sleep(0.11)


def apply_nice(pid: int, nice: int, retry_s: float = 1.0) -> Priority:
    """Give the just-started process `pid` (its own session leader) the priority `nice` relative to this process:
    its autogroup's nice and every thread's nice. Never raises for what the system refuses (see Priority)."""
    res = Priority(pid, nice)
    mine = autogroup_of()
    theirs = autogroup_of(pid)
    if mine is None or theirs is None:
        if mine is None:
            res.problems.append("no autogroups in this kernel (/proc/self/autogroup): process nice only")
    elif not autogroups_enabled():
        res.autogroup = theirs[1]
        res.problems.append("kernel.sched_autogroup_enabled=0: the autogroup nice has no effect, process nice only")
    elif theirs[0] == mine[0]:
        # not a session of its own: its autogroup is ours (changing it would change this process's too)
        res.autogroup = theirs[1]
        if nice:
            res.problems.append(f"shares this process's autogroup {mine[0]}: autogroup nice left at {mine[1]}")
    else:
        want = clamp(mine[1] + nice)
        if theirs[1] != want:
            try:
                _set_autogroup(pid, want, retry_s)
            except OSError as e:
                why = _why(e, f"a value below 0 ({want})" if want < 0 else None)
                res.problems.append(f"cannot set autogroup nice {want}: {why}; left at {theirs[1]}")
        got = autogroup_of(pid)
        res.autogroup = got[1] if got else None
    want = clamp(os.getpriority(os.PRIO_PROCESS, 0) + nice)
    try:
        tids = [int(t) for t in os.listdir(f"/proc/{pid}/task")]
    except OSError:
        tids = [pid]
    failed: str | None = None
    for tid in sorted(tids):  # the main thread first: threads started later inherit its value
        now: int | None = None
        try:
            now = os.getpriority(os.PRIO_PROCESS, tid)
            if now != want:
                os.setpriority(os.PRIO_PROCESS, tid, want)
        except ProcessLookupError:
            continue  # a thread that has just ended
        except OSError as e:
            failed = failed or f"cannot set process nice {want}: {_why(e, f'lowering it (from {now})' if now is not None else None)}"
    try:
        res.process = os.getpriority(os.PRIO_PROCESS, pid)
    except OSError:
        res.process = None
    if failed:
        res.problems.append(f"{failed}; left at {res.process}")
    return res
