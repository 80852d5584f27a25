"""The experiments a plan chooses between: what is done at the bench, what it costs, and
the file it gives.

Three kinds, one class each, each knowing its settings, its cost in minutes at the bench
(:class:`Costs`), its sentence in the problem file's terms (:meth:`describe`) and the
columns of the file to record (:meth:`record`):

* :class:`CyclesExperiment`: triangle compression cycles on a tester, to a depth, at a
  set of crosshead rates, logged at a rate;
* :class:`VideoExperiment`: jumps filmed at a frame rate, released from a set of
  compressions, a number of trials at each;
* :class:`SummaryExperiment`: jumps released from a set of compressions, a number at
  each, air-time and clearance read per jump and averaged.

:func:`candidates` spans each kind's settings over the bellow's range.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import pandas as pd
from typing_extensions import override

from tmpopt.calibration.effects import CYCLES, SUMMARIES, TRAJECTORIES
from tmpopt.errors import DataError


@dataclass(frozen=True)
class Costs:
    """Minutes at the bench (defaults for one experimentalist; ``--cost NAME=MINUTES``).

    Attributes
    ----------
    tester_setup : float
        Mounting the bellow on the tester and zeroing it [min].
    tester_per_cycle : float
        Setting up and saving each cycle, on top of the crosshead's travel [min].
    jump_setup : float
        Setting up the jump rig and the grid behind it [min].
    per_jump : float
        Compressing, releasing and reading one jump [min].
    video_setup : float
        The high-speed camera, its lighting and the markers [min].
    per_filmed_jump : float
        One filmed jump, its tracking included [min].
    per_1000_frames : float
        Checking the tracking of every thousand frames [min].
    """

    tester_setup: float = 15.0
    tester_per_cycle: float = 2.0
    jump_setup: float = 10.0
    per_jump: float = 1.5
    video_setup: float = 30.0
    per_filmed_jump: float = 4.0
    per_1000_frames: float = 1.0

    def overridden(self, pairs: list[str] | None) -> Costs:
        """These costs with ``NAME=MINUTES`` pairs put in (a clear error names the keys)."""
        names = [f.name for f in fields(self)]
        updates = number_pairs(pairs, "--cost")
        for name, value in updates.items():
            if name not in names:
                raise DataError(f"--cost {name}: unknown cost; the costs are {', '.join(names)}")
            if value < 0:
                raise DataError(f"--cost {name}={value:g}: a cost cannot be negative")
        return replace(self, **updates)


def number_pairs(texts, what: str) -> dict[str, float]:
    """``NAME=NUMBER`` options (``--cost``, ``--values``, ``--noise``) as a mapping; a
    clear error names the option for anything else."""
    out = {}
    for text in texts or ():
        name, sep, value = text.partition("=")
        if not sep or not name.strip():
            raise DataError(f"{what} {text!r}: write NAME=NUMBER")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise DataError(
                f"{what} {text!r}: {value!r} is not a number; write NAME=NUMBER"
            ) from None
    return out


def _mm(values) -> str:
    """``70, 100 and 130 mm``."""
    text = [f"{1e3 * v:.0f}" for v in values]
    joined = text[0] if len(text) == 1 else ", ".join(text[:-1]) + " and " + text[-1]
    return f"{joined} mm"


class Experiment:
    """The protocol of a candidate experiment (one subclass per data kind)."""

    kind: str  # the data kind it records (tmpopt.calibration.effects)

    def cost(self, costs: Costs) -> float:
        """Minutes at the bench."""
        raise NotImplementedError

    def describe(self) -> str:
        """The experiment in the problem file's terms, as a user reads it."""
        raise NotImplementedError

    def record(self) -> pd.DataFrame:
        """The file to record: its columns (SI units), rows filled in where known."""
        raise NotImplementedError

    def instructions(self) -> str:
        """What each row of the record holds."""
        raise NotImplementedError


@dataclass(frozen=True)
class CyclesExperiment(Experiment):
    """Cycles at each of ``rates_m_s``, logged at ``sample_hz``: from rest to ``depth_m``
    compression and back, and, with ``extension_m``, on through rest to that much
    extension (the bellow pulled beyond its resting height) and back to rest."""

    depth_m: float
    rates_m_s: tuple[float, ...]
    sample_hz: float = 50.0
    extension_m: float = 0.0
    kind = CYCLES

    @override
    def cost(self, costs: Costs) -> float:
        travel = 2 * (self.depth_m + self.extension_m)
        travel_min = sum(travel / r for r in self.rates_m_s) / 60
        return costs.tester_setup + len(self.rates_m_s) * costs.tester_per_cycle + travel_min

    @override
    def describe(self) -> str:
        rates = ", ".join(f"{1e3 * r:g}" for r in self.rates_m_s)
        cycles = "one cycle" if len(self.rates_m_s) == 1 else f"{len(self.rates_m_s)} cycles"
        pulled = (
            f" and back through rest to {1e3 * self.extension_m:.0f} mm extension"
            if self.extension_m else ""
        )  # fmt: skip
        return (
            f"tester: {cycles} to {1e3 * self.depth_m:.0f} mm compression{pulled} at {rates} "
            f"mm/s, logged at {self.sample_hz:g} Hz"
        )

    @override
    def record(self) -> pd.DataFrame:
        return pd.DataFrame(columns=["time_s", "displacement_m", "force_N", "cycle"])

    @override
    def instructions(self) -> str:
        text = (
            "one row per logged sample: time [s], compression from rest [m], the force the "
            "bellow pushes back with [N] (compression positive), and the cycle's number"
        )
        if self.extension_m:
            text += (
                "; a pulled cycle logs tension (negative force, negative compression), which "
                "may outweigh its compression and turn the reader's sign detection round: "
                "declare data: {tester: {force_sign: 1, displacement_sign: 1, "
                "displacement_zero: 0}} in the problem file, with the signs the tester exports"
            )
        return text


