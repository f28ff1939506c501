"""Service processes start with one BLAS/OpenMP thread each unless the user chose otherwise."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from runtime.threads import MATH_THREAD_VARS, single_threaded_math


def test_unset_variables_become_one_and_a_users_choice_is_kept():
    env = single_threaded_math({"OPENBLAS_NUM_THREADS": "4", "PATH": "/bin"})
    assert env["OPENBLAS_NUM_THREADS"] == "4" and env["PATH"] == "/bin"
    assert all(env[v] == "1" for v in MATH_THREAD_VARS if v != "OPENBLAS_NUM_THREADS")


PROBE = """
import ctypes, glob, os, numpy
libs = glob.glob(os.path.join(os.path.dirname(numpy.__file__) + ".libs", "libscipy_openblas*.so"))
names = ("scipy_openblas_get_num_threads64_", "scipy_openblas_get_num_threads_64_", "openblas_get_num_threads")
fns = [getattr(ctypes.CDLL(lib), n) for lib in libs for n in names if hasattr(ctypes.CDLL(lib), n)]
print(fns[0]() if fns else "unknown")
"""


def test_numpy_in_a_started_service_runs_one_blas_thread():
    # what robotctl run, the scenario runner and the test stack hand their children; OpenBLAS reads it at load
    base = {k: v for k, v in os.environ.items() if k not in MATH_THREAD_VARS}
    got = subprocess.run([sys.executable, "-c", PROBE], env=single_threaded_math(dict(base)),
                         capture_output=True, text=True, check=True).stdout.strip()
    if got == "unknown":
        pytest.skip("this numpy does not bundle scipy-openblas: cannot ask it for its thread count")
    assert got == "1"
