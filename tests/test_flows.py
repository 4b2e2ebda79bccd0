"""The Prefect pipeline end to end on a small profile: outputs, caching, invalidation, Dask."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

SMOKE_PROFILE = {
    "name": "smoke", "base": "tiny", "tasks": ["box_place"],
    # the budget bounds the build; the box's 2 experiences take seconds, but not on a busy machine
    "time_limits": {"box_place": 2.0}, "rrtc_experiences": 2, "rrtc_budget": 60.0,
}


COMPUTATIONS = {"ertchd.stages": ("record_demonstrations", "build_human_database"),
                "ertchd.experience": ("build_rrtc_database",),
                "ertchd.bench": ("write_report",)}
"""Library calls that do a stage's work, counted while two runs overlap (patched where the
stages and flows look them up: ``ertchd.stages`` imports its two at the top)."""


@pytest.fixture(scope="module")
def smoke_runs(prefect_home, tmp_path_factory):
    """Two runs started together on one store (threads of this process, so the work folders must
    be per run, not per PID), then a third after one stage output's recording was damaged."""
    import importlib

    import flows._store as store
    from flows.pipeline import pipeline

    folder = tmp_path_factory.mktemp("runs")
    profile = folder / "smoke.json"
    profile.write_text(json.dumps(SMOKE_PROFILE))
    calls: dict[str, int] = {}
    guard = threading.Lock()
    meet = threading.Barrier(2, timeout=600)
    met: set[int] = set()
    real_acquire = store.EntryLock.acquire

    def acquire(self, *args, **kwargs):  # both runs' first claim is the same entry: take it together
        with guard:
            first = threading.get_ident() not in met
            met.add(threading.get_ident())
        if first:
            meet.wait()
        return real_acquire(self, *args, **kwargs)

    def counted(name, real):
        def call(*args, **kwargs):
            with guard:
                calls[name] = calls.get(name, 0) + 1
            return real(*args, **kwargs)
        return call

    results: dict[str, object] = {}

    def run(label):
        try:
            results[label] = pipeline(profile=str(profile), seed=0, out=str(folder / label), workers=2)
        except BaseException as exc:  # noqa: BLE001 - reported by the test
            results[label] = exc

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(store.EntryLock, "acquire", acquire)
        for module, names in COMPUTATIONS.items():
            mod = importlib.import_module(module)
            for name in names:
                mp.setattr(mod, name, counted(name, getattr(mod, name)))
        threads = [threading.Thread(target=run, args=(label,)) for label in ("first", "second")]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    for label in ("first", "second"):
        if isinstance(results[label], BaseException):
            raise results[label]
    first, second = results["first"], results["second"]
    # Damage a recording of one stage: the third run recomputes that stage only.
    outputs = json.loads(Path(first["run_dir"], "outputs.json").read_text())["outputs"]
    damaged = Path(outputs["demonstrations/box_place-mocap"]["path"], "recordings", "demonstrations.rrd")
    damaged.write_bytes(b"damaged")
    third = pipeline(profile=str(profile), seed=0, out=str(folder / "third"), workers=2)
    return {"first": first, "second": second, "third": third, "profile": profile, "calls": calls}


def test_overlapping_runs_write_each_entry_once_and_agree(smoke_runs):
    """Two runs at once on one store: each stage's work is done once, and both run folders hold
    the same files (the second waited for the first's entries and reused them)."""
    first, second, calls = smoke_runs["first"], smoke_runs["second"], smoke_runs["calls"]
    # 2 channels of demonstrations and experiences, 1 RRT-Connect database, 1 report
    assert calls == {"record_demonstrations": 2, "build_human_database": 2, "build_rrtc_database": 1,
                     "write_report": 1}, calls
    docs = [json.loads(Path(r["run_dir"], "outputs.json").read_text()) for r in (first, second)]
    assert docs[0]["outputs"] == docs[1]["outputs"]
    assert docs[0]["files"] == docs[1]["files"] and len(docs[0]["files"]) > 20
    assert sorted([first["stages"].pop("trials"), second["stages"].pop("trials")]) == ["0 run", "10 run"]
    # a run that waited for an entry reused it ("Completed"), or found the other's cache record
    assert set(first["stages"].values()) | set(second["stages"].values()) <= {"Completed", "Cached"}
    store = Path(docs[0]["outputs"]["demonstrations/box_place-mocap"]["path"]).parents[1]
    assert not [p for p in store.rglob("*.partial")], "work folders left in the store"


def test_pipeline_writes_every_output(smoke_runs):
    import polars as pl

    first = smoke_runs["first"]
    run = Path(first["run_dir"])
    assert (run / "report" / "report.md").read_text().startswith("#")
    assert (run / "report" / "fig8.png").stat().st_size > 10_000
    trials = pl.read_parquet(run / "report" / "trials.parquet")
    # 5 planners × 2 conditions × 1 problem × 1 repeat, every one with a status
    assert trials.height == 10 and trials["status"].is_in(["EXACT", "TIMEOUT"]).all()
    assert set(trials["planner"]) == {"ERTC-HD", "ERTC-RRTC", "GMR-RRT", "RRT-Connect", "OMPL-RRTConnect"}
    # a solved trial's path passed the independent re-check
    assert trials.filter(pl.col("solved"))["path_valid"].all()
    for sub in ("demonstrations/box_place-rgb", "feature/box_place-mocap", "experiences/box_place-rgb",
                "rrtc-experiences/box_place", "plans"):
        assert (run / sub).exists(), sub


