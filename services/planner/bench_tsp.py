"""Benchmark of the visiting order: solve time and optimality gap, the product's solver beside the report's GA.

Run: `make bench-tsp` (PYTHONPATH=services:proto/python python -m planner.bench_tsp [--instances 10]).
Instances: for each size (10, 20, 50, 100 places), `--instances` seeded random point sets in a 1000 x 1000
square with TSPLIB's EUC_2D integer distances (so the optimum is an exact integer). The product's solver is
`planner.tsp.solve(..., "auto")`: Held-Karp DP up to 12 places, LKH (elkai, 1 run) beyond; timed, closed
tour from place 0. The reference optimum: DP (untimed) up to 20 places; at 50 and 100 the best of a long LKH
run (30 runs) and of 2-opt from 50 random tours (OR-Tools, the intended second solver, cannot be installed
beside this stack: its wheels need protobuf < 7). Gaps: the worst instance; times: the median.
Prints a table, then as its very last line one JSON object.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numba
import numpy as np

from planner import tsp
from planner.tsplib import coord_distances

SIZES = (10, 20, 50, 100)


@numba.njit(cache=True)
def _two_opt(D, tour):
    n = tour.shape[0]
    improved = True
    while improved:
        improved = False
        for i in range(n - 1):
            for j in range(i + 2, n if i > 0 else n - 1):
                a, b = tour[i], tour[i + 1]
                c, d = tour[j], tour[(j + 1) % n]
                delta = D[a, c] + D[b, d] - D[a, b] - D[c, d]
                if delta < -1e-9:
                    tour[i + 1 : j + 1] = tour[i + 1 : j + 1][::-1].copy()
                    improved = True
    return tour


def two_opt_best(D: np.ndarray, restarts: int, rng: np.random.Generator) -> float:
    best = np.inf
    for _ in range(restarts):
        t = _two_opt(D, rng.permutation(len(D)).astype(np.int64))
        best = min(best, tsp.tour_length(D, t.tolist()))
    return best


def instance(n: int, k: int) -> np.ndarray:
    rng = np.random.default_rng(1000 * n + k)
    return coord_distances("EUC_2D", rng.uniform(0, 1000, (n, 2))).astype(np.float64)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", type=int, default=10)
    ap.add_argument("--sizes", default=",".join(map(str, SIZES)))
    ap.add_argument("--ga-generations", type=int, default=2000)
    a = ap.parse_args(argv)
    sizes = [int(s) for s in a.sizes.split(",")]
    # warm-up (numba compilation, elkai import) outside every figure
    D0 = instance(8, 0)
    tsp.solve_exact(D0)
    tsp.solve_lkh(D0)
    tsp.solve_ga(D0, config=tsp.GaConfig(generations=2))
    _two_opt(D0, np.arange(8, dtype=np.int64))
    out: dict = {}
    print(f"{'places':>6} {'solver':>8} {'time median [s]':>16} {'gap worst':>10} {'GA time [s]':>12} {'GA gap worst':>13} reference")
    for n in sizes:
        times, gaps, ga_times, ga_gaps = [], [], [], []
        ref_kind = "dp" if n <= 20 else "best of LKH(30 runs), 2-opt x50"
        for k in range(a.instances):
            D = instance(n, k)
            if n <= 20:
                opt = tsp.solve_exact(D, max_nodes=22).length
            else:
                opt = min(tsp.solve_lkh(D, runs=30).length, two_opt_best(D, 50, np.random.default_rng(k)))
            t0 = time.perf_counter()
            r = tsp.solve(D, 0, True, "auto")
            times.append(time.perf_counter() - t0)
            gaps.append(r.length / opt - 1.0)
            t0 = time.perf_counter()
            g = tsp.solve_ga(D, 0, True, tsp.GaConfig(generations=a.ga_generations), np.random.default_rng(k))
            ga_times.append(time.perf_counter() - t0)
            ga_gaps.append(g.length / opt - 1.0)
            opt = min(opt, r.length)
        out[f"gap_{n}"] = round(max(gaps), 6)
        out[f"time_{n}_s"] = round(statistics.median(times), 6)
        out[f"ga_gap_{n}"] = round(max(ga_gaps), 6)
        out[f"ga_time_{n}_s"] = round(statistics.median(ga_times), 6)
        print(f"{n:>6} {r.solver:>8} {statistics.median(times):>16.4f} {max(gaps):>10.4%} "
              f"{statistics.median(ga_times):>12.3f} {max(ga_gaps):>13.4%} {ref_kind}", flush=True)
    out.update({"instances": a.instances, "distances": "EUC_2D (TSPLIB integer rounding)", "solver": "auto",
                "exact_max": 12, "lkh_runs": 1, "ga": {"generations": a.ga_generations, "population": 100,
                                                        "elite": 2, "crossover": 0.7, "mutation": 0.05},
                "reference_50_100": "best of LKH 30 runs and 2-opt from 50 random tours"})
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
