"""The typed seams generic code uses: every registered algorithm is an AlgorithmParams with an AgentFactory, a
warm start reaches an agent as plain columns (and only a WarmStartable one), the env says whether its clock is
measured, and validation yields typed sections (the backend's too) before anything is built."""

from __future__ import annotations

import dataclasses
import inspect
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from hydra import compose, initialize_config_module

from sim2real.agents.base import RecordedRun, WarmStartable, WarmStartSettings
from sim2real.agents.random_agent import RandomAgent
from sim2real.agents.registry import ALGORITHMS, agent_factory, params_class
from sim2real.envs.capabilities import MeasuredClock
from sim2real.experiment.config.schema import register_configs
from sim2real.experiment.config.validation import RunSetupError, validate
from sim2real.experiment.factory import build_arena_env
from sim2real.experiment.runner.warm_start import read_train_steps, warm_start
from sim2real.robots.base import SimulatedField
from sim2real.robots.ros.params import RosParams
from sim2real.robots.sim import SimParams


@pytest.mark.parametrize("name", sorted(ALGORITHMS))
def test_every_algorithm_has_typed_params_and_the_factory_signature(name):
    params = params_class(name)()
    assert params.name == name and params.train_episodes >= 1  # AlgorithmParams
    signature = inspect.signature(agent_factory(name))
    assert list(signature.parameters)[:3] == ["params", "env", "seed"]
    assert signature.parameters["task"].kind is inspect.Parameter.KEYWORD_ONLY


def test_only_deep_pilco_asks_for_and_takes_a_warm_start():
    assert [name for name in sorted(ALGORITHMS) if isinstance(params_class(name)(), WarmStartSettings)] == ["pilco"]
    env = build_arena_env(case="1v1")
    assert not isinstance(RandomAgent(env.action_space, 0), WarmStartable)


def test_a_warm_start_hands_the_steps_as_plain_columns_and_refuses_an_agent_that_cannot_use_them(tmp_path: Path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "steps.csv").write_text(
        "episode,phase,t,action,est_x,est_y,true_x,true_y,detected,true_visible,reward,reached,outcome,exec_s\n"
        "0,train,1,0,1.5,0.5,1.5,0.5,0,0,0,1,reached,10.0\n"
        "0,train,0,1,0.5,1.5,0.5,1.5,0,0,0,1,reached,10.0\n"
        "0,test,0,1,0.5,1.5,0.5,1.5,0,0,0,1,reached,10.0\n"
    )
    steps = read_train_steps(run)
    assert steps is not None and list(steps["t"]) == [0, 1]  # train rows only, in time order
    assert all(isinstance(column, np.ndarray) for column in steps.values())
    agent = RandomAgent(build_arena_env(case="1v1").action_space, 0)
    with pytest.raises(ValueError, match="cannot start from another run"):
        warm_start(agent, init_from=str(run), init_model=False)

    class Recorder:
        def warm_start(self, recorded: RecordedRun, *, with_model: bool) -> None:
            self.recorded, self.with_model = recorded, with_model

    recorder = Recorder()
    warm_start(recorder, init_from=str(run), init_model=True)  # type: ignore[arg-type]
    assert recorder.recorded.source == str(run) and recorder.recorded.agent_state is None and recorder.with_model


def test_the_arena_env_says_whether_its_clock_is_measured_and_exposes_its_simulated_field():
    env = build_arena_env(case="1v2", backend="twin")
    assert isinstance(env, MeasuredClock) and env.measures_time is False
    assert isinstance(env.backend, SimulatedField)
    assert not isinstance(gym.make("CartPole-v1").unwrapped, MeasuredClock)


@pytest.fixture
def compose_train():
    register_configs()
    with initialize_config_module(version_base="1.3", config_module="sim2real.conf"):
        yield lambda overrides: compose("config", overrides=overrides)


def test_validation_types_every_section_the_factory_builds_from(compose_train):
    sections = validate(compose_train(["algo=dqn", "backend=ros_nav2", "seed=4"]))
    assert isinstance(sections.backend, RosParams) and sections.backend.navigation == "nav2"
    assert (sections.algo.name, sections.seed, sections.train_episodes) == ("dqn", 4, 400)
    assert isinstance(validate(compose_train([])).backend, SimParams)
    assert dataclasses.is_dataclass(sections.config)


def test_a_bad_backend_value_is_refused_by_validation(compose_train):
    with pytest.raises(RunSetupError, match=r"^backend.real_time_factor = 0.0 must be positive"):
        validate(compose_train(["backend.real_time_factor=0"]))
