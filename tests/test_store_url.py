"""The store addressed by URL: paths and file:// URLs are folders (as on one machine), other
fsspec URLs are object stores (memory:// here) with a local cache per machine, publish-once
entries (manifest last, first writer wins) and trial parts uploaded one object each."""

from __future__ import annotations

import hashlib
import json
import uuid
from pathlib import Path

import pytest

from flows._address import StoreAddressError, local_root, local_store_path, store_fs
from flows._checks import check_store
from flows._object_store import fetch_entry, shared_location, upload_entry
from flows._refs import FileRef
from flows._rundir import RunFolderError
from flows._store import claim_dir, locked_stage, publish_dir
from flows._trial_folder import chunk_folder, done_trial_keys, localize_context, read_trials


@pytest.fixture
def object_store(tmp_path, monkeypatch):
    """A fresh memory:// store and this "machine's" home (its local cache lives there)."""
    import fsspec

    address = f"memory://ertchd-{uuid.uuid4().hex[:8]}"
    monkeypatch.setenv("ERTCHD_STORE", address)
    monkeypatch.setenv("ERTCHD_HOME", str(tmp_path / "machine-a"))
    yield address
    fs = fsspec.filesystem("memory")
    root = store_fs(address)[1]
    if fs.exists(root):
        fs.rm(root, recursive=True)


def _stage(final: Path, text: str, recording: bytes = b"rrd") -> FileRef:
    """A stage that writes two files into its claimed work folder and publishes them."""
    def fn() -> FileRef:
        work = claim_dir(final)
        (work / "data.txt").write_text(text)
        (work / "recordings").mkdir()
        (work / "recordings" / "x.rrd").write_bytes(recording)
        return FileRef.of(publish_dir(work, final))

    return locked_stage(fn)()


def test_paths_and_file_urls_are_folders(tmp_path):
    assert local_store_path(str(tmp_path / "s")) == tmp_path / "s"
    assert local_store_path((tmp_path / "s").as_uri()) == tmp_path / "s"
    assert local_store_path("file:///mnt/shared/ertchd") == Path("/mnt/shared/ertchd")
    assert local_store_path("s3://bucket/ertchd") is None
    assert local_root(str(tmp_path / "s")) == tmp_path / "s"
    with pytest.raises(StoreAddressError, match="not a host"):
        local_store_path("file://nas/ertchd")
    assert check_store((tmp_path / "new" / "store").as_uri()) == (tmp_path / "new" / "store").as_uri()
    with pytest.raises(RunFolderError, match=r"^file://nas/ertchd.*not a host|--store 'file://nas/ertchd'"):
        check_store("file://nas/ertchd")


def test_an_object_store_that_cannot_be_used_is_one_line(object_store):
    assert check_store(object_store) == object_store
    with pytest.raises(RunFolderError) as err:
        check_store("nosuchprotocol://bucket/ertchd")
    assert "\n" not in str(err.value) and "nosuchprotocol://bucket/ertchd" in str(err.value)


def test_entries_are_published_once_and_fetched_by_another_machine(object_store, tmp_path, monkeypatch):
    fs, root = store_fs(object_store)
    cache_a = local_root(object_store)
    assert cache_a.is_relative_to(tmp_path / "machine-a")
    final_a = cache_a / "feature" / "k1"
    ref_a = _stage(final_a, "one")
    manifest = json.loads(fs.cat_file(f"{root}/feature/k1.json"))  # written last: the completion marker
    assert sorted(manifest["files"]) == ["data.txt", "recordings/x.rrd"]
    assert manifest["sha256"] == ref_a.sha256
    assert fs.cat_file(f"{root}/feature/k1/{manifest['prefix']}/data.txt") == b"one"

    # Machine B (another home, so another cache) finds the entry in the object store.
    monkeypatch.setenv("ERTCHD_HOME", str(tmp_path / "machine-b"))
    cache_b = local_root(object_store)
    assert cache_b != cache_a
    computed = []

    def fn() -> FileRef:
        claim_dir(cache_b / "feature" / "k1")
        computed.append(True)  # not reached: the entry is fetched
        raise AssertionError

    ref_b = locked_stage(fn)()
    assert not computed
    assert Path(ref_b.path) == cache_b / "feature" / "k1"
    assert ref_b.sha256 == ref_a.sha256 and (cache_b / "feature" / "k1" / "data.txt").read_text() == "one"

    # First writer wins: publishing the same key again (other recording bytes) keeps the first.
    other = cache_b / "feature" / "k1"
    (other / "recordings" / "x.rrd").write_bytes(b"other rrd")
    prefix = upload_entry(other)
    assert prefix == f"{root}/feature/k1/{manifest['prefix']}"
    assert len(fs.ls(f"{root}/feature/k1")) == 1
    assert fs.cat_file(f"{prefix}/recordings/x.rrd") == b"rrd"
    assert shared_location(cache_b / "feature" / "k1" / "data.txt") == \
        fs.unstrip_protocol(f"{root}/feature/k1/{manifest['prefix']}/data.txt")