def test_recordings_open_with_their_tools(smoke_runs):
    from ertchd.record import read_mcap_summary, verify_rrd

    run = Path(smoke_runs["first"]["run_dir"])
    rrds = sorted(run.rglob("*.rrd"))
    mcaps = sorted(run.rglob("*.mcap"))
    stages = {p.stem for p in rrds}
    assert {"demonstrations", "feature", "experiences", "statistics", "plan_box_place"} <= stages
    for p in rrds:
        verify_rrd(p)
    for p in mcaps:
        summary = read_mcap_summary(p)
        assert summary and all(s.count > 0 and s.schema for s in summary.values()), p


def test_recomputed_stage_leaves_the_rest_cached(smoke_runs):
    """A damaged recording reruns its stage; the new recording differs byte for byte, but the
    data downstream stages key on does not, so every other stage is a cache hit."""
    first, third = smoke_runs["first"], smoke_runs["third"]
    assert third["stages"].pop("demonstrations/box_place-mocap") == "Recomputed"
    assert all(v == "Cached" for k, v in third["stages"].items() if k != "trials"), third["stages"]
    assert third["stages"]["trials"] == "0 run"
    outputs = [json.loads(Path(r["run_dir"], "outputs.json").read_text())["outputs"] for r in (first, third)]
    before, after = (o["demonstrations/box_place-mocap"] for o in outputs)
    assert before["sha256"] != after["sha256"] and before["data_sha256"] == after["data_sha256"]
    assert Path(third["run_dir"], "report", "report.md").read_text() == \
        Path(first["run_dir"], "report", "report.md").read_text()


def test_code_digest_and_corrupt_outputs_invalidate(smoke_runs, monkeypatch):
    """A new library digest reruns a stage; a cached output with a bad hash is recomputed."""
    from prefect import flow

    from flows._store import FileRef
    from flows.pipeline import report, run_stage

    first = smoke_runs["first"]
    trials_ref = FileRef.of(Path(first["run_dir"]) / "trials")
    meta = {"profile": "smoke", "seed": 0}

    @flow
    def one_stage(code: str) -> dict:
        states: dict[str, str] = {}
        ref = run_stage(states, "report", report, trials_ref, meta, code)
        return {"state": states["report"], "ref": ref}

    a = one_stage("digest-a")
    assert a["state"] == "Completed"
    assert one_stage("digest-a")["state"] == "Cached"
    assert one_stage("digest-b")["state"] == "Completed"  # library edited: new digest
    shutil.rmtree(Path(a["ref"].path) / "recordings")  # corrupt the cached output
    again = one_stage("digest-a")
    assert again["state"] == "Recomputed" and again["ref"].ok()
    healed = one_stage("digest-a")  # the repaired entry is what the next run finds
    assert healed["state"] == "Cached" and healed["ref"] == again["ref"]


def test_run_folder_belongs_to_its_run_and_verifies(smoke_runs, tmp_path):
    """The marker records the run; `ertchd verify` passes; another profile is refused."""
    from typer.testing import CliRunner

    from ertchd.cli import app
    from flows._rundir import RUN_MARKER, RunFolderError, check_run_dir

    run = Path(smoke_runs["first"]["run_dir"])
    marker = json.loads((run / RUN_MARKER).read_text())
    assert marker["seed"] == 0 and marker["profile"]["name"] == "smoke"
    assert "report/report.md" in marker["owned"] and not (run / ".ertchd-run.lock").exists()
    res = CliRunner().invoke(app, ["verify", str(run)])
    assert res.exit_code == 0 and "files match outputs.json" in res.output, res.output
    files = json.loads((run / "outputs.json").read_text())["files"]
    assert set(files) == set(marker["owned"]) - {"outputs.json"}
    with pytest.raises(RunFolderError, match="holds another run"):
        check_run_dir(run, marker["profile"], seed=1)
    check_run_dir(run, marker["profile"], seed=0)  # the same run: accepted


# ------------------------------------------------------------------------------ under serve
ROOT = Path(__file__).resolve().parents[1]


