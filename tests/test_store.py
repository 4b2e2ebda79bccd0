"""The stage store's one-writer rule (no Prefect): entry locks, per-run work folders, reuse."""

from __future__ import annotations

import threading
import time

import pytest

from flows._refs import FileRef
from flows._store import claim_dir, complete_entry, entry_scope, locked_stage, publish_dir


def _build(final, calls, text="data"):
    """A stage body: claim the entry, write one file, publish."""
    work = claim_dir(final)
    calls.append(work.name)
    (work / "data.txt").write_text(text)
    return FileRef.of(publish_dir(work, final))


def test_second_writer_waits_for_the_first_and_reuses_its_entry(tmp_path):
    final = tmp_path / "feature" / "k1"
    calls, lines, refs = [], [], {}
    holding, go = threading.Event(), threading.Event()

    def slow(final):
        work = claim_dir(final)
        calls.append(work.name)
        holding.set()
        assert go.wait(30)
        (work / "data.txt").write_text("first")
        return FileRef.of(publish_dir(work, final))

    stage = locked_stage(slow, log=lambda: lines.append)
    first = threading.Thread(target=lambda: refs.setdefault("first", stage(final)))
    first.start()
    assert holding.wait(30)
    second = threading.Thread(target=lambda: refs.setdefault("second", stage(final)))
    second.start()
    t0 = time.monotonic()
    while not any(line.startswith("waiting for store entry feature/k1") for line in lines):
        assert time.monotonic() - t0 < 30, lines
        time.sleep(0.05)
    go.set()
    first.join(30)
    second.join(30)
    assert len(calls) == 1, calls  # the second did no work
    assert refs["first"] == refs["second"] and (final / "data.txt").read_text() == "first"
    assert any("completed by another run; reusing it" in line for line in lines)
    assert sorted(p.name for p in final.parent.iterdir()) == [".k1.json", ".k1.lock", "k1"]


def test_a_damaged_entry_is_rewritten_not_reused(tmp_path):
    final = tmp_path / "report" / "k2"
    calls = []
    stage = locked_stage(_build)
    ref = stage(final, calls)
    assert stage(final, calls) == ref and len(calls) == 1  # intact: reused
    (final / "data.txt").write_text("bit rot")
    assert complete_entry(final) is None
    again = stage(final, calls, "data")
    assert len(calls) == 2 and again.sha256 == ref.sha256 and again.ok()
    assert not list(final.parent.glob("*.old")) and not list(final.parent.glob("*.partial"))


def test_each_claim_gets_its_own_folder_and_a_killed_runs_is_adopted(tmp_path):
    final = tmp_path / "demonstrations" / "k3"
    killed = final.with_name(".k3.partial")  # the name of an earlier version's work folder
    (killed / "demos" / "d1").mkdir(parents=True)
    (killed / "demos" / "d1" / "frames.npz").write_text("finished")
    stale = final.with_name(".k3.4242.tmp")
    stale.mkdir()
    with entry_scope():
        work = claim_dir(final, resume=True)
        assert work.name.startswith(".k3.") and work.name.endswith(".partial") and work != killed
        assert (work / "demos" / "d1" / "frames.npz").read_text() == "finished"
        assert not killed.exists() and not stale.exists()
        publish_dir(work, final)
    with entry_scope():  # two claims never share a folder (the same process, one after the other)
        a = claim_dir(tmp_path / "demonstrations" / "k4")
    with entry_scope():
        b = claim_dir(tmp_path / "demonstrations" / "k4")
    assert a != b and not a.exists() and not b.exists()  # an empty work folder is removed


def test_claim_outside_a_stage_is_refused(tmp_path):
    with pytest.raises(RuntimeError, match="outside a stage"):
        claim_dir(tmp_path / "x" / "k")


def test_data_digest_leaves_out_rerun_recordings(tmp_path):
    out = tmp_path / "entry"
    (out / "recordings").mkdir(parents=True)
    (out / "feature.npz").write_bytes(b"\x00" * 10)
    (out / "recordings" / "feature.rrd").write_bytes(b"run 1")
    (out / "recordings" / "feature.mcap").write_bytes(b"same")
    a = FileRef.of(out)
    (out / "recordings" / "feature.rrd").write_bytes(b"run 2")
    b = FileRef.of(out)
    assert a.sha256 != b.sha256 and a.data_sha256 == b.data_sha256 == b.key
    (out / "recordings" / "feature.mcap").write_bytes(b"other")
    assert FileRef.of(out).data_sha256 != a.data_sha256


