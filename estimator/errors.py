"""Errors a user sees at start-up.  Every one names the file, the key and the problem."""

from __future__ import annotations

EXIT_CONFIG = 2
"""Exit code of the service when a config or DBC file is unusable."""


class ConfigError(Exception):
    """A config, parameter, gain, mapping or DBC file is unusable.

    ``str(err)`` reads ``FILE: KEY: PROBLEM`` so that a log line alone says what to fix.
    """

    def __init__(self, file: str, key: str, problem: str) -> None:
        self.file = str(file)
        self.key = key
        self.problem = problem
        super().__init__(f"{self.file}: {key}: {problem}" if key else f"{self.file}: {problem}")
