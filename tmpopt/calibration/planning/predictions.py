"""What a model predicts an experiment will record, weighted by the experiment's noise.

A :class:`Predictor` is made once per experiment and truth: it fixes the samples the
bench would record (the tester's path at its logging rate, the camera's frames from the
release to the truth's landing, the summaries' compressions) and the standard deviation
of each value. Called with a model (its effects and full parameter vector) it returns the
predicted values and the columns of the bench's nuisances at them. The nuisances that
enter linearly (a load cell's zero, a marker's offset) and the camera's time origin
(linearised: a shift of ``dt`` moves a marker by ``-v dt``) are profiled out by
:mod:`tmpopt.calibration.planning.criteria`, as the calibration estimates them.

Every jump is simulated by the event-detecting simulator at the calibration's own
tolerance (:data:`tmpopt.calibration.summaries.FIT_SETTINGS`) and cached, so that the
frames of another camera rate, or another count of trials, cost no new simulation.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from tmpopt.calibration.cycles import predicted_force
from tmpopt.calibration.effects import CYCLES, LIBRARY, SUMMARIES, TRAJECTORIES
from tmpopt.calibration.layout import model_layout
from tmpopt.calibration.summaries import FIT_SETTINGS, changed_problem
from tmpopt.numerics.simulate import JumpModel, simulate_model


@dataclasses.dataclass(frozen=True)
class Noise:
    """The bench's noise.

    Attributes
    ----------
    force_N : float
        A tester's force [N].
    marker_m : float
        A tracked marker's height [m].
    release_scatter_m : float
        The sd of a hand release's compression about the nominal one [m]: one jump's
        air-time and clearance scatter together, by their derivatives in the compression
        times it (4 mm gives the thesis's spread of single jumps at 0.110 m, 14 ms and
        14 mm).
    airtime_s, clearance_m : float
        One jump's reading error besides [s, m] (a frame, a grid's line).
    """

    force_N: float = 0.01
    marker_m: float = 0.5e-3
    release_scatter_m: float = 0.004
    airtime_s: float = 0.0
    clearance_m: float = 0.0


#: Frames at rest before each release (a video's first frames show the compressed jumper).
REST_FRAMES = 10
#: Step of the release compression for its nuisance column [m].
COMPRESSION_STEP = 1e-5
#: The calibration's tolerance, its trajectory sampled every 2 ms: a video's frames are
#: interpolated between the samples by cubic Hermite polynomials on the heights and
#: speeds, whose error (h^4 / 384 times the fourth derivative, a few nanometres; the
#: lift-off's kink is a sample) is far below a marker's noise. Sampling every 0.5 ms took
#: a third of a video plan's time.
SETTINGS = dataclasses.replace(FIT_SETTINGS, sample_dt_s=2e-3)


@functools.lru_cache(maxsize=4096)
def jump(problem, effects: tuple[str, ...], values: tuple[float, ...], compression: float):
    """One simulated jump of a model from ``compression`` [m] (None when it does not land)."""
    model = dataclasses.replace(
        _jump_model(problem, effects, values), compression=float(compression)
    )
    result = simulate_model(model, SETTINGS)
    return result if result.success else None


@functools.lru_cache(maxsize=1024)
def _jump_model(problem, effects: tuple[str, ...], values: tuple[float, ...]) -> JumpModel:
    """A model's jump model, made once per parameter set (a validated problem each time
    cost 11 % of a several-heights summaries fit; :mod:`tmpopt.calibration.summaries`), its
    compressions put in by :func:`jump`."""
    effect_list = [LIBRARY[n] for n in effects]
    names = model_layout(problem, effect_list).names
    return JumpModel.from_problem(changed_problem(problem, effect_list, names, values))


def hermite(times, t, y, v) -> np.ndarray:
    """Cubic Hermite interpolation of heights ``y`` with speeds ``v`` sampled at ``t``, at
    ``times`` (held at the ends: at rest before the first sample, landed after the last)."""
    times = np.clip(times, t[0], t[-1])
    k = np.clip(np.searchsorted(t, times, side="right") - 1, 0, t.size - 2)
    h = t[k + 1] - t[k]
    x = np.where(h > 0, (times - t[k]) / np.where(h > 0, h, 1.0), 0.0)
    h00, h10 = 2 * x**3 - 3 * x**2 + 1, x**3 - 2 * x**2 + x
    h01, h11 = -2 * x**3 + 3 * x**2, x**3 - x**2
    return h00 * y[k] + h10 * h * v[k] + h01 * y[k + 1] + h11 * h * v[k + 1]


#: Half the compression step of a release slope [m]: the slope is taken across a
#: millimetre, the scale of a hand release's scatter, not at a point.
SLOPE_STEP = 0.5e-3


def release_slopes(problem, effects, values, compression) -> tuple[float, float]:
    """d(air-time)/d(compression) [s/m] and d(clearance)/d(compression) [-] of a model's
    jump, by a central difference over :data:`SLOPE_STEP` either way."""
    ahead = jump(problem, effects, values, compression + SLOPE_STEP)
    behind = jump(problem, effects, values, compression - SLOPE_STEP)
    if ahead is None or behind is None:
        return math.nan, math.nan
    return (
        (ahead.airtime_s - behind.airtime_s) / (2 * SLOPE_STEP),
        (ahead.clearance_m - behind.clearance_m) / (2 * SLOPE_STEP),
    )


def crosshead_path(depth_m: float, rate_m_s: float, sample_hz: float, extension_m: float = 0.0):
    """One cycle at ``rate_m_s`` from rest to ``depth_m`` compression, back through rest
    to ``extension_m`` pulled beyond it, and back to rest: compressions [m] and
    compression rates [m/s] at the log's samples (half a sample in, off the turns)."""
    first = depth_m / rate_m_s  # the turn at the deepest compression [s]
    second = first + (depth_m + extension_m) / rate_m_s  # the turn at the extension
    duration = second + extension_m / rate_m_s
    t = (np.arange(math.floor(duration * sample_hz)) + 0.5) / sample_hz
    u = np.where(t < first, rate_m_s * t, depth_m - rate_m_s * (t - first))
    u = np.where(t < second, u, -extension_m + rate_m_s * (t - second))
    rate = np.where((t < first) | (t >= second), rate_m_s, -rate_m_s)
    return u, rate


