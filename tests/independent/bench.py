"""Bench files as a tester and a high-speed camera record them, from the Appendix A force
law integrated by SciPy's LSODA (or Radau): nothing here calls tmpopt.

* :func:`tester_cycles`: triangle cycles at several rates on the tester's own clock, an
  untared load cell (a force offset), an optional displacement zero offset, and optional
  effects (loss factor, viscous force, Coulomb force, load-cell drift).
* :func:`video_trajectories`: frames at a camera's clock, some at rest before the release,
  the release between two frames, marker offsets on both masses, dropped frames, noise
  across the ground and across full extension, frames after the landing; optional effects
  (viscous damping, loss factor, Coulomb force, air drag on the masses).
* :func:`jump_summaries`: air-time and clearance averaged over jumps at one or several
  release compressions (column ``compression_m``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp

from tests.independent.appendix_a import Bellow, force_at_height

#: The jumpers of Table 3.4 (N = 8) and one more design of Table 2.2's space.
NONLINEAR = Bellow(8, 0.0211, 0.0342, 0.0399, 0.0232, 30.0, 0.0186, 0.0946)
LINEAR = Bellow(8, 0.0340, 0.0216, 0.0317, 0.0391, 50.0, 0.0946, 0.0186)
WIDE = Bellow(7, 0.0300, 0.0300, 0.0380, 0.0300, 40.0, 0.0300, 0.0700)
#: Appendix C's attached masses [kg] and the PET sheet's.
ATTACHED = (0.017713, 0.017615)
G = 9.81
#: Width of the smoothed sign of a direction-dependent force in a jump [m/s], and on a
#: tester, whose crosshead crawls at millimetres a second [m/s].
SIGN_WIDTH = 0.01
TESTER_SIGN_WIDTH = 2e-4
#: How long a tester's crosshead takes to turn round [s].
TURN_S = 0.15


@dataclass(frozen=True)
class Effects:
    """What the bench adds to the elastic bellow.

    Attributes: viscous damping C [N s/m], loss factor eta [-] (force times 1 + eta on
    loading, 1 - eta on unloading), Coulomb force [N], air drag on each mass [kg/m]
    (outside tmpopt's library), the share of the sheet mass at each end [-], a rest-angle
    shift [deg] and fold-limit shifts [deg].
    """

    viscous: float = 0.0
    eta: float = 0.0
    friction: float = 0.0
    drag: float = 0.0
    mass_share: float = 1.0
    rest_shift_deg: float = 0.0
    limit_shifts_deg: tuple[float, float] = (0.0, 0.0)


def _actual(bellow: Bellow, effects: Effects) -> Bellow:
    return replace(
        bellow,
        theta_M0_deg=bellow.theta_M0_deg + effects.rest_shift_deg,
        theta_1_deg=bellow.theta_1_deg + effects.limit_shifts_deg[0],
        theta_2_deg=bellow.theta_2_deg + effects.limit_shifts_deg[1],
    )


def _bellow_force(bellow, effects, h, extension_rate, sign_width=SIGN_WIDTH):
    """The force between the masses at height h, lengthening at extension_rate [m/s]."""
    elastic = force_at_height(bellow, h)
    direction = math.tanh(extension_rate / sign_width)
    return (
        elastic * (1 - effects.eta * direction)
        - effects.friction * direction
        - effects.viscous * extension_rate
    )


# --- tester ------------------------------------------------------------------------------


def tester_cycles(
    bellow: Bellow,
    path,
    *,
    stroke_m: float = 0.080,
    rates_m_s=(0.004, 0.008, 0.016, 0.032),
    sample_hz: float = 25.0,
    effects: Effects = Effects(),
    force_offset_N: float = 0.0,
    displacement_offset_m: float = 0.0,
    drift_N: float = 0.0,
    noise_N: float = 0.01,
    seed: int = 0,
    one_cycle: bool = False,
    turn_s: float = TURN_S,
    extension_m: float = 0.0,
):
    """A tester log: one loading-unloading cycle per rate, on one clock.

    The crosshead moves at constant speed and turns round smoothly (its speed follows a
    tanh over ``turn_s``, :data:`TURN_S` by default, as a motor's does; a small ``turn_s``
    reverses it abruptly, as a stiff drive does); the log samples it at ``sample_hz``,
    starting at an arbitrary phase. The logged displacement is the crosshead's
    (``displacement_offset_m`` off the bellow's true compression), the force the load
    cell's (``force_offset_N`` off, untared). With ``extension_m`` each cycle goes on
    from the top of its unloading through rest to that much extension (the bellow pulled
    beyond its resting height) and back to rest, three runs with two turns between them.
    Returns the DataFrame written to ``path``.
    """
    bellow = _actual(bellow, effects)
    rng = np.random.default_rng(seed)
    rates = rates_m_s[:1] if one_cycle else rates_m_s
    parts, clock = [], 3.7  # the tester's clock does not start at 0
    for cycle, rate in enumerate(rates):
        duration = 2 * (stroke_m + extension_m) / rate
        t = float(rng.uniform(0, 1 / sample_hz)) + np.arange(0.0, duration, 1.0 / sample_hz)
        # Speed +rate, then -rate (and +rate again after a pull), with smooth turns at the
        # start, the top, the bottom of a pull and the end.
        fine = np.linspace(0.0, duration, 200001 if turn_s < TURN_S else 20001)
        top = stroke_m / rate
        turns = [top] if extension_m == 0 else [top, top + (stroke_m + extension_m) / rate]
        speed = rate * np.tanh(fine / turn_s) * np.tanh((duration - fine) / turn_s)
        for turn in turns:
            speed = speed * np.tanh((turn - fine) / turn_s)
        travel = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(fine))])
        # The turns shorten the travel: stretch it back to the stroke, and the pull to its
        # extension.
        scale = np.where(travel >= 0, stroke_m / travel.max(), 1.0)
        if extension_m:
            scale = np.where(travel >= 0, scale, extension_m / -travel.min())
        u = np.interp(t, fine, travel * scale)
        velocity = np.interp(t, fine, speed * scale)
        F = np.array(
            [
                _bellow_force(bellow, effects, bellow.rest_height - ui, -vi, TESTER_SIGN_WIDTH)
                for ui, vi in zip(u, velocity, strict=True)
            ]
        )
        F = (
            F
            + drift_N * (clock + t) / 100.0
            + force_offset_N
            + noise_N * rng.standard_normal(t.size)
        )
        frame = {"time_s": clock + t, "displacement_m": u + displacement_offset_m, "force_N": F}
        if not one_cycle:
            frame["cycle"] = cycle
        parts.append(pd.DataFrame(frame))
        clock += duration + 2.0
    table = pd.concat(parts, ignore_index=True)
    table.to_csv(path, index=False)
    return table


# --- jumps -------------------------------------------------------------------------------


def _masses(bellow, effects):
    sheet = bellow.sheet_mass() * effects.mass_share
    return ATTACHED[0] + sheet, ATTACHED[1] + sheet


def simulate_jump(bellow: Bellow, compression_m: float, effects=Effects(), method="LSODA"):
    """The two-phase jump, from release to landing, as dense-output solutions.

    Returns
    -------
    dict
        ``liftoff`` and ``landing`` times from release [s], ``clearance`` [m], and
        ``state(t)`` giving y1, y2 at times from release (the rest before it).
    """
    bellow_actual = _actual(bellow, effects)
    m1, m2 = _masses(bellow, effects)
    h0 = bellow_actual.rest_height - compression_m
    k_drag = effects.drag

    def pre(t, x):
        y2, v2 = x
        F = _bellow_force(bellow_actual, effects, y2, v2)
        return [v2, (F - m2 * G - k_drag * v2 * abs(v2)) / m2]

    def liftoff(t, x):
        y2, v2 = x
        return m1 * G + _bellow_force(bellow_actual, effects, y2, v2)

    liftoff.terminal, liftoff.direction = True, -1

    def flight(t, x):
        y1, v1, y2, v2 = x
        F = _bellow_force(bellow_actual, effects, y2 - y1, v2 - v1)
        return [
            v1,
            (-F - m1 * G - k_drag * v1 * abs(v1)) / m1,
            v2,
            (F - m2 * G - k_drag * v2 * abs(v2)) / m2,
        ]

    def landing(t, x):
        return x[0] + 1e-12

    landing.terminal, landing.direction = True, -1

    def apex(t, x):
        return x[1]

    apex.direction = -1
    options = {"method": method, "rtol": 1e-10, "atol": 1e-12, "dense_output": True}
    first = solve_ivp(pre, (0, 1), [h0, 0.0], events=liftoff, **options)
    t_lo = float(first.t_events[0][0])
    y2_lo, v2_lo = first.y_events[0][0]
    second = solve_ivp(
        flight, (t_lo, t_lo + 3), [0.0, 0.0, y2_lo, v2_lo], events=(landing, apex), **options
    )
    t_land = float(second.t_events[0][0])
    apexes = second.y_events[1][second.t_events[1] > t_lo + 1e-6]
    clearance = float(apexes[:, 0].max())

    def state(t):
        t = np.asarray(t, float)
        y1, y2 = np.zeros(t.shape), np.full(t.shape, h0)
        a = (t > 0) & (t <= t_lo)
        y2[a] = first.sol(t[a])[0]
        b = (t > t_lo) & (t <= t_land)
        later = second.sol(t[b])
        y1[b], y2[b] = later[0], later[2]
        # After the landing the lower mass rests; the upper one rings on (not modelled by
        # the fit, which stops at the landing): hold its last height.
        y2[t > t_land] = second.sol(t_land)[2]
        return y1, y2

    return {"liftoff": t_lo, "landing": t_land, "clearance": clearance, "state": state}


def video_trajectories(
    bellow: Bellow,
    path,
    *,
    compressions_m=(0.110,),
    effects: Effects = Effects(),
    fps: float = 240.0,
    rest_frames=(6, 18),
    offsets_m=0.004,
    dropped: float = 0.02,
    noise_m: float = 0.5e-3,
    frames_after_landing: int = 12,
    seed: int = 0,
    method: str = "LSODA",
):
    """Tracked marker heights of one or more jumps (one trial per compression).

    Each trial has its own camera clock origin, a random number of frames at rest before
    the release (``rest_frames`` range), the release at a random phase between two
    frames, marker offsets drawn uniformly in +-``offsets_m`` for each mass, ``dropped``
    of the frames missing, Gaussian tracking noise (a resting mass reads below zero in
    some frames), and frames after the landing.

    Returns
    -------
    table : pandas.DataFrame
        What is written to ``path`` (``time_s, y1_m, y2_m, trial``).
    truth : list of dict
        Per trial: ``release_time`` [s, camera clock], ``y1_offset``, ``y2_offset`` [m],
        ``release_height`` [m], ``landing_time`` [s, camera clock].
    """
    rng = np.random.default_rng(seed)
    parts, truth = [], []
    for trial, compression in enumerate(compressions_m):
        jump = simulate_jump(bellow, compression, effects, method)
        n_rest = int(rng.integers(*rest_frames))
        phase = float(rng.uniform(0.05, 0.95))
        clock0 = float(rng.uniform(0.0, 50.0))
        n_frames = n_rest + int(math.ceil(jump["landing"] * fps)) + frames_after_landing
        camera = clock0 + np.arange(n_frames) / fps
        release = clock0 + (n_rest - 1 + phase) / fps
        keep = rng.uniform(size=n_frames) >= dropped
        keep[: n_rest + 3] = True  # a tracker does not drop the first frames
        camera = camera[keep]
        y1, y2 = jump["state"](camera - release)
        off1, off2 = rng.uniform(-offsets_m, offsets_m, size=2)
        y1 = y1 + off1 + noise_m * rng.standard_normal(camera.size)
        y2 = y2 + off2 + noise_m * rng.standard_normal(camera.size)
        parts.append(pd.DataFrame({"time_s": camera, "y1_m": y1, "y2_m": y2, "trial": trial}))
        truth.append(
            {
                "release_time": release,
                "y1_offset": off1,
                "y2_offset": off2,
                "release_height": _actual(bellow, effects).rest_height - compression,
                "landing_time": release + jump["landing"],
            }
        )
    table = pd.concat(parts, ignore_index=True)
    if len(compressions_m) == 1:
        table = table.drop(columns="trial")
    table.to_csv(path, index=False)
    return table, truth


def jump_summaries(
    bellow: Bellow,
    path,
    *,
    compressions_m=(0.090, 0.110, 0.130),
    effects: Effects = Effects(),
    jumps: int = 10,
    scatter_m: float = 0.002,
    seed: int = 0,
    method: str = "LSODA",
):
    """Air-time and clearance averaged over ``jumps`` releases at each compression.

    Each jump is released ``scatter_m`` (sd) off its nominal compression, as a hand
    release is; a row holds the means, the standard deviations of single jumps and the
    count, and its nominal compression.
    """
    rng = np.random.default_rng(seed)
    rows = []
    for compression in compressions_m:
        results = [
            simulate_jump(bellow, compression + scatter_m * rng.standard_normal(), effects, method)
            for _ in range(jumps)
        ]
        airtime = np.array([r["landing"] - r["liftoff"] for r in results])
        clearance = np.array([r["clearance"] for r in results])
        rows.append(
            {
                "compression_m": compression,
                "airtime_s": airtime.mean(),
                "clearance_m": clearance.mean(),
                "airtime_std_s": airtime.std(ddof=1),
                "clearance_std_m": clearance.std(ddof=1),
                "trials": jumps,
            }
        )
    table = pd.DataFrame(rows)
    table.to_csv(path, index=False)
    return table
