"""CPU priority of started services (runtime/priority.py, deploy/stack.yaml's `nice`): parsed, applied to a child's
autogroup and threads, and reported (never fatal) when the system refuses it."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import threading

import pytest

from robotctl.stack import DEFAULT_STACK, StackError, load_stack, priority_report
from runtime.priority import (
    Priority,
    apply_nice,
    autogroup_of,
    autogroups_enabled,
    cpu_weight,
    parse_autogroup,
    parse_nice,
)
from support.paths import REPO, free_port
from support.wait import wait_for

HAS_AUTOGROUPS = autogroup_of() is not None and autogroups_enabled()
# a child with a second thread, started before its priority is applied (so every thread must be changed)
CHILD = ("import sys, threading; threading.Thread(target=sys.stdin.read, daemon=True).start(); "
         "print('ready', flush=True); sys.stdin.read()")


def child(new_session: bool = True) -> subprocess.Popen:
    p = subprocess.Popen([sys.executable, "-c", CHILD], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                         start_new_session=new_session)
    assert p.stdout.readline().strip() == "ready"
    return p


def end(p: subprocess.Popen) -> None:
    p.kill()
    p.wait(10)


def thread_nices(pid: int) -> set[int]:
    return {os.getpriority(os.PRIO_PROCESS, int(t)) for t in os.listdir(f"/proc/{pid}/task")}


@pytest.mark.parametrize("value", [0, 10, 19, -20, -5])
def test_a_nice_value_is_an_integer_from_minus_20_to_19(value):
    assert parse_nice(value, "x") == value


@pytest.mark.parametrize("value", [20, -21, "10", 2.5, True, None])
def test_anything_else_is_refused_naming_where(value):
    with pytest.raises(ValueError, match="services\\[3\\] \\(vslam\\): nice must be an integer from -20 to 19"):
        parse_nice(value, "services[3] (vslam)")


def test_the_weights_are_the_kernels():
    assert cpu_weight(0) == 1024 and cpu_weight(5) == 335 and cpu_weight(10) == 110 and cpu_weight(-20) == 88761
    assert all(cpu_weight(n) > cpu_weight(n + 1) for n in range(-20, 19))


@pytest.mark.parametrize("text,parsed", [("/autogroup-778 nice 0\n", ("/autogroup-778", 0)),
                                         ("/autogroup-5 nice -3", ("/autogroup-5", -3)),
                                         ("", None), ("\n", None), ("/autogroup-5", None),
                                         ("/autogroup-5 nice", None), ("/autogroup-5 nice x", None),
                                         ("something else entirely here", None)])
def test_an_autogroup_file_in_any_other_form_means_no_autogroups(text, parsed):
    """CI's sandbox gave a /proc/self/autogroup that was not "<id> nice <n>": that is "no autogroups", not a crash
    of `robotctl run` (it crashed the supervisor and every test that started one)."""
    assert parse_autogroup(text) == parsed


def test_stack_file_nice_default_and_errors(tmp_path):
    f = tmp_path / "stack.yaml"
    f.write_text("router: {port: 7000, nice: 2}\nservices:\n  - {name: a, module: m}\n  - {name: b, module: m, nice: 7}\n")
    st = load_stack(f)
    assert st.router_nice == 2 and [(s.name, s.nice) for s in st.services] == [("a", 0), ("b", 7)]
    f.write_text("services:\n  - {name: a, module: m, nice: high}\n")
    with pytest.raises(StackError, match=r"services\[0\] \(a\): nice must be an integer"):
        load_stack(f)
    f.write_text("router: {port: 7000, priority: 3}\nservices: []\n")
    with pytest.raises(StackError, match=r"router: unknown field\(s\) \['priority'\]"):
        load_stack(f)


def test_the_products_stack_puts_the_safety_path_first():
    st = load_stack(DEFAULT_STACK)
    nice = {s.name: s.nice for s in st.services}
    assert st.router_nice == 0
    critical = ("motor_bridge", "gateway", "executive")
    assert all(nice[n] == 0 for n in critical)
    for heavy in ("vslam", "mapper", "vision", "camera_ingest", "replay"):
        assert nice[heavy] > 0, f"{heavy} must wait for the safety path: nice {nice[heavy]}"


@pytest.mark.skipif(not HAS_AUTOGROUPS, reason="this kernel has no (enabled) autogroup scheduling")
def test_applied_to_the_childs_autogroup_and_every_thread():
    mine = autogroup_of()
    own_nice = os.getpriority(os.PRIO_PROCESS, 0)
    p = child()
    try:
        assert len(os.listdir(f"/proc/{p.pid}/task")) >= 2
        got = apply_nice(p.pid, 7)
        assert got.problems == []
        want = min(19, mine[1] + 7)
        assert autogroup_of(p.pid)[1] == want and got.autogroup == want
        assert thread_nices(p.pid) == {min(19, own_nice + 7)} and got.process == min(19, own_nice + 7)
        assert autogroup_of() == mine, "this process's own autogroup must not change"
    finally:
        end(p)


def test_process_nice_without_a_session_of_its_own_and_our_autogroup_untouched():
    mine = autogroup_of()
    own_nice = os.getpriority(os.PRIO_PROCESS, 0)
    p = child(new_session=False)
    try:
        got = apply_nice(p.pid, 4)
        assert thread_nices(p.pid) == {min(19, own_nice + 4)}
        assert autogroup_of() == mine
        if HAS_AUTOGROUPS:
            assert any("shares this process's autogroup" in m for m in got.problems), got.problems
    finally:
        end(p)


def test_a_process_that_is_gone_is_reported_not_raised():
    p = subprocess.Popen([sys.executable, "-c", "pass"], start_new_session=True)
    p.wait(10)
    got = apply_nice(p.pid, 3)  # reaped: nothing there, and no exception
    assert got.process is None and got.autogroup is None


UNPRIVILEGED = """
import json, os, subprocess, sys
from runtime.priority import apply_nice
p = subprocess.Popen([sys.executable, "-c", "import sys; print('ready', flush=True); sys.stdin.read()"],
                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, start_new_session=True)
