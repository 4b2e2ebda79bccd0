"""A one-stage flow that tests/test_flows.py serves in a subprocess (``python served_stage.py``).

The stage is made like the pipeline's (``_stage_task``, ``claim_dir``, ``run_stage``) and writes,
besides its data, a file that differs on every write (as a Rerun recording does), so damaging
it and recomputing gives a new SHA-256 that the next run must find.
"""

from __future__ import annotations

import json
import sys
import time
import uuid

from prefect import flow

import flows  # noqa: F401  (store and Prefect settings; the test passes them in the environment too)
from flows._refs import FileRef
from flows._running import run_stage
from flows._stage_tasks import _stage_dir, _stage_task
from flows._store import claim_dir, publish_dir


@_stage_task("served-toy", task_run_name="served-toy[{name}]")
def toy_stage(name: str, code: str) -> FileRef:
    """``data.txt`` (reproducible) and ``recording.rrd`` (new bytes on every write)."""
    final = _stage_dir("served-toy", name=name)
    out = claim_dir(final)
    (out / "data.txt").write_text(name)
    (out / "recording.rrd").write_text(uuid.uuid4().hex)
    return FileRef.of(publish_dir(out, final))


@flow(name="served-toy")
def toy_flow(name: str, log: str, hold: float = 0.0) -> None:
    """Run the stage (recomputing a damaged output), stay ``hold`` seconds, append a JSON line."""
    start = time.time()
    states: dict[str, str] = {}
    ref = run_stage(states, "toy", toy_stage, name, "code")
    time.sleep(hold)
    with open(log, "a") as fh:
        fh.write(json.dumps({"name": name, "state": states["toy"], "path": ref.path, "sha256": ref.sha256,
                             "start": start, "end": time.time()}) + "\n")


if __name__ == "__main__":
    from flows.serve import deployment_limit

    toy_flow.serve(name="toy", global_limit=deployment_limit(sys.argv[1] if len(sys.argv) > 1 else "queue"),
                   print_starting_message=False)
