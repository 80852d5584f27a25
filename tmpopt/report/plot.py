"""Figures. With :mod:`tmpopt.report.design_plots`, the only modules that use matplotlib.

Each ``plot_*`` function draws into a given ``ax`` and returns it; nothing here
calls ``show()``. :func:`new_figure` makes a figure with the non-interactive
Agg backend, so plotting works on machines without a screen.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tmpopt.numerics.forcecurve import ForceCurve  # noqa: E402
from tmpopt.numerics.simulate import JumpResult  # noqa: E402


def new_figure(ncols: int = 1, width: float = 7.0, height: float = 4.5):
    """A figure and its axes (one, or a row of ``ncols``)."""
    fig, axes = plt.subplots(1, ncols, figsize=(width, height), constrained_layout=True)
    return fig, axes


def plot_jump(ax, result: JumpResult, rest_height_m: float | None = None, title: str = ""):
    """Heights of both masses and the centre of mass against time (Figure 2.3b).

    Parameters
    ----------
    ax : matplotlib Axes
    result : JumpResult
    rest_height_m : float, optional
        Resting bellow height, drawn as a dashed line [m].
    title : str
    """
    t = result.trajectory
    com = (result.m1_kg * t.y1_m + result.m2_kg * t.y2_m) / (result.m1_kg + result.m2_kg)
    ax.plot(t.time_s, t.y1_m, color="tab:red", label="lower mass $m_1$")
    ax.plot(t.time_s, t.y2_m, color="tab:blue", label="upper mass $m_2$")
    ax.plot(t.time_s, com, color="black", label="centre of mass")
    if rest_height_m is not None:
        ax.axhline(rest_height_m, color="gray", ls="--", lw=0.8, label="resting height")
    if result.success:
        ax.axvline(result.liftoff_time_s, color="gray", ls=":", lw=0.8)
        ax.axvline(result.landing_time_s, color="gray", ls=":", lw=0.8)
        ax.plot(
            [result.clearance_time_s],
            [result.clearance_m],
            "o",
            color="tab:red",
            label=f"clearance {result.clearance_m * 1e3:.1f} mm",
        )
        ax.annotate(
            f"air-time {result.airtime_s:.4f} s",
            xy=(0.5 * (result.liftoff_time_s + result.landing_time_s), 0.0),
            xytext=(0, 6),
            textcoords="offset points",
            ha="center",
            fontsize=8,
        )
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("height above ground y [m]")
    ax.set_title(title or "TMP jump")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    return ax


def plot_force_curve(ax, curve: ForceCurve, title: str = ""):
    """Total, main-fold and sub-fold force against displacement, with and without
    the fold-limit stiffening (Figure 2.2)."""
    u_mm = curve.displacement_m * 1e3
    for label, stiff, plain, color in (
        ("total", curve.force_N, curve.force_unstiffened_N, "black"),
        ("main-folds", curve.main_fold_N, curve.main_fold_unstiffened_N, "tab:blue"),
        ("sub-folds", curve.sub_fold_N, curve.sub_fold_unstiffened_N, "tab:orange"),
    ):
        ax.plot(u_mm, stiff, color=color, label=f"{label}, with stiffening")
        ax.plot(u_mm, plain, color=color, ls="--", lw=1.0, label=f"{label}, Eq. 2.1 alone")
    ax.set_xlabel("displacement u [mm]")
    ax.set_ylabel("reaction force F [N]")
    ax.set_title(title or "TMP force-displacement")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return ax


def plot_front(axes, result, reference_design=None, title: str = ""):
    """The air-time / clearance front (Section 2.4), whole and zoomed in.

    Parameters
    ----------
    axes : pair of matplotlib Axes
        Left: everything NSGA-II evaluated with both fronts; right: the fronts only.
    result : tmpopt.pareto.ParetoResult
    reference_design : tuple of (label, air-time [s], clearance [m]), optional
        A design to mark, e.g. the thesis's Table 2.4 optimum.
    title : str
    """
    evaluations = [e for e in result.nsga2.evaluations if e.feasible]
    front = [(e.point.clearance_m, e.point.airtime_s) for e in result.front]
    seeds = [(s.clearance_m, s.airtime_s) for s in result.nsga2_front]
    for k, ax in enumerate(axes):
        if k == 0:
            ax.scatter(
                [e.clearance_m * 1e3 for e in evaluations],
                [e.airtime_s for e in evaluations],
                s=6,
                color="0.75",
                label=f"NSGA-II population ({len(evaluations)} feasible designs)",
            )
        if seeds:
            c, a = zip(*seeds, strict=True)
            ax.plot(np.array(c) * 1e3, a, "s", color="tab:orange", ms=4, label="NSGA-II front")
        if front:
            c, a = zip(*front, strict=True)
            ax.plot(np.array(c) * 1e3, a, "o-", color="tab:blue", ms=4, label="epsilon front")
        if result.knee is not None:
            c, a = front[result.knee]
            ax.plot(c * 1e3, a, "o", ms=11, mfc="none", mec="black", mew=1.5, label="knee")
        if reference_design is not None and k == 0:
            label, airtime, clearance = reference_design
            ax.plot(clearance * 1e3, airtime, "*", color="tab:red", ms=12, label=label)
        ax.set_xlabel("clearance of the lower mass [mm]")
        ax.set_ylabel("air-time [s]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower right")
    axes[1].set_title("the fronts, zoomed in", fontsize=9)
    if title:
        axes[0].set_title(title, fontsize=9)
    return axes


def plot_linear_fit(ax, result, problem, title: str = ""):
    """Force against displacement: the nonlinear reference, the ideal line, tmpopt's fitted
    linear TMP and the thesis's Powell design (Section 2.5, Table 2.5).

    Parameters
    ----------
    ax : matplotlib Axes
    result : tmpopt.linear_fit.LinearFitResult
    problem : Problem
        The fit problem (its ``tmp`` design is the nonlinear reference).
    title : str
    """
    from tmpopt.design.linear.fit import THESIS_DESIGNS, linear_crease, tmp_forces

    ideal = result.ideal
    u = ideal.displacements_m
    reference = tmp_forces(
        problem.tmp.N,
        _design_of(problem),
        problem.crease_model(),
        u,
    )
    ax.plot(u * 1e3, reference, color="tab:red", label=f"nonlinear TMP (N = {problem.tmp.N})")
    ax.plot(u * 1e3, ideal.forces_N, "k--", label="ideal linear spring")
    best = result.best
    if best is not None:
        e = best.evaluation
        F = tmp_forces(e.N, e.design, linear_crease(problem), u)
        ax.plot(
            u * 1e3,
            F,
            color="tab:blue",
            label=f"tmpopt linear TMP (N = {e.N}, error {e.error_N:.1f} N)",
        )
    N, design, _ = THESIS_DESIGNS["thesis_powell"]
    powell = next(p for p in result.thesis if p.source == "thesis_powell")
    F = tmp_forces(N, design, linear_crease(problem), u)
    ax.plot(
        u * 1e3,
        F,
        color="tab:green",
        alpha=0.8,
        label=f"thesis Powell design (error {powell.evaluation.error_N:.1f} N)",
    )
    top = 2.0 * max(float(np.max(reference)), ideal.final_force_N)
    ax.set_ylim(0.0, top)  # the thesis design's force near folding flat would hide the rest
    ax.set_xlabel("compression u [mm]")
    ax.set_ylabel("force [N]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def _design_of(problem):
    from tmpopt.model.design import Design

    t = problem.tmp
    return Design(t.c, t.d, t.l, t.m, t.alpha_deg)


_UNITS = {"N": "", "c": " mm", "d": " mm", "l": " mm", "m": " mm", "alpha_deg": " deg"}


def plot_sweep(axes, points, parameters):
    """Force against displacement for each value of each swept parameter (Figure 2.4).

    Designs that violate Eq. 2.13/2.14 are drawn dashed.

    Parameters
    ----------
    axes : sequence of matplotlib Axes
        One per parameter.
    points : list of tmpopt.sweep.SweepPoint
    parameters : sequence of str
    """
    for ax, parameter in zip(axes, parameters, strict=False):
        chosen = [p for p in points if p.parameter == parameter]
        colours = plt.cm.viridis(np.linspace(0, 0.9, max(len(chosen), 1)))
        for colour, p in zip(colours, chosen, strict=True):
            scale = 1e3 if _UNITS[parameter] == " mm" else 1.0
            label = f"{parameter} = {p.value * scale:g}{_UNITS[parameter]}"
            if p.violations:
                label += " (" + ", ".join(p.violations) + ")"
            ax.plot(
                p.displacements_m * 1e3,
                p.forces_N,
                "--" if p.violations else "-",
                color=colour,
                label=label,
            )
        ax.set_xlabel("compression u [mm]")
        ax.set_ylabel("force [N]")
        ax.set_title(f"sweep of {parameter}", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    return axes


def plot_calibration_fit(axes, data, baseline, final, selected: str):
    """Measured data with the declared (baseline) and the corrected model.

    Tester cycles: force against compression. Trajectories: y1 and y2 against time.
    Summaries: air-time and clearance per row with their spread.
    """
    label_after = f"corrected ({selected})" if selected else "corrected (no effect selected)"
    # A declared model that could not be fitted has no curve: its label says so.
    fitted = "fitted" if baseline.fitted else "could not be fitted"
    label_before = f"declared model ({fitted})"
    draw = _CALIBRATION_FIT_PLOTS.get(data.kind, _fit_summaries)
    draw(axes, data.frame, baseline, final, (label_before, label_after))
    np.atleast_1d(axes)[0].legend(fontsize=8, loc="best")
    return axes


def _fit_cycles(axes, frame, baseline, final, labels):
    (ax,) = np.atleast_1d(axes)[:1]
    label_before, label_after = labels
    u = frame.displacement_m.to_numpy() * 1e3
    ax.plot(u, frame.force_N, ".", color="0.6", markersize=2, label="measured")
    ax.plot(u, baseline.model, color="tab:blue", lw=1, label=label_before)
    ax.plot(u, final.model, color="tab:red", lw=1, ls="--", label=label_after)
    ax.set_xlabel("compression u [mm]")
    ax.set_ylabel("force F [N]")


def _fit_trajectories(axes, frame, baseline, final, labels):
    (ax,) = np.atleast_1d(axes)[:1]
    label_before, label_after = labels
    n = len(frame)
    for column, offset, name in (("y1_m", 0, "$y_1$"), ("y2_m", n, "$y_2$")):
        for trial, part in frame.groupby("trial", sort=True):
            rows = frame.index.get_indexer(part.index)
            first = trial == frame.trial.min()
            ax.plot(
                part.time_s,
                part[column] * 1e3,
                ".",
                color="0.6",
                markersize=3,
                label=f"measured {name}" if first else None,
            )
            ax.plot(
                part.time_s,
                baseline.model[offset + rows] * 1e3,
                color="tab:blue",
                lw=1,
                label=label_before if first and offset == 0 else None,
            )
            ax.plot(
                part.time_s,
                final.model[offset + rows] * 1e3,
                color="tab:red",
                lw=1,
                ls="--",
                label=label_after if first and offset == 0 else None,
            )
    ax.set_xlabel("time from release [s]")
    ax.set_ylabel("height above the platform [mm]")


def _fit_summaries(axes, frame, baseline, final, labels):
    axes = np.atleast_1d(axes)
    label_before, label_after = labels
    n = len(frame)
    for ax, column, offset, scale, unit, std in (
        (axes[0], "airtime_s", 0, 1.0, "s", "airtime_std_s"),
        (axes[-1], "clearance_m", n, 1e3, "mm", "clearance_std_m"),
    ):
        x = np.arange(n)
        spread = frame[std].to_numpy() * scale if std in frame else None
        ax.errorbar(
            x,
            frame[column] * scale,
            yerr=spread,
            fmt="o",
            color="0.3",
            capsize=4,
            label="measured (spread of single jumps)",
        )
        ax.plot(
            x,
            baseline.model[offset : offset + n] * scale,
            "s",
            color="tab:blue",
            label=label_before,
        )
        ax.plot(
            x, final.model[offset : offset + n] * scale, "D", color="tab:red", label=label_after
        )
        ax.set_xticks(x)
        ax.set_xlabel("row")
        ax.set_ylabel(f"{column.split('_')[0]} [{unit}]")


#: The figure of each data kind (summaries for any other).
_CALIBRATION_FIT_PLOTS = {"tester_cycles": _fit_cycles, "jump_trajectories": _fit_trajectories}


def plot_calibration_residuals(axes, data, baseline, final):
    """The residual of the declared and the corrected model (before and after)."""
    axes = np.atleast_1d(axes)
    frame = data.frame
    if data.kind == "jump_summaries":
        n = len(frame)
        x = np.arange(2 * n)
        labels = [f"air-time {i}" for i in range(n)] + [f"clearance {i}" for i in range(n)]
        scale = np.concatenate([np.full(n, 1e3), np.full(n, 1e3)])
        for ax, fit, title in ((axes[0], baseline, "before"), (axes[-1], final, "after")):
            ax.bar(x, fit.residual * scale, color="tab:blue" if title == "before" else "tab:red")
            ax.set_xticks(x, labels, rotation=30, fontsize=8)
            ax.axhline(0, color="k", lw=0.5)
            ax.set_ylabel("measured - model [ms, mm]")
            ax.set_title(title)
        return axes
    time = frame.time_s.to_numpy()
    if data.kind == "tester_cycles":
        series = [(time, 1.0, "residual [N]", slice(0, len(frame)))]
    else:
        n = len(frame)
        series = [
            (time, 1e3, "residual $y_1$ [mm]", slice(0, n)),
            (time, 1e3, "residual $y_2$ [mm]", slice(n, 2 * n)),
        ]
    for ax, fit, title, color in (
        (axes[0], baseline, "before: declared model", "tab:blue"),
        (axes[-1], final, "after: corrected model", "tab:red"),
    ):
        for i, (t, scale, label, part) in enumerate(series):
            ax.plot(
                t,
                fit.residual[part] * scale,
                ".",
                markersize=2,
                color=color if i == 0 else "tab:green",
                label=label,
            )
        ax.axhline(0, color="k", lw=0.5)
        ax.set_xlabel("time [s]")
        ax.set_title(f"{title}: RMSE {fit.rmse * series[0][1]:.3g}")
        ax.legend(fontsize=8)
    return axes


def plot_robust(ax, result, objective: str, title: str = ""):
    """The Monte Carlo distributions of the robust and the nominal design's objective,
    each design's nominal value and 10 % quantile marked."""
    column, scale, unit = (
        ("airtime_s", 1.0, "s") if objective == "airtime" else ("clearance_m", 1e3, "mm")
    )
    for (name, mc), colour in zip(result.monte_carlo.items(), ("tab:red", "tab:blue"),
                                  strict=False):  # fmt: skip
        values = mc.frame.loc[mc.frame.status == "landed", column].to_numpy() * scale
        stats = result.stats[name]
        ax.hist(
            values, bins=60, alpha=0.5, color=colour, label=f"{name} design ({len(values)} jumps)"
        )
        ax.axvline(stats["nominal"] * scale, color=colour, lw=1.5, label=f"{name}: nominal")
        ax.axvline(
            stats["q10"] * scale, color=colour, lw=1.0, ls="--", label=f"{name}: 10 % quantile"
        )
    ax.set_xlabel(f"{objective.replace('airtime', 'air-time')} [{unit}]")
    ax.set_ylabel("Monte Carlo jumps")
    ax.set_title(title)
    ax.legend(fontsize=8)
    return ax