def test_stage_cache_key_holds_the_source_and_counts_file_refs_by_their_data():
    from flows._cache import call_key, stable_inputs

    before = FileRef("/store/demonstrations/k", "full-1", "data")
    recomputed = FileRef("/store/demonstrations/k", "full-2", "data")  # new recording, same data
    key = call_key("digest-a", {"demos": before, "n": 20})
    assert key == call_key("digest-a", {"demos": recomputed, "n": 20})
    assert key != call_key("digest-a", {"demos": FileRef("/store/x", "f", "other"), "n": 20})
    assert key != call_key("digest-b", {"demos": before, "n": 20})
    assert key == call_key("digest-a", {"n": 20, "demos": before})
    with pytest.raises(TypeError, match="no stable cache key"):
        stable_inputs({"lock": threading.Lock()})


# ------------------------------------------------- issue 25, item 5: a killed writer's temp files
def _plant_killed_writer(final):
    """A killed run's work folder: one finished demo, one demo cut off while its video was
    written (``write_demo_folder``'s ``.<id>.<uuid>.tmp/``), an atomic writer's temp file, and
    a folder ``replace_folder`` had moved aside."""
    killed = final.with_name(f".{final.name}.999-deadbeef.partial")
    (killed / "demos" / "d1").mkdir(parents=True)
    (killed / "demos" / "d1" / "video.mp4").write_bytes(b"finished")
    partial = killed / "demos" / ".d2.0123456789abcdef0123456789abcdef.tmp"
    partial.mkdir()
    (partial / "video.mp4").write_bytes(b"\x00\x00\x00\x18ftypmp42 cut off")
    (killed / "demos" / ".manifest.json.tmp-999-abc123.tmp").write_text('{"demos": [')
    (killed / "demos" / ".d0.0123456789ab.old").mkdir()
    (killed / "demos" / ".d0.0123456789ab.old" / "video.mp4").write_bytes(b"old")
    return killed


def test_a_killed_writers_temp_files_are_never_published(tmp_path):
    """``--resume`` adopts a killed run's work folder: its finished parts are kept, its temp
    files and folders are removed, and nothing hidden and temporary reaches the entry, its
    manifest or a run folder's ``outputs.json``."""
    from ertchd.bench import get_profile
    from flows._outputs import publish_run
    from flows._refs import output_files
    from flows._rundir import RunLock, open_run_dir

    final = tmp_path / "store" / "demonstrations" / "k5"
    _plant_killed_writer(final)
    with entry_scope():
        work = claim_dir(final, resume=True)
        assert (work / "demos" / "d1" / "video.mp4").read_bytes() == b"finished"
        (work / "demos" / "d2").mkdir()
        (work / "demos" / "d2" / "video.mp4").write_bytes(b"done now")
        (work / "demos" / "manifest.json").write_text("{}")
        ref = FileRef.of(publish_dir(work, final))
    names = sorted(p.relative_to(final).as_posix() for p in final.rglob("*"))
    assert names == ["demos", "demos/d1", "demos/d1/video.mp4", "demos/d2", "demos/d2/video.mp4",
                     "demos/manifest.json"], names
    assert output_files(ref) == ["demos/d1/video.mp4", "demos/d2/video.mp4", "demos/manifest.json"]
    out = tmp_path / "run"
    with RunLock(out):
        open_run_dir(out, get_profile("tiny").to_dict(), 0)
        files = publish_run(out, {"demonstrations": ref}, {"demonstrations": "Completed"})
    assert not any("tmp" in rel or "/." in rel for rel in files), files


def test_temp_files_already_in_an_entry_are_not_placed_in_a_run(tmp_path):
    """An entry published by an older version with a temp folder in it: the run folder and its
    ``outputs.json`` still get only the real outputs."""
    from flows._refs import output_files

    entry = tmp_path / "demonstrations" / "k6"
    (entry / ".d2.0123456789abcdef.tmp").mkdir(parents=True)
    (entry / ".d2.0123456789abcdef.tmp" / "video.mp4").write_bytes(b"cut off")
    (entry / ".x.json.tmp-1-a.tmp").write_text("{")
    (entry / "manifest.json").write_text("{}")
    assert output_files(FileRef.of(entry)) == ["manifest.json"]
