"""One thread per numerical library in every service process.

NumPy's OpenBLAS (and OpenMP / MKL where present) start a pool of threads per process, as many as there are
cores. Our services are each single-threaded cores doing many small products (a few thousand 3-vectors per
depth frame), several services per 2-core NUC: there those pools only contend and spin. Measured on the
2-core machine with other services running: a (70000 x 3) @ (3 x 3) product took 18.8 ms with the default
pool and 0.7 ms with one thread (the mapper's depth frame went from ~37 ms to ~5 ms).

The variables are read when the library loads, so they must be in the environment of the process at its
start: `robotctl run` and the scenario runner put them into their children's environment, the container
image sets them, and a benchmark calls `single_threaded_math()` before it imports numpy. A value already set
(say OPENBLAS_NUM_THREADS=4 for an offline job on a big machine) is kept.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping

MATH_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def single_threaded_math(env: MutableMapping[str, str] | None = None) -> MutableMapping[str, str]:
    """Set each of MATH_THREAD_VARS to 1 where it is not set, in `env` (default: this process's
    environment, which only takes effect before numpy is first imported); returns `env`."""
    env = os.environ if env is None else env
    for v in MATH_THREAD_VARS:
        env.setdefault(v, "1")
    return env
