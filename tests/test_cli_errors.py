"""Bad overrides stop sim2real-train before anything runs: non-zero exit, the key named, nothing written."""

import os

import pytest

#: one thread more than the bound: harmless if it were accepted (a value that exhausts threads never is tested)
TOO_MANY_THREADS = 4 * (os.cpu_count() or 1) + 1

BAD_OVERRIDES = [
    ("algo.lr=-0.1", "algo.lr"),
    ("algo.eps_train=1.5", "algo.eps_train"),
    ("algo.gamma=2", "algo.gamma"),
    ("train.episodes=0", "train.episodes"),
    ("eval.episodes=-1", "eval.episodes"),
    ("algo.lr=fast", "algo.lr"),
    ("algo.hidden_sizes=[a]", "algo.hidden_sizes"),
    ("algo.foo=1", "algo.foo"),
    ("+algo.foo=1", "foo"),
    ("seed=abc", "seed"),
    ("backend.real_time_factor=0", "backend.real_time_factor"),
    ("backend.nav_failure_prob=2", "backend.nav_failure_prob"),
    ("backend.lidar.beams=many", "backend.lidar.beams"),
    ("case.target=5", "case.target"),
    ("case.start=[0.5]", "case.start"),
    ("arena.cell_size=-1", "arena.cell_size"),
    ("detection.min_points=1", "detection.min_points"),
    ("torch_threads=0", "torch_threads"),
    (f"torch_threads={TOO_MANY_THREADS}", f"torch_threads = {TOO_MANY_THREADS} must be at most"),
    ("algo.lr=1e308", "algo.lr = 1e+308 must be at most 1 (larger Adam steps overflow"),
    ("algo.lr=2", "algo.lr = 2.0 must be at most 1"),
    ("output.progress=maybe", "output.progress"),
    # NaN and inf pass "x <= 0" checks: refused everywhere a number must be finite, naming the full key
    ("algo.lr=nan", "algo.lr = nan must be a finite number"),
    ("algo.lr=inf", "algo.lr = inf must be a finite number"),
    ("backend.real_time_factor=nan", "backend.real_time_factor = nan must be a finite number"),
    ("backend.localisation_noise=nan", "backend.localisation_noise = nan must be a finite number"),
    ("backend.stop_noise=inf", "backend.stop_noise = inf must be a finite number"),
    ("backend.lidar.range_max=nan", "backend.lidar.range_max = nan must be a finite number"),
    ("detection.max_radius=nan", "detection.max_radius = nan must be a finite number"),
    ("arena.cell_size=nan", "arena.cell_size = nan must be a finite number"),
    ("case.start=[0.5,nan]", "case.start[1] = nan must be a finite number"),
    ("seed=-1", "seed = -1 must lie in 0..4294967295"),
    ("seed=18446744073709551617", "seed = 18446744073709551617 must lie in"),
    ("algo.buffer_size=100000000000", "algo.buffer_size = 100000000000 transitions would take about"),
    ("arena.cell_size=0.001", "arena.cell_size = 0.001 m gives 5000 x 8000 = 40,000,000 cells"),
    ("backend.refused_move_s=-1", "backend.refused_move_s"),
    (
        "case.enemies=[[4.5,1.0,90.0],[4.7,1.0,90.0]]",
        "case.enemies[1] = [4.7, 1.0, 90.0]: the enemy overlaps case.enemies[0]",
    ),
]


@pytest.mark.parametrize(("override", "key"), BAD_OVERRIDES)
def test_bad_override_exits_non_zero_naming_the_key_and_writes_nothing(train_cli, tmp_path, capsys, override, key):
    run_dir = tmp_path / "run"
    code = train_cli(["algo=dqn", override, "train.episodes=1" if "episodes" not in override else "seed=0",
                      f"hydra.run.dir={run_dir}"])  # fmt: skip
    captured = capsys.readouterr()
    assert code != 0
    assert key in captured.err + captured.out
    assert "Traceback" not in captured.err + captured.out
    assert not run_dir.exists()
    assert not list(tmp_path.rglob("*.csv"))


def test_unknown_option_lists_the_available_ones(train_cli, capsys):
    assert train_cli(["algo=nope"]) != 0
    captured = capsys.readouterr()
    assert "algo/nope" in captured.err + captured.out and "dqn" in captured.err + captured.out


def test_exit_code_and_message_from_the_real_process(run_train, tmp_path):
    result = run_train(["algo=dqn", "algo.lr=-1", f"hydra.run.dir={tmp_path / 'run'}"], timeout=60)
    assert result.returncode == 2
    assert "configuration error" in result.stderr and "algo.lr = -1.0 must be positive" in result.stderr
    assert not (tmp_path / "run").exists()


def test_resume_of_a_dir_that_is_no_run_fails_clearly(train_cli, tmp_path, capsys):
    assert train_cli([f"resume={tmp_path}"]) == 2
    assert "config.yaml does not exist" in capsys.readouterr().err


def test_rect_messages_are_rounded_plain_numbers(train_cli, tmp_path, capsys):
    """Map-derived rectangles used to print as Rect(x_min=np.float64(0.0), ... 8.100000000000001)."""
    from sim2real.world.arena import arena_from_spec
    from sim2real.world.rosmap import write_ros_map

    write_ros_map(arena_from_spec("field", [8.0, 5.0], {"O4": [3.5, 2.375, 4.5, 2.625]}), tmp_path / "maps")
    map_yaml = tmp_path / "maps" / "field.yaml"
    args = ["algo=random", "case=1v1", "arena=rosmap", f"arena.map_yaml={map_yaml}", "case.enemies=[[4.0,2.5,0.0]]"]
    assert train_cli([*args, f"hydra.run.dir={tmp_path / 'run'}"]) == 2
    err = capsys.readouterr().err
    assert "np.float64" not in err and "00000001" not in err
    assert "the enemy overlaps obstacle M" in err and "(x 3.5..4.5 m, y 2.35..2.65 m)" in err  # map pixels: 5 cm
