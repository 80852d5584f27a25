"""States of an integration at arbitrary times: one DOP853 step from the last accepted
point before each time, so they are as accurate as the integration's own steps; or, for
many times at once, DOP853's continuous extension of the accepted steps."""

from __future__ import annotations

import casadi as ca
import numpy as np

from tmpopt.numerics.integrator import dop853_tableau as tableau
from tmpopt.numerics.integrator.dop853 import dop853_stages
from tmpopt.numerics.integrator.steps import Path, sx_function
from tmpopt.numerics.per_thread import PerThread

#: Requested times evaluated per mapped call of the dense output.
DENSE_CHUNK = 256


def dop853_interpolant(rhs: ca.Function, name: str) -> ca.Function:
    """The coefficients of DOP853's continuous extension (order 7) over one step.

    Parameters
    ----------
    rhs : casadi.Function
        ``(x, p) -> dx/dt`` (only the first output is used).
    name : str

    Returns
    -------
    casadi.Function
        ``(x, h, p) -> F``, ``F`` of shape ``nx x 7``: the state at ``x + theta h``
        (``theta`` in [0, 1]) is ``x + F0 theta + F1 theta (1 - theta) + F2 theta^2
        (1 - theta) + ...``, the Horner form of :meth:`Dense.interpolate` (the same polynomial as
        SciPy's ``DOP853`` dense output).
    """
    x = ca.SX.sym("x", rhs.size1_in(0))
    h = ca.SX.sym("h")
    p = ca.SX.sym("p", rhs.size1_in(1))

    def f(state):
        return rhs(state, p)[0] if rhs.n_out() > 1 else rhs(state, p)

    return sx_function(name, [x, h, p], [ca.horzcat(*dop853_coefficients(f, x, h))])


def dop853_coefficients(f, x, h) -> list:
    """The seven coefficients of DOP853's continuous extension over the step ``h`` from
    ``x`` of ``dx/dt = f(x)``, as CasADi expressions (:func:`dop853_interpolant`)."""
    stages, x_new = dop853_stages(f, x, h)
    for a in tableau.A_EXTRA:
        stages.append(f(x + h * sum(value * stages[j] for j, value in a.items())))
    delta = x_new - x
    F = [delta, h * stages[0] - delta, 2 * delta - h * (stages[12] + stages[0])]
    F += [h * sum(value * stages[j] for j, value in d.items()) for d in tableau.D]
    return F


def interpolated(F: list, x, theta):
    """The continuous extension with coefficients ``F`` at the fraction ``theta`` of its
    step from ``x`` (Horner's form, as SciPy's DOP853), for CasADi expressions and NumPy
    arrays alike (:meth:`Dense.interpolate`, the lane kernel's crossings)."""
    y = 0
    for i in range(len(F) - 1, -1, -1):
        y = (y + F[i]) * (theta if (len(F) - 1 - i) % 2 == 0 else 1 - theta)
    return y + x


class Dense:
    """The states of a :class:`Path` at arbitrary times, each by one DOP853 step from the
    last accepted point before it.

    ``stepper`` and ``interpolant`` are zero-argument callables returning the compiled
    step and the continuous extension's coefficients (module-level functions or
    ``functools.partial`` of them), so that a result can be pickled to another process
    without the compiled functions.
    """

    def __init__(self, stepper, p, rtol: float, atol: float, path: Path, interpolant=None):
        self._stepper, self._p = stepper, np.asarray(p, float)
        self._interpolant = interpolant
        self._tol = (rtol, atol)
        self._times = np.asarray(path.times, float)
        self._states = np.asarray(path.states, float)

    @property
    def times(self) -> np.ndarray:
        """The path's accepted times [s] (a view: not to be written)."""
        return self._times

    @property
    def states(self) -> np.ndarray:
        """The states there, one row per time."""
        return self._states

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

    def interpolate(self, times) -> np.ndarray:
        """States at ``times`` by DOP853's continuous extension (order 7) of the accepted
        steps, as a (n_state, len) array: one call of the coefficients per step instead of
        a step per time (a 4001-time request took 10-15 ms as steps). Each pair of
        consecutive points of the path is one step (the events and kinks end steps, never
        cut a state), so the polynomial of the step holding a time is the extension there;
        it agrees with :meth:`__call__` to the integration's tolerance."""
        times = np.atleast_1d(np.asarray(times, float))
        if self._interpolant is None or len(self._times) < 2:
            return self(times)
        k = np.clip(np.searchsorted(self._times, times, side="right") - 1, 0,
                    len(self._times) - 2)  # fmt: skip
        steps, where = np.unique(k, return_inverse=True)
        h = self._times[steps + 1] - self._times[steps]
        coefficients = np.asarray(
            self._interpolant().map(len(steps))(self._states[steps].T, h[None, :], self._p)
        ).reshape(self._states.shape[1], len(steps), -1)  # (n_state, steps, 7)
        theta = ((times - self._times[k]) / h[where])[None, :]
        F = coefficients[:, where, :]
        return interpolated([F[:, :, i] for i in range(F.shape[2])], self._states[k].T, theta)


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
