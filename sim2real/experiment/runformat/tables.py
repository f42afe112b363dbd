"""The run's tables on disk: append-only CSV tables (fixed columns) and JSON-lines logs, flushed per row and cut
back to a checkpointed size, and the checked reader of a CSV table (what plotting and the tests read with)."""

from __future__ import annotations

import contextlib
import csv
import errno
import io
import json
import math
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd


class RunFileWriteError(OSError):
    """A run file could not be written (a full disk, a read-only file system): the message is one line naming the
    file, the cause and what to do; ``errno`` and ``filename`` are the failed write's."""

    def __str__(self) -> str:
        return str(self.strerror)


_REMEDY = {errno.ENOSPC: "free some space", errno.EDQUOT: "free some space", errno.EROFS: "use a writable disk"}


@contextlib.contextmanager
def writing(path: Path) -> Iterator[None]:
    """Report a failed write of ``path`` as :class:`RunFileWriteError`."""
    try:
        yield
    except RunFileWriteError:
        raise
    except OSError as err:
        cause = err.strerror or str(err) or type(err).__name__
        remedy = _REMEDY.get(err.errno or 0, "check the disk")
        message = f"cannot write {err.filename or path}: {cause} ({remedy})"
        raise RunFileWriteError(err.errno or errno.EIO, message, str(err.filename or path)) from err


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
        with writing(Path(self._file.name)):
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
        optional: columns a file written by an earlier version may lack; resuming such a file keeps its own
            header and leaves them out of the rows appended (see :func:`resumable_columns`).
    """

    def __init__(
        self, path: Path, columns: Sequence[str], resume_bytes: int | None = None, optional: Sequence[str] = ()
    ) -> None:
        self.path = Path(path)
        self.columns = tuple(columns)
        with writing(self.path):
            if resume_bytes is None:
                self._file = self.path.open("w", newline="", encoding="utf-8")
                self._writer = self._dict_writer()
                self._writer.writeheader()
                self._file.flush()
            else:
                self.columns = resumable_columns(self.path, columns, optional)
                truncate_file(self.path, resume_bytes)
                self._file = self.path.open("a", newline="", encoding="utf-8")
                self._writer = self._dict_writer()
        self._left_out = frozenset(columns) - set(self.columns)

    def _dict_writer(self) -> csv.DictWriter:
        # lineterminator "\n": the csv module's default is "\r\n", which most tools show as a stray "\r"
        return csv.DictWriter(self._file, fieldnames=self.columns, extrasaction="raise", lineterminator="\n")

    def write(self, row: Mapping[str, Any]) -> None:
        """Append one row (keys must match the columns) and flush it to the OS."""
        missing = set(self.columns) - set(row)
        if missing:
            raise KeyError(f"{self.path.name}: row lacks columns {sorted(missing)}")
        with writing(self.path):
            self._writer.writerow({key: format_cell(v) for key, v in row.items() if key not in self._left_out})
            self._file.flush()


def header_of(path: Path) -> tuple[str, ...]:
    """The column names in the first line of a CSV file (empty when the file is empty)."""
    with path.open(encoding="utf-8", errors="replace", newline="") as file:
        first = file.readline()
    return tuple(name.strip() for name in next(csv.reader([first]), []))


def resumable_columns(path: Path, columns: Sequence[str], optional: Sequence[str] = ()) -> tuple[str, ...]:
    """The columns to go on appending to ``path`` with: its own header, which must be ``columns`` or ``columns``
    without some of ``optional`` (a file written before those columns existed), in order.

    Raises:
        TableError: the header is something else; the message names the file and the difference.
    """
    header = header_of(path)
    older = tuple(c for c in columns if c in header or c not in optional)
    if header in (tuple(columns), older):
        return header
    missing = [c for c in columns if c not in header]
    unknown = [c for c in header if c not in columns]
    raise TableError(
        f"{path}: its header is not this version's columns (missing {missing}, unknown {unknown}, or in another "
        "order), so rows cannot be appended to it"
    )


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
        with writing(self.path):
            if resume_bytes is not None:
                truncate_file(self.path, resume_bytes)
            self._file = self.path.open("a" if resume_bytes is not None else "w", encoding="utf-8")

    def write(self, record: Mapping[str, Any]) -> None:
        """Append one object; NaN and infinities become null (strict JSON)."""
        clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in record.items()}
        with writing(self.path):
            self._file.write(json.dumps(clean, allow_nan=False) + "\n")
            self._file.flush()


def finished_rows(path: Path) -> int:
    """Complete data lines of a CSV file (header excluded; 0 when absent)."""
    if not path.is_file():
        return 0
    with path.open("rb") as file:
        return max(file.read().count(b"\n") - 1, 0)


class TableError(ValueError):
    """A run CSV that cannot be read as its schema says; the message names the file."""


#: columns that hold text; every other column of a run CSV is parsed as numbers
TEXT_COLUMNS = ("phase", "algo", "case", "backend", "outcome")


def read_table(
    path: Path, columns: Sequence[str], numeric: Sequence[str], warn: list[str], optional: Sequence[str] = ()
) -> pd.DataFrame:
    """Read one of a run's CSV files, checked against its ``columns``.

    A last line without a newline (the run is still writing it) is dropped; rows whose ``numeric`` columns do not
    parse are dropped. Both add a note to ``warn``. The other non-text columns are parsed as numbers (NaN where
    empty or not a number). Columns in ``optional`` that the file lacks (written by an earlier version) are added
    as NaN.

    Raises:
        TableError: the file is unreadable, empty, or its header is not exactly ``columns`` (in any order; the
            ``optional`` ones may be missing).
    """
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as err:
        raise TableError(f"{path}: cannot be read ({err.strerror})") from err
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
        warn.append(f"{path}: dropped a half-written last line (the run may still be going)")
    if not text.strip():
        raise TableError(f"{path}: empty file")
    rows = list(csv.reader(io.StringIO(text)))
    header = [name.strip() for name in rows[0]]
    missing = [c for c in columns if c not in header and c not in optional]
    unknown = [c for c in header if c not in columns]
    if missing or unknown:
        raise TableError(f"{path}: columns do not match the schema (missing {missing}, unknown {unknown})")
    body = [row for row in rows[1:] if row]
    if ragged := [i + 2 for i, row in enumerate(body) if len(row) != len(header)]:
        raise TableError(f"{path}: not a readable CSV (line {ragged[0]} has a different number of fields)")
    table = pd.DataFrame(body, columns=header)
    for name in columns:
        if name not in table:
            table[name] = ""
    return _coerce_numbers(table[list(columns)], path, columns, numeric, warn)


def _coerce_numbers(
    table: pd.DataFrame, path: Path, columns: Sequence[str], numeric: Sequence[str], warn: list[str]
) -> pd.DataFrame:
    for name in columns:
        if name not in TEXT_COLUMNS:
            table[name] = pd.to_numeric(table[name], errors="coerce")
    bad = table[list(numeric)].isna().any(axis=1)
    if bad.any():
        warn.append(f"{path}: dropped {int(bad.sum())} row(s) with missing or non-numeric values")
        table = table[~bad].reset_index(drop=True)
    if "phase" in table:
        table["phase"] = table["phase"].fillna("").str.strip()
    return table
