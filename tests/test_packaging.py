"""The package metadata: every package folder ships, and the configs travel inside the package."""

import tomllib
from importlib.resources import files
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_folder_is_listed_in_pyproject():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for p in (ROOT / "sim2real").rglob("__init__.py")
        if "__pycache__" not in p.parts
    }
    assert found | {"sim2real.conf"} == listed


def test_configs_are_package_data():
    conf = files("sim2real.conf")
    for group, name in [("arena", "icra2019"), ("case", "1v1"), ("case", "1v2"), ("backend", "sim")]:
        assert conf.joinpath(group, f"{name}.yaml").is_file()
