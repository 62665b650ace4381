"""The one place that finds the shipped models: the package data ``sloshval.models`` (the repository's
``models/`` folder, mapped onto the package by ``[tool.setuptools.package-dir]``), through
``importlib.resources``, so that a wheel, a plain ``pip install .`` and an editable install all
find the same files.

MuJoCo and Pinocchio open the MJCF files by path (and resolve a scene's ``<include>`` beside it),
so the models must be a folder on disk: an installation that keeps them elsewhere (a zip) is
refused with one line.
"""

from __future__ import annotations

import functools
import importlib.resources
import os
import pathlib

from sloshval.core.errors import EngineUnavailable

__all__ = ["MODELS_PACKAGE", "models_dir", "model_file"]

#: the package whose data the models are
MODELS_PACKAGE = "sloshval.models"


@functools.cache
def models_dir() -> str:
    """The folder of the shipped models (absolute)."""
    root = importlib.resources.files(MODELS_PACKAGE)
    if not isinstance(root, pathlib.Path):
        raise EngineUnavailable(f"the package data {MODELS_PACKAGE} is not a folder on disk ({root!r}): MuJoCo "
                                "opens its files by path; install sloshval unpacked (pip install, not a zip)")
    return str(root)


def model_file(*parts: str) -> str:
    """The path of a shipped file: ``model_file("scenarios", "free-vibration.toml")``."""
    return os.path.join(models_dir(), *parts)
