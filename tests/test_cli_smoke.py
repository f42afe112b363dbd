"""sim2real-train end to end in this process: every algorithm, case and backend, two training episodes."""

import dataclasses

import pandas as pd
import pytest
import yaml

from sim2real.experiment.runformat.columns import EPISODE_COLUMNS, STEP_COLUMNS

#: overrides that keep each algorithm's smoke run short (only keys its params class has are applied)
FAST = {
    "dqn": {"hidden_sizes": "[16,16]", "buffer_size": "100", "batch_size": "8"},
    "pilco": {
        "random_episodes": "1",
        "model_iterations": "5",
        "policy_iterations": "3",
        "particles": "4",
        "hidden": "[16,16]",
        "policy_hidden": "[8]",
    },
}


def available_algorithms() -> list[str]:
    from sim2real.agents.registry import ALGORITHMS

    return sorted(ALGORITHMS)


def fast_overrides(algo: str) -> list[str]:
    from sim2real.agents.registry import params_class

    fields = {f.name for f in dataclasses.fields(params_class(algo))}
    return [f"algo.{key}={value}" for key, value in FAST.get(algo, {}).items() if key in fields]


@pytest.mark.parametrize("backend", ["sim", "twin"])
@pytest.mark.parametrize("case", ["1v1", "1v2"])
@pytest.mark.parametrize("algo", available_algorithms())
def test_smoke_run_writes_both_csvs_and_the_config(train_cli, tmp_path, algo, case, backend):
    run_dir = tmp_path / "run"
    args = [f"algo={algo}", f"case={case}", f"backend={backend}", "train.episodes=2", "eval.episodes=1", "seed=1"]
    assert train_cli([*args, *fast_overrides(algo), f"hydra.run.dir={run_dir}"]) == 0
    episodes = pd.read_csv(run_dir / "episodes.csv")
    steps = pd.read_csv(run_dir / "steps.csv")
    assert tuple(episodes.columns) == EPISODE_COLUMNS
    assert tuple(steps.columns) == STEP_COLUMNS
    assert list(episodes["phase"]) == ["train", "train", "test"]
    assert list(episodes["episode"]) == [0, 1, 0]
    assert set(episodes["algo"]) == {algo} and set(episodes["case"]) == {case}
    assert set(episodes["backend"]) == {backend} and set(episodes["seed"]) == {1}
    assert len(steps) == episodes["n_iterations"].sum() == 30
    config = yaml.safe_load((run_dir / ".hydra" / "config.yaml").read_text())
    assert (config["algo"]["name"], config["case"]["name"], config["backend"]["name"]) == (algo, case, backend)
    assert (run_dir / "checkpoint.pt").is_file()


def test_default_run_dir_names_algo_case_backend_and_seed(train_cli, tmp_path):
    assert train_cli(["algo=random", "backend=twin", "seed=4", "train.episodes=1", "eval.episodes=0"]) == 0
    (run_dir,) = (tmp_path / "outputs" / "runs").glob("*/*")
    assert run_dir.name.endswith("_random_1v2_twin_s4")
    assert len(pd.read_csv(run_dir / "episodes.csv")) == 1


def test_basic_launcher_multirun_gives_one_dir_per_job(train_cli, tmp_path):
    sweep = tmp_path / "sweep"
    args = ["-m", "algo=random", "seed=0,1", "train.episodes=1", "eval.episodes=0", f"hydra.sweep.dir={sweep}"]
    assert train_cli(args) == 0
    assert sorted(p.name for p in sweep.iterdir() if p.is_dir()) == ["0_random_1v2_sim_s0", "1_random_1v2_sim_s1"]
    overrides = yaml.safe_load((sweep / "1_random_1v2_sim_s1" / ".hydra" / "overrides.yaml").read_text())
    assert "seed=1" in overrides
