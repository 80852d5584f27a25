"""One thread of linear algebra per process: tmpopt runs its parallel work as processes.

tmpopt's sweeps run one forked worker per core (:mod:`tmpopt.runtime.parallel`). The
BLAS that CasADi bundles for IPOPT's MUMPS is built with OpenMP, and by default starts a
thread per core in every process; with two workers on two cores the threads outnumber
the cores, and OpenMP's waiting threads spin in the kernel. Measured on this 2-core
machine, ``tmpopt solve problems/thesis_optimum_scatter.yaml --robust`` (two workers
solving robust NLPs): 34.3 s with 15.5 s of system time by default, 29.1 s with 4.7 s
with one thread a process; its robust stage 24.8 s against 19.6 s. A single robust NLP
solve in one process took the same time either way (4.99 and 4.87 s in IPOPT), so the
threads bought nothing even there.

The limits are the libraries' own environment variables, read when a library loads, so
:func:`one_blas_thread_per_process` must run before the first solver is made (the
command line calls it first). A value the user has set is kept.
"""

from __future__ import annotations

import os

#: The variables that cap a BLAS's or OpenMP's threads, as the libraries read them.
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def one_blas_thread_per_process() -> dict[str, str]:
    """Set each of :data:`THREAD_VARIABLES` that is not set to 1; returns those set."""
    chosen = {}
    for name in THREAD_VARIABLES:
        if not os.environ.get(name, "").strip():
            os.environ[name] = chosen[name] = "1"
    return chosen
