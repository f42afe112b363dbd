"""Sweeps with hydra-joblib-launcher: parallel jobs in worker processes, each job reseeded."""

import pandas as pd

TIMED = ["compute_s", "wall_s"]


def job_dirs(sweep):
    return sorted(p for p in sweep.iterdir() if p.is_dir())


def test_two_job_joblib_multirun_in_parallel_workers(run_train, tmp_path):
    sweep = tmp_path / "sweep"
    args = ["-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "algo=random", "seed=0,1",
            "train.episodes=2", "eval.episodes=1", f"hydra.sweep.dir={sweep}"]  # fmt: skip
    result = run_train(args, timeout=240)
    assert result.returncode == 0, result.stderr
    assert "Joblib.Parallel(n_jobs=2" in result.stdout + result.stderr
    jobs = job_dirs(sweep)
    assert [p.name for p in jobs] == ["0_random_1v2_sim_s0", "1_random_1v2_sim_s1"]
    assert [len(pd.read_csv(job / "episodes.csv")) for job in jobs] == [3, 3]
    assert (sweep / "multirun.yaml").is_file()


def test_jobs_sharing_a_process_are_reseeded(train_cli, tmp_path):
    """n_jobs=1 runs both jobs in one process, as a reused loky worker would: global RNG state must not leak."""
    sweep = tmp_path / "sweep"
    args = ["-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=1", "algo=dqn", "algo.hidden_sizes=[16,16]",
            "seed=3,3", "train.episodes=3", "eval.episodes=1", f"hydra.sweep.dir={sweep}"]  # fmt: skip
    assert train_cli(args) == 0
    first, second = (pd.read_csv(job / "episodes.csv").drop(columns=TIMED) for job in job_dirs(sweep))
    assert len(first) == 4
    pd.testing.assert_frame_equal(first, second)
