"""``runs.csv``: one row per run, every per-seed number the summary tables are computed from.

Columns:
    algo, case, backend, variant, gap, seed: the run (variant: its swept values; gap: ``backend.gap.name``).
    train_episodes, test_episodes: its episodes per phase.
    target: the training reward it must reach: its field's optimum, rounded (:func:`.measures.target_reward`).
    episodes_to_optimum, minutes_to_optimum: the paper's measure: training episodes (compute + execution minutes)
        up to and including the first whose reward reached ``target``; empty when none did.
    episodes_to_sustained, minutes_to_sustained: the same for the first episode *from which* ``sustain``
        consecutive training episodes reached it (``sustain`` column); empty when that never happened.
    compute_s_per_episode, exec_s_per_episode: mean seconds per training episode.
    setup_s, compile_s: wall seconds of set-up and of compiling over every process of the run (``setup.csv``,
        never part of an episode); empty for a run written before set-up was measured apart.
    test_reward, test_true_reward: mean test reward by the detector and by ground truth (empty without one).
    optimum, true_optimum: the field's optimum of each reward (unrounded; :mod:`.measures`).
    detector_rewarded, true_rewarded, true_pos: the detector's confusion over all its episodes with ground truth,
        iterations (precision = true_pos / detector_rewarded, recall = true_pos / true_rewarded).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from sim2real.analysis.groups import RunGroup
from sim2real.analysis.measures import (
    confusion,
    episode_seconds,
    or_nan,
    reaching,
    run_gap,
    run_optimum,
    run_true_optimum,
    setup_seconds,
    target_reward,
)
from sim2real.analysis.runs import Run

RUN_COLUMNS = (
    "algo", "case", "backend", "variant", "gap", "seed", "train_episodes", "test_episodes", "target",
    "episodes_to_optimum", "minutes_to_optimum", "sustain", "episodes_to_sustained", "minutes_to_sustained",
    "compute_s_per_episode", "exec_s_per_episode", "setup_s", "compile_s", "test_reward", "test_true_reward",
    "optimum", "true_optimum", "detector_rewarded", "true_rewarded", "true_pos",
)  # fmt: skip


def _mean(values: pd.Series) -> float:
    return float(values.mean()) if len(values) and values.notna().any() else float("nan")


def run_outcome(run: Run, variant: str, sustain: int) -> dict:
    """The :data:`RUN_COLUMNS` of one run (see the module docstring)."""
    target = target_reward(run)
    first = reaching(run, target, "total")
    held = reaching(run, target, "total", sustain=sustain)
    train, test = run.train, run.test
    seconds = episode_seconds(run, "compute")
    setup, compiling = setup_seconds(run)
    detector, truth, true_pos = confusion(run.episodes).counts()
    return {
        "algo": run.algo, "case": run.case, "backend": run.backend, "variant": variant, "gap": run_gap(run),
        "seed": run.seed, "train_episodes": len(train), "test_episodes": len(test), "target": target,
        "episodes_to_optimum": or_nan(first.episodes), "minutes_to_optimum": or_nan(first.minutes),
        "sustain": sustain, "episodes_to_sustained": or_nan(held.episodes),
        "minutes_to_sustained": or_nan(held.minutes),
        "compute_s_per_episode": float(np.mean(seconds)) if len(seconds) else float("nan"),
        "exec_s_per_episode": _mean(train["exec_s"]), "setup_s": setup, "compile_s": compiling,
        "test_reward": _mean(test["reward"]), "test_true_reward": _mean(test["true_reward"]),
        "optimum": run_optimum(run), "true_optimum": run_true_optimum(run),
        "detector_rewarded": detector, "true_rewarded": truth, "true_pos": true_pos,
    }  # fmt: skip


def run_table(groups: list[RunGroup], sustain: int) -> pd.DataFrame:
    """One row per run of every group, in group order, then by seed."""
    rows = [run_outcome(run, group.key.variant_label, sustain) for group in groups for run in group.runs]
    return pd.DataFrame(rows, columns=list(RUN_COLUMNS))


def read_run_table(path) -> pd.DataFrame:
    """``runs.csv`` as :func:`run_table` made it (an empty variant is an empty string, not NaN)."""
    table = pd.read_csv(path)
    for column in ("variant", "gap"):
        table[column] = table[column].fillna("").astype(str)
    return table
