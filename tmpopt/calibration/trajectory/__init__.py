"""The fit of a jump model to tracked trajectories: trials on the camera clock, the multiple-
shooting NLP, its starts and solves.

* :mod:`~tmpopt.calibration.trajectory.fit`: calibration against tracked jump trajectories,
  as a camera records them.
* :mod:`~tmpopt.calibration.trajectory.jump_dynamics`: the jump as a trajectory fit sees it:
  the bellow's height and its rate, two states.
* :mod:`~tmpopt.calibration.trajectory.shooting`: the trajectory fit as one NLP: multiple
  shooting over the measured frames.
* :mod:`~tmpopt.calibration.trajectory.shooting_points`: the frame intervals of the
  trajectory fit's shooting NLP as point functions.
* :mod:`~tmpopt.calibration.trajectory.shooting_starts`: starting points of the trajectory
  fit's shooting NLP (:mod:`tmpopt.calibration.trajectory.shooting`): a solution of one
  event placement carried to another, and the tau-lengths of the steps filled in so that a
  start is consistent in time.
* :mod:`~tmpopt.calibration.trajectory.solve`: one solve of a trajectory fit from one start:
  its starting point, the stage that places the bench's nuisances, the moves of the release
  and lift-off frames, and the check of the integration steps.
* :mod:`~tmpopt.calibration.trajectory.step_accuracy`: how accurate a trajectory fit's
  Runge-Kutta steps are, frame interval by frame interval, and the substeps that make them
  as accurate as the data ask.
* :mod:`~tmpopt.calibration.trajectory.trials`: the trials of a video: their frames, the
  first guesses of their nuisances, and the model's own jump on their frames (the start of a
  trajectory fit).
"""

from tmpopt.calibration.trajectory.fit import best_of_starts, extended_start, fit_trajectories
from tmpopt.calibration.trajectory.jump_dynamics import JumpDynamics, rk4_step
from tmpopt.calibration.trajectory.shooting import (
    ShootingNLP,
    TrialFrames,
    interval_substeps,
    noise_floor,
    substep_plan,
)
from tmpopt.calibration.trajectory.shooting_points import PhaseIntervals, template
from tmpopt.calibration.trajectory.shooting_starts import fill_lengths, transfer
from tmpopt.calibration.trajectory.solve import (
    fold_angle,
    frames_for,
    jump_dynamics,
    measured_states,
    solve_from_start,
    trajectory_nlp,
    within_domain,
)
from tmpopt.calibration.trajectory.step_accuracy import interval_errors, refined_substeps
from tmpopt.calibration.trajectory.trials import (
    Trial,
    check_limits,
    release_guess,
    simulate_frames,
    tracking_noise,
    trials_of,
)

__all__ = [
    "JumpDynamics",
    "PhaseIntervals",
    "ShootingNLP",
    "Trial",
    "TrialFrames",
    "best_of_starts",
    "check_limits",
    "extended_start",
    "fill_lengths",
    "fit_trajectories",
    "fold_angle",
    "frames_for",
    "interval_errors",
    "interval_substeps",
    "jump_dynamics",
    "measured_states",
    "noise_floor",
    "refined_substeps",
    "release_guess",
    "rk4_step",
    "simulate_frames",
    "solve_from_start",
    "substep_plan",
    "template",
    "tracking_noise",
    "trajectory_nlp",
    "transfer",
    "trials_of",
    "within_domain",
]
