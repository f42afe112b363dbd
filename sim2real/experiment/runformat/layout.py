"""The names of everything a run dir holds; :class:`RunDir` gives their paths."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

EPISODES_CSV = "episodes.csv"  #: one row per finished episode
STEPS_CSV = "steps.csv"  #: one row per iteration
DIAGNOSTICS_JSONL = "diagnostics.jsonl"  #: what the agent reported after each training episode
#: one row per process that worked on the run (the fresh start, then each resume): its set-up and compile time
SETUP_CSV = "setup.csv"
CHECKPOINT = "checkpoint.pt"  #: everything needed to continue, rewritten after episodes (output.checkpoint_every_s)
CHECKPOINT_TMP = ".checkpoint.pt.tmp"  #: the checkpoint being written (hidden: not matched by checkpoint* globs)
FIELD_RECORD = "field.json"  #: simulated backends: the reality gap, the drawn field and its optima
TRANSFER_RECORD = "transfer.json"  #: fine-tune and zero-shot runs: the run whose agent this one started from
LOCK = ".run.lock"  #: held by the one process that writes the run dir; names it
HYDRA_DIR = ".hydra"
CONFIG_YAML = f"{HYDRA_DIR}/config.yaml"  #: the resolved config (what resume and plotting read)
OVERRIDES_YAML = f"{HYDRA_DIR}/overrides.yaml"  #: the command-line overrides (what plotting groups by)
HYDRA_YAML = f"{HYDRA_DIR}/hydra.yaml"
TRAIN_LOG = "train.log"

#: the append-only logs whose sizes a checkpoint records, in :class:`RunPosition` order
APPENDED_LOGS = (EPISODES_CSV, STEPS_CSV, DIAGNOSTICS_JSONL)
#: files whose presence means the run dir holds a run (finished rows or a checkpoint)
RECORD_FILES = (EPISODES_CSV, CHECKPOINT)
#: what a fresh run writes before its first episode finishes (removed again if it stops there)
SETUP_FILES = (
    CONFIG_YAML, HYDRA_YAML, OVERRIDES_YAML, TRAIN_LOG, *APPENDED_LOGS, CHECKPOINT_TMP, LOCK, FIELD_RECORD,
    TRANSFER_RECORD, SETUP_CSV,
)  # fmt: skip


@dataclass(frozen=True)
class RunDir:
    """The paths of one run dir's files."""

    path: Path

    def __post_init__(self) -> None:
        object.__setattr__(self, "path", Path(self.path))

    @property
    def episodes_csv(self) -> Path:
        return self.path / EPISODES_CSV

    @property
    def steps_csv(self) -> Path:
        return self.path / STEPS_CSV

    @property
    def diagnostics_jsonl(self) -> Path:
        return self.path / DIAGNOSTICS_JSONL

    @property
    def setup_csv(self) -> Path:
        return self.path / SETUP_CSV

    @property
    def checkpoint(self) -> Path:
        return self.path / CHECKPOINT

    @property
    def checkpoint_tmp(self) -> Path:
        return self.path / CHECKPOINT_TMP

    @property
    def field_record(self) -> Path:
        return self.path / FIELD_RECORD

    @property
    def transfer_record(self) -> Path:
        return self.path / TRANSFER_RECORD

    @property
    def config_yaml(self) -> Path:
        return self.path / CONFIG_YAML

    @property
    def overrides_yaml(self) -> Path:
        return self.path / OVERRIDES_YAML

    @property
    def train_log(self) -> Path:
        return self.path / TRAIN_LOG

    @property
    def lock(self) -> Path:
        return self.path / LOCK
