"""Scheduled benchmark jobs: serve the pipeline as a deployment with a cron schedule.

Schedules live in a Prefect API server, so run a persistent one first (the ephemeral server
of a one-off run forgets them when the process ends)::

    prefect server start                      # terminal 1; UI at http://127.0.0.1:4200
    export PREFECT_API_URL=http://127.0.0.1:4200/api
    python -m flows.serve --cron "0 2 * * *" --profile quick     # terminal 2: serves until stopped

Each scheduled run is an ordinary pipeline run (cached stages are reused, trials resume) and
writes its own run folder ``runs/<profile>-<time>`` below the serving process's current
directory.  ``--dask-address`` sends the trials to an existing Dask cluster, otherwise a
temporary local one of ``--workers`` processes runs them.

Before anything is served, the arguments are checked as ``ertchd run`` checks its own (the
same pre-flight, :func:`flows._preflight.preflight`): the cron schedule as Prefect parses
it, the profile, the seed, ``--workers``, the run's size (``--yes``), the store and
``--dask-address`` with every worker of its cluster; a refusal is one line on stderr and exit
code 2.  Each served run then runs the same pre-flight inside its flow, when it starts (its
run folder included, and the cluster probed again: days may have passed).

Runs of the deployment never overlap: it gets a deployment concurrency limit of one run
(Prefect's ``global_limit`` of ``serve``, held by the API server, so it also covers several
``flows.serve`` processes serving the same deployment).  A run that comes due while another
is running waits for it (``--overlap queue``, the default; the server retries it every
``PREFECT_SERVER_DEPLOYMENTS_CONCURRENCY_SLOT_WAIT_SECONDS``, 30 s) or is cancelled
(``--overlap skip``).  Runs outside the deployment (``ertchd run`` by hand) are not counted,
but they cannot corrupt a served one either: every store entry has one writer at a time
(:func:`flows._store.claim_dir`).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import flows  # noqa: F401  (Prefect settings)
from flows._checks import check_cron
from flows._preflight import preflight

OVERLAP = {"queue": "ENQUEUE", "skip": "CANCEL_NEW"}
"""``--overlap`` -> Prefect's collision strategy for a run that finds the limit taken."""


def deployment_limit(overlap: str = "queue") -> Any:
    """The deployment concurrency limit: one run at a time, later ones queued or cancelled.

    Returns
    -------
    prefect.client.schemas.objects.ConcurrencyLimitConfig
        For ``Flow.serve(global_limit=...)`` / ``Flow.to_deployment(concurrency_limit=...)``.
    """
    from prefect.client.schemas.objects import ConcurrencyLimitConfig, ConcurrencyLimitStrategy

    if overlap not in OVERLAP:
        raise ValueError(f"--overlap must be one of {', '.join(OVERLAP)}, got {overlap!r}")
    return ConcurrencyLimitConfig(limit=1, collision_strategy=ConcurrencyLimitStrategy(OVERLAP[overlap]))


def check_serve_args(args: argparse.Namespace) -> Any:
    """Everything ``ertchd run`` checks before its first stage, for the served runs: the cron
    schedule (as Prefect will parse it), then the pre-flight (:func:`flows._preflight.preflight`)
    of the profile, the seed, ``--workers``, the run's size, the store and ``--dask-address``
    (each run's folder is checked when that run starts).

    Returns
    -------
    ertchd.bench.Profile
        The checked profile.

    Raises
    ------
    RunFolderError
        The first bad value, one line naming it and the fix.
    """
    check_cron(args.cron)
    return preflight(args.profile, seed=args.seed, workers=args.workers, dask_address=args.dask_address,
                     yes=getattr(args, "yes", False), check_out=False, log=print).profile


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m flows.serve", description=__doc__.splitlines()[0])
    ap.add_argument("--cron", default="0 2 * * *", help="cron schedule (default: daily at 02:00)")
    ap.add_argument("--profile", default="quick")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--dask-address", default=None)
    ap.add_argument("--workers", type=int, default=2,
                    help="local Dask worker processes for the trials when no --dask-address is given")
    ap.add_argument("--overlap", choices=sorted(OVERLAP), default="queue",
                    help="a run due while the previous one still runs: wait for it (queue) or skip it")
    ap.add_argument("--name", default="ertchd-benchmark")
    ap.add_argument("--yes", action="store_true",
                    help="serve a profile whose worst case on the local workers is past a day")
    args = ap.parse_args(argv)
    try:
        check_serve_args(args)
    except ValueError as exc:  # before anything is served: one line, as `ertchd run` refuses
        print(f"{ap.prog}: error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    from flows.pipeline import pipeline

    pipeline.serve(name=args.name, cron=args.cron, global_limit=deployment_limit(args.overlap),
                   parameters={"profile": args.profile, "seed": args.seed,
                               "dask_address": args.dask_address, "workers": args.workers,
                               "yes": args.yes},
                   tags=["ertchd", "benchmark"])


if __name__ == "__main__":
    main()