def _serve_toy(tmp_path: Path) -> tuple[subprocess.Popen, Path]:
    """``tests/served_stage.py`` served against the test API server; its output in a file."""
    from prefect.settings import PREFECT_API_URL

    env = {**os.environ, "PREFECT_API_URL": PREFECT_API_URL.value(), "PREFECT_RUNNER_POLL_FREQUENCY": "1",
           "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "tests")])}
    out = tmp_path / "serve.log"
    with open(out, "w") as fh:
        proc = subprocess.Popen([sys.executable, str(ROOT / "tests" / "served_stage.py")], env=env,
                                cwd=tmp_path, stdout=fh, stderr=subprocess.STDOUT)
    return proc, out


def _wait_for_deployment(proc: subprocess.Popen, out: Path, name: str, timeout: float = 120.0) -> None:
    from prefect.client.orchestration import get_client

    t0 = time.monotonic()
    with get_client(sync_client=True) as client:
        while True:
            assert proc.poll() is None, f"the served flow exited:\n{out.read_text()[-3000:]}"
            try:
                client.read_deployment_by_name(name)
                return
            except Exception:  # noqa: BLE001 - not registered yet
                assert time.monotonic() - t0 < timeout, f"no deployment {name} after {timeout} s"
                time.sleep(0.5)


def _lines(log: Path) -> list[dict]:
    return [json.loads(line) for line in log.read_text().splitlines()]


def test_served_recompute_heals_once_and_runs_never_overlap(prefect_home, tmp_path):
    """Under ``serve``: a damaged output is recomputed once and the next run, served or not, finds
    the repaired entry in the cache; two runs due at once run one after the other."""
    from prefect.client.orchestration import get_client
    from prefect.deployments import run_deployment

    log = tmp_path / "runs.jsonl"
    proc, out = _serve_toy(tmp_path)
    try:
        _wait_for_deployment(proc, out, "served-toy/toy")

        def served(name: str) -> dict:
            fr = run_deployment("served-toy/toy", parameters={"name": name, "log": str(log)}, timeout=240)
            assert fr.state.is_completed(), f"{fr.state}\n{out.read_text()[-3000:]}"
            return _lines(log)[-1]

        first = served("a")
        assert first["state"] == "Completed"
        (Path(first["path"]) / "recording.rrd").write_text("damaged")
        healed = served("a")
        assert healed["state"] == "Recomputed" and healed["sha256"] != first["sha256"]
        again = served("a")
        assert again["state"] == "Cached" and again["sha256"] == healed["sha256"], again
        # ... and a run outside the deployment finds the same record
        sys.path.insert(0, str(ROOT / "tests"))
        try:
            from served_stage import toy_flow
        finally:
            sys.path.remove(str(ROOT / "tests"))
        toy_flow("a", str(log))
        assert _lines(log)[-1]["state"] == "Cached" and _lines(log)[-1]["sha256"] == healed["sha256"]

        # the deployment's concurrency limit: two runs due at once do not overlap
        runs = [run_deployment("served-toy/toy", parameters={"name": "b", "log": str(log), "hold": 2.0},
                               timeout=0) for _ in range(2)]
        t0 = time.monotonic()
        with get_client(sync_client=True) as client:
            while not all((state := client.read_flow_run(fr.id).state).is_final() for fr in runs):
                assert time.monotonic() - t0 < 240, f"{state}\n{out.read_text()[-3000:]}"
                time.sleep(0.5)
            states = [client.read_flow_run(fr.id).state for fr in runs]
        assert all(s.is_completed() for s in states), states
        b = sorted((line for line in _lines(log) if line["name"] == "b"), key=lambda line: line["start"])
        assert len(b) == 2 and b[0]["end"] <= b[1]["start"], b
        assert [line["state"] for line in b] == ["Completed", "Cached"]
    finally:
        proc.terminate()
        proc.wait(timeout=60)


def test_failed_run_leaves_no_run_folder(prefect_home, tmp_path, monkeypatch):
    """A stage that fails before any output is published: no run folder, no empty work folder."""
    import ertchd.stages
    from flows.pipeline import pipeline, store_root

    def broken(*args, **kwargs):
        raise RuntimeError("demonstrations failed on purpose")

    monkeypatch.setattr(ertchd.stages, "record_demonstrations", broken)
    profile = tmp_path / "smoke.json"
    profile.write_text(json.dumps(SMOKE_PROFILE))
    with pytest.raises(RuntimeError, match="on purpose"):
        pipeline(profile=str(profile), seed=11, out=str(tmp_path / "runs" / "failed"), workers=2)
    assert not (tmp_path / "runs").exists()
    assert not list((store_root() / "demonstrations").glob("*.partial"))


def test_task_runs_name_their_stage_and_cell(smoke_runs):
    """The Prefect UI lists ``demonstrations[box_place/rgb]``, not ``demonstrations-109``."""
    from prefect.client.orchestration import get_client
    from prefect.client.schemas.filters import TaskRunFilter, TaskRunFilterName

    with get_client(sync_client=True) as client:
        names = {r.name for r in client.read_task_runs(
            task_run_filter=TaskRunFilter(name=TaskRunFilterName(like_="[")), limit=200)}
    assert {"demonstrations[box_place/mocap]", "demonstrations[box_place/rgb]", "feature[box_place/rgb]",
            "experiences[box_place/mocap]", "rrtc-experiences[box_place]"} <= names, names
    chunks = sorted(n for n in names if n.startswith("trial-chunk["))
    assert chunks and all(n.endswith(" trials]") and "box_place/condition" in n for n in chunks), chunks
