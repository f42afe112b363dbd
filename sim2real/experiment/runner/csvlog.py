"""Append-only CSV tables (fixed columns) and JSON-lines logs, flushed per row, cut back to a checkpointed size."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np


def format_cell(value: Any) -> Any:
    """CSV text of one value: NaN and None as empty cells, bools as 0/1, floats rounded to 1 µs / 1e-6."""
    if value is None:
        return ""
    if isinstance(value, bool | np.bool_):
        return int(value)
    if isinstance(value, float | np.floating):
        value = float(value)
        return "" if math.isnan(value) else round(value, 6)
    return value


class _AppendedFile:
    """The size and closing of an append-only log whose open text file is ``self._file``."""

    _file: Any

    def size_bytes(self) -> int:
        """Bytes written so far (flushed first): what a checkpoint records to cut the file back to."""
        self._file.flush()
        return self._file.tell()

    def close(self) -> None:
        self._file.close()


class CsvTable(_AppendedFile):
    """One CSV file with a header row; :meth:`write` appends and flushes a row.

    Args:
        path: the file.
        columns: the header, in order; every row must have exactly these keys.
        resume_bytes: None to start a new file; else keep the first ``resume_bytes`` bytes (a checkpointed size:
            header plus whole rows) and append after them, dropping any rows written after that checkpoint.
    """

    def __init__(self, path: Path, columns: Sequence[str], resume_bytes: int | None = None) -> None:
        self.path = Path(path)
        self.columns = tuple(columns)
        if resume_bytes is None:
            self._file = self.path.open("w", newline="", encoding="utf-8")
            self._writer = self._dict_writer()
            self._writer.writeheader()
            self._file.flush()
        else:
            truncate_file(self.path, resume_bytes)
            self._file = self.path.open("a", newline="", encoding="utf-8")
            self._writer = self._dict_writer()

    def _dict_writer(self) -> csv.DictWriter:
        # lineterminator "\n": the csv module's default is "\r\n", which most tools show as a stray "\r"
        return csv.DictWriter(self._file, fieldnames=self.columns, extrasaction="raise", lineterminator="\n")

    def write(self, row: Mapping[str, Any]) -> None:
        """Append one row (keys must match the columns) and flush it to the OS."""
        missing = set(self.columns) - set(row)
        if missing:
            raise KeyError(f"{self.path.name}: row lacks columns {sorted(missing)}")
        self._writer.writerow({key: format_cell(value) for key, value in row.items()})
        self._file.flush()


def truncate_file(path: Path, size_bytes: int) -> None:
    """Cut ``path`` back to ``size_bytes`` bytes; raises when it is shorter (rows would be missing)."""
    actual = path.stat().st_size
    if actual < size_bytes:
        raise RuntimeError(f"{path} has {actual} bytes but the checkpoint recorded {size_bytes}: rows are missing")
    with path.open("r+b") as file:
        file.truncate(size_bytes)


class JsonLines(_AppendedFile):
    """An append-only JSON-lines file (one object per line, flushed), cut back like :class:`CsvTable`."""

    def __init__(self, path: Path, resume_bytes: int | None = None) -> None:
        self.path = Path(path)
        if resume_bytes is not None:
            truncate_file(self.path, resume_bytes)
        self._file = self.path.open("a" if resume_bytes is not None else "w", encoding="utf-8")

    def write(self, record: Mapping[str, Any]) -> None:
        """Append one object; NaN and infinities become null (strict JSON)."""
        clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in record.items()}
        self._file.write(json.dumps(clean, allow_nan=False) + "\n")
        self._file.flush()