def plot_robust_front(axes, table, title: str = "", traced=None):
    """The front's designs (``tmpopt pareto --robust``): left at their nominal values,
    right at their robust statistics, the robust front (non-dominated in the statistics)
    filled in both; and on the right the robust NLP's front (``traced``, the table of
    :func:`tmpopt.design.robust.nlp_front.robust_nlp_front`) at its Monte Carlo statistics."""
    statistic = table.statistic.iloc[0] if len(table) else "mean"
    kept = table.robust_nondominated.to_numpy(bool)
    panels = (
        (table.clearance_m, table.airtime_s, "nominal jump"),
        (table.clearance_statistic_m, table.airtime_statistic_s, f"{statistic} under scatter"),
    )
    for ax, (clearance, airtime, what) in zip(axes, panels, strict=True):
        x, y = clearance.to_numpy() * 1e3, airtime.to_numpy()
        ax.plot(x, y, "-", color="0.8", lw=0.8)
        ax.plot(x[~kept], y[~kept], "o", color="tab:blue", mfc="none", ms=4,
                label="front design")  # fmt: skip
        ax.plot(x[kept], y[kept], "o", color="tab:red", ms=5, label="robust front")
        ax.set_xlabel(f"clearance of the lower mass, {what} [mm]")
        ax.set_ylabel(f"air-time, {what} [s]")
        ax.grid(alpha=0.3)
    if traced is not None and len(traced):
        x, y = traced.clearance_statistic_m.to_numpy() * 1e3, traced.airtime_statistic_s
        axes[1].plot(x, y, "s-", color="tab:green", ms=4, lw=0.8, label="robust NLP front")
        axes[1].legend(fontsize=8)
    axes[0].legend(fontsize=8)
    if title:
        axes[0].set_title(title, fontsize=9)
    return axes
