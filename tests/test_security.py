"""Nothing a file says can run code or reach outside the run (issue 25, items 1-3).

Each test reproduces an attack that worked on main 3c8cdad and shows it no longer does.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest


class _Payload:
    """Unpickling this creates ``marker``: proof that a pickle from the store was loaded."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _prefect_call_key(source: str, inputs: dict) -> str:
    """The key Prefect looked stage results up by (main 3c8cdad's ``StageCachePolicy``), which
    is also the key of the store's own index now."""
    blob = json.dumps({"source": source, "inputs": inputs}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


def test_a_pickled_record_in_the_store_does_not_run(prefect_home, tmp_path):
    """A crafted Prefect result record (``"serializer": {"type": "pickle"}``) and a pickle
    payload for the very key the next run looks up, plus forged index records: the run does
    not unpickle anything, computes the stage and overwrites the index record."""
    from prefect._internal.result_records import ResultRecordMetadata
    from prefect.serializers import PickleSerializer
    from served_stage import toy_flow

    from flows._stage_tasks import _SOURCES, store_root

    root = store_root()
    marker = tmp_path / "pwned"
    key = _prefect_call_key(_SOURCES["served-toy"], {"name": "attacked", "code": "code"})
    results = root / "prefect" / "results"
    for folder in (root / "prefect" / "keys", results):
        folder.mkdir(parents=True, exist_ok=True)
    payload = PickleSerializer().dumps(_Payload(marker))
    (results / key).write_bytes(payload)
    meta = ResultRecordMetadata(storage_key=str(results / key), serializer=PickleSerializer())
    (root / "prefect" / "keys" / key).write_bytes(meta.dump_bytes())
    index = root / "index" / "served-toy" / f"{key}.json"
    index.parent.mkdir(parents=True, exist_ok=True)
    index.write_bytes(payload)  # not JSON: ignored

    log = tmp_path / "runs.jsonl"
    try:
        toy_flow("attacked", str(log))
    finally:
        assert not marker.exists(), "a pickle from the store was loaded"
    line = json.loads(log.read_text().splitlines()[-1])
    assert line["state"] == "Completed" and Path(line["path"], "data.txt").read_text() == "attacked"
    assert json.loads(index.read_text()) == {"entry": f"served-toy/{Path(line['path']).name}"}
    toy_flow("attacked", str(log))  # the run's own record serves the next run
    assert json.loads(log.read_text().splitlines()[-1])["state"] == "Cached"


def _entry(root: Path) -> Path:
    e = root / "served-toy" / "0123456789abcdef"
    e.mkdir(parents=True)
    return e


FORGED_INDEX = [
    ("not json", b"\x80\x04\x95 pickle"),
    ("a list", b'["served-toy/0123456789abcdef"]'),
    ("extra keys", b'{"entry": "served-toy/0123456789abcdef", "serializer": {"type": "pickle"}}'),
    ("absolute", b'{"entry": "/tmp/served-toy/0123456789abcdef"}'),
    ("dot-dot", b'{"entry": "served-toy/../../../tmp/victim"}'),
    ("another stage", b'{"entry": "report/0123456789abcdef"}'),
    ("not a key", b'{"entry": "served-toy/victim"}'),
    ("huge", b'{"entry": "served-toy/0123456789abcdef", "x": "' + b"a" * 10_000 + b'"}'),
]


@pytest.mark.parametrize(("case", "content"), FORGED_INDEX, ids=[c for c, _ in FORGED_INDEX])
def test_forged_index_records_are_ignored(case, content, tmp_path):
    from flows._cache import lookup_entry

    _entry(tmp_path)
    key = "ab" * 32
    f = tmp_path / "index" / "served-toy" / f"{key}.json"
    f.parent.mkdir(parents=True)
    f.write_bytes(content)
    assert lookup_entry(tmp_path, "served-toy", key) is None
    f.write_text(json.dumps({"entry": "served-toy/0123456789abcdef"}))  # the genuine form is read
    assert lookup_entry(tmp_path, "served-toy", key) == tmp_path / "served-toy" / "0123456789abcdef"


def test_an_index_record_through_a_symlink_is_ignored(tmp_path):
    from flows._cache import lookup_entry

    elsewhere = tmp_path / "elsewhere"
    _entry(elsewhere)
    store = tmp_path / "store"
    store.mkdir()
    (store / "served-toy").symlink_to(elsewhere / "served-toy")
    key = "cd" * 32
    f = store / "index" / "served-toy" / f"{key}.json"
    f.parent.mkdir(parents=True)
    f.write_text(json.dumps({"entry": "served-toy/0123456789abcdef"}))
    assert lookup_entry(store, "served-toy", key) is None


# ------------------------------------------------------------------------ item 3: the local cluster
def test_the_local_cluster_admits_only_the_run(tmp_path, monkeypatch):
    """The run's temporary Dask cluster: TLS on 127.0.0.1, no dashboard, and a client without
    the run's certificates is refused (anyone who connects could run code on the workers)."""
    import urllib.error
    import urllib.request

    import distributed
    import psutil

    from flows._running import _task_runner

    monkeypatch.setenv("ERTCHD_HOME", str(tmp_path))
    with _task_runner(None, 1) as runner:
        client = runner.client
        address = client.scheduler.address
        assert address.startswith("tls://127.0.0.1:"), address
        http = client.cluster.scheduler.http_server  # what a dashboard would be served from
        for page in ("/status", "/info/main/workers.html", "/health", "/metrics"):
            with pytest.raises(urllib.error.HTTPError, match="404"):
                urllib.request.urlopen(f"http://{http.address}:{http.port}{page}", timeout=5)
        listening = [c.laddr for p in [psutil.Process(), *psutil.Process().children(recursive=True)]
                     for c in p.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
        assert listening and all(a.ip == "127.0.0.1" for a in listening), listening
        with pytest.raises((OSError, TimeoutError)):
            distributed.Client(address.replace("tls://", "tcp://"), timeout="3s")
        with pytest.raises((OSError, TimeoutError, TypeError)):
            distributed.Client(address, timeout="3s")  # tls without the run's certificates
        assert client.submit(sum, [1, 2]).result(timeout=60) == 3  # the run itself gets in
