"""A run's saved config (``.hydra/config.yaml``), read back one way for every reader: resume, sim2real-eval,
transfer and the plots all get the same plain values, every interpolation resolved."""

from __future__ import annotations

from pathlib import Path
from typing import Any, cast

import yaml
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from sim2real.experiment.runformat.layout import RunDir


class RunConfigError(ValueError):
    """A run dir's config cannot be read; the message says why and names the file."""


def _first_line(err: BaseException) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


#: PyYAML's safe loader, in C (libyaml) where PyYAML was built with it: the same values, several times faster
#: (a study's plots read hundreds of configs)
SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _load(path: Path) -> object:
    try:
        return yaml.load(path.read_text(encoding="utf-8"), Loader=SAFE_LOADER)
    except OSError as err:
        raise RunConfigError(f"{path} cannot be read ({err.strerror})") from err
    except (yaml.YAMLError, UnicodeDecodeError) as err:
        raise RunConfigError(f"{path} is not a readable sim2real config (not YAML: {_first_line(err)})") from err


def read_run_config(run_dir: str | Path) -> dict[str, Any]:
    """The config ``run_dir`` ran with, as plain values with its interpolations resolved (Hydra saves a
    multirun's ``backend.gap.seed=${seed}`` as it was given).

    Raises:
        RunConfigError: no such dir, a file instead, no ``.hydra/config.yaml`` (not a sim2real run dir), a config
            that cannot be read, is not YAML, is not a mapping, or holds an interpolation that cannot be resolved.
    """
    run_dir = Path(run_dir)
    if not run_dir.exists():
        raise RunConfigError(f"{run_dir} does not exist")
    if not run_dir.is_dir():
        raise RunConfigError(f"{run_dir} is a file, not a run dir")
    path = RunDir(run_dir).config_yaml
    if not path.is_file():
        raise RunConfigError(f"{path} does not exist (not a sim2real-train run dir)")
    config = _load(path)
    if not isinstance(config, dict):
        kind = type(config).__name__
        raise RunConfigError(f"{path} is not a readable sim2real config (it holds a {kind}, not a mapping)")
    try:
        resolved = OmegaConf.to_container(OmegaConf.create(config), resolve=True)
    except OmegaConfBaseException as err:
        raise RunConfigError(f"{path}: an interpolation cannot be resolved ({_first_line(err)})") from err
    return {str(key): value for key, value in cast(dict[str, Any], resolved).items()}
