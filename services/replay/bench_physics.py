"""Benchmark: simulator physics step rate, with and without the IR and IMU models.

    python -m replay.bench_physics [--world paper_env1] [--duration 20] [--seed 0]

The robot is driven by seeded random PWM commands (a new pair every 0.5 s: a base PWM of 80-255,
reversed one time in five, plus a turn offset of up to +-100), so runs include free driving, arcs,
collisions and pushing against walls. Each row steps the full
physics (motors, slip noise, exact arc, footprint collision) and reads the encoders every step, the
IMU every 20 ms, and the IR array at the given interval. Each row is the median of --repeats runs
(the machine is shared; wall-clock rates are noisy, so the CPU-time rate is printed beside them). Worlds: a shipped world and a synthetic
cluttered room (dense walls and objects). Prints a table, then one JSON line; the headline
`physics_steps_per_s` is dt = 1 ms, IR every 20 ms (50 Hz), in the shipped world.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time

import numpy as np

from replay.physics import Physics, PhysicsParams
from runtime.robot import load_robot


def clutter_world(seed: int = 0) -> tuple[list[np.ndarray], list]:
    """A 6 x 6 m room with 40 random interior wall segments (5 cm thick) and 20 objects."""
    from replay.world import Wall, WorldObject

    rng = np.random.default_rng(seed)
    walls = [Wall((0, 0), (6, 0), 0.1, 0.5, "w"), Wall((6, 0), (6, 6), 0.1, 0.5, "w"),
             Wall((6, 6), (0, 6), 0.1, 0.5, "w"), Wall((0, 6), (0, 0), 0.1, 0.5, "w")]
    polys = [w.polygon() for w in walls]
    objects = []
    while len(polys) < 44:
        a = rng.uniform(0.5, 5.5, 2)
        ang = rng.uniform(0, math.pi)
        b = a + rng.uniform(0.3, 1.0) * np.array([math.cos(ang), math.sin(ang)])
        if np.hypot(*(a - 0.6)) < 0.8 or np.hypot(*(b - 0.6)) < 0.8:
            continue  # keep the start free
        polys.append(Wall(tuple(a), tuple(b), 0.05, 0.5, "w").polygon())
    for i in range(20):
        x, y = rng.uniform(1.2, 5.5, 2)
        kind = ("cube", "ball", "cylinder", "star")[i % 4]
        objects.append(WorldObject(f"{kind}_{i}", kind, "red", 0.05, float(x), float(y), float(rng.uniform(0, 6)), False))
    return polys, objects


def run(physics: Physics, dt: float, duration: float, ir_every: int | None, imu_every: int, seed: int) -> dict:
    """Step `physics` for `duration` sim seconds; return the timing figures."""
    rng = np.random.default_rng(seed)
    n = round(duration / dt)
    hold = max(1, round(0.5 / dt))
    k = n // hold + 1
    base = rng.uniform(80, 255, k) * np.where(rng.random(k) < 0.2, -1.0, 1.0)  # mostly forward
    turn = rng.uniform(-100, 100, k)
    cmds = np.clip(np.stack([base - turn, base + turn], axis=1), -255, 255).round()
    ir_times = []
    n_coll = 0
    t0 = time.perf_counter()
    c0 = time.process_time()
    for i in range(n):
        pl, pr = cmds[i // hold]
        physics.step(dt, pl, pr)
        physics.encoder_counts()
        if i % imu_every == 0:
            physics.imu()
        if ir_every is not None and i % ir_every == 0:
            s = time.perf_counter()
            physics.adc_values()
            ir_times.append(time.perf_counter() - s)
        if physics.in_contact:
            n_coll += 1
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    return {
        "steps": n,
        "wall_s": wall,
        "steps_per_s": n / wall,
        "steps_per_cpu_s": n / max(cpu, 1e-9),
        "realtime_factor": duration / wall,
        "ir_read_us_median": float(np.median(ir_times) * 1e6) if ir_times else None,
        "contact_fraction": n_coll / n,
        "collisions": len(physics.collisions()),
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="paper_env1", help="shipped world name or path")
    ap.add_argument("--duration", type=float, default=20.0, help="simulated seconds per row")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3, help="runs per row; the row reports the median rate")
    args = ap.parse_args(argv)

    from replay.world import load_world

    robot = load_robot()
    world = load_world(args.world)
    worlds = {
        args.world: (world.wall_polygons(), world.objects, tuple(world.start)),
        "clutter": (*clutter_world(args.seed), (0.6, 0.6, 0.0)),
    }
    rows = []
    for wname, (walls, objects, start) in worlds.items():
        for dt in (0.001, 0.01):
            for ir_label, ir_period in (("none", None), ("every step", dt), ("50 Hz", 0.02)):
                ir_every = None if ir_period is None else max(1, round(ir_period / dt))
                runs = []
                for _ in range(max(1, args.repeats)):
                    ph = Physics(robot, walls, objects, rng=np.random.default_rng(args.seed), start=start,
                                 params=PhysicsParams())
                    runs.append(run(ph, dt, args.duration, ir_every, max(1, round(0.02 / dt)), args.seed))
                r = sorted(runs, key=lambda q: q["steps_per_s"])[len(runs) // 2]  # median run
                r.update(world=wname, dt=dt, ir=ir_label, edges=len(ph._checker.obstacles.edge_a),
                         full_tests_per_step=ph._checker.full_tests / r["steps"])
                rows.append(r)

    hdr = f"{'world':<12} {'edges':>5} {'dt_ms':>5} {'IR':<10} {'steps/s':>9} {'steps/cpu-s':>11} {'x realtime':>10} {'IR us':>6} {'exact tests/step':>16} {'in contact':>10} {'collisions':>10}"
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        ir_us = f"{r['ir_read_us_median']:.0f}" if r["ir_read_us_median"] is not None else "-"
        print(f"{r['world']:<12} {r['edges']:>5} {r['dt'] * 1000:>5.0f} {r['ir']:<10} {r['steps_per_s']:>9.0f} {r['steps_per_cpu_s']:>11.0f} "
              f"{r['realtime_factor']:>10.1f} {ir_us:>6} {r['full_tests_per_step']:>16.2f} "
              f"{r['contact_fraction']:>10.2f} {r['collisions']:>10d}")

    def pick(world: str, dt: float, ir: str, key: str = "steps_per_s") -> float:
        return next(r[key] for r in rows if r["world"] == world and r["dt"] == dt and r["ir"] == ir)

    head = args.world
    summary = {
        "physics_steps_per_s": round(pick(head, 0.001, "50 Hz")),
        "physics_steps_per_cpu_s": round(pick(head, 0.001, "50 Hz", "steps_per_cpu_s")),
        "physics_steps_per_s_no_ir": round(pick(head, 0.001, "none")),
        "physics_steps_per_cpu_s_no_ir": round(pick(head, 0.001, "none", "steps_per_cpu_s")),
        "physics_steps_per_s_ir_every_step": round(pick(head, 0.001, "every step")),
        "physics_steps_per_cpu_s_ir_every_step": round(pick(head, 0.001, "every step", "steps_per_cpu_s")),
        "physics_steps_per_s_dt10ms_ir_every_step": round(pick(head, 0.01, "every step")),
        "physics_steps_per_cpu_s_dt10ms_ir_every_step": round(pick(head, 0.01, "every step", "steps_per_cpu_s")),
        "physics_steps_per_s_clutter": round(pick("clutter", 0.001, "50 Hz")),
        "physics_steps_per_s_clutter_ir_every_step": round(pick("clutter", 0.001, "every step")),
        "ir_read_us_median": round(float(np.median([r["ir_read_us_median"] for r in rows if r["ir_read_us_median"]])), 1),
        "params": {
            "world": head, "dt_s": 0.001, "ir_rate_hz": 50.0, "imu_rate_hz": 50.0, "sim_duration_s": args.duration, "repeats": args.repeats,
            "seed": args.seed, "command_hold_s": 0.5, "command_base_pwm": [80, 255], "command_turn_pwm": 100, "motor_time_constant_s": PhysicsParams().motor_time_constant,
            "max_check_motion_m": PhysicsParams().max_check_motion, "python": platform.python_version(),
        },
    }
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
