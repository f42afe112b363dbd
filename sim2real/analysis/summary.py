"""``summary.csv`` and ``summary.md``: one row per algo x case x backend x variant.

Columns:
    algo, case, backend, variant: the group (variant: swept values other than the seed, e.g. ``lr=0.01``).
    runs, seeds: number of runs and their seeds (``0 1 2``).
    train_episodes: mean training episodes per run.
    optimal_reward: the oracle optimum of the case.
    reached_optimum: runs whose training reward reached the optimum at least once.
    episodes_to_optimum, episodes_to_optimum_std: training episodes up to and including the first optimal one,
        mean and std over the runs that reached it (empty when none did).
    minutes_to_optimum: compute + execution minutes up to then, mean over those runs.
    compute_s_per_episode, exec_s_per_episode: mean seconds per training episode over all runs.
    test_episodes, test_reward_mean, test_reward_std: pooled test episodes of all runs (std with ddof 1).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from sim2real.analysis.evaluation import mean_and_std, pooled_test_rewards
from sim2real.analysis.groups import RunGroup
from sim2real.analysis.measures import reaching

SUMMARY_COLUMNS = (
    "algo", "case", "backend", "variant", "runs", "seeds", "train_episodes", "optimal_reward", "reached_optimum",
    "episodes_to_optimum", "episodes_to_optimum_std", "minutes_to_optimum", "compute_s_per_episode",
    "exec_s_per_episode", "test_episodes", "test_reward_mean", "test_reward_std",
)  # fmt: skip


def _mean(values: list[float]) -> float:
    return float(np.mean(values)) if values else float("nan")


def summary_row(group: RunGroup) -> dict:
    """The summary numbers of one group (see the module docstring)."""
    optimum = group.optimal_reward
    hits = (
        [r for r in (reaching(run, optimum, "total") for run in group.runs) if r.reached] if optimum is not None else []
    )
    episodes = [float(h.episodes) for h in hits if h.episodes is not None]
    train = pd.concat([run.train for run in group.runs])
    tests = pooled_test_rewards(group)
    test_mean, test_std = mean_and_std(tests) if len(tests) else (float("nan"), float("nan"))
    return {
        "algo": group.key.algo,
        "case": group.key.case,
        "backend": group.key.backend,
        "variant": group.key.variant_label,
        "runs": len(group.runs),
        "seeds": " ".join(str(s) for s in group.seeds),
        "train_episodes": _mean([len(run.train) for run in group.runs]),
        "optimal_reward": optimum if optimum is not None else float("nan"),
        "reached_optimum": len(hits),
        "episodes_to_optimum": _mean(episodes),
        "episodes_to_optimum_std": float(np.std(episodes, ddof=1)) if len(episodes) > 1 else float("nan"),
        "minutes_to_optimum": _mean([h.minutes for h in hits if h.minutes is not None]),
        "compute_s_per_episode": float(train["compute_s"].mean()) if len(train) else float("nan"),
        "exec_s_per_episode": float(train["exec_s"].mean()) if len(train) else float("nan"),
        "test_episodes": len(tests),
        "test_reward_mean": test_mean,
        "test_reward_std": test_std,
    }


def summary_table(groups: list[RunGroup]) -> pd.DataFrame:
    """One row per group, columns :data:`SUMMARY_COLUMNS`."""
    return pd.DataFrame([summary_row(g) for g in groups], columns=list(SUMMARY_COLUMNS))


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


def write_summary(groups: list[RunGroup], out_dir: Path, notes: list[str]) -> list[Path]:
    """Write summary.csv and summary.md (the table plus ``notes``: figure notes and warnings)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    table = summary_table(groups)
    csv_path, md_path = out_dir / "summary.csv", out_dir / "summary.md"
    table.to_csv(csv_path, index=False, lineterminator="\n")
    text = [
        "# sim2real results summary",
        "",
        "Episodes and minutes to optimum: training episodes (and compute + execution minutes) up to and including",
        "the first training episode whose reward reached the oracle optimum; means over the runs that reached it",
        "(`reached_optimum` of `runs`). Compute and execution: mean seconds per training episode. Test reward:",
        "mean and standard deviation over all test episodes of all runs.",
        "",
        markdown_table(table),
    ]
    if notes:
        text += ["", "## Notes", "", *(f"- {note}" for note in notes)]
    md_path.write_text("\n".join(text) + "\n")
    return [csv_path, md_path]
