"""The compiled simulator writes the rows the old numpy simulator wrote, for fixed seeds on sim and the twin.

Two references, each catching what the other cannot:

- golden files (``tests/data/golden_runs``), recorded by ``support.golden_runs`` from the code before the step was
  compiled: whole runs through the CLI (random and DQL agents), compared cell for cell;
- the old sensing functions kept verbatim in ``support.reference_sensing``: the new kernels must equal them bit
  for bit on random poses, and the env driven by either must give identical observations and info, on every gap
  preset in ``conf/gap`` (so presets added after the golden files were recorded are covered too).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support import reference_sensing as reference
from support.golden_runs import COMMON, CONFIGS, GOLDEN_DIR, read_rows

import sim2real.envs.arena_env as arena_env_module
import sim2real.robots.sim as sim_module
from sim2real.core.types import Pose2D
from sim2real.experiment.config.presets import preset
from sim2real.experiment.factory import build_arena_env
from sim2real.robots import gap_effects
from sim2real.sensing import detection, lidar, visibility

GAP_PRESETS = sorted(p.stem for p in (Path(__file__).parents[1] / "conf" / "gap").glob("*.yaml"))


def twin(gap: str, seed: int) -> dict:
    """The twin preset with gap preset ``gap`` drawn from ``seed``."""
    return {**preset("backend", "twin"), "gap": {**preset("gap", "none"), **preset("gap", gap), "seed": seed}}


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_a_golden_run_writes_the_recorded_rows(name, train_cli, tmp_path):
    assert train_cli([*CONFIGS[name], *COMMON, f"hydra.run.dir={tmp_path / 'run'}"]) == 0
    for table in ("steps", "episodes"):
        expected = read_rows(GOLDEN_DIR / f"{name}.{table}.csv")
        got = read_rows(tmp_path / "run" / f"{table}.csv")
        columns = list(expected[0])  # columns added since the recording are not compared
        assert [{c: row[c] for c in columns} for row in got] == expected, f"{name}: {table}.csv differs"


def _random_poses(rng: np.random.Generator, count: int) -> list[Pose2D]:
    """Poses over and a little beyond the 8 x 5 m field (inside obstacles and outside the walls too)."""
    return [Pose2D(rng.uniform(-0.5, 8.5), rng.uniform(-0.5, 5.5), rng.uniform(-4.0, 4.0)) for _ in range(count)]


@pytest.mark.parametrize("backend", ["sim", *(f"twin-{gap}" for gap in GAP_PRESETS)])
def test_the_kernels_equal_the_old_functions_bit_for_bit(backend):
    values = "sim" if backend == "sim" else twin(backend.removeprefix("twin-"), seed=3)
    env = build_arena_env(case="1v2", backend=values)
    field, arena = env.backend.field, env.world.arena
    rng = np.random.default_rng(0)
    detections = 0
    for i, pose in enumerate(_random_poses(rng, 200)):
        angles = lidar.beam_angles(field.lidar.angle_min, field.lidar.angle_increment, field.lidar.beams) + pose.yaw
        old = reference.cast_rays((pose.x, pose.y), angles, field.scene, field.lidar.range_max)
        new = lidar.cast_rays((pose.x, pose.y), angles, field.scene, field.lidar.range_max)
        assert np.array_equal(old[0], new[0]) and np.array_equal(old[1], new[1])
        old_scan, old_hits = reference.simulate_scan(field.lidar, pose, field.scene, np.random.default_rng(i))
        new_scan, new_hits = lidar.simulate_scan(field.lidar, pose, field.scene, np.random.default_rng(i))
        assert np.array_equal(old_scan.ranges, new_scan.ranges, equal_nan=True)
        assert np.array_equal(old_hits, new_hits)
        n_static, n_enemies = field.n_static, len(field.enemies)
        assert reference.visible_enemies(old_hits, n_static, n_enemies, 3) == visibility.visible_enemies(
            new_hits, n_static, n_enemies, 3
        )
        old_scan = reference.field_scan(old_scan, field, np.random.default_rng(i + 1))
        new_scan = gap_effects.field_scan(new_scan, field, np.random.default_rng(i + 1))
        assert np.array_equal(old_scan.ranges, new_scan.ranges, equal_nan=True)
        fused, fused_hits = gap_effects.sense_field(field, pose, np.random.default_rng(i), np.random.default_rng(i + 1))
        assert np.array_equal(old_scan.ranges, fused.ranges, equal_nan=True) and np.array_equal(old_hits, fused_hits)
        estimate = Pose2D(pose.x + rng.normal(0, 0.05), pose.y + rng.normal(0, 0.05), pose.yaw + rng.normal(0, 0.02))
        old_found = reference.detect_enemies(old_scan, estimate, arena, env.lidar, env.detection_params)
        new_found = detection.detect_enemies(old_scan, estimate, arena, env.lidar, env.detection_params)
        assert np.array_equal(old_found.positions, new_found.positions)
        assert np.array_equal(old_found.radii, new_found.radii)
        detections += old_found.count
    assert detections > 50  # the comparison saw enemies, not only empty scans


def test_the_detector_equals_the_old_one_on_long_walls_and_other_beam_counts():
    """Groups of more than 129 points (the pairwise sum's recursion), a 1000-beam and a 90-degree LiDAR."""
    env = build_arena_env(case="1v2", backend="sim")
    rng = np.random.default_rng(1)
    for spec in (lidar.LidarSpec(beams=1000), lidar.LidarSpec(beams=181, fov_deg=90.0), lidar.LidarSpec(beams=3)):
        for i, pose in enumerate(_random_poses(rng, 60)):
            scan, _ = reference.simulate_scan(spec, pose, env.backend.scene, np.random.default_rng(i))
            old = reference.detect_enemies(scan, pose, env.world.arena, spec, env.detection_params)
            new = detection.detect_enemies(scan, pose, env.world.arena, spec, env.detection_params)
            assert np.array_equal(old.positions, new.positions) and np.array_equal(old.radii, new.radii)


def _old_sense_field(field, robot, rng, gap_rng):
    """What the simulator's step did before: the LiDAR's scan, then the field's effects on it."""
    scan, hits = reference.simulate_scan(field.lidar, robot, field.scene, rng)
    return reference.field_scan(scan, field, gap_rng), hits


def _rows(env, seed: int, episodes: int) -> list[tuple]:
    """Every observation and info value of ``episodes`` episodes of seeded random moves."""
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    out = [(obs.tobytes(), tuple(info.items()))]
    for _ in range(episodes):
        for _ in range(env.episode_length):
            obs, reward, _, _, info = env.step(int(rng.integers(4)))
            out.append((obs.tobytes(), reward, tuple(info.items())))
        obs, info = env.reset()
        out.append((obs.tobytes(), tuple(info.items())))
    return out


@pytest.mark.parametrize("backend", ["sim", *(f"twin-{gap}" for gap in GAP_PRESETS)])
@pytest.mark.parametrize("case", ["1v1", "1v2"])
def test_the_env_gives_the_old_rows_on_sim_and_every_gap_preset(backend, case, monkeypatch):
    values = "sim" if backend == "sim" else twin(backend.removeprefix("twin-"), seed=2)
    new = _rows(build_arena_env(case=case, backend=values), seed=4, episodes=12)
    monkeypatch.setattr(sim_module, "sense_field", _old_sense_field)
    monkeypatch.setattr(sim_module, "visible_enemies", reference.visible_enemies)
    monkeypatch.setattr(arena_env_module, "detect_enemies", reference.detect_enemies)
    old = _rows(build_arena_env(case=case, backend=values), seed=4, episodes=12)
    assert new == old
