"""The one atomic writer and file digest (ertchd._io)."""

from __future__ import annotations

import hashlib
import json
import os

import numpy as np
import pytest

from ertchd._io import (
    atomic_path,
    atomic_write_json,
    atomic_write_text,
    file_digest,
    is_temp_name,
    remove_temps,
    replace_folder,
    temp_sibling,
)


def test_atomic_write_replaces_and_leaves_no_temp(tmp_path):
    target = tmp_path / "sub" / "a.txt"
    atomic_write_text(target, "one")
    atomic_write_text(target, "two")
    assert target.read_text() == "two"
    assert [p.name for p in target.parent.iterdir()] == ["a.txt"]


def test_failed_write_keeps_old_file(tmp_path):
    target = tmp_path / "a.json"
    atomic_write_json(target, {"x": 1})
    with pytest.raises(RuntimeError, match="boom"), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert json.loads(target.read_text()) == {"x": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]


def test_json_refuses_nan(tmp_path):
    with pytest.raises(ValueError, match="Out of range float"):
        atomic_write_json(tmp_path / "n.json", {"x": float("nan")})
    assert not list(tmp_path.iterdir())
    atomic_write_json(tmp_path / "n.json", {"x": float("nan")}, allow_nan=True)
    assert "NaN" in (tmp_path / "n.json").read_text()


def test_temp_names_hidden_recognised_and_cleaned(tmp_path):
    plain = temp_sibling(tmp_path / "x.rrd")
    kept = temp_sibling(tmp_path / "x.npz", keep_suffix=True)
    assert plain.name.startswith(".x.rrd.tmp-") and plain.suffix == ".tmp"
    assert kept.suffix == ".npz" and is_temp_name(kept.name)
    assert not list(tmp_path.glob("*.rrd")) and not list(tmp_path.glob("[!.]*.npz"))
    (tmp_path / "keep.txt").write_text("k")
    assert sorted(p.name for p in remove_temps(tmp_path)) == sorted([plain.name, kept.name])
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]


def test_keep_suffix_lets_numpy_write_its_format(tmp_path):
    target = tmp_path / "m.npz"
    with atomic_path(target, keep_suffix=True) as tmp:
        np.savez(tmp, a=np.arange(3))
    np.testing.assert_array_equal(np.load(target)["a"], np.arange(3))
    assert [p.name for p in tmp_path.iterdir()] == ["m.npz"]


def test_replace_folder(tmp_path):
    old, new = tmp_path / "out", tmp_path / ".new"
    old.mkdir()
    (old / "a").write_text("old")
    new.mkdir()
    (new / "b").write_text("new")
    replace_folder(new, old)
    assert [p.name for p in tmp_path.iterdir()] == ["out"]
    assert [p.name for p in old.iterdir()] == ["b"]


def test_file_digest_matches_hashlib(tmp_path):
    data = os.urandom(3 << 20)
    (tmp_path / "f").write_bytes(data)
    assert file_digest(tmp_path / "f") == hashlib.sha256(data).hexdigest()
    assert file_digest(tmp_path / "f", "md5") == hashlib.md5(data).hexdigest()
