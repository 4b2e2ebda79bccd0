"""Write the default blueprint of every pipeline stage as a Rerun ``.rbl`` layout file.

Usage::

    python dashboards/write_blueprints.py [OUT_DIR]      # default: this folder

Each ``{stage}.rbl`` belongs to the application id ``ertchd_{stage}`` (the id of that stage's
recordings, see :func:`ertchd.record.stage_app_id`); open it beside a recording with
``rerun run.rrd dashboards/{stage}.rbl`` to restore the layout.  The layouts themselves live in
:mod:`ertchd.record._blueprints` (the library does not import this folder).
"""

from __future__ import annotations

import sys
from pathlib import Path

from ertchd._io import atomic_path
from ertchd.record import STAGES, blueprint_for, stage_app_id


def write_all(out_dir: Path) -> list[Path]:
    """Write ``{stage}.rbl`` for every stage into ``out_dir``; returns the paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for stage in STAGES:
        path = out_dir / f"{stage}.rbl"
        with atomic_path(path) as tmp:
            blueprint_for(stage).save(stage_app_id(stage), tmp)
        written.append(path)
    return written


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parent
    for p in write_all(target):
        print(p)
