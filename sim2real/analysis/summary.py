"""``summary.csv`` / ``summary.md`` (one row per algo x case x backend x variant), ``detection.csv`` (the
detector against ground truth per case x backend x gap level) and ``runs.csv`` (the per-run numbers both are
computed from: :mod:`.outcomes`), so every summary number can be recomputed from ``runs.csv``.

Summary columns:
    algo, case, backend, variant: the group (variant: swept values other than the seed, e.g. ``lr=0.01``).
    runs, seeds: number of runs and their seeds (``0 1 2``).
    train_episodes: mean training episodes per run.
    optimum: the training reward each run must reach (its field's optimum, rounded), mean over the runs.
    reached_optimum, episodes_to_optimum (± std), minutes_to_optimum: the paper's measure: runs whose training
        reward reached it at least once, and the training episodes (compute + execution minutes) up to and
        including the first such episode, mean over those runs.
    sustained_optimum, episodes_to_sustained (± std), minutes_to_sustained: the same for the first episode from
        which ``sustain`` consecutive training episodes all reached it (luck does not meet it).
    compute_s_per_episode, exec_s_per_episode: mean seconds per training episode over all runs' episodes.
    setup_s, compile_s: mean set-up and compile seconds per run over the ``setup_runs`` runs that measured it
        (``setup.csv``; never part of an episode).
    test_episodes: all test episodes; test_reward_mean / _std: mean and std (ddof 1) over the runs' mean test
        rewards (the detector's count); test_true_reward_mean / _std: the same by ground truth; true_optimum: the
        fields' ground-truth optimum, mean.
    detector_precision, detector_recall: over every iteration with ground truth of every run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from sim2real.analysis.groups import RunGroup
from sim2real.analysis.options import PlotOptions
from sim2real.analysis.outcomes import run_table

GROUP_KEY = ["algo", "case", "backend", "variant"]
SUMMARY_COLUMNS = (
    *GROUP_KEY, "runs", "seeds", "train_episodes", "optimum", "reached_optimum", "episodes_to_optimum",
    "episodes_to_optimum_std", "minutes_to_optimum", "sustained_optimum", "episodes_to_sustained",
    "episodes_to_sustained_std", "minutes_to_sustained", "compute_s_per_episode", "exec_s_per_episode", "setup_s",
    "compile_s", "setup_runs", "test_episodes", "test_reward_mean", "test_reward_std", "test_true_reward_mean",
    "test_true_reward_std", "true_optimum", "detector_precision", "detector_recall",
)  # fmt: skip
DETECTION_COLUMNS = (
    "case", "backend", "gap", "runs", "detector_rewarded", "true_rewarded", "true_pos", "precision", "recall",
)  # fmt: skip
#: the two tables of summary.md: what learning cost, then what the final policy earns and the detector
LEARNING_TABLE = (
    *GROUP_KEY, "runs", "optimum", "reached_optimum", "episodes_to_optimum", "minutes_to_optimum",
    "sustained_optimum", "episodes_to_sustained", "minutes_to_sustained", "compute_s_per_episode",
    "exec_s_per_episode", "setup_s",
)  # fmt: skip
RESULT_TABLE = (
    *GROUP_KEY, "runs", "test_episodes", "test_reward_mean", "test_reward_std", "test_true_reward_mean",
    "test_true_reward_std", "true_optimum", "detector_precision", "detector_recall",
)  # fmt: skip


def _std(values: pd.Series) -> float:
    known = values.dropna()
    return float(known.std(ddof=1)) if len(known) > 1 else float("nan")


def _ratio(numerator: float, denominator: float) -> float:
    return numerator / denominator if denominator else float("nan")


def summary_row(runs: pd.DataFrame) -> dict:
    """The summary numbers of one group's rows of ``runs.csv`` (see the module docstring)."""
    first, held = runs.dropna(subset="episodes_to_optimum"), runs.dropna(subset="episodes_to_sustained")
    measured = runs.dropna(subset="setup_s")
    weights = runs["train_episodes"]
    return {
        **{key: runs[key].iloc[0] for key in GROUP_KEY},
        "runs": len(runs),
        "seeds": " ".join(str(s) for s in sorted(runs["seed"])),
        "train_episodes": float(weights.mean()),
        "optimum": float(runs["target"].mean()),
        "reached_optimum": len(first),
        "episodes_to_optimum": float(first["episodes_to_optimum"].mean()),
        "episodes_to_optimum_std": _std(first["episodes_to_optimum"]),
        "minutes_to_optimum": float(first["minutes_to_optimum"].mean()),
        "sustained_optimum": len(held),
        "episodes_to_sustained": float(held["episodes_to_sustained"].mean()),
        "episodes_to_sustained_std": _std(held["episodes_to_sustained"]),
        "minutes_to_sustained": float(held["minutes_to_sustained"].mean()),
        "compute_s_per_episode": _ratio(float((runs["compute_s_per_episode"] * weights).sum()), float(weights.sum())),
        "exec_s_per_episode": _ratio(float((runs["exec_s_per_episode"] * weights).sum()), float(weights.sum())),
        "setup_s": float(measured["setup_s"].mean()) if len(measured) else float("nan"),
        "compile_s": float(measured["compile_s"].mean()) if len(measured) else float("nan"),
        "setup_runs": len(measured),
        "test_episodes": int(runs["test_episodes"].sum()),
        "test_reward_mean": float(runs["test_reward"].mean()),
        "test_reward_std": _std(runs["test_reward"]),
        "test_true_reward_mean": float(runs["test_true_reward"].mean()),
        "test_true_reward_std": _std(runs["test_true_reward"]),
        "true_optimum": float(runs["true_optimum"].mean()),
        "detector_precision": _ratio(float(runs["true_pos"].sum()), float(runs["detector_rewarded"].sum())),
        "detector_recall": _ratio(float(runs["true_pos"].sum()), float(runs["true_rewarded"].sum())),
    }