class Predictor:
    """The values ``experiment`` records of any model, at the samples the ``truth``'s run
    of it gives.

    Parameters
    ----------
    problem : Problem
    experiment : Experiment
    noise : Noise
    truth : tuple
        ``(effects, values)`` of the model the data come from: a video's frames run from
        the release to its landing.
    """

    def __init__(self, problem, experiment, noise: Noise, truth):
        self.problem, self.experiment, self.kind = problem, experiment, experiment.kind
        #: The weighted errors are ``noise_map @ z``, z standard normal; None: independent.
        self.noise_map = None
        if self.kind == CYCLES:
            paths = [crosshead_path(experiment.depth_m, r, experiment.sample_hz,
                                 experiment.extension_m) for r in experiment.rates_m_s]  # fmt: skip
            self.u = np.concatenate([p[0] for p in paths])
            self.rate = np.concatenate([p[1] for p in paths])
            self.sigma = np.full(self.u.size, noise.force_N)
        elif self.kind == TRAJECTORIES:
            self.frames = [self._frames(truth, c) for c in experiment.compressions_m]
            n = 2 * sum(f.size for f in self.frames) * experiment.trials
            self.sigma = np.full(n, noise.marker_m)
        else:
            self._summary_noise(truth, noise)

    def _frames(self, truth, compression) -> np.ndarray:
        result = jump(self.problem, *truth, compression)
        fps = self.experiment.fps
        end = result.landing_time_s if result is not None else 0.0
        # The release falls between two frames, after REST_FRAMES at rest.
        return (np.arange(-REST_FRAMES, math.floor(end * fps)) + 0.5) / fps

    def _summary_noise(self, truth, noise: Noise) -> None:
        """A summary's errors: each row's mean release compression is off by the release
        scatter over the root of its jumps, which moves its air-time and clearance
        together (by their derivatives in the compression), plus each jump's reading
        error. ``sigma`` is each value's sd as a summaries file reports it (what the
        calibration weights by), ``noise_map`` the weighted errors' square root (the
        calibration takes them as independent; they are not)."""
        compressions = self.experiment.compressions_m
        per = math.sqrt(self.experiment.jumps)
        slopes = np.array([release_slopes(self.problem, *truth, c) for c in compressions])
        k = len(compressions)
        spread = np.abs(slopes) * noise.release_scatter_m
        reading = np.array([noise.airtime_s, noise.clearance_m])
        self.sigma = np.sqrt(spread**2 + reading**2).T.ravel() / per  # airtimes, clearances
        columns = np.zeros((2 * k, 3 * k))
        for i in range(k):
            for q in range(2):  # air-time, clearance
                row = q * k + i
                columns[row, i] = slopes[i, q] * noise.release_scatter_m / per
                columns[row, k + q * k + i] = reading[q] / per
        self.noise_map = columns / self.sigma[:, None]
        # The file's sds are estimates from its jumps, and the calibration weights by them.
        self.weight_dof = self.experiment.jumps - 1

    @property
    def known_noise(self) -> bool:
        """Whether the calibration takes these values' noise as given (summaries)."""
        return self.kind == SUMMARIES

    def __call__(self, model, values=None) -> tuple[np.ndarray, np.ndarray]:
        """Predicted values of ``model`` (a :class:`~tmpopt.calibration.planning.criteria.
        Model`, at ``values`` or its own; NaN where it does not jump) and the nuisance
        columns."""
        values = tuple(float(v) for v in (model.values if values is None else values))
        if self.kind == CYCLES:
            return self._cycles(model, values)
        if self.kind == TRAJECTORIES:
            return self._video(model.effects, values)
        return self._summaries(model.effects, values)

    def _cycles(self, model, values):
        effects = model.effects
        force = predicted_force(
            self.problem, [LIBRARY[n] for n in effects], values, self.u, self.rate
        )
        columns = [np.ones_like(force)]
        nuisances = (*self.problem.calibrate.nuisance, *model.nuisances)
        if "displacement_offset" in nuisances:
            step = 1e-6  # the logged zero's column: minus the slope of the force
            ahead = predicted_force(
                self.problem, [LIBRARY[n] for n in effects], values, self.u + step, self.rate
            )
            columns.append(-(ahead - force) / step)
        return force, np.column_stack(columns)

    def _summaries(self, effects, values):
        results = [jump(self.problem, effects, values, c) for c in self.experiment.compressions_m]
        airtime = [r.airtime_s if r else np.nan for r in results]
        clearance = [r.clearance_m if r else np.nan for r in results]
        return np.array(airtime + clearance), np.zeros((2 * len(results), 0))

    def _video(self, effects, values):
        trials = self.experiment.trials
        blocks = []
        for compression, frames in zip(self.experiment.compressions_m, self.frames, strict=True):
            y = self._markers(effects, values, compression, frames)
            # The release height is a nuisance of the video fit: its column by a
            # difference of two jumps (the frames at rest read it too).
            ahead = self._markers(effects, values, compression + COMPRESSION_STEP, frames)
            blocks += [(y, (ahead[:2] - y[:2]) / COMPRESSION_STEP)] * trials
        n = sum(b[0].shape[1] for b in blocks)
        values_out = np.concatenate([np.concatenate([y[0], y[1]]) for y, _ in blocks])
        # Per trial: the two markers' offsets, the camera's time origin, the release height.
        columns = np.zeros((2 * n, 4 * len(blocks)))
        row = 0
        for j, (y, by_compression) in enumerate(blocks):
            m = y.shape[1]
            columns[row : row + m, 4 * j] = 1.0
            columns[row + m : row + 2 * m, 4 * j + 1] = 1.0
            columns[row : row + 2 * m, 4 * j + 2] = -np.concatenate([y[2], y[3]])
            columns[row : row + 2 * m, 4 * j + 3] = -np.concatenate(by_compression)
            row += 2 * m
        return values_out, np.nan_to_num(columns)

    def _markers(self, effects, values, compression, frames) -> np.ndarray:
        """Heights and speeds of both masses at the frames (4 rows; NaN: no landing)."""
        result = jump(self.problem, effects, values, compression)
        if result is None:
            return np.full((4, frames.size), np.nan)
        path = result.trajectory
        # Before the release a model is at rest, as at its first sample; after its own
        # landing it holds its last state (the truth's frames may outlast its flight).
        t = path.time_s
        return np.array([
            hermite(frames, t, path.y1_m, path.v1_m_s),
            hermite(frames, t, path.y2_m, path.v2_m_s),
            np.interp(frames, t, path.v1_m_s),
            np.interp(frames, t, path.v2_m_s),
        ])  # fmt: skip
