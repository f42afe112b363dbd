"""The run format reads a run's .hydra/config.yaml one way for every reader: plain values, interpolations resolved,
and a refusal that says what is wrong with the file."""

from __future__ import annotations

from pathlib import Path

import pytest

from sim2real.experiment.runformat.runconfig import RunConfigError, read_run_config
from sim2real.experiment.runner.transfer import run_config


def _run(tmp_path: Path, text: str) -> Path:
    (tmp_path / ".hydra").mkdir()
    (tmp_path / ".hydra" / "config.yaml").write_text(text)
    return tmp_path


def test_interpolations_are_resolved(tmp_path):
    run = _run(tmp_path, "seed: 3\nbackend:\n  gap:\n    seed: ${seed}\n")
    assert read_run_config(run) == {"seed": 3, "backend": {"gap": {"seed": 3}}}
    assert run_config(run) == read_run_config(run)  # transfer and sim2real-eval read it the same way


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("seed: [1\n", "is not a readable sim2real config (not YAML"),
        ("- 1\n- 2\n", "it holds a list, not a mapping"),
        ("seed: ${nowhere}\n", "an interpolation cannot be resolved"),
    ],
)
def test_a_bad_config_is_refused_naming_the_file_and_why(tmp_path, text, message):
    run = _run(tmp_path, text)
    with pytest.raises(RunConfigError, match=r"config\.yaml") as caught:
        read_run_config(run)
    assert message in str(caught.value)
    assert run_config(run) is None


def test_a_dir_without_a_config_or_no_dir_at_all_is_named(tmp_path):
    with pytest.raises(RunConfigError, match="does not exist \\(not a sim2real-train run dir\\)"):
        read_run_config(tmp_path)
    with pytest.raises(RunConfigError, match="nowhere does not exist"):
        read_run_config(tmp_path / "nowhere")
    (tmp_path / "file").write_text("")
    with pytest.raises(RunConfigError, match="is a file, not a run dir"):
        read_run_config(tmp_path / "file")
