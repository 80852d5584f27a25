"""States of an integration at arbitrary times: one DOP853 step from the last accepted
point before each time, so they are as accurate as the integration's own steps."""

from __future__ import annotations

import casadi as ca
import numpy as np

from tmpopt.numerics.integrate import Path
from tmpopt.numerics.per_thread import PerThread

#: Requested times evaluated per mapped call of the dense output.
DENSE_CHUNK = 256


class Dense:
    """The states of a :class:`Path` at arbitrary times, each by one DOP853 step from the
    last accepted point before it.

    ``stepper`` is a zero-argument callable returning the compiled step (a module-level
    function or a ``functools.partial`` of one), so that a result can be pickled to
    another process without the compiled function.
    """

    def __init__(self, stepper, p, rtol: float, atol: float, path: Path):
        self._stepper, self._p = stepper, np.asarray(p, float)
        self._tol = (rtol, atol)
        self._times = np.asarray(path.times, float)
        self._states = np.asarray(path.states, float)

    @property
    def t_min(self) -> float:
        """The first time of the path [s]."""
        return float(self._times[0])

    @property
    def t_max(self) -> float:
        """The last time of the path [s]."""
        return float(self._times[-1])

    def __call__(self, times) -> np.ndarray:
        """States at ``times`` (within the path's span) as a (n_state, len) array."""
        times = np.atleast_1d(np.asarray(times, float))
        k = np.clip(np.searchsorted(self._times, times, side="right") - 1, 0, len(self._times) - 1)
        starts = self._states[k]
        h = times - self._times[k]
        out = np.empty((times.size, self._states.shape[1]))
        steps = _chunked(self._stepper())
        for i in range(0, times.size, DENSE_CHUNK):
            j = min(i + DENSE_CHUNK, times.size)
            out[i:j] = steps(starts[i:j], h[i:j], self._p, self._tol)
        return out.T


class _ChunkSteps:
    """A stepper mapped over :data:`DENSE_CHUNK` steps, called through its buffer API: a
    plain call spent 0.6 ms of 1.5 converting its 5 x 256 result to numpy (measured), and
    only the new states are asked for."""

    def __init__(self, stepper: ca.Function):
        nx = stepper.size1_in(0)
        self._x, self._h = np.zeros((DENSE_CHUNK, nx)), np.zeros(DENSE_CHUNK)
        self._p = np.zeros(stepper.size1_in(2))
        self._rtol, self._atol = np.zeros(1), np.zeros(1)
        # Column-major (nx, DENSE_CHUNK) matrices are row-major (DENSE_CHUNK, nx) arrays.
        self._x_new = np.zeros((DENSE_CHUNK, nx))
        quiet = (np.zeros(stepper.size1_in(5)), np.zeros(stepper.size1_in(6)))
        # Only x and h are mapped; the parameters, tolerances and event inputs are shared.
        mapped = stepper.map("dense_steps", "serial", DENSE_CHUNK, [2, 3, 4, 5, 6], [])
        self._buffer, self._eval = mapped.buffer()
        for i, arg in enumerate((self._x, self._h, self._p, self._rtol, self._atol, *quiet)):
            self._buffer.set_arg(i, memoryview(arg))
        self._buffer.set_res(0, memoryview(self._x_new))

    def __call__(self, starts, h, p, tol) -> np.ndarray:
        """The states one step ``h[i]`` from ``starts[i]`` (at most DENSE_CHUNK rows)."""
        n = len(h)
        self._x[:n], self._h[:n], self._h[n:] = starts, h, 0.0
        self._p[:], (self._rtol[0], self._atol[0]) = p, tol
        self._eval()
        return self._x_new[:n]


_PER_THREAD = PerThread(_ChunkSteps)


def _chunked(stepper: ca.Function) -> _ChunkSteps:
    """The calling thread's :class:`_ChunkSteps` of ``stepper`` (made on first use; a
    Dask worker may evaluate dense outputs on several threads)."""
    return _PER_THREAD.of(stepper)
