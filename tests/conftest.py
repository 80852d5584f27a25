"""Shared fixtures: the shipped problem files and a helper to write YAML problems."""

from __future__ import annotations

import functools
import math
from pathlib import Path

import pytest
import yaml

import tmpopt
from tmpopt.runtime.threads import one_blas_thread_per_process

# Before any test loads a BLAS (importing tmpopt loads none): the suite's two xdist
# workers each ran a BLAS thread per core otherwise, as the command line's workers did
# (tmpopt/runtime/threads.py).
one_blas_thread_per_process()

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"


@functools.lru_cache(maxsize=1)
def lane_code_here() -> bool:
    """Whether this machine can run lane code at all (x86-64 with AVX2, a C compiler,
    glibc's libmvec): a one-function lane library with a transcendental compiles and runs.
    Where it does, a lane kernel that does not compile is a defect the tests must show,
    not a reason to skip them (the kernel falls back to CasADi's without a word)."""
    import casadi as ca

    from tmpopt.numerics.batch.lane_code import lane_library

    x = ca.SX.sym("x")
    probe = lane_library([ca.Function("lane_probe", [x], [ca.sin(x)])])
    if probe is None:
        return False
    (value,) = probe.functions["lane_probe"]([0.5])
    return abs(float(value[0, 0]) - math.sin(0.5)) < 1e-15


@pytest.fixture(scope="session")
def nonlinear_problem():
    return tmpopt.load_problem(PROBLEMS / "nonlinear_jumper.yaml")


@pytest.fixture(scope="session")
def linear_problem():
    return tmpopt.load_problem(PROBLEMS / "linear_jumper.yaml")


@pytest.fixture(scope="session")
def nonlinear_result(nonlinear_problem):
    return tmpopt.simulate(nonlinear_problem)


@pytest.fixture
def raw_problem():
    """The nonlinear jumper's problem file as a mutable dict."""
    return yaml.safe_load((PROBLEMS / "nonlinear_jumper.yaml").read_text())


@pytest.fixture
def write_problem(tmp_path):
    """Write a dict (or raw text) as a problem file and return its path."""

    def write(content, name="problem.yaml"):
        path = tmp_path / name
        path.write_text(content if isinstance(content, str) else yaml.safe_dump(content))
        return path

    return write
