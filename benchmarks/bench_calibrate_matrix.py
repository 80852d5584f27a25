"""Robustness matrix of ``tmpopt calibrate`` on bench files it did not write.

Run from the repository root:

    python benchmarks/bench_calibrate_matrix.py            # every case (~20 min here)
    python benchmarks/bench_calibrate_matrix.py --kinds cycles --seeds 1
    python benchmarks/bench_calibrate_matrix.py --batch    # through tmpopt calibrate-batch

Every case is a data file made by ``tests/independent/bench.py`` (the Appendix A force law
integrated by SciPy's LSODA, nothing from tmpopt) with the bench's nuisances in it: tester
logs on their own clock with an untared load cell and smooth crosshead turns; videos on a
camera clock with frames at rest, a release between two frames, marker offsets, dropped
frames and frames after the landing; jump summaries at several release heights with the
release scattered. The case is then calibrated by the whole command, in a fresh process
(``python -m tmpopt calibrate``), or with ``--batch`` through one ``tmpopt calibrate-batch``
per data kind and seed (a row's time is then its run's inside the batch), and judged from
its ``calibration.json``:

* **right** when the claimed effects are exactly the ones put in; where the report says
  the data cannot tell candidates apart (one release height: damping against a lighter
  bellow; one jump: viscous against Coulomb dissipation), right means nothing is claimed
  and the true effect is among the named rivals (counted apart, as "rivals named"); on one
  release height a claimed effect is wrong even when it is the true one, because those
  data cannot support the claim;
* a clean case is right when nothing is claimed.

Prints one line per case and a summary against the issue's targets (>= 95 % right, no
effect claimed on a clean case, exit 0 everywhere, the 7000-row four-rate tester file in
under 30 s) and writes results/benchmarks/calibrate_matrix.csv (one row per case, written
after every case so an interrupted run keeps what it measured). Nothing here is a test.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from tests.independent import bench  # noqa: E402
from tests.independent.bench import LINEAR, NONLINEAR, WIDE, Bellow, Effects  # noqa: E402
from tmpopt.runtime import files  # noqa: E402

DESIGNS = {"nonlinear": NONLINEAR, "linear": LINEAR, "wide": WIDE}
OUTPUT = ROOT / "results" / "benchmarks" / "calibrate_matrix.csv"
#: Release compressions of the multi-height summaries, per design [m]: each bellow's range
#: short of full extension in flight (the wide one, N d = 0.21 m, is shorter).
HEIGHTS = {
    "nonlinear": (0.070, 0.085, 0.100, 0.115, 0.130),
    "wide": (0.050, 0.060, 0.070, 0.080, 0.090),
}


@dataclass(frozen=True)
class Case:
    """One calibration: what data, of which design, with which effects put in."""

    kind: str  # cycles | video | summaries | summaries_one_height
    design: str
    effects: tuple[str, ...]
    bench_effects: Effects
    seed: int
    calibrate: dict = field(default_factory=dict)  # the problem's calibrate: section
    compression_m: float = 0.080
    options: dict = field(default_factory=dict)  # generator keywords
    label: str = ""

    def noise_seed(self, base: int) -> int:
        """The noise seed of this case's file: its own for every case, so that one unlucky
        noise draw is one case, not all of a seed's cases (measured: the draw of seed 101
        fails the Ljung-Box test by itself, p = 6.5e-5 on its 250-sample cycle, with no
        model in it, and so made every cycles case of seed 1 decline its claim)."""
        return base + zlib.crc32(self.name.encode()) % 100_000

    @property
    def name(self) -> str:
        put = "+".join(self.effects) or "clean"
        extra = f" {self.label}" if self.label else ""
        return f"{self.kind}/{self.design}/{put}/seed{self.seed}{extra}"


# Effect sizes a bench would notice without the model being lost: per data kind, the
# generator's effects and the calibrate: section of the problem file.
#   * Tester: fold-limit shifts and a plastic set look like a changed crease stiffness
#     unless that stiffness is known (measured separately: free: []).
#   * Jumps: the crease stiffness is the tester's (free: [], as the shipped problems).
CYCLE_EFFECTS = {
    "viscous_damping": (Effects(viscous=20.0), {}),
    "hysteresis": (Effects(eta=0.05), {}),
    "coulomb_friction": (Effects(friction=0.1), {}),
    "fold_limit": (Effects(limit_shifts_deg=(-4.0, 0.0)), {"free": []}),
    "rest_angle": (Effects(rest_shift_deg=2.0), {"free": []}),
}
VIDEO_EFFECTS = {
    "viscous_damping": Effects(viscous=0.0657),
    "hysteresis": Effects(eta=0.1),
    "coulomb_friction": Effects(friction=0.03),
    "distributed_mass": Effects(mass_share=0.5),
    "fold_limit": Effects(limit_shifts_deg=(4.0, 0.0)),
    "rest_angle": Effects(rest_shift_deg=3.0),
}
SUMMARY_EFFECTS = {
    "viscous_damping": Effects(viscous=0.0657),
    "distributed_mass": Effects(mass_share=0.5),
    "fold_limit": Effects(limit_shifts_deg=(4.0, 0.0)),
    "rest_angle": Effects(rest_shift_deg=3.0),
}
#: Jump compressions per design [m]: each inside what its bellow can take.
JUMP_COMPRESSION = {"nonlinear": 0.110, "linear": 0.090, "wide": 0.090}


def cases(kinds, seeds) -> list[Case]:
    out: list[Case] = []
    for seed in seeds:
        if "cycles" in kinds:
            for design in ("nonlinear", "linear", "wide"):
                out.append(Case("cycles", design, (), Effects(), seed))
            for effect, (effects, calibrate) in CYCLE_EFFECTS.items():
                for design in ("nonlinear", "wide"):
                    out.append(Case("cycles", design, (effect,), effects, seed, calibrate))
            out.append(
                Case("cycles", "linear", ("viscous_damping",), Effects(viscous=20.0), seed,
                     label="4 rates, 7000 rows", options={"sample_hz": 93.4})
            )  # fmt: skip
            out.append(
                Case("cycles", "nonlinear", (), Effects(), seed, {"nuisance":
                     ["displacement_offset"]}, label="displacement offset",
                     options={"displacement_offset_m": 0.002})
            )  # fmt: skip
            # Issue 40's failure cases: a tester zeroed at a preload (the nuisance not
            # declared), and viscous cycles with abrupt reversals (a stiff drive).
            out.append(
                Case("cycles", "nonlinear", (), Effects(), seed, {}, label="zeroed at a preload",
                     options={"displacement_offset_m": 0.002})
            )  # fmt: skip
            out.append(
                Case("cycles", "nonlinear", ("viscous_damping",), Effects(viscous=20.0), seed,
                     label="abrupt reversals", options={"turn_s": 0.01})
            )  # fmt: skip
        if "video" in kinds:
            for design in ("nonlinear", "wide"):
                compression = JUMP_COMPRESSION[design]
                out.append(Case("video", design, (), Effects(), seed, {"free": []}, compression))
                for effect, effects in VIDEO_EFFECTS.items():
                    out.append(
                        Case("video", design, (effect,), effects, seed, {"free": []}, compression)
                    )
            out.append(
                Case("video", "linear", (), Effects(), seed, {"free": []}, 0.090,
                     label="noise across full extension", options={"offsets_m": 0.0})
            )  # fmt: skip
            # Issue 40's light, fast jumper filmed near full extension: half its sheet mass
            # rides with the ends.
            out.append(
                Case("video", "linear", ("distributed_mass",), Effects(mass_share=0.5), seed,
                     {"free": []}, 0.100, label="light, near full extension")
            )  # fmt: skip
        if "summaries" in kinds:
            for design in ("nonlinear", "wide"):
                compression = JUMP_COMPRESSION[design]
                clean = Case("summaries", design, (), Effects(), seed, {"free": []}, compression)
                out.append(clean)
                for effect, effects in SUMMARY_EFFECTS.items():
                    out.append(
                        Case("summaries", design, (effect,), effects, seed, {"free": []},
                             compression)
                    )  # fmt: skip
            out.append(
                Case("summaries_one_height", "nonlinear", ("viscous_damping",),
                     SUMMARY_EFFECTS["viscous_damping"], seed, {"free": []}, 0.110)
            )  # fmt: skip
    return out


def problem_file(case: Case, path: Path) -> Path:
    """The problem a user of this bench would write: its design, its crease stiffness, its
    compression, its calibrate: section."""
    bellow: Bellow = DESIGNS[case.design]
    raw = yaml.safe_load((ROOT / "problems" / "nonlinear_jumper_110mm.yaml").read_text())
    raw["name"] = f"matrix_{case.design}"
    raw["tmp"] = {
        "N": bellow.N, "c": bellow.c, "d": bellow.d, "l": bellow.l, "m": bellow.m,
        "alpha_deg": bellow.alpha_deg,
    }  # fmt: skip
    raw["crease"]["kM_hat"], raw["crease"]["kS_hat"] = bellow.km_pul, bellow.ks_pul
    raw["compression"] = {"displacement_m": case.compression_m}
    raw["calibrate"] = dict(case.calibrate)
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def data_file(case: Case, path: Path) -> Path:
    bellow = DESIGNS[case.design]
    if case.kind == "cycles":
        # An untared load cell on every log.
        bench.tester_cycles(
            bellow, path, effects=case.bench_effects, force_offset_N=0.03 - 0.02 * case.seed,
            seed=case.noise_seed(100), **case.options,
        )  # fmt: skip
    elif case.kind == "video":
        bench.video_trajectories(
            bellow, path, compressions_m=(case.compression_m,), effects=case.bench_effects,
            seed=case.noise_seed(200), **case.options,
        )  # fmt: skip
    else:
        heights = HEIGHTS[case.design] if case.kind == "summaries" else (case.compression_m,)
        bench.jump_summaries(
            bellow, path, compressions_m=heights, effects=case.bench_effects, scatter_m=0.001,
            seed=case.noise_seed(300),
        )  # fmt: skip
    return path


def judge(case: Case, report: dict) -> tuple[bool, str]:
    """Right or wrong, and the outcome (see the module docstring): ``selected`` (the
    effects put in, exactly), ``rivals named`` (nothing claimed, the report says the data
    cannot tell the named rivals apart, the truth among them), or what went wrong."""
    claimed = tuple(report["selected_effects"])
    put = case.effects
    if claimed == put and not (case.kind == "summaries_one_height" and put):
        return True, "selected" if put else "nothing claimed"
    rivals = tuple(report["rivals"])
    if put and claimed == () and rivals and all(e in rivals for e in put):
        return True, "rivals named"
    if case.kind == "summaries_one_height":
        return False, f"claimed {'+'.join(claimed) or 'nothing'}, rivals {'+'.join(rivals)}"
    return False, f"claimed {'+'.join(claimed) or 'nothing'}, rivals {'+'.join(rivals) or '-'}"


def _flat(prefix: str, error) -> dict:
    if isinstance(error, dict):
        return {f"{prefix}_{k}": v for k, v in error.items()}
    return {prefix: error}


def calibrate(tree: Path, problem: Path, data: Path, out: Path):
    """``tmpopt calibrate`` of ``tree``'s code in a fresh process: the finished process and
    its wall time [s] (``python -m`` puts the working directory first on the path)."""
    began = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "tmpopt", "calibrate", str(problem), str(data), "--out", str(out)],
        capture_output=True, text=True, cwd=tree,
    )  # fmt: skip
    return done, time.perf_counter() - began


def run(case: Case, folder: Path, baseline: Path | None = None) -> dict:
    """One case in this tree, and then, with ``baseline``, in that tree on the same file."""
    problem = problem_file(case, folder / "problem.yaml")
    data = data_file(case, folder / "data.csv")
    out = folder / "out"
    done, wall = calibrate(ROOT, problem, data, out)
    row = _row(case, data, done, wall, out)
    return _against(row, case, problem, data, folder, baseline)


def run_batch(todo: list[Case], folder: Path, baseline: Path | None = None) -> list[dict]:
    """The cases through one ``tmpopt calibrate-batch`` of this tree (one process, the
    runs over its two workers), and then, with ``baseline``, each in that tree's fresh
    ``tmpopt calibrate`` process as :func:`run` does. Each row's ``wall_time_s`` is its
    run's time inside the batch; ``batch_wall_time_s`` the whole batch command's."""
    listing, paths = ["problem,data,name,out"], []
    for i, case in enumerate(todo):
        sub = folder / f"case{i}"
        sub.mkdir()
        paths.append((problem_file(case, sub / "problem.yaml"), data_file(case, sub / "data.csv")))
        listing.append(f"{paths[-1][0]},{paths[-1][1]},case{i},{sub / 'out'}")
    (folder / "runs.csv").write_text("\n".join(listing) + "\n")
    began = time.perf_counter()
    command = [sys.executable, "-m", "tmpopt", "calibrate-batch", str(folder / "runs.csv"),
               "--out", str(folder / "batch")]  # fmt: skip
    batch = subprocess.run(command, capture_output=True, text=True, cwd=ROOT)
    batch_wall = time.perf_counter() - began
    if not (folder / "batch" / "runs.csv").is_file():  # the listing refused, or a crash
        raise SystemExit(f"calibrate-batch wrote no runs.csv: {batch.stderr.strip()}")
    runs = pd.read_csv(folder / "batch" / "runs.csv", keep_default_na=False).set_index("name")
    rows = []
    for i, (case, (problem, data)) in enumerate(zip(todo, paths, strict=True)):
        ran = runs.loc[f"case{i}"]
        done = subprocess.CompletedProcess([], int(ran.exit_code), "", str(ran.get("message", "")))
        row = _row(case, data, done, float(ran.wall_time_s), folder / f"case{i}" / "out")
        row["batch_wall_time_s"] = round(batch_wall, 2)
        rows.append(_against(row, case, problem, data, folder / f"case{i}", baseline))
    return rows


def _against(row: dict, case: Case, problem: Path, data: Path, folder: Path, baseline) -> dict:
    """``row`` with the baseline tree's run of the same files beside it."""
    if baseline is not None:
        done, wall = calibrate(baseline, problem, data, folder / "baseline")
        other = _row(case, data, done, wall, folder / "baseline")
        row["baseline_wall_time_s"] = other["wall_time_s"]
        row["baseline_effects_selected"] = other["effects_selected"]
        row["baseline_right"] = other["right"]
    return row


