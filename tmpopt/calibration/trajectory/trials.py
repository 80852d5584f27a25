"""The trials of a video: their frames, the first guesses of their nuisances, and the
model's own jump on their frames (the start of a trajectory fit).

A trial is at rest, then released between two frames, then in flight, then landed: the
first clear motion of the upper marker places the release, the lower marker's return to
its rest height the landing. :func:`simulate_frames` integrates the model's jump on the
measured frames with fine fixed steps, which starts
:func:`tmpopt.calibration.trajectory.fit.fit_trajectories`.
"""

from __future__ import annotations

import math

import numpy as np

from tmpopt.errors import DataError

#: The noise assumed when a file is too short to estimate its own [m].
DEFAULT_NOISE_M = 0.5e-3

#: The lower mass has left the ground once its marker is this far above its height at rest,
#: and has landed when it comes back within this of it [m] (10 and 4 tracking noises).
RISEN_M, LANDED_M = 5e-3, 2e-3
#: A frame counts as moving once the upper marker is this many noise levels above rest.
MOVING_NOISES = 6.0
#: Runge-Kutta steps a frame of the model's own jump that starts a fit, and of the
#: reference that checks a fitted fit's steps (tmpopt.calibration.trajectory.shooting): enough for
#: the bounce of a bellow within half a millimetre of full extension (9 um of error at 64).
FINE_SUBSTEPS = 64


def trials_of(data) -> list[np.ndarray]:
    """Row indices of each trial, in time order."""
    frame = data.frame
    return [
        frame.index.get_indexer(part.sort_values("time_s").index)
        for _, part in frame.groupby("trial", sort=True)
    ]


def _rest_level(values: np.ndarray, count: int) -> float:
    return float(np.median(values[: max(count, 1)]))


def _first_motion(y2: np.ndarray, noise: float) -> int:
    """The first frame where the upper marker has clearly left its rest height."""
    baseline = np.median(y2[: min(5, y2.size)])
    moving = np.flatnonzero(y2 - baseline > MOVING_NOISES * noise)
    if not moving.size:
        raise DataError("the upper mass never leaves its rest height: is this a jump?")
    return int(moving[0])


def _landing_end(y1: np.ndarray, off1: float, start: int) -> int:
    """One past the last frame to fit: the jump ends when the lower marker, having risen
    RISEN_M above its rest, comes back within LANDED_M of it."""
    height = y1 - off1
    risen = np.flatnonzero((height > RISEN_M) & (np.arange(y1.size) >= start))
    if not risen.size:
        return y1.size
    back = np.flatnonzero((height < LANDED_M) & (np.arange(y1.size) > risen[0]))
    return int(back[0]) if back.size else y1.size


class Trial:
    """The measured frames of one trial and the first guesses of its nuisances."""

    def __init__(self, data, index, noise, declared_h0):
        frame = data.frame
        self.index = index
        self.t = frame.time_s.to_numpy()[index]
        self.y1 = frame.y1_m.to_numpy()[index]
        self.y2 = frame.y2_m.to_numpy()[index]
        moving = _first_motion(self.y2, noise)
        if moving < 1:
            raise DataError(
                f"{data.path}: a trial starts in motion: a frame at rest before the release "
                "is needed to place it"
            )
        # At rest the lower marker reads its offset; the upper one reads the release height
        # plus its own offset, and only the jump tells the two apart. The first guess
        # gives both markers the same offset: each trial's own release height (trials
        # may be released from different compressions), within a few millimetres.
        self.off1 = _rest_level(self.y1, moving)
        self.off2 = self.off1
        self.h0 = _rest_level(self.y2, moving) - self.off1
        if not 0.0 < self.h0 < 2 * declared_h0 + 0.1:
            raise DataError(
                f"{data.path}: a trial rests at a bellow height of {self.h0 * 1e3:.1f} mm before "
                f"its release, where the problem's compression gives {declared_h0 * 1e3:.1f} mm: "
                "is it the right design, and are the heights in metres above the platform?"
            )
        self.moving = moving
        self.end = _landing_end(self.y1, self.off1, moving)
        if self.end - moving < 3:
            raise DataError(f"{data.path}: a trial has fewer than 3 frames before its landing")


