"""The run dir format, in one place: what a run writes, where, and how it is read back.

- :mod:`.layout`: the file names of a run dir (``episodes.csv``, ``steps.csv``, ``diagnostics.jsonl``,
  ``checkpoint.pt``, ``field.json``, ``transfer.json``, ``.hydra/``, the lock) and :class:`~.layout.RunDir`.
- :mod:`.columns`: the CSV columns and the builders of one episode row and one step row.
- :mod:`.tables`: the append-only writers (flushed per row, cut back to a checkpointed size) and the reader.
- :mod:`.runconfig`: the saved config (``.hydra/config.yaml``), read back resolved, one way for every reader.
- :mod:`.checkpoint`: the checkpoint's contents (:class:`~.checkpoint.RunPosition`), atomic write and checked read.

The runner writes with it; plotting, ``algo.init_from``, transfer, the benchmarks and the tests read with it.
"""
