"""Hand-written run dirs (config, overrides, raw episodes.csv lines) for the plotting input tests."""

from __future__ import annotations

from pathlib import Path

import yaml

from sim2real.experiment.runformat.columns import EPISODE_COLUMNS, GROUND_TRUTH_COLUMNS

#: the header of a run written before the ground-truth columns existed: the plots read such runs too (ground truth
#: unknown), so the hand-written lines below stay short
HEADER = ",".join(c for c in EPISODE_COLUMNS if c not in GROUND_TRUTH_COLUMNS)


def episode_line(episode: int, reward: float, phase: str = "train", algo: str = "dqn", seed: int = 0) -> str:
    return f"{episode},{phase},{reward},8.0,10,0,1.0,30.0,0.0,{31.0 * (episode + 1)},{algo},1v1,sim,{seed}"


def write_run(
    run_dir: Path,
    lines: list[str] | None = None,
    *,
    algo: str = "dqn",
    seed: int = 0,
    overrides: list[str] | None = None,
    config_extra: dict | None = None,
    text: str | None = None,
) -> Path:
    """A minimal run dir: config with names and seed, overrides, and episodes.csv from ``lines`` or ``text``."""
    (run_dir / ".hydra").mkdir(parents=True, exist_ok=True)
    config = {"algo": {"name": algo, "lr": 0.001}, "case": {"name": "1v1"}, "backend": {"name": "sim"}, "seed": seed}
    for section, values in (config_extra or {}).items():
        config[section].update(values)
    (run_dir / ".hydra" / "config.yaml").write_text(yaml.safe_dump(config))
    (run_dir / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides or [f"algo={algo}", f"seed={seed}"]))
    if text is None:
        text = "\n".join([HEADER, *(lines or [episode_line(0, 1.0), episode_line(1, 2.0)])]) + "\n"
    (run_dir / "episodes.csv").write_text(text)
    return run_dir
