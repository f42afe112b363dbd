"""``sim2real-eval``: zero-shot transfer. Test a trained run's final greedy policy on another backend.

Usage::

    sim2real-eval run=outputs/runs/<date>/<time>_pilco_1v2_sim_s0 backend=twin eval.episodes=10
    sim2real-eval run=<run dir> backend=twin gap=strong backend.gap.seed=3
    sim2real-eval -m run=<run dir> gap=none,mild,strong

The evaluation takes the run's own ``algo``, ``arena``, ``case`` and ``detection`` (from its
``.hydra/config.yaml``) and this command's ``backend`` (with its gap), ``eval``, ``seed`` and ``output``. It is a
run of ``sim2real-train`` with ``transfer.mode=zero_shot``: its own run dir (``outputs/eval/...``) gets
``episodes.csv`` and ``steps.csv`` with test rows only, ``checkpoint.pt`` (the unchanged agent) and
``.hydra/config.yaml``, the config that ran (the command's own composition is kept as ``.hydra/eval.yaml``), so
``sim2real-plot`` reads it like any run and ``sim2real-train resume=<eval dir>`` continues a stopped one.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import NoReturn

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from sim2real.apps.launch import CONFIG_ERROR_EXIT, run_fresh
from sim2real.apps.signals import program_stops
from sim2real.experiment.config.schema import TrainConfig, TransferMode, TransferSection, register_configs
from sim2real.experiment.factory import RunSetupError
from sim2real.experiment.runformat.layout import RunDir
from sim2real.experiment.runner.transfer import config_problem, run_config

LABEL_RESOLVER = "sim2real_run_label"


def run_label(run_dir: str) -> str:
    """``<algo>_<case>_<backend>_s<seed>`` of a run dir (for the evaluation's own dir name), else its folder name."""
    config = run_config(Path(run_dir).expanduser())
    if config is None:
        return Path(run_dir).name or "run"
    names = [config.get(k, {}).get("name", "?") if isinstance(config.get(k), dict) else "?" for k in ("algo", "case")]
    backend = config.get("backend", {})
    return (
        f"{names[0]}_{names[1]}_{backend.get('name', '?') if isinstance(backend, dict) else '?'}_s{config.get('seed')}"
    )


def evaluation_config(cfg: DictConfig) -> DictConfig:
    """The sim2real-train config of the evaluation: the source run's, with this command's backend and tests.

    Raises:
        RunSetupError: ``run`` is not a sim2real-train run dir.
    """
    source = Path(str(cfg.run)).expanduser().resolve()
    saved = run_config(source)
    if saved is None:
        raise RunSetupError(f"run={cfg.run}: {config_problem(source)}")
    merged = OmegaConf.merge(OmegaConf.structured(TrainConfig), OmegaConf.create(saved))
    merged.backend = cfg.backend
    merged.eval = cfg.eval
    merged.output = cfg.output
    merged.torch_threads = cfg.torch_threads
    merged.torch_flush_denormal = cfg.torch_flush_denormal
    merged.seed = int(saved.get("seed", 0)) if cfg.seed is None else int(cfg.seed)
    merged.resume = None
    merged.transfer = TransferSection(mode=TransferMode.zero_shot, source=str(source))
    if "init_from" in merged.algo:  # the agent comes from the source's checkpoint, not from its warm-start data
        merged.algo.init_from = None
        if "init_model" in merged.algo:
            merged.algo.init_model = False
    return merged  # type: ignore[return-value]  # merging into TrainConfig gives a DictConfig


def _fail(message: str, kind: str = "configuration error") -> NoReturn:
    print(f"sim2real-eval: {kind}: {message}", file=sys.stderr)
    sys.exit(CONFIG_ERROR_EXIT)


@hydra.main(version_base="1.3", config_path="pkg://sim2real.conf", config_name="eval")
def _hydra_main(cfg: DictConfig) -> None:
    run_dir = Path(HydraConfig.get().runtime.output_dir)

    def config() -> DictConfig:
        merged = evaluation_config(cfg)
        config_yaml = RunDir(run_dir).config_yaml
        if config_yaml.is_file():  # Hydra's composed eval config, kept beside the run's config
            os.replace(config_yaml, config_yaml.with_name("eval.yaml"))
        OmegaConf.save(merged, config_yaml, resolve=True)
        return merged

    own_files = (".hydra/eval.yaml", f"{HydraConfig.get().job.name}.log")
    if code := run_fresh(config, run_dir, program="sim2real-eval", extra_files=own_files):
        sys.exit(code)


def main() -> None:
    """Console entry point of ``sim2real-eval``."""
    os.environ.setdefault("NUMBA_DISABLE_JIT", "1")  # as sim2real-train: no numba compiles for tianshou
    args = sys.argv[1:]
    asks_hydra = any(a.startswith(("-h", "--help", "--hydra-help", "--cfg", "--info", "--version")) for a in args)
    if not asks_hydra and not any(a.startswith("run=") for a in args):
        _fail("run=<the trained run dir> is required, e.g. sim2real-eval run=outputs/runs/<date>/<run> backend=twin")
    register_configs()
    if not OmegaConf.has_resolver(LABEL_RESOLVER):
        OmegaConf.register_new_resolver(LABEL_RESOLVER, run_label)
    with program_stops("sim2real-eval"):
        _hydra_main()


if __name__ == "__main__":
    main()
