"""Transfer modes: zero-shot evaluation (sim2real-eval, transfer.mode=zero_shot) and fine-tuning."""

import json
import pickle

import pandas as pd
import pytest
import torch
import yaml

from sim2real.experiment.runner.transfer import TransferError, find_source_run

DQN_FAST = ["algo=dqn", "algo.hidden_sizes=[16,16]", "algo.buffer_size=500", "algo.batch_size=8"]
PILCO_FAST = ["algo=pilco", "algo.random_episodes=1", "algo.model_iterations=5", "algo.policy_iterations=3",
              "algo.particles=4", "algo.hidden=[16,16]", "algo.policy_hidden=[8]", "algo.class_hidden=[8]"]  # fmt: skip


def agent_of(run_dir):
    return torch.load(run_dir / "checkpoint.pt", weights_only=False)["agent"]


def weights(state):
    return {k: v.clone() for k, v in state["algorithm"].items() if isinstance(v, torch.Tensor)}


@pytest.fixture
def dqn_source(train_cli, tmp_path):
    """A finished DQN run on the simulator: 3 training episodes, 1 test."""
    run_dir = tmp_path / "sources" / "dqn_s0"
    args = [*DQN_FAST, "case=1v2", "backend=sim", "seed=0", "train.episodes=3", "eval.episodes=1"]
    assert train_cli([*args, f"hydra.run.dir={run_dir}"]) == 0
    return run_dir


def test_zero_shot_writes_test_rows_only_and_never_trains(eval_cli, dqn_source, tmp_path):
    out = tmp_path / "zero_shot"
    args = [f"run={dqn_source}", "backend=twin", "gap=mild", "eval.episodes=2", f"hydra.run.dir={out}"]
    assert eval_cli(args) == 0
    episodes, steps = pd.read_csv(out / "episodes.csv"), pd.read_csv(out / "steps.csv")
    assert list(episodes["phase"]) == ["test", "test"] and set(steps["phase"]) == {"test"} and len(steps) == 20
    assert set(episodes["backend"]) == {"twin"} and set(episodes["algo"]) == {"dqn"} and set(episodes["seed"]) == {0}
    before, after = agent_of(dqn_source), agent_of(out)
    assert after["n_updates"] == before["n_updates"] == 30  # nothing learnt: no update, no transition stored
    assert len(pickle.loads(after["buffer"])) == len(pickle.loads(before["buffer"])) == 30
    assert all(torch.equal(weights(before)[k], weights(after)[k]) for k in weights(before))
    config = yaml.safe_load((out / ".hydra" / "config.yaml").read_text())
    assert config["transfer"] == {"mode": "zero_shot", "source": str(dqn_source.resolve())}
    assert (config["algo"]["name"], config["case"]["name"], config["backend"]["gap"]["name"]) == ("dqn", "1v2", "mild")
    assert json.loads((out / "transfer.json").read_text())["source_backend"] == "sim"
    field = json.loads((out / "field.json").read_text())
    assert field["gap"] == "mild" and field["optimal_reward"] == episodes["optimal_reward"].iloc[0]


def test_sim2real_eval_is_sim2real_train_in_zero_shot_mode(eval_cli, train_cli, dqn_source, tmp_path):
    assert eval_cli([f"run={dqn_source}", "backend=twin", "eval.episodes=2", f"hydra.run.dir={tmp_path / 'a'}"]) == 0
    args = [*DQN_FAST, "case=1v2", "backend=twin", "transfer.mode=zero_shot", f"transfer.source={dqn_source}"]
    assert train_cli([*args, "eval.episodes=2", f"hydra.run.dir={tmp_path / 'b'}"]) == 0
    a, b = (pd.read_csv(tmp_path / d / "steps.csv") for d in "ab")
    pd.testing.assert_frame_equal(a, b)  # the same seed: the same test episodes, row for row
    assert train_cli([f"resume={tmp_path / 'a'}"]) == 0  # a finished evaluation resumes to nothing new
    assert len(pd.read_csv(tmp_path / "a" / "steps.csv")) == 20


def test_a_zero_shot_run_compiles_nothing(train_cli, tmp_path, monkeypatch):
    """Testing a loaded agent never learns, so nothing is compiled for it (the source's run compiled)."""
    from sim2real.agents.pilco import compiled

    monkeypatch.setattr(compiled, "DEFAULT_BACKEND", "aot_eager")  # traced as inductor would, in seconds
    torch._dynamo.reset()
    source, out = tmp_path / "pilco_src", tmp_path / "pilco_zero_shot"
    args = [*PILCO_FAST, "case=1v2", "seed=0", "algo.compile=true", f"algo.compile_cache={tmp_path / 'cache'}"]
    assert train_cli([*args, "backend=sim", "train.episodes=2", "eval.episodes=1", f"hydra.run.dir={source}"]) == 0
    assert pd.read_csv(source / "setup.csv")["compile_cache"].tolist() == ["cold"]
    zero_shot = ["backend=twin", "transfer.mode=zero_shot", f"transfer.source={source}", "eval.episodes=1"]
    assert train_cli([*args, *zero_shot, f"hydra.run.dir={out}"]) == 0
    row = pd.read_csv(out / "setup.csv").iloc[0]
    assert row["compile_cache"] == "none" and row["compile_s"] == 0
    assert "compiling the Deep PILCO rollout" not in (out / "train.log").read_text()
    assert list(pd.read_csv(out / "episodes.csv")["phase"]) == ["test"]
    torch._dynamo.reset()


