"""One damaged record never poisons the store, and a store works wherever it is moved (issue 25,
item 6).

Each case damages one thing a run reads from the store — a leftover Prefect result record, an
index record, an entry's manifest, a file inside an entry — and runs the one-stage toy flow of
``served_stage.py`` (made like the pipeline's stages) against it: the stage is recomputed or
served, never a crash.  Every case uses its own store (``ERTCHD_STORE`` in ``tmp_path``).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest


def _run(name: str, log: Path) -> dict:
    from served_stage import toy_flow

    toy_flow(name, str(log))
    return json.loads(log.read_text().splitlines()[-1])


def _index_record(root: Path) -> Path:
    (record,) = (root / "index" / "served-toy").glob("*.json")
    return record


def _manifest(entry: Path) -> Path:
    return entry.with_name(f".{entry.name}.json")


def _prefect_records(root: Path, content: bytes) -> None:
    """Records where Prefect kept cached results before the store became the cache."""
    for sub in ("keys", "results"):
        (root / "prefect" / sub).mkdir(parents=True, exist_ok=True)
        for key in ("0" * 64, "f" * 64):
            (root / "prefect" / sub / key).write_bytes(content)


def _entry_file_truncated(entry: Path) -> None:
    data = entry / "data.txt"
    data.write_bytes(data.read_bytes()[:2])


def _entry_file_emptied(entry: Path) -> None:
    (entry / "data.txt").write_bytes(b"")


def _entry_replaced_by_a_file(entry: Path) -> None:
    shutil.rmtree(entry)
    entry.write_bytes(b"PAR1 truncated")


def _index(content: bytes):
    return lambda root, entry: _index_record(root).write_bytes(content)


def _manifest_holds(content: bytes):
    return lambda root, entry: _manifest(entry).write_bytes(content)


def _manifest_is_a_folder(root: Path, entry: Path) -> None:
    _manifest(entry).unlink()
    _manifest(entry).mkdir()


# (what is damaged, how) -> the state the stage must end in
DAMAGE = [
    ("prefect records empty", lambda root, entry: _prefect_records(root, b""), "Cached"),
    ("prefect records truncated", lambda root, entry: _prefect_records(root, b'{"metadata": {"st'), "Cached"),
    ("index record empty", _index(b""), "Completed"),
    ("index record truncated", _index(b'{"entry": "served-t'), "Completed"),
    ("index record garbled", _index(b"\xff\xfe\x00garbage"), "Completed"),
    ("index record nested deeply", _index(b"[" * 100_000), "Completed"),
    ("manifest empty", _manifest_holds(b""), "Recomputed"),
    ("manifest truncated", _manifest_holds(b'{"sha256": "ab'), "Recomputed"),
    ("manifest garbled", _manifest_holds(b"\x00\x01\x02\xff"), "Recomputed"),
    ("manifest nested deeply", _manifest_holds(b"[" * 100_000), "Recomputed"),
    ("manifest nested deeply, short", _manifest_holds(b"[" * 4000), "Recomputed"),
    ("manifest of another shape", _manifest_holds(b'{"sha256": [1]}'), "Recomputed"),
    ("manifest huge", _manifest_holds(b'{"sha256": "' + b"a" * (8 << 20) + b'"}'), "Recomputed"),
    ("manifest is a folder", _manifest_is_a_folder, "Recomputed"),
    ("entry file truncated", lambda root, entry: _entry_file_truncated(entry), "Recomputed"),
    ("entry file emptied", lambda root, entry: _entry_file_emptied(entry), "Recomputed"),
    ("entry replaced by a file", lambda root, entry: _entry_replaced_by_a_file(entry), "Recomputed"),
]


@pytest.mark.parametrize(("case", "damage", "state"), DAMAGE, ids=[c for c, _, _ in DAMAGE])
def test_a_damaged_record_is_detected_and_recomputed(case, damage, state, prefect_home, tmp_path,
                                                     monkeypatch):
    root = tmp_path / "store"
    monkeypatch.setenv("ERTCHD_STORE", str(root))
    log = tmp_path / "runs.jsonl"
    first = _run(case, log)
    assert first["state"] == "Completed"
    entry = Path(first["path"])
    damage(root, entry)
    again = _run(case, log)
    assert again["state"] == state, again
    assert (Path(again["path"]) / "data.txt").read_text() == case
    assert _run(case, log)["state"] == "Cached"  # the store is healthy again
    leftovers = [p.name for p in entry.parent.iterdir() if p.name.endswith((".old", ".partial", ".tmp"))]
    assert not leftovers, leftovers


def test_a_moved_store_is_served_from_its_new_place(prefect_home, tmp_path, monkeypatch):
    """Index records and manifests hold no absolute path: a store copied or moved elsewhere
    serves its entries there (and the old place is never read)."""
    old, new = tmp_path / "a" / "store", tmp_path / "b" / "moved"
    monkeypatch.setenv("ERTCHD_STORE", str(old))
    log = tmp_path / "runs.jsonl"
    first = _run("moved", log)
    assert first["state"] == "Completed"
    new.parent.mkdir()
    old.rename(new)
    monkeypatch.setenv("ERTCHD_STORE", str(new))
    again = _run("moved", log)
    assert again["state"] == "Cached", again
    assert Path(again["path"]).parent.parent == new.resolve() and again["sha256"] == first["sha256"]
    assert not old.exists()
    copy = tmp_path / "c" / "copy"
    shutil.copytree(new, copy, symlinks=True)
    monkeypatch.setenv("ERTCHD_STORE", str(copy))
    assert _run("moved", log)["state"] == "Cached"


def test_keys_of_stages_that_take_store_paths_do_not_depend_on_where_the_store_is(tmp_path):
    """The trials and plans stages take the trial context, which holds the databases' paths in
    the store: their cache and entry keys count those paths relative to the store, so a moved
    store keeps its trials and plans."""
    from flows._cache import call_key, portable

    def context(root: Path) -> dict:
        return {"TrialContext": {"human_databases": {"box_place/rgb": str(root / "experiences" / "k" /
                                                                        "database.parquet")},
                                 "problem_seed": 0, "scenes": {}}}

    a, b = tmp_path / "a", tmp_path / "b"
    assert portable(context(a), a) == portable(context(b), b)
    assert portable(context(a), a) != portable(context(a), b)  # a path outside the store stays itself
    key = call_key("src", {"context": context(a)}, root=a)
    assert key == call_key("src", {"context": context(b)}, root=b)
    assert portable({"p": Path(a / "x")}, a) == {"p": "<store>/x"} and portable(str(a), a) == "<store>"
