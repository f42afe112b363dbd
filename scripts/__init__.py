"""Benchmarks, the paper reproduction and the transfer study: run as ``python scripts/<name>.py``.

A package only so that the layer contract (import-linter) covers them: they sit above ``sim2real.apps``.
"""
