"""States of an integration at arbitrary times: one DOP853 step from the last accepted
point before each time, so they are as accurate as the integration's own steps."""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from tmpopt.numerics.integrate import Path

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
        out = np.empty((self._states.shape[1], times.size))
        stepper = self._stepper()
        mapped = _mapped(stepper)
        quiet = (np.zeros(stepper.size1_in(5)), np.zeros(stepper.size1_in(6)))
        for i in range(0, times.size, DENSE_CHUNK):
            j = min(i + DENSE_CHUNK, times.size)
            x = np.zeros((self._states.shape[1], DENSE_CHUNK))
            hh = np.zeros(DENSE_CHUNK)
            x[:, : j - i], hh[: j - i] = starts[i:j].T, h[i:j]
            result = mapped(x, hh, self._p, *self._tol, *quiet)[0]
            out[:, i:j] = np.asarray(result)[:, : j - i]
        return out


@functools.lru_cache(maxsize=8)
def _mapped(stepper: ca.Function) -> ca.Function:
    return stepper.map(DENSE_CHUNK)
