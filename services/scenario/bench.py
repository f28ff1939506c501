"""`make bench-nav`: the paper's Table I in simulation, and how we do against it.

    python -m scenario.bench [--trials 20] [--workers 2] [--seed 0] [--worlds paper_env1,paper_env2]
                             [--time-limit 240] [--plots DIR] [--max-minutes M]

For each world, `--trials` trials with the feature constraint and as many naive ones (the same loop with
lambda 0), `--workers` processes at a time, one process per trial, deterministic per seed (trial i of every
configuration uses seed S+i, so constrained and naive trials start from the same jittered poses). Progress
on stderr as trials end; then a table like the paper's Table I: success rates with their 95 % Wilson
interval, the average travelled length over successful trials and its ratio to the shortest route
(`robotctl world route`), failure causes; the very last line is one JSON object with env1_success,
env2_success, env1_naive_success, env2_naive_success, env1_path_ratio, env2_path_ratio, trials and the
parameters. `--plots DIR` also writes one picture per trial. `--max-minutes M` starts no trial after M minutes:
the table and JSON then cover the trials that ran (`"complete": false`, the count per configuration) and say so.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

from scenario.runner import progress_line, route_length, run_configs
from scenario.score import summary
from scenario.trial import SettingError, TrialConfig, check_settings, parse_setting

PAPER = {"paper_env1": {"constrained": 0.9, "naive": 0.0, "length": 12.55, "route": 9.23},
         "paper_env2": {"constrained": 0.8, "naive": 0.0, "length": 17.6, "route": 12.8}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--worlds", default="paper_env1,paper_env2")
    ap.add_argument("--time-limit", type=float, default=240.0)
    ap.add_argument("--plots", type=Path, default=None)
    ap.add_argument("--max-minutes", type=float, default=None,
                    help="start no trial after this many minutes; the table then covers the trials that ran "
                         "(interleaved, so every configuration has about as many) and says so")
    ap.add_argument("--set", dest="settings", action="append", default=[], metavar="SERVICE.FIELD=VALUE",
                    help="a service setting for every trial (repeatable; as robotctl scenario run --set), for an A/B")
    a = ap.parse_args(argv)
    worlds = [w.strip() for w in a.worlds.split(",") if w.strip()]
    try:
        base = TrialConfig(time_limit=a.time_limit, settings=tuple(parse_setting(t) for t in a.settings))
        check_settings(base)
    except SettingError as e:
        ap.error(str(e))
    cfgs, keys, plots = [], [], []
    for i in range(a.trials):  # interleaved, so a partial run still covers every configuration
        for w in worlds:
            for naive in (False, True):
                c = dataclasses.replace(base, world=w, naive=naive, seed=a.seed + i)
                cfgs.append(c)
                keys.append((w, naive))
                plots.append(str(a.plots / f"{w}-{'naive' if naive else 'constrained'}-{c.seed}.png")
                             if a.plots else None)
    t0 = time.monotonic()
    print(f"bench-nav: {len(cfgs)} trials ({a.trials} per configuration: {', '.join(worlds)}, constrained and naive), "
          f"{a.workers} workers, seeds {a.seed}..{a.seed + a.trials - 1}", file=sys.stderr, flush=True)

    def on_result(r: dict, done: int, total: int) -> None:
        el = time.monotonic() - t0
        print(f"{progress_line(r, done, total)}  [{el / 60:.1f} min, about {el / done * (total - done) / 60:.0f} min "
              "left]", file=sys.stderr, flush=True)

    budget = None if a.max_minutes is None else t0 + 60.0 * a.max_minutes
    results = run_configs(cfgs, a.workers, plots, on_result, start_before=budget)
    ran = {k: [r for r, kk in zip(results, keys, strict=True) if kk == k and r is not None] for k in set(keys)}
    table: dict[tuple[str, bool], dict] = {}
    for w in worlds:
        route = route_length(w, base.goal)
        for naive in (False, True):
            table[(w, naive)] = summary(ran[(w, naive)], route)
    wall = time.monotonic() - t0
    done = sum(r is not None for r in results)
    print()
    if done < len(cfgs):
        print(f"PARTIAL: {done} of {len(cfgs)} trials ran within --max-minutes {a.max_minutes:g}; per configuration: "
              + ", ".join(f"{w} {'naive' if n else 'constrained'} {len(ran[(w, n)])}" for w in worlds
                          for n in (False, True)))
    print("Table I in simulation (paper's figures in brackets)")
    width = max([30] + [len(_causes(t)) + 2 for t in table.values()])  # the failure causes can be long
    print(f"{'':34s}" + "".join(f"{w:>{width}s}" for w in worlds))

    def row(name: str, fn) -> None:
        print(f"{name:34s}" + "".join(f"{fn(w):>{width}s}" for w in worlds))

    def rate(w, naive):
        s = table[(w, naive)]
        lo, hi = s["success_ci95"]
        paper = PAPER.get(w, {}).get("naive" if naive else "constrained")
        return f"{s['success_rate']:.0%} [{lo:.0%}-{hi:.0%}]" + (f" ({paper:.0%})" if paper is not None else "")

    row("success w/ constraint [95 % CI]", lambda w: rate(w, False))
    row("success w/o constraint [95 % CI]", lambda w: rate(w, True))
    row("avg. travelled length [m]", lambda w: f"{table[(w, False)]['mean_path_length_m'] or float('nan'):.2f}"
        + (f" ({PAPER[w]['length']})" if w in PAPER else ""))
    row("shortest route [m]", lambda w: f"{table[(w, False)]['route_length_m'] or float('nan'):.2f}")
    row("path ratio", lambda w: f"{table[(w, False)]['path_ratio'] or float('nan'):.2f}"
        + (f" ({PAPER[w]['length'] / PAPER[w]['route']:.2f})" if w in PAPER else ""))
    row("failures w/ constraint", lambda w: _causes(table[(w, False)]))
    row("failures w/o constraint", lambda w: _causes(table[(w, True)]))
    row("mean time of successes [s]", lambda w: f"{table[(w, False)]['mean_time_s'] or float('nan'):.1f}")
    print(f"\n{done} trials in {wall / 60:.1f} min with {a.workers} workers")
    out = {"trials": a.trials, "workers": a.workers, "wall_time_min": round(wall / 60, 1), "seed": a.seed,
           "complete": done == len(cfgs), "trials_run": done}
    for i, w in enumerate(worlds, start=1):
        k = f"env{i}" if w.startswith("paper_env") else w
        c, n = table[(w, False)], table[(w, True)]
        out[f"{k}_trials"] = c["trials"]
        out[f"{k}_naive_trials"] = n["trials"]
        out[f"{k}_success"] = c["success_rate"]
        out[f"{k}_success_ci95"] = c["success_ci95"]
        out[f"{k}_naive_success"] = n["success_rate"]
        out[f"{k}_naive_success_ci95"] = n["success_ci95"]
        out[f"{k}_path_ratio"] = c["path_ratio"]
        out[f"{k}_mean_path_length_m"] = c["mean_path_length_m"]
        out[f"{k}_route_length_m"] = c["route_length_m"]
        out[f"{k}_failure_causes"] = c["failure_causes"]
        out[f"{k}_naive_failure_causes"] = n["failure_causes"]
    out["parameters"] = base.params() | {"worlds": worlds}
    print(json.dumps(out))
    return 0


def _causes(s: dict) -> str:
    return ", ".join(f"{k} {v}" for k, v in s["failure_causes"].items()) or "-"


if __name__ == "__main__":
    sys.exit(main())
