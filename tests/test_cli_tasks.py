"""``sim2real-train task=<name>``: Gymnasium tasks through the same runner, CSV files, checkpoints and plots."""

import gymnasium as gym
import pandas as pd
import pytest
from hydra import compose, initialize_config_module
from omegaconf import OmegaConf

from sim2real.envs.gym_task import DiscretisedActions, TaskParams
from sim2real.experiment.config.schema import packaged_options, register_configs
from sim2real.experiment.factory import build_env, build_run, validate
from sim2real.experiment.runformat.columns import EPISODE_COLUMNS, STEP_COLUMNS
from sim2real.experiment.runner.run import RunStopped, run_training

register_configs()
TIMED = ["compute_s", "wall_s"]


def compose_train(overrides: list[str]):
    with initialize_config_module(version_base="1.3", config_module="sim2real.conf"):
        return compose("config", overrides=overrides)


@pytest.mark.parametrize("option", packaged_options("task"))
def test_every_task_option_validates_and_builds_its_env(option):
    cfg = compose_train([f"task={option}"])
    sections = validate(cfg)
    assert isinstance(sections.task, TaskParams) and sections.task.name == option
    env = build_env(sections)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    env.close()


def test_cartpole_runs_dqn_and_random_through_the_runner(train_cli, tmp_path):
    for algo in ("random", "dqn"):
        run_dir = tmp_path / algo
        fast = ["algo.hidden_sizes=[16,16]", "algo.batch_size=8"] if algo == "dqn" else []
        args = ["task=cartpole", f"algo={algo}", "train.episodes=3", "eval.episodes=2", *fast]
        assert train_cli([*args, f"hydra.run.dir={run_dir}"]) == 0
        episodes, steps = pd.read_csv(run_dir / "episodes.csv"), pd.read_csv(run_dir / "steps.csv")
        assert tuple(episodes.columns) == EPISODE_COLUMNS and tuple(steps.columns) == STEP_COLUMNS
        assert list(episodes["phase"]) == ["train"] * 3 + ["test"] * 2
        assert set(episodes["case"]) == {"cartpole"} and set(episodes["backend"]) == {"gym"}
        assert (episodes["optimal_reward"] == 500).all()
        assert steps["est_x"].isna().all() and steps["detected"].isna().all()  # no arena fields
        assert len(steps) == episodes["n_iterations"].sum() == episodes["reward"].sum()  # +1 per step
        assert episodes["exec_s"].tolist() == pytest.approx((0.02 * episodes["n_iterations"]).tolist())


def test_pendulum_box_actions_are_logged_as_torques(train_cli, tmp_path):
    run_dir = tmp_path / "run"
    args = ["task=pendulum", "algo=random", "train.episodes=1", "eval.episodes=0", "task.episode_length=15"]
    assert train_cli([*args, f"hydra.run.dir={run_dir}"]) == 0
    steps = pd.read_csv(run_dir / "steps.csv")
    assert len(steps) == 15 and steps["action"].between(-2, 2).all() and steps["action"].nunique() > 1
    assert pd.read_csv(run_dir / "episodes.csv")["optimal_reward"].isna().all()  # unknown optimum: empty


def test_default_run_dir_names_the_task(train_cli, tmp_path):
    args = ["task=pendulum", "algo=random", "seed=2", "train.episodes=1", "eval.episodes=0", "task.episode_length=5"]
    assert train_cli(args) == 0
    (run_dir,) = (tmp_path / "outputs" / "runs").glob("*/*")
    assert run_dir.name.endswith("_random_pendulum_gym_s2")  # <algo>_<case>_<backend> as on the arena


class InterruptAt(gym.Wrapper):
    """Raises KeyboardInterrupt (Ctrl-C) at the ``at``-th step of the env's life, mid-episode."""

    def __init__(self, env: gym.Env, at: int) -> None:
        super().__init__(env)
        self.at, self.steps = at, 0

    def step(self, action):
        self.steps += 1
        if self.steps == self.at:
            raise KeyboardInterrupt
        return self.env.step(action)


def test_a_stopped_task_run_resumes_to_the_uninterrupted_rows(train_cli, tmp_path):
    args = ["task=cartpole", "algo=dqn", "algo.hidden_sizes=[16,16]", "algo.batch_size=8", "seed=3"]
    args += ["train.episodes=4", "eval.episodes=1"]
    reference, run_dir = tmp_path / "reference", tmp_path / "run"
    assert train_cli([*args, f"hydra.run.dir={reference}"]) == 0
    steps_in_two = int(pd.read_csv(reference / "episodes.csv")["n_iterations"][:2].sum())
    cfg = compose_train(args)
    (run_dir / ".hydra").mkdir(parents=True)
    OmegaConf.save(cfg, run_dir / ".hydra" / "config.yaml")
    spec, env, agent = build_run(cfg, run_dir)
    with pytest.raises(RunStopped):  # Ctrl-C in the middle of the third episode
        run_training(spec, InterruptAt(env, steps_in_two + 3), agent)
    assert len(pd.read_csv(run_dir / "episodes.csv")) == 2
    assert train_cli([f"resume={run_dir}"]) == 0
    for name in ("episodes.csv", "steps.csv"):
        expected = pd.read_csv(reference / name).drop(columns=TIMED, errors="ignore")
        pd.testing.assert_frame_equal(pd.read_csv(run_dir / name).drop(columns=TIMED, errors="ignore"), expected)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["task=cartpole", "task.env_id=NoSuchEnv-v9"], "task.env_id = 'NoSuchEnv-v9' is not a registered"),
        (["task=pendulum", "algo=dqn"], "task.discrete_actions"),
        (["task=pendulum", "task.step_s=-1"], "task.step_s = -1.0"),
        (["task=cartpole", "task.discrete_actions=3", "algo=random"], "needs a bounded Box action space"),
        (["task=pendulum", "+task.env_kwargs.g=nope", "algo=random"], "task=pendulum"),
    ],
)
def test_bad_task_settings_name_the_key_and_leave_no_run_dir(run_train, tmp_path, args, message):
    result = run_train([*args, "train.episodes=1", f"hydra.run.dir={tmp_path / 'run'}"], timeout=60)
    assert result.returncode == 2, result.stderr
    assert message in result.stderr
    assert not (tmp_path / "run").exists()


def test_discretised_actions_cover_the_box_bounds():
    env = DiscretisedActions(gym.make("Pendulum-v1"), 5)
    assert env.action_space.n == 5
    assert [float(env.action(k)[0]) for k in range(5)] == [-2.0, -1.0, 0.0, 1.0, 2.0]