@dataclass(frozen=True)
class VideoExperiment(Experiment):
    """``trials`` jumps from each of ``compressions_m``, filmed at ``fps``."""

    compressions_m: tuple[float, ...]
    fps: float
    trials: int = 1
    kind = TRAJECTORIES
    #: Frames per jump assumed for the cost: its 0.5 s or so of flight, and the rest.
    SECONDS_FILMED = 0.8

    @property
    def jumps(self) -> int:
        """Jumps filmed in all."""
        return self.trials * len(self.compressions_m)

    @override
    def cost(self, costs: Costs) -> float:
        frames = self.jumps * self.fps * self.SECONDS_FILMED
        return (
            costs.video_setup + self.jumps * costs.per_filmed_jump
            + frames / 1000 * costs.per_1000_frames
        )  # fmt: skip

    @override
    def describe(self) -> str:
        each = f"{self.trials} jump" + ("s" if self.trials > 1 else "")
        where = "from" if len(self.compressions_m) == 1 else "from each of"
        return (
            f"video: film {each} at {self.fps:g} fps {where} "
            f"{_mm(self.compressions_m)} compression (both masses tracked)"
        )

    @override
    def record(self) -> pd.DataFrame:
        return pd.DataFrame(columns=["time_s", "y1_m", "y2_m", "trial"])

    @override
    def instructions(self) -> str:
        return (
            "one row per frame, from a few frames at rest before the release to a few after "
            "the landing: time [s], the heights of the lower and upper masses' markers [m], "
            "and the trial's number (the trials in the order of the compressions above)"
        )


@dataclass(frozen=True)
class SummaryExperiment(Experiment):
    """``jumps`` releases from each of ``compressions_m``, air-time and clearance read."""

    compressions_m: tuple[float, ...]
    jumps: int
    kind = SUMMARIES

    @override
    def cost(self, costs: Costs) -> float:
        return costs.jump_setup + self.jumps * len(self.compressions_m) * costs.per_jump

    @override
    def describe(self) -> str:
        where = "from" if len(self.compressions_m) == 1 else "from each of"
        return (
            f"summaries: release {self.jumps} jumps {where} {_mm(self.compressions_m)} "
            f"compression, air-time and clearance of each"
        )

    @override
    def instructions(self) -> str:
        return (
            "one row per release compression: the mean air-time [s] and clearance [m] of its "
            "jumps, their standard deviations over single jumps, and the number of jumps"
        )

    @override
    def record(self) -> pd.DataFrame:
        """One row per compression, its count filled in."""
        return pd.DataFrame(
            {
                "compression_m": list(self.compressions_m),
                "airtime_s": None,
                "clearance_m": None,
                "airtime_std_s": None,
                "clearance_std_m": None,
                "trials": self.jumps,
            }
        )


#: Crosshead rates of the tester candidates [m/s]: one, a decade apart, and four.
TESTER_RATES = ((0.008,), (0.004, 0.032), (0.004, 0.008, 0.016, 0.032))
#: Fractions of the deepest safe compression a tester cycle reaches.
TESTER_DEPTHS = (0.5, 0.75, 1.0)
#: Frame rates [fps] and trials per compression of the video candidates.
VIDEO_FPS = (120.0, 240.0, 500.0, 1000.0)
VIDEO_TRIALS = (1, 3)
#: Jumps per compression of the summary candidates.
SUMMARY_JUMPS = (5, 10, 20)


def compression_sets(low: float, high: float, declared: float) -> list[tuple[float, ...]]:
    """Release compressions [m] of the jump candidates: the declared one alone, the ends
    of the range alone and together, and three across it (rounded to 5 mm, as a rig's
    stops are set)."""

    def r(v):
        return round(round(v / 0.005) * 0.005, 4)

    lo, hi, mid = r(low), r(high), r(0.5 * (low + high))
    sets = [(r(declared),), (lo,), (hi,), (lo, hi), (lo, mid, hi)]
    return list(dict.fromkeys(tuple(sorted(set(s))) for s in sets))


def candidates(kinds, tester_depth_m: float, jump_range_m, declared_m: float,
               tester_extension_m: float = 0.0) -> list:  # fmt: skip
    """Every candidate experiment of ``kinds`` over the bellow's range.

    Parameters
    ----------
    kinds : collection of str
        Data kinds to plan (:data:`~tmpopt.calibration.effects.CYCLES` ...).
    tester_depth_m : float
        The deepest compression a tester cycle may reach [m].
    tester_extension_m : float
        How far a tester cycle may pull the bellow beyond rest [m] (0: compression only).
    jump_range_m : tuple of float
        The lowest and highest release compressions at which every rival jumps [m].
    declared_m : float
        The problem's release compression [m].
    """
    out: list = []
    if CYCLES in kinds:
        pulls = (0.0, round(tester_extension_m, 4)) if tester_extension_m > 0 else (0.0,)
        out += [
            CyclesExperiment(round(f * tester_depth_m, 4), rates, extension_m=pull)
            for pull in pulls
            for f in TESTER_DEPTHS
            for rates in TESTER_RATES
        ]
    sets = compression_sets(*jump_range_m, declared_m)
    if TRAJECTORIES in kinds:
        out += [VideoExperiment(s, fps, n) for s in sets for fps in VIDEO_FPS for n in VIDEO_TRIALS]
    if SUMMARIES in kinds:
        out += [SummaryExperiment(s, n) for s in sets for n in SUMMARY_JUMPS]
    return out
