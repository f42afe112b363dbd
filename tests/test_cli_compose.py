"""Every packaged config option composes through Hydra, is typed by its schema and builds its objects."""

import pytest
from hydra import compose, initialize_config_module
from omegaconf import OmegaConf

from sim2real.agents.dqn_params import DQNParams
from sim2real.experiment.config.schema import packaged_options, register_configs
from sim2real.experiment.factory import build_env, validate
from sim2real.robots.sim import SimParams
from sim2real.world.build import ArenaParams
from sim2real.world.case import Case
from sim2real.world.rosmap import write_ros_map

register_configs()


def compose_train(overrides: list[str], hydra_config: bool = False):
    with initialize_config_module(version_base="1.3", config_module="sim2real.conf"):
        return compose("config", overrides=overrides, return_hydra_config=hydra_config)


def test_defaults_train_deep_pilco_and_each_algorithm_sets_its_episodes():
    cfg = compose_train([])
    assert (cfg.arena.name, cfg.case.name, cfg.backend.name, cfg.algo.name) == ("icra2019", "1v2", "sim", "pilco")
    assert (cfg.train.episodes, cfg.eval.episodes, cfg.resume, cfg.torch_threads) == (None, 10, None, 1)
    assert validate(cfg).train_episodes == 30  # null: the algorithm's own
    assert validate(compose_train(["algo=dqn"])).train_episodes == 400
    assert validate(compose_train(["algo=dqn", "train.episodes=7"])).train_episodes == 7


def test_dqn_defaults_are_the_paper_settings():
    cfg = compose_train(["algo=dqn"])
    params = validate(cfg).algo
    assert params == DQNParams()  # the yaml and the dataclass defaults agree
    assert (params.hidden_sizes, params.eps_train, params.lr, params.gamma, params.buffer_size) == (
        [128, 128], 0.1, 0.001, 0.9, 20000)  # fmt: skip
    assert (params.updates_per_step, params.is_double, params.target_update_freq) == (1, False, 0)


def test_real_robot_preset_has_16_units():
    assert validate(compose_train(["algo=dqn_real"])).algo.hidden_sizes == [16, 16]


@pytest.mark.parametrize("option", packaged_options("algo"))
def test_every_algo_option_composes_typed_and_builds_its_params(option):
    cfg = compose_train([f"algo={option}"])
    from sim2real.agents.registry import params_class

    assert OmegaConf.get_type(cfg.algo) is params_class(cfg.algo.name)
    assert isinstance(validate(cfg).algo, params_class(cfg.algo.name))


@pytest.mark.parametrize("option", packaged_options("backend"))
def test_every_backend_option_composes_typed(option):
    cfg = compose_train([f"backend={option}"])
    assert cfg.backend.name == option
    if cfg.backend.kind == "sim":
        assert OmegaConf.get_type(cfg.backend) is SimParams
        assert build_env(cfg).backend_params.name == option
    else:
        from sim2real.robots.ros.params import RosParams

        assert OmegaConf.get_type(cfg.backend) is RosParams
        OmegaConf.to_object(cfg.backend)  # runs its range checks; connecting needs a robot


@pytest.mark.parametrize("option", packaged_options("case"))
def test_every_case_option_builds_an_env(option):
    cfg = compose_train([f"case={option}"])
    assert OmegaConf.get_type(cfg.case) is Case
    assert build_env(cfg).world.case.name == option


@pytest.mark.parametrize("option", packaged_options("arena"))
def test_every_arena_option_builds_an_env(option, tmp_path):
    extra = []
    if option == "rosmap":  # needs a map: write the built-in field as a map_server map
        extra = [f"arena.map_yaml={write_ros_map(build_env(compose_train([])).world.arena, tmp_path)}"]
    cfg = compose_train([f"arena={option}", *extra])
    assert OmegaConf.get_type(cfg.arena) is ArenaParams
    assert build_env(cfg).world.grid is not None


@pytest.mark.parametrize("option", packaged_options("detection"))
def test_every_detection_option_builds_an_env(option):
    assert build_env(compose_train([f"detection={option}"])).detection_params is not None


def test_joblib_launcher_composes():
    cfg = compose_train(["hydra/launcher=joblib"], hydra_config=True)
    assert "JoblibLauncher" in cfg.hydra.launcher._target_


def test_slurm_launcher_preset_composes():
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher", reason="pip install 'sim2real[slurm]'")
    cfg = compose_train(["hydra/launcher=slurm", "hydra.launcher.partition=cpu"], hydra_config=True)
    assert "SlurmLauncher" in cfg.hydra.launcher._target_
    assert (cfg.hydra.launcher.cpus_per_task, cfg.hydra.launcher.partition) == (1, "cpu")


def test_ray_launcher_preset_composes():
    pytest.importorskip("hydra_plugins.hydra_ray_launcher", reason="pip install 'sim2real[ray]'")
    cfg = compose_train(["hydra/launcher=ray_cluster"], hydra_config=True)
    assert cfg.hydra.launcher.ray.remote.num_cpus == 1


def test_run_dir_names_say_algo_case_backend_and_seed():
    cfg = compose_train(["algo=random", "case=1v1", "backend=twin", "seed=3"], hydra_config=True)
    assert cfg.hydra.run.dir.startswith("outputs/runs/")
    assert cfg.hydra.run.dir.endswith("_random_1v1_twin_s3")
    assert cfg.hydra.sweep.dir.startswith("outputs/multirun/")
