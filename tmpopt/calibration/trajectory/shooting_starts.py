"""Starting points of the trajectory fit's shooting NLP
(:mod:`tmpopt.calibration.trajectory.shooting`): a solution of one event placement carried to
another, and the tau-lengths of the steps filled in so that a start is consistent in time.
"""

from __future__ import annotations

import numpy as np

from tmpopt.calibration.trajectory.shooting import ShootingNLP


def transfer(old: ShootingNLP, new: ShootingNLP, w: np.ndarray, model_state) -> np.ndarray:
    """A solution of one event placement as the start of another.

    Nodes that exist in both are copied; a frame that became a node gets ``model_state``
    ``(trial, frame) -> (theta_M, v)``.
    """
    out = np.zeros(new.n_w)
    out[: new.n_q] = w[: old.n_q]
    for j, (a, b) in enumerate(zip(old.blocks, new.blocks, strict=True)):
        for name in ("h0", "off1", "off2"):
            out[b[name]] = w[a[name]]
        old_trial, new_trial = old.trials[j], new.trials[j]
        old_nodes = w[a["nodes"]].reshape(-1, 2)
        new_nodes = np.zeros((new_trial.times.size - new_trial.rest - 1, 2))
        for k in range(new_trial.rest + 1, new_trial.times.size):
            i = k - old_trial.rest - 1
            new_nodes[k - new_trial.rest - 1] = old_nodes[i] if i >= 0 else model_state(j, k)
        out[b["nodes"]] = new_nodes.ravel()
        t = new_trial.times
        out[b["release"]] = min(max(w[a["release"]], t[new_trial.rest]), t[new_trial.rest + 1])
        out[b["liftoff"]] = min(
            max(w[a["liftoff"]], t[new_trial.liftoff]), t[new_trial.liftoff + 1]
        )
    return out


def fill_lengths(nlp: ShootingNLP, w: np.ndarray) -> np.ndarray:
    """``w`` with every step's tau-length set so that it covers its interval's time from
    its start node (a secant on each step: the starting point of a solve is then
    consistent in time, and its node defects are those of the nodes alone).

    Every interval of a phase and substep count is solved at once, in one mapped call per
    secant step (:func:`_covering_lengths`); the piece of the lift-off interval after the lift-off
    starts where the piece before it ends, so it is solved after them.
    """
    out = w.copy()
    q = w[: nlp.n_q]
    # (phase and substeps, start node, time span); per trial the indices of its lift-off
    requests, lift_offs = [], []
    for block, trial, steps in zip(nlp.blocks, nlp.trials, nlp.steps, strict=True):
        t, r, a = trial.times, trial.rest, trial.liftoff
        nodes = w[block["nodes"]].reshape(-1, 2)
        first = len(requests)
        requests.append(
            (("prejump", steps[r]), np.array([w[block["h0"]], 0.0]), t[r + 1] - w[block["release"]])
        )
        for k in range(r + 1, t.size - 1):
            phase = "prejump" if k < a else "flight"
            requests.append(((phase, steps[k]), nodes[k - r - 1], t[k + 1] - t[k]))
        requests.append((("prejump", steps[a]), nodes[a - r - 1], w[block["liftoff"]] - t[a]))
        lift_offs.append((first, len(requests) - 1))
    lengths = _covering_lengths(nlp.dynamics, q, requests)
    after = []  # the flight piece of each lift-off interval, from the lift-off state
    for (_, before), block, trial in zip(lift_offs, nlp.blocks, nlp.trials, strict=True):
        (_, count), start = requests[before][0], np.r_[requests[before][1], 0.0]
        z = np.asarray(nlp.dynamics.step_tau("prejump", int(count))(start, q, lengths[before]))
        after.append(
            (("flight", count), z.ravel()[:2], trial.times[trial.liftoff + 1] - w[block["liftoff"]])
        )
    lengths_after = _covering_lengths(nlp.dynamics, q, after)
    for (first, before), block, last in zip(lift_offs, nlp.blocks, lengths_after, strict=True):
        out[block["lengths"]] = np.r_[lengths[first : before + 1], last] / nlp.frame
    return out


def _covering_lengths(dynamics, q: np.ndarray, requests: list) -> np.ndarray:
    """The tau-length of each ``((phase, substeps), start, span)`` whose step from
    ``start`` covers ``span`` of time (0 for an empty span): a bracket by doubling from
    ``span / cos(theta_M)``, then regula falsi to 1e-14 of the span, on every request of a
    phase and substeps at once (a request that has converged keeps its length while the
    others go on)."""
    lengths = np.zeros(len(requests))
    for key in sorted({(phase, int(count)) for (phase, count), _, _ in requests}):
        index = [i for i, (k, _, span) in enumerate(requests) if k == key and span > 0]
        if not index:
            continue
        step = dynamics.step_tau(*key)
        starts = np.array([np.r_[requests[i][1], 0.0] for i in index]).T
        span = np.array([requests[i][2] for i in index])
        mapped = step.map(len(index))

        def miss(length, starts=starts, span=span, mapped=mapped):
            return np.asarray(mapped(starts, q, length[None, :]))[2] - span

        lo, f_lo = np.zeros_like(span), -span
        hi = span / np.maximum(np.cos(starts[0]), 1e-3)
        f_hi = miss(hi)
        for _ in range(30):  # the time covered grows with the length: bracket, then secant
            short = f_hi < 0
            if not short.any():
                break
            lo, f_lo, hi = (
                np.where(short, hi, lo),
                np.where(short, f_hi, f_lo),
                np.where(short, 2 * hi, hi),
            )
            f_hi = np.where(short, miss(hi), f_hi)
        length, active = hi.copy(), np.ones(span.size, bool)
        for _ in range(30):
            with np.errstate(divide="ignore", invalid="ignore"):
                secant = hi - f_hi * (hi - lo) / (f_hi - f_lo)
            length = np.where(active, np.where(f_hi != f_lo, secant, 0.5 * (lo + hi)), length)
            f = miss(length)
            active &= ~(np.abs(f) <= 1e-14 * np.maximum(span, 1e-12))
            if not active.any():
                break
            below = active & (f < 0)
            above = active & ~(f < 0)
            lo, f_lo = np.where(below, length, lo), np.where(below, f, f_lo)
            hi, f_hi = np.where(above, length, hi), np.where(above, f, f_hi)
        lengths[index] = length
    return lengths
