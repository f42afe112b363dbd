"""Algorithm name (``algo.name`` in the config) -> its parameter schema and its agent factory.

``params`` names a light module's dataclass (the schema of ``conf/algo/<name>.yaml``, an
:class:`~sim2real.agents.base.AlgorithmParams`; importing it must not import torch or tianshou, so config errors
are reported fast). ``factory`` names its :class:`~sim2real.agents.base.AgentFactory`,
``make_agent(params, env, seed, *, task=None) -> Agent``, imported only when that algorithm runs; ``task`` is the
task's differentiable model (:class:`sim2real.envs.task_model.TaskModel`) on a Gymnasium task, None on the arena.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import cast

from sim2real.agents.base import AgentFactory, AlgorithmParams


@dataclass(frozen=True)
class AlgorithmEntry:
    params: str  #: ``"module:DataclassName"``
    factory: str  #: ``"module:make_agent"``
    model_based: bool = False  #: learns a model and needs the task's differentiable reward (``task=``)


ALGORITHMS: dict[str, AlgorithmEntry] = {
    "random": AlgorithmEntry("sim2real.agents.random_agent:RandomParams", "sim2real.agents.random_agent:make_agent"),
    "dqn": AlgorithmEntry("sim2real.agents.dqn_params:DQNParams", "sim2real.agents.dqn:make_agent"),
    "pilco": AlgorithmEntry(
        "sim2real.agents.pilco.params:PilcoParams", "sim2real.agents.pilco.agent:make_agent", model_based=True
    ),
}


def _load(ref: str) -> object:
    module, name = ref.split(":")
    return getattr(importlib.import_module(module), name)


def _entry(name: str) -> AlgorithmEntry:
    if name not in ALGORITHMS:
        raise KeyError(f"algo.name = {name!r} is unknown; available: {sorted(ALGORITHMS)}")
    return ALGORITHMS[name]


def params_class(name: str) -> type[AlgorithmParams]:
    """The parameter dataclass of algorithm ``name``."""
    return cast(type[AlgorithmParams], _load(_entry(name).params))


def agent_factory(name: str) -> AgentFactory:
    """``make_agent(params, env, seed, *, task=None)`` of algorithm ``name`` (imported now)."""
    return cast(AgentFactory, _load(_entry(name).factory))


def is_model_based(name: str) -> bool:
    """Whether algorithm ``name`` needs the task's differentiable model (``task.model``)."""
    return _entry(name).model_based
