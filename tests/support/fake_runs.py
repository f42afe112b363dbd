"""Synthetic run directories in the runner's format, for the plotting tests.

The config is composed from the real presets (arena, case, backend); the rows are built and written by the run
format's own builders and writer (:mod:`sim2real.experiment.runformat`), so they have the runner's shape;
test-episode paths are real moves on the case's grid (the oracle's optimal actions, or a random walk for an
unconverged policy). The rewards are made up: a noisy logistic learning curve.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from sim2real.experiment.config.presets import build_params, preset
from sim2real.experiment.factory import build_world
from sim2real.experiment.runformat.columns import EPISODE_COLUMNS, STEP_COLUMNS, GroundTruth, episode_row
from sim2real.experiment.runformat.layout import RunDir
from sim2real.experiment.runformat.tables import CsvTable
from sim2real.sensing.lidar import LidarSpec


@dataclass(frozen=True)
class FakeRunSpec:
    """What a synthetic run looks like.

    Attributes:
        algo, case, backend, seed: identity, as in the config.
        train_episodes, test_episodes: rows per phase.
        learn_at: episode at which the learning curve is half-way to the optimum.
        compute_s: compute seconds per training episode.
        lr: ``cfg.algo.lr``; ``lr_override`` also writes ``algo.lr=<lr>`` to overrides.yaml.
        optimal_test: test episodes follow the oracle's optimal actions (else a random walk).
        init_from: ``cfg.algo.init_from`` (a warm-start source run dir), None for a cold start.
        gap: ``cfg.backend.gap.name`` (``none``: no ``gap=`` override).
        transfer_mode, transfer_source: ``cfg.transfer`` (a fine-tune or zero-shot run and its source run dir,
            also written to ``transfer.json``).
        expected_optimum: written to ``field.json`` when given (the field's expected optimum).
        true_optimum: written to ``field.json`` beside it when given (the field's optimum by ground truth).
        false_pos_prob: chance that an iteration the detector rewards is not rewarded by ground truth (its
            ``true_visible`` is one more than the target): the ground-truth columns fall below ``reward``.
    """

    algo: str = "dqn"
    case: str = "1v1"
    backend: str = "sim"
    seed: int = 0
    train_episodes: int = 30
    test_episodes: int = 3
    learn_at: float = 10.0
    compute_s: float = 0.1
    lr: float = 0.001
    lr_override: bool = False
    optimal_test: bool = True
    init_from: str | None = None
    gap: str = "none"
    transfer_mode: str = "none"
    transfer_source: str | None = None
    expected_optimum: float | None = None
    true_optimum: float | None = None
    false_pos_prob: float = 0.0


def fake_config(spec: FakeRunSpec) -> dict:
    """A resolved config like the runner's ``.hydra/config.yaml``."""
    algo = {"name": spec.algo, "lr": spec.lr, "episodes": spec.train_episodes, "init_from": spec.init_from}
    return {
        "algo": algo,
        "arena": preset("arena", "icra2019"),
        "case": preset("case", spec.case),
        "backend": {**preset("backend", spec.backend), "gap": {"name": spec.gap}},
        "seed": spec.seed,
        "transfer": {"mode": spec.transfer_mode, "source": spec.transfer_source},
    }


def fake_overrides(spec: FakeRunSpec) -> list[str]:
    overrides = [f"algo={spec.algo}", f"case={spec.case}", f"backend={spec.backend}", f"seed={spec.seed}"]
    if spec.lr_override:
        overrides.append(f"algo.lr={spec.lr}")
    if spec.init_from:
        overrides.append(f"algo.init_from={spec.init_from}")
    if spec.gap != "none":
        overrides.append(f"gap={spec.gap}")
    if spec.transfer_mode != "none":
        overrides += [f"transfer.mode={spec.transfer_mode}", f"transfer.source={spec.transfer_source}"]
    return overrides


def _oracle_and_world(config: dict):
    from sim2real.envs.oracle import solve_visibility, visibility_map

    world = build_world(arena=config["arena"], case=config["case"])
    visible = visibility_map(world, build_params(LidarSpec, config["backend"]["lidar"], "backend.lidar"))
    return solve_visibility(world, visible), world, visible


def _episode_actions(rng: np.random.Generator, oracle_actions: tuple[int, ...], optimal: bool) -> list[int]:
    return list(oracle_actions) if optimal else [int(a) for a in rng.integers(0, 4, len(oracle_actions))]


def write_fake_run(run_dir: Path, spec: FakeRunSpec) -> Path:
    """Write a complete synthetic run into ``run_dir`` and return it."""
    rng = np.random.default_rng([spec.seed, len(spec.algo), round(-np.log10(spec.lr) * 100)])
    config = fake_config(spec)
    oracle, world, visible = _oracle_and_world(config)
    paths = RunDir(run_dir)
    paths.config_yaml.parent.mkdir(parents=True, exist_ok=True)
    paths.config_yaml.write_text(yaml.safe_dump(config, sort_keys=False))
    paths.overrides_yaml.write_text(yaml.safe_dump(fake_overrides(spec)))
    rtf = float(config["backend"]["real_time_factor"])
    episodes, steps, wall = [], [], 0.0
    phases = [("train", i) for i in range(spec.train_episodes)] + [("test", i) for i in range(spec.test_episodes)]
    for phase, index in phases:
        progress = 1.0 / (1.0 + np.exp(-(index - spec.learn_at) / 2.0)) if phase == "train" else 1.0
        actions = _episode_actions(rng, oracle.actions, optimal=phase == "test" and spec.optimal_test)
        rows = _steps_of(world, visible, actions, phase, index, rtf, rng, spec.false_pos_prob)
        reward = float(np.clip(np.round(oracle.reward * progress + rng.normal(0, 1.0)), 0, oracle.reward))
        false_pos = int(rng.binomial(int(reward), spec.false_pos_prob)) if spec.false_pos_prob else 0
        if phase == "test":
            reward = float(sum(r["reward"] for r in rows))
            false_pos = sum(int(r["reward"] == 1 and r["true_visible"] != world.case.target) for r in rows)
        exec_s = float(sum(r["exec_s"] for r in rows))
        compute_s = spec.compute_s * (1 + 0.1 * rng.random()) if phase == "train" else 0.01
        wall += compute_s + exec_s  # as the runner's: test episodes keep counting
        labels = {"algo": spec.algo, "case": spec.case, "backend": spec.backend, "seed": spec.seed}
        episodes.append(
            episode_row(
                episode=index, phase=phase, reward=reward, truth=GroundTruth(int(reward) - false_pos, false_pos, 0),
                optimal_reward=oracle.reward, n_iterations=len(rows),
                failed_moves=sum(r["outcome"] != "reached" for r in rows), compute_s=compute_s, exec_s=exec_s,
                reset_s=5.0, wall_s=wall, labels=labels,
            )
        )  # fmt: skip
        steps += rows
    _write_table(paths.episodes_csv, EPISODE_COLUMNS, episodes)
    _write_table(paths.steps_csv, STEP_COLUMNS, steps)
    if spec.expected_optimum is not None:
        record = {"gap": spec.gap, "optimal_reward": oracle.reward, "expected_optimum": spec.expected_optimum}
        if spec.true_optimum is not None:
            record["true_optimum"] = spec.true_optimum
        paths.field_record.write_text(json.dumps(record))
    if spec.transfer_mode != "none":
        paths.transfer_record.write_text(json.dumps({"mode": spec.transfer_mode, "source_run": spec.transfer_source}))
    return run_dir


def _steps_of(
    world, visible, actions, phase: str, episode: int, rtf: float, rng: np.random.Generator, false_pos_prob: float
) -> list[dict]:
    cell = world.grid.cell_of(*world.case.start)
    rows = []
    for t, action in enumerate(actions):
        target = world.grid.neighbour(cell, action)
        outcome = "reached" if world.grid.is_free(target) else "blocked" if world.grid.in_grid(target) else "off_field"
        cell = world.grid.next_cell(cell, action)
        x, y = world.grid.centre(cell)
        seen = int(visible[cell])
        est_x, est_y = x + rng.normal(0, 0.03), y + rng.normal(0, 0.03)
        fooled = seen == world.case.target and false_pos_prob > 0 and rng.random() < false_pos_prob
        rows.append(
            dict(
                episode=episode, phase=phase, t=t, action=action, est_x=est_x, est_y=est_y, true_x=x, true_y=y,
                detected=seen, true_visible=seen + int(fooled), reward=float(seen == world.case.target),
                reached=int(outcome == "reached"), outcome=outcome, exec_s=10.0 / rtf,
            )
        )  # fmt: skip
    return rows


def _write_table(path: Path, columns: tuple[str, ...], rows: list[dict]) -> None:
    table = CsvTable(path, columns)
    for row in rows:
        table.write(row)
    table.close()
