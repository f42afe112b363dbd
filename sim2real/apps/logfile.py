"""The run's log file (``train.log``): a write that fails (a full disk) is reported once, not as a traceback per
line, and the file is dropped; the console keeps every line."""

from __future__ import annotations

import logging
import sys


class RunLogHandler(logging.FileHandler):
    """A :class:`logging.FileHandler` that goes quiet after its first failed write (``hydra.job_logging`` uses it)."""

    failed = False

    def emit(self, record: logging.LogRecord) -> None:
        if not self.failed:
            super().emit(record)

    def handleError(self, record: logging.LogRecord) -> None:
        if self.failed:
            return
        self.failed = True
        err = sys.exc_info()[1]
        print(f"sim2real: cannot write {self.baseFilename} ({err}); logging to the console only", file=sys.stderr)
