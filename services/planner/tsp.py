"""Visiting order (report 5.4.3): exact dynamic programming, LKH (elkai), and the report's genetic algorithm.

Every solver takes a square distance matrix D (N, N) (travel costs: grid path lengths, or TSPLIB's
integer distances) and returns an order of node indices starting at `start`, each node once; the
tour is closed (back to start) unless `closed=False` (an open path from start, ending anywhere).

- `solve_exact`: Held-Karp dynamic programming over subsets, O(2^N N^2) time, O(2^N N) memory (numba);
  optimal; practical up to about 20 nodes.
- `solve_lkh`: Helsgaun's LKH through `elkai` (integer matrices; floats are scaled to integers first);
  one run by default (each run already does many trials): about 20 ms at 20 nodes, 0.5 s at 100 here.
- `solve_ga`: the report's genetic algorithm (codification: a permutation; fitness: 1 / tour length;
  2000 generations, 100 individuals, 2 elite, crossover 0.7, mutation 0.05 per gene (a swap); tournament
  selection of 3, order crossover): the baseline.
- `solve(..., solver="auto")`: exact up to `exact_max` nodes, LKH beyond.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np


@dataclass(frozen=True)
class TspResult:
    order: list[int]
    length: float
    solver: str
    optimal: bool


class TspError(ValueError):
    """Bad input to a solver (not a square finite non-negative matrix, start out of range...)."""


def _check(D, start: int) -> np.ndarray:
    D = np.asarray(D, dtype=np.float64)
    if D.ndim != 2 or D.shape[0] != D.shape[1] or D.shape[0] == 0:
        raise TspError(f"the distance matrix must be square and non-empty, got shape {D.shape}")
    if not np.all(np.isfinite(D)) or np.any(D < 0):
        raise TspError("distances must be finite and >= 0")
    if not 0 <= start < D.shape[0]:
        raise TspError(f"start index {start} is out of range for {D.shape[0]} nodes")
    return D


def tour_length(D, order, closed: bool = True) -> float:
    D = np.asarray(D, dtype=np.float64)
    o = list(order)
    legs = list(zip(o, o[1:], strict=False)) + ([(o[-1], o[0])] if closed and len(o) > 1 else [])
    return float(sum(D[a, b] for a, b in legs))


def _rotate(order: list[int], start: int) -> list[int]:
    k = order.index(start)
    return order[k:] + order[:k]


# ---- exact -------------------------------------------------------------------------------------
@numba.njit(cache=True, nogil=True)
def _held_karp(D, start, closed):
    n = D.shape[0]
    others = np.array([i for i in range(n) if i != start], dtype=np.int64)
    m = n - 1
    full = (1 << m) - 1
    INF = np.inf
    dp = np.full((1 << m, m), INF)
    parent = np.full((1 << m, m), -1, dtype=np.int8)  # m <= 22
    for j in range(m):
        dp[1 << j, j] = D[start, others[j]]
    for mask in range(1, 1 << m):
        for j in range(m):
            if not (mask >> j) & 1:
                continue
            cur = dp[mask, j]
            if cur == INF:
                continue
            for k in range(m):
                if (mask >> k) & 1:
                    continue
                nm = mask | (1 << k)
                v = cur + D[others[j], others[k]]
                if v < dp[nm, k]:
                    dp[nm, k] = v
                    parent[nm, k] = j
    best = INF
    last = -1
    for j in range(m):
        v = dp[full, j] + (D[others[j], start] if closed else 0.0)
        if v < best:
            best = v
            last = j
    order = np.empty(n, dtype=np.int64)
    order[0] = start
    mask = full
    j = last
    for pos in range(n - 1, 0, -1):
        order[pos] = others[j]
        pj = parent[mask, j]
        mask = mask & ~(1 << j)
        j = pj
    return order, best


def solve_exact(D, start: int = 0, closed: bool = True, max_nodes: int = 22) -> TspResult:
    """Optimal order by Held-Karp dynamic programming (N <= max_nodes)."""
    D = _check(D, start)
    n = D.shape[0]
    if n > max_nodes:
        raise TspError(f"exact dynamic programming is limited to {max_nodes} nodes, got {n}")
    if n <= 2:
        order = [start] + [i for i in range(n) if i != start]
        return TspResult(order, tour_length(D, order, closed), "exact", True)
    order, best = _held_karp(np.ascontiguousarray(D), start, closed)
    return TspResult([int(i) for i in order], float(best), "exact", True)


# ---- LKH ---------------------------------------------------------------------------------------
def _integer_matrix(D: np.ndarray) -> tuple[list[list[int]], float]:
    if np.all(D == np.round(D)) and D.max(initial=0) < 2**30:
        return D.astype(np.int64).tolist(), 1.0
    scale = (2**30) / max(float(D.max(initial=0)) * len(D), 1e-12)
    scale = min(scale, 1e6)
    return np.round(D * scale).astype(np.int64).tolist(), scale


def solve_lkh(D, start: int = 0, closed: bool = True, runs: int = 1) -> TspResult:
    """Near-optimal order by LKH (elkai); floats are scaled to integers (about 1e-6 relative)."""
    import elkai

    D = _check(D, start)
    n = D.shape[0]
    if n <= 3:
        return solve_exact(D, start, closed)
    M = D
    if not closed:
        # a dummy node next to the start (cost 0) and at a constant cost from every other node:
        # a tour through it is the open path from the start plus that constant
        big = float(D.max(initial=0)) * n + 1.0
        M = np.zeros((n + 1, n + 1))
        M[:n, :n] = D
        M[n, :n] = M[:n, n] = big
        M[n, start] = M[start, n] = 0.0
    mat, _ = _integer_matrix(M)
    tour = elkai.solve_int_matrix(mat, runs=runs)
    tour = [int(i) for i in tour]
    if len(tour) > len(M) or (len(tour) == len(M) + 1 and tour[0] == tour[-1]):
        tour = tour[: len(M)]
    if not closed:
        k = tour.index(n)
        tour = tour[k + 1 :] + tour[:k]  # the path between the dummy's two neighbours
        if tour[0] != start:
            tour = tour[::-1]
        order = tour
    else:
        order = _rotate(tour, start)
    return TspResult(order, tour_length(D, order, closed), "lkh", False)


# ---- genetic algorithm (report 5.4.3) -----------------------------------------------------------
@dataclass(frozen=True)
class GaConfig:
    generations: int = 2000
    population: int = 100
    elite: int = 2
    crossover: float = 0.7
    mutation: float = 0.05
    tournament: int = 3


@numba.njit(cache=True, nogil=True)
def _ga_kernel(D, start, others, closed, generations, P, elite, p_cross, p_mut, tour_k, seed):
    np.random.seed(seed)
    m = others.shape[0]
    pop = np.empty((P, m), np.int64)
    for i in range(P):
        pop[i] = np.random.permutation(others)
    L = np.empty(P)
    new = np.empty_like(pop)
    taken = np.zeros(D.shape[0], np.bool_)
    for _g in range(generations + 1):
        for i in range(P):
            t = D[start, pop[i, 0]]
            for k in range(m - 1):
                t += D[pop[i, k], pop[i, k + 1]]
            if closed:
                t += D[pop[i, m - 1], start]
            L[i] = t
        if _g == generations:
            break
        rank = np.argsort(L)
        for e in range(elite):
            new[e] = pop[rank[e]]
        for c in range(elite, P):
            parents = np.empty(2, np.int64)
            for q in range(2):  # tournament: the fittest (shortest) of tour_k random individuals
                best = np.random.randint(P)
                for _ in range(tour_k - 1):
                    o = np.random.randint(P)
                    if L[o] < L[best]:
                        best = o
                parents[q] = best
            p1 = pop[parents[0]]
            p2 = pop[parents[1]]
            if np.random.random() < p_cross:  # order crossover: a slice of p1, the rest in p2's order
                a = np.random.randint(m + 1)
                b = np.random.randint(m + 1)
                if a > b:
                    a, b = b, a
                taken[:] = False
                for k in range(a, b):
                    new[c, k] = p1[k]
                    taken[p1[k]] = True
                pos = 0
                for k in range(m):
                    v = p2[k]
                    if taken[v]:
                        continue
                    if pos == a:
                        pos = b
                    new[c, pos] = v
                    pos += 1
            else:
                new[c] = p1
            for i in range(m):  # swap mutation, per gene
                if np.random.random() < p_mut:
                    j = np.random.randint(m)
                    tmp = new[c, i]
                    new[c, i] = new[c, j]
                    new[c, j] = tmp
        pop, new = new, pop
    return pop[np.argmin(L)].copy()


def solve_ga(D, start: int = 0, closed: bool = True, config: GaConfig = GaConfig(),
             rng: np.random.Generator | None = None) -> TspResult:
    """The report's genetic algorithm over permutations of the nodes other than the start (numba)."""
    D = _check(D, start)
    n = D.shape[0]
    rng = rng if rng is not None else np.random.default_rng(0)
    others = np.array([i for i in range(n) if i != start], dtype=np.int64)
    if len(others) <= 2:
        return solve_exact(D, start, closed)
    best = _ga_kernel(np.ascontiguousarray(D), start, others, closed, config.generations, config.population,
                      config.elite, config.crossover, config.mutation, config.tournament,
                      int(rng.integers(0, 2**31 - 1)))
    order = [start] + [int(i) for i in best]
    return TspResult(order, tour_length(D, order, closed), "ga", False)


def solve(D, start: int = 0, closed: bool = True, solver: str = "auto", exact_max: int = 12,
          seed: int = 0) -> TspResult:
    """Dispatch by name: "auto" (exact up to exact_max nodes, else LKH), "exact", "lkh", "ga"."""
    D = _check(D, start)
    if solver == "auto":
        solver = "exact" if D.shape[0] <= exact_max else "lkh"
    if solver == "exact":
        return solve_exact(D, start, closed)
    if solver == "lkh":
        return solve_lkh(D, start, closed)
    if solver == "ga":
        return solve_ga(D, start, closed, rng=np.random.default_rng(seed))
    raise TspError(f"unknown TSP solver {solver!r} (auto, exact, lkh, ga)")


def euclidean_matrix(points) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    return np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])
