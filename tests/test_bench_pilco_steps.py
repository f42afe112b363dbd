"""scripts/bench_pilco_steps.py's matrix-product floor: the layer sizes it times are the agent's own, and a run
with ``--floor`` reports both floors beside the steps (tiny sizes, eager; nothing here is timed)."""

from __future__ import annotations

import json

import pytest
from support.scripts import load_script


@pytest.mark.parametrize(("features", "policy"), [("mlp", [(4, 8), (8, 8), (8, 1)]), ("rbf", [(8, 6), (6, 1)])])
def test_the_floor_times_the_agents_own_layer_sizes(features: str, policy: list[tuple[int, int]]) -> None:
    bench = load_script("bench_pilco_steps")
    args = bench.parse_args(
        ["--hidden", "16,12", "--policy-hidden", "8,8", "--policy-features", features, "--policy-bases", "6"]
    )
    dynamics, policy_layers = bench.floor_layers(bench.build_agent(args), args)
    assert dynamics == [(5, 16), (16, 12), (12, 4)]  # (4 state dims + 1 action) -> hidden -> 4 deltas
    assert policy_layers == policy


def test_the_floor_skips_the_gradients_a_step_does_not_take(monkeypatch) -> None:
    bench = load_script("bench_pilco_steps")
    calls: list[tuple[int, int]] = []
    real_mm = bench.torch.mm

    def counting_mm(a, b, *, out):
        calls.append((a.shape[0], b.shape[1]))
        return real_mm(a, b, out=out)

    monkeypatch.setattr(bench.torch, "mm", counting_mm)
    layers = [(5, 16), (16, 4)]
    bench.matmul_floor(rows=3, layers=layers, learns=[True, True], input_grads=False)()
    # forward 2, the input gradient of the second layer only, both weight gradients
    assert calls == [(3, 16), (3, 4), (3, 16), (16, 4), (5, 16)]
    calls.clear()
    bench.matmul_floor(rows=3, layers=layers, learns=[False, False], input_grads=True, repeats=2)()
    assert calls == [(3, 16), (3, 4), (3, 16), (3, 5)] * 2  # frozen weights: inputs only, every layer


def test_a_floor_run_reports_both_floors_beside_the_steps(capsys) -> None:
    bench = load_script("bench_pilco_steps")
    argv = ["--floor", "--compile", "false", "--no-cmaes", "--hidden", "8,8", "--policy-hidden", "4"]
    bench.main([*argv, "--horizon", "2", "--batch", "6", "--steps", "1", "--blocks", "1"])
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for key in ("model_matmul_floor_ms", "policy_matmul_floor_ms", "model_step_ms", "eager_policy_step_ms"):
        assert result[key] > 0, key