def summary_from_runs(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per group of ``runs.csv`` rows, in their order, columns :data:`SUMMARY_COLUMNS`."""
    groups = runs.groupby(GROUP_KEY, sort=False, dropna=False)
    return pd.DataFrame([summary_row(rows) for _, rows in groups], columns=list(SUMMARY_COLUMNS))


def detection_from_runs(runs: pd.DataFrame) -> pd.DataFrame:
    """The detector against ground truth per case x backend x gap level, over every run with ground truth."""
    known = runs.dropna(subset="detector_rewarded")
    rows = []
    for (case, backend, gap), part in known.groupby(["case", "backend", "gap"], sort=True):
        detector, truth, both = (float(part[c].sum()) for c in ("detector_rewarded", "true_rewarded", "true_pos"))
        rows.append(
            {
                "case": case, "backend": backend, "gap": gap, "runs": len(part), "detector_rewarded": int(detector),
                "true_rewarded": int(truth), "true_pos": int(both), "precision": _ratio(both, detector),
                "recall": _ratio(both, truth),
            }
        )  # fmt: skip
    return pd.DataFrame(rows, columns=list(DETECTION_COLUMNS))


def summary_table(groups: list[RunGroup], sustain: int = 3) -> pd.DataFrame:
    """One row per group, columns :data:`SUMMARY_COLUMNS`."""
    return summary_from_runs(run_table(groups, sustain))


def _cell(value: object) -> str:
    if isinstance(value, float):
        return "–" if np.isnan(value) else f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"
    return str(value) if value != "" else "–"


def markdown_table(table: pd.DataFrame) -> str:
    """A GitHub markdown table of ``table`` (no extra dependency)."""
    header = "| " + " | ".join(table.columns) + " |"
    rule = "|" + "|".join("---" for _ in table.columns) + "|"
    rows = ["| " + " | ".join(_cell(v) for v in row) + " |" for row in table.itertuples(index=False)]
    return "\n".join([header, rule, *rows])


def write_summary(groups: list[RunGroup], options: PlotOptions, notes: list[str]) -> list[Path]:
    """Write runs.csv, summary.csv, detection.csv and summary.md (the tables plus ``notes``)."""
    out_dir = options.out_dir
    out_dir.mkdir(parents=True, exist_ok=True)
    runs = run_table(groups, options.sustain)
    table, detection = summary_from_runs(runs), detection_from_runs(runs)
    paths = [out_dir / name for name in ("runs.csv", "summary.csv", "detection.csv", "summary.md")]
    for frame, path in zip((runs, table, detection), paths, strict=False):
        frame.to_csv(path, index=False, lineterminator="\n")
    unmeasured = int(runs["setup_s"].isna().sum())
    text = [
        "# sim2real results summary",
        "",
        "Each run is judged against its own field: the reward it must reach (`optimum`) is its field's expected",
        "optimum rounded (field.json; else the logged optimum). First: the training episodes (compute + execution",
        "minutes) up to and including the first training episode that reached it, means over the runs that did",
        f"(`reached_optimum` of `runs`). Sustained: the first episode from which {options.sustain} consecutive",
        "training episodes reached it. Set-up (`setup_s`, from setup.csv) is never in an episode's compute time.",
        "",
        markdown_table(table[list(LEARNING_TABLE)]),
        "",
        "Test reward of the final greedy policy: mean ± std over the runs (each run's mean over its test",
        "episodes), by the detector's count (`test_reward`) and by ground truth (`test_true_reward`: iterations",
        "whose truly visible count equals the target). Detector precision and recall over every iteration with",
        "ground truth (empty on a real robot).",
        "",
        markdown_table(table[list(RESULT_TABLE)]),
        "",
        "## The detector against ground truth, per case, backend and gap level (all runs' iterations)",
        "",
        markdown_table(detection),
    ]
    if unmeasured:
        notes = [
            f"{unmeasured} run(s) have no setup.csv (written before set-up was measured apart): their set-up is "
            "unknown and their first episode's compute time may include a compile",
            *notes,
        ]
    if notes:
        text += ["", "## Notes", "", *(f"- {note}" for note in notes)]
    paths[-1].write_text("\n".join(text) + "\n")
    return paths