def _row(case: Case, data: Path, done, wall: float, out: Path) -> dict:
    row = {
        "case": case.name,
        "data_kind": case.kind,
        "design": case.design,
        "seed": case.seed,
        "rows": len(pd.read_csv(data)),
        "effects_put_in": "+".join(case.effects) or "none",
        "exit_code": done.returncode,
        "wall_time_s": round(wall, 2),
    }
    if done.returncode:
        last = done.stderr.strip().splitlines()[-1:] or [""]
        return {**row, "effects_selected": "", "right": False, "outcome": last[0][:200]}
    report = json.loads((out / "calibration.json").read_text())
    right, why = judge(case, report)
    row.update(
        effects_selected="+".join(report["selected_effects"]) or "none",
        rivals="+".join(report["rivals"]),
        right=right,
        outcome=why,
        residual_consistent_with_noise=report["residual_consistent_with_noise"],
        error_unit=report["unit"],
        **_flat("error_before", report["error_before"]),
        **_flat("error_after", report["error_after"]),
    )
    if report["error_before"] is None:
        row["error_before_reason"] = report.get("error_before_reason", "")
    return row


def summary(frame: pd.DataFrame) -> list[str]:
    clean = frame[frame.effects_put_in == "none"]
    big = frame[frame.case.str.contains("7000 rows")]
    lines = [
        f"cases: {len(frame)}",
        f"right: {int(frame.right.sum())} of {len(frame)} "
        f"({100 * frame.right.mean():.1f} %, target >= 95 %)",
        # A clean case that crashed claimed nothing: it counts under the exit codes.
        f"effects claimed on clean cases: "
        f"{int(((clean.exit_code == 0) & (clean.effects_selected != 'none')).sum())} of "
        f"{len(clean)} (target 0)",
        f"nonzero exit codes: {int((frame.exit_code != 0).sum())} (target 0)",
    ]
    if len(big):
        lines.append(
            f"7000-row four-rate tester file: {big.wall_time_s.max():.1f} s whole command "
            f"({int(big.rows.max())} rows, target < 30 s)"
        )
    wrong = frame[~frame.right.astype(bool)]
    named = frame[frame.outcome == "rivals named"]
    lines.append(
        f"of the right cases with an effect: {int((frame.outcome == 'selected').sum())} "
        f"selected it, {len(named)} named it among rivals the data cannot tell apart"
    )
    lines += [f"  wrong: {r.case}: {r.outcome}" for r in wrong.itertuples()]
    batched = "batch_wall_time_s" in frame
    if batched:
        walls = frame.groupby("batch").batch_wall_time_s.first()
        lines.append(
            f"calibrate-batch: {len(walls)} command(s), {walls.sum():.0f} s in all (the runs "
            f"inside them {frame.wall_time_s.sum():.0f} s, two at a time)"
        )
    if "baseline_wall_time_s" in frame:
        ours = walls.sum() if batched else frame.wall_time_s.sum()
        theirs = frame.baseline_wall_time_s.sum()
        same = (frame.effects_selected == frame.baseline_effects_selected).sum()
        lines.append(
            f"commands: {ours:.0f} s here{' (calibrate-batch)' if batched else ''}, "
            f"{theirs:.0f} s on the baseline (a fresh tmpopt calibrate each), run side by side: "
            f"{theirs / ours:.2f}x; the same selection in {same} of {len(frame)} cases, right "
            f"on the baseline: {int(frame.baseline_right.sum())}"
        )
    return lines


