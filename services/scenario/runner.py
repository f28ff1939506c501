"""Many trials, one process each (`--workers` at a time), JSON Lines out, a summary with the parameters.

Trial i uses seed S+i. Each trial runs in a fresh process (spawned, one trial per process), so nothing a
trial leaves behind (caches, global random states of libraries) reaches the next one, and a trial's result
depends only on its seed and the configuration.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import json
import multiprocessing as mp
import sys
import time
from collections.abc import Callable
from pathlib import Path

from runtime.threads import single_threaded_math
from scenario.score import summary
from scenario.trial import TrialConfig

LOG_LEVELS = ("error", "warning", "info", "debug")


def _trial_in_child(cfg: TrialConfig, plot: str | None, log_level: str = "error", trace: str | None = None) -> dict:
    import logging

    handler = logging.StreamHandler(sys.stderr)
    # sim_time: the trial's simulated time, stamped by run_trial (a record from before it has none)
    handler.setFormatter(logging.Formatter(f"seed {cfg.seed} t=%(sim_time)s %(name)s %(levelname)s: %(message)s",
                                           defaults={"sim_time": "-"}))
    logging.basicConfig(level=log_level.upper(), handlers=[handler], force=True)
    from scenario.trial import run_trial

    res = run_trial(cfg)
    out = res.json()
    out["world"], out["naive"] = cfg.world, cfg.naive  # what a line of a mixed run (bench-nav) is about
    out["wall_time_s"] = round(res.wall_time, 1)
    if res.ignored_settings:
        out["settings_not_taken"] = res.ignored_settings
    if plot:
        from scenario.plot import plot_trial

        plot_trial(res, cfg, plot)
        out["plot"] = plot
    if trace:
        from scenario.trace import write_trace

        write_trace(res.record, trace)
        out["trace"] = trace
    return out


def trial_file(name: str | None, seed: int, n: int, suffix: str = ".png") -> str | None:
    """A trial's output file (plot, trace): `name` itself for one trial, else NAME-SEED.SUFFIX."""
    if not name:
        return None
    if n == 1:
        return name
    p = Path(name)
    return str(p.with_name(f"{p.stem}-{seed}{p.suffix or suffix}"))


def route_length(world: str, goal: str) -> float | None:
    from replay.route import NoRoute, robot_route_radius, shortest_route
    from replay.world import load_world

    w = load_world(world)
    try:
        return shortest_route(w, robot_route_radius(), goal=w.goal(goal)[:2])[0]
    except NoRoute:
        return None


def run_configs(cfgs: list[TrialConfig], workers: int = 1, plots: list[str | None] | None = None,
                on_result: Callable[[dict, int, int], None] | None = None,
                start_before: float | None = None, log_level: str = "error",
                traces: list[str | None] | None = None) -> list[dict | None]:
    """Each configuration as a trial in a fresh process, `workers` at a time; records in the given order.

    `start_before` (time.monotonic()): no trial starts after it; the running ones finish, and the record of
    each configuration that did not run is None (without `start_before` every record is there). `log_level`:
    the services' log records at or above it go to stderr, stamped with the seed and the simulated time. `traces`:
    a per-frame CSV for each configuration (None: none)."""
    if log_level not in LOG_LEVELS:
        raise ValueError(f"log level must be one of {', '.join(LOG_LEVELS)}, not {log_level!r}")
    results: dict[int, dict] = {}
    plots = plots or [None] * len(cfgs)
    traces = traces or [None] * len(cfgs)
    ctx = mp.get_context("spawn")
    single_threaded_math()  # the spawned trials inherit it: numpy loads there with one BLAS thread
    with cf.ProcessPoolExecutor(max_workers=max(1, workers), mp_context=ctx, max_tasks_per_child=1) as pool:
        futs = {pool.submit(_trial_in_child, c, pl, log_level, tr): (i, c)
                for i, (c, pl, tr) in enumerate(zip(cfgs, plots, traces, strict=True))}
        pending = set(futs)
        while pending:
            timeout = None if start_before is None else max(0.0, start_before - time.monotonic())
            done, pending = cf.wait(pending, timeout=timeout, return_when=cf.FIRST_COMPLETED)
            if start_before is not None and time.monotonic() >= start_before:
                # cancel() fails for the running ones: they are waited for; the queued ones never start
                pending = {f for f in pending if not f.cancel()}
                start_before = None
            for f in done:
                _collect(f, futs, results, len(cfgs), on_result)
    return [results.get(i) for i in range(len(cfgs))]


def _collect(f: cf.Future, futs: dict, results: dict[int, dict], total: int,
             on_result: Callable[[dict, int, int], None] | None) -> None:
    i, c = futs[f]
    try:
        r = f.result()
    except Exception as e:  # noqa: BLE001 - a crashed trial is a failed trial with its reason
        r = {"seed": c.seed, "world": c.world, "naive": c.naive, "success": False, "failure_cause": "crash",
             "failure_detail": f"{type(e).__name__}: {e}", "path_length_m": 0.0, "time_s": 0.0,
             "replans": 0, "proximity_explorations": 0, "frames_lost": 0, "max_pose_error_m": None}
    results[i] = r
    if on_result is not None:
        on_result(r, len(results), total)


def run_trials(base: TrialConfig, trials: int, workers: int = 1, plot: str | None = None,
               on_result: Callable[[dict, int, int], None] | None = None,
               log_level: str = "error", trace: str | None = None) -> tuple[list[dict], dict]:
    """Run `trials` trials (seeds base.seed + i); returns (per-trial records in seed order, summary)."""
    cfgs = [dataclasses.replace(base, seed=base.seed + i) for i in range(trials)]
    t0 = time.monotonic()
    ordered = run_configs(cfgs, workers, [trial_file(plot, c.seed, trials) for c in cfgs], on_result,
                          log_level=log_level, traces=[trial_file(trace, c.seed, trials, ".csv") for c in cfgs])
    s = summary(ordered, route_length(base.world, base.goal))
    s.update({"world": base.world, "goal": base.goal, "naive": base.naive, "seed": base.seed,
              "wall_time_s": round(time.monotonic() - t0, 1), "workers": workers, "parameters": base.params()})
    return ordered, s


def progress_line(r: dict, done: int, total: int) -> str:
    ok = "success" if r["success"] else f"FAILED ({r['failure_cause']}: {r.get('failure_detail') or ''})"
    what = f"{Path(r['world']).stem} {'naive' if r.get('naive') else 'constrained'} " if r.get("world") else ""
    return (f"[{done}/{total}] {what}seed {r['seed']}: {ok}; {r['path_length_m']:.2f} m in {r['time_s']:.1f} s, "
            f"{r['replans']} replans, {r['proximity_explorations']} proximity explorations, "
            f"{r['frames_lost']} frames lost, wall {r.get('wall_time_s', 0):.0f} s")


def print_json_lines(results: list[dict], s: dict, out=sys.stdout) -> None:
    for r in results:
        print(json.dumps(r), file=out)
    print(json.dumps(s), file=out)
