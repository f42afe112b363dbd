"""Helpers the tests share: CLI subprocesses, hand-written and synthetic run dirs."""