def simulate_frames(dynamics, times, h0, t_release, q):
    """The model's own jump on the frames, from rest at ``h0`` released at ``t_release``.

    Returns ``(nodes (n, 2), liftoff frame, liftoff time)``; nodes before the release are
    the rest state.
    """
    # Fine steps in time everywhere: a start that blows up at the bounce is no start.
    step_pre, step_fl = (
        dynamics.step("prejump", FINE_SUBSTEPS),
        dynamics.step("flight", FINE_SUBSTEPS),
    )

    def pre(x, dt):
        return np.asarray(step_pre(x, q, dt)).ravel()

    def reaction(x):
        return float(dynamics.reaction(x, q))

    nodes = np.zeros((times.size, 2))
    nodes[:, 0] = h0
    r = int(np.searchsorted(times, t_release) - 1)
    x = pre(np.array([h0, 0.0]), times[r + 1] - t_release)
    nodes[r + 1] = x
    a = None
    for k in range(r + 1, times.size - 1):
        x_next = pre(nodes[k], times[k + 1] - times[k])
        if reaction(x_next) <= 0 or not np.all(np.isfinite(x_next)):
            a = k
            break
        nodes[k + 1] = x_next
    if a is None:
        raise DataError(
            "the model with the starting parameters does not lift off within the measured "
            f"{times[-1] - t_release:.3g} s after the release"
        )
    low, high = 0.0, times[a + 1] - times[a]
    for _ in range(60):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if reaction(pre(nodes[a], middle)) > 0 else (low, middle)
    t_lo = times[a] + low
    x = np.asarray(step_fl(pre(nodes[a], low), q, times[a + 1] - t_lo)).ravel()
    nodes[a + 1] = x
    for k in range(a + 1, times.size - 1):
        nodes[k + 1] = np.asarray(step_fl(nodes[k], q, times[k + 1] - times[k])).ravel()
    return nodes, r, a, t_lo


def release_guess(dynamics, trial: Trial, q) -> float:
    """When the upper mass left its rest: from its first clear motion back along the
    model's initial acceleration."""
    k = trial.moving
    accel = float(dynamics.rhs["prejump"](np.array([trial.h0, 0.0]), q)[1])
    rise = trial.y2[k] - (trial.h0 + trial.off2)
    back = math.sqrt(max(2 * rise / accel, 0.0)) if accel > 0 else 0.0
    return float(np.clip(trial.t[k] - back, trial.t[k - 1] + 1e-9, trial.t[k] - 1e-9))


def tracking_noise(data) -> float:
    """The tracking noise [m]: the spread of the lower marker's frame-to-frame changes
    while that mass rests, before its lift-off (a stretch of pure noise in every trial:
    the frames at rest and the pre-jump), by the median absolute deviation."""
    changes = []
    for index in trials_of(data):
        y1 = data.frame.y1_m.to_numpy()[index]
        level = np.median(y1[: min(5, y1.size)])
        moving = np.flatnonzero(np.abs(y1 - level) > 0.01)
        end = (moving[0] if moving.size else y1.size) - 3
        if end > 3:
            changes.append(np.diff(y1[:end]))
    if not changes:
        return DEFAULT_NOISE_M
    joined = np.concatenate(changes)
    spread = 1.4826 * float(np.median(np.abs(joined - np.median(joined)))) / math.sqrt(2.0)
    return spread if spread > 0 else DEFAULT_NOISE_M


def check_limits(data, trials, full_height) -> None:
    """Refuse a file whose bellow height goes far beyond full extension (DataError)."""
    worst = max(float(np.max(t.y2 - t.y1)) for t in trials)
    limit = full_height + max(0.01, 0.05 * full_height)
    if worst > limit:
        raise DataError(
            f"{data.path}: the measured bellow height reaches {worst * 1e3:.1f} mm, far beyond "
            f"full extension of the problem's design ({full_height * 1e3:.1f} mm); noise "
            "cannot explain that: is it the right design, or are the columns swapped?"
        )
