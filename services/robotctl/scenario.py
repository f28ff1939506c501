"""`robotctl scenario run`: the paper's experiment (Table I) in the lockstep simulator, scored from ground truth.

    robotctl scenario run --world W [--goal NAME] --trials N --seed S [--naive] [--workers K] [--json]
                          [--plot FILE.png] [--trace FILE.csv] [--log-level info] [--set SERVICE.FIELD=VALUE ...]

Trial i uses seed S+i and runs in a process of its own: the stack's nodes (camera ingest, VSLAM, mapper,
planner, motor bridge, executive) on the in-process lockstep bus with the simulator, deterministic for its
seed. `--json` prints JSON Lines: one object per trial (seed, success, failure_cause, path_length_m, time_s,
replans, proximity_explorations, frames_lost, max_pose_error_m, ...) then one summary object with
"summary": true, the rates and every parameter that shaped them. Progress goes to stderr.
"""

from __future__ import annotations

import dataclasses
import sys


def register(sub) -> None:
    p = sub.add_parser("scenario", help="run the paper's navigation experiment in the lockstep simulator")
    ss = p.add_subparsers(dest="scenario_verb", metavar="VERB", required=True)
    r = ss.add_parser("run", help="trials of going to a world's goal, scored from ground truth",
                      description=__doc__.split("\n\n")[0])
    r.add_argument("--world", required=True, help="shipped world name or path to a world YAML")
    r.add_argument("--goal", default="goal", help="the world's named goal (default: goal)")
    r.add_argument("--trials", type=int, default=1)
    r.add_argument("--seed", type=int, default=0, help="trial i uses seed S+i")
    r.add_argument("--naive", action="store_true", help="the same loop with the feature constraint off")
    r.add_argument("--workers", type=int, default=1, help="trials run at once (one process each)")
    r.add_argument("--json", action="store_true", help="JSON Lines on stdout: one per trial, then the summary")
    r.add_argument("--plot", default=None, metavar="FILE.png",
                   help="one picture per trial (FILE-SEED.png when more than one trial)")
    r.add_argument("--trace", default=None, metavar="FILE.csv",
                   help="one per-frame CSV per trial (FILE-SEED.csv when more than one trial): tracking state, "
                        "associated map points, ORB features, keyframe, the executive's phase, true and VSLAM pose")
    r.add_argument("--time-limit", type=float, default=240.0, help="[s] of simulated time per trial")
    r.add_argument("--lambda", dest="lam", type=int, default=60, help="feature threshold lambda")
    r.add_argument("--proximity-floor", type=int, default=100)
    r.add_argument("--radius", type=float, default=1.5, help="proximity-exploration radius r [m]")
    r.add_argument("--camera-rate", type=float, default=10.0, help="camera frames per simulated second")
    r.add_argument("--plan-iterations", type=int, default=None, help="RRT* iterations per plan request")
    r.add_argument("--services", default=None, metavar="LIST",
                   help="comma-separated services of a trial (default: camera_ingest,vslam,mapper,planner,"
                        "motor_bridge,executive); NAME=MODULE:NODE:SETTINGS runs another implementation of NAME")
    r.add_argument("--set", dest="settings", action="append", default=[], metavar="SERVICE.FIELD=VALUE",
                   help="a service setting for the trials (repeatable), e.g. executive.route_progress=true; echoed in "
                        "the summary's parameters (ROBOT_* environment variables and ROBOT_CONFIG never reach a trial)")
    r.add_argument("--log-level", default="error", choices=("error", "warning", "info", "debug"),
                   help="the services' log records at or above this level to stderr, each with the seed and the "
                        "simulated time (info: phases, plans, explorations; default: error)")
    r.set_defaults(func=cmd_run)


def cmd_run(args) -> int:
    from scenario.runner import print_json_lines, progress_line, run_trials
    from scenario.trial import ServiceMissing, SettingError, TrialConfig, check_settings, parse_setting

    if args.trials < 1 or args.workers < 1:
        print("scenario: --trials and --workers must be >= 1", file=sys.stderr)
        return 2
    try:
        from replay.world import WorldError, load_world

        w = load_world(args.world)
        w.goal(args.goal)
    except (WorldError, FileNotFoundError, KeyError) as e:
        print(f"scenario: {e}", file=sys.stderr)
        return 2
    cfg = TrialConfig(world=args.world, goal=args.goal, seed=args.seed, naive=args.naive, time_limit=args.time_limit,
                      min_map_points=args.lam, proximity_floor=args.proximity_floor, exploration_radius=args.radius,
                      camera_rate=args.camera_rate)
    if args.plan_iterations is not None:
        cfg = dataclasses.replace(cfg, plan_iterations=args.plan_iterations)
    if args.services:
        cfg = dataclasses.replace(cfg, services=tuple(s.strip() for s in args.services.split(",") if s.strip()))
    try:
        cfg = dataclasses.replace(cfg, settings=tuple(parse_setting(t) for t in args.settings))
        check_settings(cfg)
    except (SettingError, ServiceMissing) as e:
        print(f"scenario: {e}", file=sys.stderr)
        return 2
    print(f"scenario: {args.trials} trial(s) of {w.name} -> {args.goal}, {'naive' if args.naive else 'constrained'}, "
          f"seeds {args.seed}..{args.seed + args.trials - 1}, {args.workers} worker(s)", file=sys.stderr)
    results, summary = run_trials(cfg, args.trials, args.workers, args.plot,
                                  on_result=lambda r, i, n: print(progress_line(r, i, n), file=sys.stderr, flush=True),
                                  log_level=args.log_level, trace=args.trace)
    if args.json:
        print_json_lines(results, summary)
    else:
        lo, hi = summary["success_ci95"]
        print(f"success {summary['successes']}/{summary['trials']} ({summary['success_rate']:.0%}, 95 % CI "
              f"{lo:.0%}-{hi:.0%}); mean travelled {summary['mean_path_length_m']} m over successes, route "
              f"{summary['route_length_m']} m, ratio {summary['path_ratio']}; failures {summary['failure_causes']}")
    return 0
