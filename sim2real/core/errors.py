"""Errors that several layers raise: each names the key, file or value at fault."""

from __future__ import annotations


class ConfigError(ValueError):
    """A bad configuration value; the message names the key."""
