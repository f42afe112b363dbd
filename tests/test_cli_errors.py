"""Bad overrides stop sim2real-train before anything runs: non-zero exit, the key named, nothing written."""

import pytest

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
    ("output.progress=maybe", "output.progress"),
]


@pytest.mark.parametrize(("override", "key"), BAD_OVERRIDES)
def test_bad_override_exits_non_zero_naming_the_key_and_writes_nothing(train_cli, tmp_path, capsys, override, key):
    run_dir = tmp_path / "run"
    code = train_cli(["algo=dqn", override, "train.episodes=1" if "episodes" not in override else "seed=0",
                      f"hydra.run.dir={run_dir}"])  # fmt: skip
    captured = capsys.readouterr()
    assert code != 0
    assert key in captured.err + captured.out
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
