"""The sustained metric is one luck does not meet: the random policy never holds the optimum for three training
episodes in a row, in either case over the paper's 7 seeds x 400 episodes, although it reaches it by the paper's
measure (slow: 14 runs of 400 episodes on the simulator; the published study measures the same, see the docs)."""

import pandas as pd
import pytest
from hydra import compose, initialize_config_module

from sim2real.analysis.measures import SUSTAIN_EPISODES
from sim2real.analysis.stats import first_reaching, first_sustained
from sim2real.experiment.config.schema import register_configs
from sim2real.experiment.factory import build_run
from sim2real.experiment.runner.run import run_training

register_configs()


def random_rewards(run_dir, case: str, seed: int) -> tuple[list[float], float]:
    with initialize_config_module(version_base="1.3", config_module="sim2real.conf"):
        cfg = compose("config", overrides=["algo=random", f"case={case}", f"seed={seed}", "train.episodes=400",
                                           "eval.episodes=0", "output.progress=false"])  # fmt: skip
    run_dir.mkdir(parents=True)
    spec, env, agent = build_run(cfg, run_dir)
    run_training(spec, env, agent)
    episodes = pd.read_csv(run_dir / "episodes.csv")
    return episodes["reward"].tolist(), float(episodes["optimal_reward"].iloc[0])


@pytest.mark.slow
@pytest.mark.timeout(3600)  # 7 runs of 400 episodes: minutes on a shared machine
@pytest.mark.parametrize("case", ["1v1", "1v2"])
def test_the_random_policy_never_sustains_the_optimum(tmp_path, case):
    lucky = 0
    for seed in range(7):
        rewards, optimum = random_rewards(tmp_path / f"s{seed}", case, seed)
        assert first_sustained(rewards, optimum, SUSTAIN_EPISODES) is None, f"seed {seed}"
        lucky += first_reaching(rewards, optimum) is not None
    if case == "1v1":
        assert lucky >= 4  # by the paper's measure the random policy "reaches" 1v1 in most seeds