p.stdout.readline()
r = apply_nice(p.pid, -5, retry_s=2.0)
print(json.dumps(r.as_dict()))
p.kill()
"""


def test_a_value_below_zero_without_cap_sys_nice_is_a_clear_message_and_the_child_runs():
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO / "services"), str(REPO / "proto" / "python")]))
    cmd = [sys.executable, "-c", UNPRIVILEGED]
    if os.geteuid() == 0:  # root without CAP_SYS_NICE (util-linux setpriv): what an ordinary user has
        if shutil.which("setpriv") is None:
            pytest.skip("running as root and no setpriv to drop CAP_SYS_NICE")
        cmd = ["setpriv", "--bounding-set=-sys_nice", "--inh-caps=-sys_nice", "--", *cmd]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout.splitlines()[-1])
    if got["process"] is not None and got["process"] < 0:
        pytest.skip("this user may lower nice values (RLIMIT_NICE): nothing is refused")
    assert got["problems"], got
    assert any("cannot set process nice" in m and "needs CAP_SYS_NICE" in m for m in got["problems"]), got
    if HAS_AUTOGROUPS:
        assert any("cannot set autogroup nice" in m and "needs CAP_SYS_NICE" in m and "left at 0" in m
                   for m in got["problems"]), got
        assert got["autogroup"] == 0


def test_the_report_is_one_summary_and_one_line_per_problem():
    a = Priority(1, 10, autogroup=10, process=10)
    b = Priority(2, 5, autogroup=None, process=5, problems=["no autogroups in this kernel"])
    c = Priority(3, 5, autogroup=None, process=5, problems=["no autogroups in this kernel"])
    lines = priority_report({"vslam": a, "replay": b, "planner": c})
    assert lines[0].endswith("vslam 10/10, replay -/5, planner -/5")
    assert lines[1:] == ["CPU priority not applied as asked for replay (nice +5), planner (nice +5): "
                         "no autogroups in this kernel"]


@contextlib.contextmanager
def robotctl_run_one_service(tmp_path, nice: int, prefix: tuple[str, ...] = ()):
    """`robotctl run` of a stack with one demo service at `nice`: yields (process, output lines so far);
    stopped (SIGINT, then SIGKILL) afterwards."""
    port = free_port()
    stack_file = tmp_path / "stack.yaml"
    stack_file.write_text(f"router: {{port: {port}}}\nservices:\n"
                          f"  - {{name: mapper, module: support.demo_node, nice: {nice}, env: {{PYTHONPATH: tests}}}}\n")
    run = subprocess.Popen([*prefix, sys.executable, "-m", "robotctl", "run", "--stack", str(stack_file)], cwd=REPO,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    out: list[str] = []
    threading.Thread(target=lambda: out.extend(run.stdout), daemon=True).start()
    try:
        yield run, out
    finally:
        if run.poll() is None:
            os.killpg(run.pid, signal.SIGINT)
        try:
            run.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(run.pid, signal.SIGKILL)
            run.wait(10)


def test_robotctl_run_applies_and_reports_the_stack_files_nice(tmp_path):
    with robotctl_run_one_service(tmp_path, 3) as (_, out):
        line = wait_for(lambda: next((x for x in out if "CPU priority (" in x), None), 30, "the priority line").rstrip()
        own = os.getpriority(os.PRIO_PROCESS, 0)  # robotctl's process nice (its autogroup: a new session's, 0)
        if HAS_AUTOGROUPS:
            assert f"router 0/{own}, mapper 3/{min(19, own + 3)}" in line, line
        else:
            assert f"/{own}, mapper " in line and line.endswith(f"/{min(19, own + 3)}"), line


def test_robotctl_run_says_what_it_could_not_apply_and_the_service_runs(tmp_path):
    """nice -5 without CAP_SYS_NICE: a log line with the reason, and the stack runs on (never fatal)."""
    prefix: tuple[str, ...] = ()
    if os.geteuid() == 0:
        if shutil.which("setpriv") is None:
            pytest.skip("running as root and no setpriv to drop CAP_SYS_NICE")
        prefix = ("setpriv", "--bounding-set=-sys_nice", "--inh-caps=-sys_nice", "--")
    with robotctl_run_one_service(tmp_path, -5, prefix) as (run, out):
        # one line per problem: a kernel with autogroups off adds a line of its own (about every service)
        line = wait_for(lambda: next((x for x in out if "CPU priority not applied" in x and "CAP_SYS_NICE" in x),
                                     None), 30, f"the refusal in {out}")
        assert "mapper (nice -5)" in line and "needs CAP_SYS_NICE" in line, line
        wait_for(lambda: any("all started" in x for x in out), 30, "the stack to start")
        assert run.poll() is None, out
    assert not any("exited with code" in x for x in out), out