def test_fine_tuning_continues_the_dqn_agent(train_cli, dqn_source, tmp_path):
    out = tmp_path / "finetune"
    args = [*DQN_FAST, "case=1v2", "backend=twin", "gap=strong", "transfer.mode=finetune",
            f"transfer.source={dqn_source.parent}", "train.episodes=2", "eval.episodes=1"]  # fmt: skip
    assert train_cli([*args, f"hydra.run.dir={out}"]) == 0
    before, after = agent_of(dqn_source), agent_of(out)
    assert after["n_updates"] == before["n_updates"] + 20  # one update per step, on top of the source's
    buffer = pickle.loads(after["buffer"])
    assert len(buffer) == 30 + 20
    source_buffer = pickle.loads(before["buffer"])
    assert (buffer.obs[:30] == source_buffer.obs[:30]).all()  # the sim transitions are still there
    assert any(not torch.equal(weights(before)[k], weights(after)[k]) for k in weights(before))
    assert list(pd.read_csv(out / "episodes.csv")["phase"]) == ["train", "train", "test"]


def test_fine_tuning_continues_the_deep_pilco_agent(train_cli, tmp_path):
    source, out = tmp_path / "pilco_src", tmp_path / "pilco_ft"
    common = [*PILCO_FAST, "case=1v1", "eval.episodes=1"]
    assert train_cli([*common, "backend=sim", "train.episodes=2", f"hydra.run.dir={source}"]) == 0
    args = [*common, "backend=twin", "transfer.mode=finetune", f"transfer.source={source}", "train.episodes=1"]
    assert train_cli([*args, f"hydra.run.dir={out}"]) == 0
    before, after = agent_of(source), agent_of(out)
    assert len(after["episodes"]) == len(before["episodes"]) + 1  # the sim data set plus one twin episode
    assert after["learn_steps"] == before["learn_steps"] + 1
    assert (after["episodes"][0]["obs"] == before["episodes"][0]["obs"]).all()


def test_bad_transfers_are_refused_naming_the_source(train_cli, dqn_source, tmp_path, capsys):
    def refused(args, message):
        run_dir = tmp_path / "refused"
        assert train_cli([*args, "train.episodes=1", f"hydra.run.dir={run_dir}"]) == 2
        assert message in capsys.readouterr().err
        assert not run_dir.exists()

    refused([*PILCO_FAST, "transfer.mode=finetune", f"transfer.source={dqn_source}"], "holds a dqn agent")
    refused(["algo=dqn", "transfer.mode=zero_shot", f"transfer.source={dqn_source}"], "does not fit")  # 128 vs 16
    refused(["algo=dqn", "transfer.mode=finetune"], "transfer.mode = finetune needs transfer.source")
    refused(["algo=dqn", f"transfer.source={dqn_source}"], "transfer.mode = none")
    refused([*DQN_FAST, "transfer.mode=zero_shot", f"transfer.source={dqn_source}", "eval.episodes=0"], "eval.episodes")
    refused([*DQN_FAST, "transfer.mode=finetune", f"transfer.source={tmp_path / 'nowhere'}"], "is not a directory")
    refused([*DQN_FAST, "case=1v1", "transfer.mode=finetune", f"transfer.source={dqn_source.parent}"], "holds no run")
    checkpoint = torch.load(dqn_source / "checkpoint.pt", weights_only=False)
    checkpoint["position"]["phase"], checkpoint["position"]["episode"] = "train", 2
    torch.save(checkpoint, dqn_source / "checkpoint.pt")
    refused([*DQN_FAST, "transfer.mode=finetune", f"transfer.source={dqn_source}"], "stopped in training")


def test_sim2real_eval_errors(eval_cli, tmp_path, capsys):
    assert eval_cli(["backend=twin"]) == 2
    assert "run=<the trained run dir> is required" in capsys.readouterr().err
    assert eval_cli([f"run={tmp_path}", f"hydra.run.dir={tmp_path / 'out'}"]) == 2
    assert "config.yaml does not exist (not a sim2real-train run dir)" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
    assert eval_cli(["run=nope"]) == 2  # the default run dir: outputs/eval/<date>/<time>_...
    assert f"run=nope: {tmp_path / 'nope'} does not exist" in capsys.readouterr().err
    assert not (tmp_path / "outputs").exists()  # no empty dated folders either
    (tmp_path / "garbage" / ".hydra").mkdir(parents=True)
    (tmp_path / "garbage" / ".hydra" / "config.yaml").write_bytes(b"\xff\xfe: [unclosed")
    assert eval_cli([f"run={tmp_path / 'garbage'}"]) == 2
    assert "config.yaml is not a readable sim2real config (not YAML" in capsys.readouterr().err
    assert not (tmp_path / "outputs").exists()


def test_a_folder_of_runs_gives_the_one_with_the_same_algo_case_and_seed(tmp_path):
    for name, seed in (("a", 0), ("b", 1)):
        (tmp_path / name / ".hydra").mkdir(parents=True)
        config = {"algo": {"name": "dqn"}, "case": {"name": "1v2"}, "seed": seed}
        (tmp_path / name / ".hydra" / "config.yaml").write_text(yaml.safe_dump(config))
    assert find_source_run(tmp_path, algo="dqn", case="1v2", seed=1) == tmp_path / "b"
    assert find_source_run(tmp_path / "a", algo="pilco", case="1v1", seed=9) == tmp_path / "a"  # a run dir: itself
    with pytest.raises(TransferError, match="holds no run"):
        find_source_run(tmp_path, algo="dqn", case="1v1", seed=0)
    with pytest.raises(TransferError, match="holds no run"):
        find_source_run(tmp_path, algo="dqn", case="1v2", seed=1, exclude=tmp_path / "b")