def test_a_damaged_shared_copy_is_not_fetched(object_store, tmp_path, monkeypatch):
    fs, root = store_fs(object_store)
    _stage(local_root(object_store) / "feature" / "k2", "good")
    manifest = json.loads(fs.cat_file(f"{root}/feature/k2.json"))
    fs.pipe_file(f"{root}/feature/k2/{manifest['prefix']}/data.txt", b"bit rot")
    monkeypatch.setenv("ERTCHD_HOME", str(tmp_path / "machine-b"))
    final = local_root(object_store) / "feature" / "k2"
    work = final.with_name(".k2.test.partial")
    work.mkdir(parents=True)
    assert not fetch_entry(final, work)
    assert list(work.iterdir()) == []  # nothing half-downloaded is left


def test_trial_parts_go_to_the_object_store_and_come_back(object_store, tmp_path):
    from ertchd.bench import ChunkJob, ResultStore, TrialSpec

    fs, root = store_fs(object_store)
    url = fs.unstrip_protocol(f"{root}/trials/t1")
    assert shared_location(local_root(object_store) / "trials" / "t1") == url
    specs = [TrialSpec(task="box_place", condition="condition2", problem_id=f"box_place/c2/{i:03d}",
                       problem_index=i, repeat=0, planner="P", seed=i, time_limit=1.0) for i in range(2)]

    def execute(spec):
        return {"status": "EXACT", "solved": True, "time_s": 0.1, "state_checks": 10 + spec.seed,
                "motion_checks": 1, "n_waypoints": 2, "tree_start": 1, "tree_goal": 1}

    for chunk in (specs[:1], specs[1:]):
        with chunk_folder(url) as folder:
            assert not folder.startswith("memory:")
            ChunkJob(execute, folder)(chunk)
    assert len(fs.glob(f"{root}/trials/t1/part-*.parquet")) == 2
    assert done_trial_keys(url) == {s.key for s in specs}
    local = read_trials(url, tmp_path / "cache" / "t1")
    table = ResultStore(local).table()
    assert table["state_checks"].to_list() == [10, 11]
    assert read_trials(str(tmp_path / "plain"), tmp_path / "unused") == tmp_path / "plain"


def test_a_trial_context_of_urls_becomes_local_files(object_store, tmp_path):
    from ertchd.bench import TrialContext

    fs, root = store_fs(object_store)
    fs.pipe_file(f"{root}/experiences/k/p/database.parquet", b"parquet bytes")
    url = fs.unstrip_protocol(f"{root}/experiences/k/p/database.parquet")
    fs.pipe_file(f"{root}/experiences/k/p/gmr_demos.npz", b"demo model bytes")
    demos_url = fs.unstrip_protocol(f"{root}/experiences/k/p/gmr_demos.npz")
    ctx = TrialContext(human_databases={"box_place/mocap": url}, gmr_models={"box_place/mocap": "/a/gmr.npz"},
                       gmr_demo_models={"box_place/mocap": demos_url})
    local = localize_context(ctx)
    assert Path(local.human_databases["box_place/mocap"]).read_bytes() == b"parquet bytes"
    assert Path(local.gmr_demo_models["box_place/mocap"]).read_bytes() == b"demo model bytes"
    assert local.gmr_models == ctx.gmr_models  # a path stays a path
    plain = TrialContext(human_databases={"box_place/mocap": "/x/database.parquet"})
    assert localize_context(plain) is plain


