"""Soak: run test suites N times beside a CPU hog and report, per test, how many runs passed.

    python tests/support/soak.py [--runs 5] [--hog-cores 1] [--pytest-args "-k bridge"] SUITE...

A test that fails one run in five fails CI one submission in five; a loaded machine shows such
tests long before CI does. The hog is a busy Python process per core asked for (no dependency);
each run is `pytest -q -n 2 -p no:cacheprovider --junitxml=...` on the suites, as CI runs them.
Exit status 0 only if every test passed in every run.
"""

from __future__ import annotations

import argparse
import multiprocessing
import shlex
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def _hog() -> None:
    while True:
        pass


def _outcomes(junit: Path) -> dict[str, tuple[str, str]]:
    """test id -> (passed | failed | error | skipped, first line of the failure), from a JUnit XML report."""
    out: dict[str, tuple[str, str]] = {}
    if not junit.exists():
        return out
    for case in ET.parse(junit).getroot().iter("testcase"):
        name = f"{case.get('classname', '')}::{case.get('name', '')}"
        state, why = "passed", ""
        for child in case:
            if child.tag in ("failure", "error"):
                state = "failed" if child.tag == "failure" else "error"
                why = (child.get("message") or (child.text or "").strip()).splitlines()[0][:160] if (
                    child.get("message") or child.text) else ""
            elif child.tag == "skipped":
                state = "skipped"
        out[name] = (state, why)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--hog-cores", type=int, default=1, help="busy processes beside the suite (default 1)")
    p.add_argument("--workers", default="2", help="pytest-xdist workers, as CI (default 2)")
    p.add_argument("--pytest-args", default="", help="extra pytest arguments, one string")
    p.add_argument("suites", nargs="+", help="test paths")
    args = p.parse_args(argv)
    extra = shlex.split(args.pytest_args)
    if args.runs < 1:
        p.error("--runs must be >= 1")
    hogs = [multiprocessing.Process(target=_hog, daemon=True) for _ in range(max(0, args.hog_cores))]
    for h in hogs:
        h.start()
    results: dict[str, list[str]] = defaultdict(list)
    durations: list[float] = []
    run_ok = 0
    try:
        with tempfile.TemporaryDirectory(prefix="soak-") as tmp:
            for i in range(1, args.runs + 1):
                junit = Path(tmp) / f"run{i}.xml"
                cmd = [sys.executable, "-m", "pytest", "-q", "-n", args.workers, "--dist", "loadgroup",
                       "-p", "no:cacheprovider", f"--junitxml={junit}", *args.suites, *extra]
                t0 = time.monotonic()
                print(f"soak: run {i}/{args.runs} with {len(hogs)} busy core(s) beside it ...", flush=True)
                proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
                durations.append(time.monotonic() - t0)
                outcomes = _outcomes(junit)
                for name, (state, _) in outcomes.items():
                    results[name].append(state)
                bad = sorted(n for n, (s, _) in outcomes.items() if s in ("failed", "error"))
                ok = proc.returncode == 0
                run_ok += ok
                summary = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else "(no output)"
                print(f"soak: run {i}: {'green' if ok else 'RED'} in {durations[-1]:.0f} s: {summary}", flush=True)
                for n in bad:
                    print(f"soak:   failed: {n}: {outcomes[n][1]}", flush=True)
                if not ok and not bad:  # a collection error or a crash: show the tail
                    print("\n".join(proc.stdout.splitlines()[-30:] + proc.stderr.splitlines()[-30:]), flush=True)
    finally:
        for h in hogs:
            h.terminate()
    flaky = {n: s for n, s in results.items() if any(x in ("failed", "error") for x in s)}
    print()
    print(f"{'test':<100} passed/runs")
    for name in sorted(flaky):
        states = flaky[name]
        print(f"{name:<100} {states.count('passed')}/{len(states)}")
    n_tests = len(results)
    print(f"soak: {run_ok}/{args.runs} runs green; {n_tests - len(flaky)}/{n_tests} tests passed in every run; "
          f"run time {min(durations):.0f}-{max(durations):.0f} s with {len(hogs)} busy core(s)")
    return 0 if run_ok == args.runs and not flaky else 1


if __name__ == "__main__":
    sys.exit(main())
