"""Prefect flows over the ertchd library: one cached task per stage.

Importing this package sets the Prefect settings that keep a run offline and local unless
the user has set them already (see :func:`configure_prefect`): a project-local
``PREFECT_HOME``, no telemetry, and time for the ephemeral API server to start.

Logging: Prefect's loggers run at INFO, so every stage's lines (started, done, where its output
went) reach the API and the flow run's Logs tab; the console handler of Prefect's
``logging.yml`` passes only warnings (``PREFECT_LOGGING_HANDLERS_CONSOLE_LEVEL``), so a
terminal shows the progress board and nothing else unless ``ertchd run --verbose`` lowers it.
"""

from __future__ import annotations

import os
from pathlib import Path

from ertchd._home import ertchd_home

OFFLINE_SETTINGS = {
    "PREFECT_SERVER_ANALYTICS_ENABLED": "false",
    "DO_NOT_TRACK": "1",
    "PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS": "90",
    "PREFECT_LOGGING_LEVEL": "INFO",  # what reaches the API (the run's Logs tab) ...
    "PREFECT_LOGGING_HANDLERS_CONSOLE_LEVEL": "WARNING",  # ... and what the terminal shows
    "PREFECT_LOGGING_LOG_PRINTS": "true",
    "DASK_LOGGING__DISTRIBUTED": "error",  # the local cluster's start-up and shutdown chatter
    "DASK_DISTRIBUTED__DASHBOARD__LINK": "",
}


def configure_prefect(home: str | os.PathLike | None = None) -> None:
    """Offline, project-local Prefect settings (set before ``import prefect``).

    ``PREFECT_HOME`` defaults to ``.ertchd/prefect`` below the current directory and the stage
    store (``ERTCHD_STORE``) to ``.ertchd/store``; values already in the environment win.
    """
    base = ertchd_home().resolve()
    os.environ.setdefault("PREFECT_HOME", str(Path(home).resolve() if home else base / "prefect"))
    os.environ.setdefault("ERTCHD_STORE", str(base / "store"))
    for key, value in OFFLINE_SETTINGS.items():
        os.environ.setdefault(key, value)
    # Prefect creates its home without parents and then fails to open its database.
    Path(os.environ["PREFECT_HOME"]).mkdir(parents=True, exist_ok=True)


configure_prefect()
