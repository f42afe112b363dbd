"""sim2real-train algo=pilco end to end: three-episode smoke runs, kill-and-resume, warm start from another run."""

import subprocess

import pandas as pd
import pytest
from support.cli import killed_train, start_train

#: small networks and few iterations: the smoke runs check wiring, not learning
FAST = [
    "algo.model_iterations=20",
    "algo.policy_iterations=5",
    "algo.particles=6",
    "algo.hidden=[32,32]",
    "algo.policy_hidden=[16]",
]
TIMED = ["compute_s", "wall_s"]  # measured clocks: the only columns that differ between two runs


@pytest.mark.parametrize("case", ["1v1", "1v2"])
def test_three_episode_smoke_run(train_cli, tmp_path, case):
    run_dir = tmp_path / "run"
    args = ["algo=pilco", f"case={case}", "train.episodes=3", "eval.episodes=1", *FAST, f"hydra.run.dir={run_dir}"]
    assert train_cli(args) == 0
    episodes = pd.read_csv(run_dir / "episodes.csv")
    assert list(episodes["phase"]) == ["train"] * 3 + ["test"]
    assert set(episodes["algo"]) == {"pilco"} and set(episodes["case"]) == {case}
    assert episodes["compute_s"].iloc[2] > episodes["compute_s"].iloc[0]  # episode 3 learns, episode 1 is random
    assert (run_dir / "checkpoint.pt").is_file()


#: CMA-ES instead of Adam: its generations draw from the agent's own generators, so a resumed run is exact too
CMAES = ["algo.optimizer=cmaes", "algo.cmaes_generations=4", "algo.cmaes_popsize=6"]


def _args(extra: list[str]) -> list[str]:
    return ["algo=pilco", "case=1v1", "backend=twin", "seed=3", "train.episodes=6", "eval.episodes=2", *FAST, *extra]


def _start(run_dir, cwd, extra: list[str]) -> subprocess.Popen:
    return start_train(_args(extra), run_dir, cwd)


@pytest.mark.parametrize("extra", [[], CMAES], ids=["adam", "cmaes"])
def test_killed_run_resumes_to_the_uninterrupted_rows(train_cli, tmp_path, extra):
    reference_dir, run_dir = tmp_path / "reference", tmp_path / "run"
    reference = _start(reference_dir, tmp_path, extra)
    assert killed_train(_args(extra), run_dir, tmp_path, after_step_rows=3 * 10 + 2) == 32  # 3 episodes, 2 steps
    assert len(pd.read_csv(run_dir / "episodes.csv")) == 3  # one of them learned
    assert train_cli([f"resume={run_dir}"]) == 0
    _, err = reference.communicate(timeout=180)
    assert reference.returncode == 0, err
    for name in ("episodes.csv", "steps.csv"):
        expected = pd.read_csv(reference_dir / name).drop(columns=TIMED, errors="ignore")
        got = pd.read_csv(run_dir / name).drop(columns=TIMED, errors="ignore")
        pd.testing.assert_frame_equal(got, expected)


def test_init_from_seeds_the_data_set_from_an_earlier_run(train_cli, tmp_path):
    first = tmp_path / "sim_run"
    assert (
        train_cli(["algo=pilco", "case=1v1", "train.episodes=2", "eval.episodes=0", *FAST, f"hydra.run.dir={first}"])
        == 0
    )
    second = tmp_path / "twin_run"
    args = ["algo=pilco", "case=1v1", "backend=twin", "train.episodes=1", "eval.episodes=0", *FAST]
    assert train_cli([*args, f"algo.init_from={first}", "algo.init_model=true", f"hydra.run.dir={second}"]) == 0
    # two seeded episodes end the random phase: the only episode of the second run already learns (read from its
    # diagnostics, not from how long the episode took, which depends on the machine)
    diagnostics = pd.read_json(second / "diagnostics.jsonl", lines=True)
    assert len(diagnostics) == 1 and diagnostics["learned"].iloc[0] == 1.0
    import torch

    state = torch.load(second / "checkpoint.pt", weights_only=False)["agent"]
    assert len(state["episodes"]) == 3
