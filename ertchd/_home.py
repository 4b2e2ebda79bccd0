"""Where ertchd keeps its own state on this machine: ``ERTCHD_HOME``, default ``./.ertchd``.

The Prefect history (``<home>/prefect``), the default stage store (``<home>/store``), the
local Dask workers' scratch space and the object stores' local caches live below it.  The rule
is here once so that the CLI can find a run's history without importing :mod:`flows` (whose
import configures Prefect).
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["HOME_ENV", "ertchd_home"]

HOME_ENV = "ERTCHD_HOME"
"""The environment variable that moves ertchd's state folder."""


def ertchd_home() -> Path:
    """``$ERTCHD_HOME``, else ``.ertchd`` (relative to the current folder, as given)."""
    return Path(os.environ.get(HOME_ENV, ".ertchd"))
