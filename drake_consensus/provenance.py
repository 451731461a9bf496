"""Provenance of written results: software versions and a JSON encoder for numpy and paths.

Used by the Monte Carlo store headers (:mod:`drake_consensus.montecarlo`) and by the results of
:func:`drake_consensus.experiments.reproduce`, so both name the same packages.
"""

from __future__ import annotations

import platform
from importlib import metadata
from pathlib import PurePath

import numpy as np

from . import __version__

__all__ = ["PACKAGES", "json_default", "versions"]

PACKAGES = ("drake", "numpy", "scipy", "matplotlib")
"""Distributions whose installed versions :func:`versions` reports (beside Python and us)."""


def versions() -> dict[str, str]:
    """``{"python": ..., "drake_consensus": ..., "drake": ..., ...}``: the versions in use.

    A distribution of :data:`PACKAGES` that is not installed is reported as ``"not installed"``.
    """
    found = {"python": platform.python_version(), "drake_consensus": __version__}
    for name in PACKAGES:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


def json_default(value):
    """``default=`` for :func:`json.dumps`: paths as text, numpy scalars and arrays as lists.

    Raises ``TypeError`` (what :mod:`json` expects) naming the type of anything else.
    """
    if isinstance(value, PurePath):
        return str(value)
    if isinstance(value, np.ndarray | np.generic):
        return value.tolist()
    raise TypeError(f"cannot write {type(value).__name__} {value!r} as JSON")
