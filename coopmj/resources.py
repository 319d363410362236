"""Where the shipped MJCF models and scenarios live.

In a wheel they are packaged under ``coopmj/_data``; in a source checkout (editable install
or plain ``PYTHONPATH``) they are the top-level ``models/`` and ``scenarios/`` folders.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def _data_dir(name: str) -> Path:
    packaged = _PACKAGE / "_data" / name
    if packaged.is_dir():
        return packaged
    return _PACKAGE.parent / name


def model_path(filename: str) -> Path:
    """Path of a shipped MJCF file, e.g. ``model_path("diffdrive.xml")``."""
    path = _data_dir("models") / filename
    if not path.is_file():
        raise FileNotFoundError(f"shipped model {filename!r} not found in {path.parent}")
    return path


def scenarios_dir() -> Path:
    """Folder of the shipped scenario files."""
    return _data_dir("scenarios")