def _chunks(todo: list[Case], batch: bool) -> list[list[Case]]:
    """The cases a command at a time: each alone, or, with ``batch``, a kind and seed
    together (one height's summaries with the summaries)."""
    if not batch:
        return [[case] for case in todo]
    chunks: dict[tuple, list[Case]] = {}
    for case in todo:
        chunks.setdefault((case.seed, case.kind.split("_")[0]), []).append(case)
    return list(chunks.values())


def _print(i: int, n: int, case: Case, row: dict, baseline) -> None:
    mark = "right" if row["right"] else "WRONG"
    against = (
        f" (baseline {row['baseline_wall_time_s']:.1f} s, selected "
        f"{row['baseline_effects_selected'] or '-'})"
        if baseline
        else ""
    )
    print(
        f"[{i:>3}/{n}] {mark:<5} {row['wall_time_s']:>6.1f} s  exit {row['exit_code']}"
        f"  {case.name}: selected {row['effects_selected'] or '-'} ({row['outcome']})"
        f"{against}",
        flush=True,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kinds", default="cycles,video,summaries")
    parser.add_argument("--seeds", type=int, default=2, help="noise seeds per case")
    parser.add_argument("--output", type=Path, default=OUTPUT)
    parser.add_argument("--only", help="run only the cases whose name contains this text")
    parser.add_argument(
        "--batch", action="store_true",
        help="calibrate through tmpopt calibrate-batch, one command per data kind and seed "
        "(as a bench with many files would), instead of a fresh tmpopt calibrate per case",
    )  # fmt: skip
    parser.add_argument(
        "--baseline", type=Path,
        help="a git worktree of older code: every case runs there too, right after this "
        "tree (this machine's speed swings by 2x between hours: only a ratio of runs side by "
        "side says anything)",
    )  # fmt: skip
    args = parser.parse_args()
    kinds = set(args.kinds.split(","))
    todo = [c for c in cases(kinds, range(args.seeds)) if not args.only or args.only in c.name]
    rows: list[dict] = []
    print(f"tmpopt calibrate robustness matrix: {len(todo)} cases")
    for chunk in _chunks(todo, args.batch):
        with tempfile.TemporaryDirectory() as folder:
            if args.batch:
                done = run_batch(chunk, Path(folder), args.baseline)
                for row in done:
                    row["batch"] = f"{chunk[0].kind.split('_')[0]}/seed{chunk[0].seed}"
            else:
                done = [run(chunk[0], Path(folder), args.baseline)]
        for case, row in zip(chunk, done, strict=True):
            rows.append(row)
            _print(len(rows), len(todo), case, row, args.baseline)
        files.write_csv(args.output, pd.DataFrame(rows))
    frame = pd.DataFrame(rows)
    print("\n".join(summary(frame)))
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