def test_a_writer_that_finishes_second_keeps_the_first_entry(object_store, monkeypatch):
    """Two machines computed the same entry at once: the one whose manifest came first stands,
    the other removes its upload (nothing mixed, nothing left behind)."""
    fs, root = store_fs(object_store)
    real_put = type(fs).put_file
    calls = []

    def put_file(self, lpath, rpath, *args, **kwargs):
        if not calls:  # the other writer publishes while this one uploads its first file
            self.pipe_file(f"{root}/feature/k3/theirs/data.txt", b"theirs")
            self.pipe_file(f"{root}/feature/k3.json", json.dumps(
                {"prefix": "theirs", "sha256": "x", "files": {"data.txt": "y"}}).encode())
        calls.append(rpath)
        return real_put(self, lpath, rpath, *args, **kwargs)

    monkeypatch.setattr(type(fs), "put_file", put_file)
    _stage(local_root(object_store) / "feature" / "k3", "mine")
    assert calls  # this writer did upload, and then saw the other's manifest
    assert json.loads(fs.cat_file(f"{root}/feature/k3.json"))["prefix"] == "theirs"
    assert [p.rsplit("/", 1)[-1] for p in fs.ls(f"{root}/feature/k3", detail=False)] == ["theirs"]


@pytest.mark.parametrize(("store_arg", "detail"), [
    ("nosuchprotocol://bucket/x", "nosuchprotocol://bucket/x"),
    ("file://nas/ertchd", "not a host"),
])
def test_run_refuses_a_store_it_cannot_use_in_one_line(store_arg, detail, tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from ertchd.cli import app

    monkeypatch.setenv("ERTCHD_HOME", str(tmp_path / "home"))
    monkeypatch.setenv("ERTCHD_STORE", str(tmp_path / "home" / "store"))  # restored after --store set it
    res = CliRunner().invoke(app, ["run", "--profile", "tiny", "--out", str(tmp_path / "run"),
                                   "--store", store_arg])
    assert res.exit_code == 2, res.output
    err = res.stderr.strip().splitlines()
    assert len(err) == 1 and detail in err[0] and "Traceback" not in res.output
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("bad", ["../../escaped.txt", "/tmp/escaped.txt", "a/../../escaped.txt"])
def test_a_manifest_naming_a_path_outside_the_entry_is_not_fetched(bad, object_store, tmp_path, monkeypatch):
    """The object store's manifest names the files to download: a name that leaves the work
    folder is refused (the entry is recomputed), nothing is written outside it."""
    fs, root = store_fs(object_store)
    _stage(local_root(object_store) / "feature" / "k3", "good")
    manifest = json.loads(fs.cat_file(f"{root}/feature/k3.json"))
    fs.pipe_file(f"{root}/feature/k3/{manifest['prefix']}/{bad.lstrip('/')}", b"evil")
    manifest["files"] = {bad: hashlib.sha256(b"evil").hexdigest()}
    fs.pipe_file(f"{root}/feature/k3.json", json.dumps(manifest).encode())
    monkeypatch.setenv("ERTCHD_HOME", str(tmp_path / "machine-b"))
    final = local_root(object_store) / "feature" / "k3"
    work = final.with_name(".k3.test.partial")
    work.mkdir(parents=True)
    before = sorted(p for p in tmp_path.rglob("*") if p.name == "escaped.txt")
    assert not fetch_entry(final, work)
    assert list(work.iterdir()) == []
    assert sorted(p for p in tmp_path.rglob("*") if p.name == "escaped.txt") == before == []
    assert not Path("/tmp/escaped.txt").exists()
