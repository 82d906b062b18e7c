"""Where the default files are: ``config/`` (service, vehicle and observer YAML) and ``dbc/``.

In a checkout (and an editable install) they are the top-level ``config/`` and ``dbc/``
directories beside ``estimator/``; a wheel or sdist ships the same files as package data under
``estimator/_data/`` (pyproject.toml maps the two directories there, nothing is copied in
git).  ``estimator config export DIR`` writes an editable copy of both.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def data_dir(name: str) -> Path:
    """The directory of the default ``config`` or ``dbc`` files."""
    packaged = _PACKAGE / "_data" / name
    return packaged if packaged.is_dir() else _PACKAGE.parent / name


CONFIG_DIR = data_dir("config")
DBC_DIR = data_dir("dbc")
