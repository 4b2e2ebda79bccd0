"""Where a pip user stands: the worked examples ship with the package.

The example scene is package data (``ertchd plan --scene shelf_wide`` finds it by name), and
the example demonstrations are a command, ``ertchd example-demos``, calling the library
function ``datasets/make_user_demos.py`` wraps.
"""

from __future__ import annotations

import fnmatch
import json
import sys
import tomllib
from pathlib import Path

from typer.testing import CliRunner

from ertchd.cli import app

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


def _invoke(*args: str):
    return runner.invoke(app, list(args), prog_name="ertchd", terminal_width=80)


# ------------------------------------------------------------------------------------ scene
def test_the_example_scene_is_package_data_and_the_clone_s_copy_is_the_same_file():
    from ertchd.tasks import SHIPPED_SCENES_DIR, shipped_scenes

    scenes = shipped_scenes()
    assert list(scenes) == ["shelf_wide"]
    rel = scenes["shelf_wide"].relative_to(ROOT / "ertchd").as_posix()
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    globs = setuptools["package-data"]["ertchd"]
    assert any(fnmatch.fnmatch(rel, g) for g in globs), (rel, globs)
    assert SHIPPED_SCENES_DIR == ROOT / "ertchd" / "tasks" / "scenes"
    # datasets/scenes/shelf_wide.json (README, datasets/README.md) is the shipped file, not a copy
    assert (ROOT / "datasets" / "scenes" / "shelf_wide.json").resolve() == scenes["shelf_wide"]


def test_a_bare_name_stands_for_a_shipped_scene_unless_a_file_of_that_name_is_here(tmp_path, monkeypatch):
    from ertchd.tasks import load_scene_file, shipped_scene, shipped_scenes

    shipped = shipped_scenes()["shelf_wide"]
    monkeypatch.chdir(tmp_path)
    assert shipped_scene("shelf_wide") == shipped == shipped_scene("shelf_wide.json")
    assert shipped_scene("elsewhere/shelf_wide.json") is None and shipped_scene("nope") is None
    tdef = load_scene_file("shelf_wide", check=False)
    assert tdef.name == "shelf_pick" and tdef.scene.name == "shelf_wide" and tdef.n_targets == 6
    (tmp_path / "shelf_wide.json").write_text(shipped.read_text())
    assert shipped_scene("shelf_wide.json") is None  # the user's own file of that name wins


def test_plan_names_the_shipped_scenes_when_a_scene_is_neither_task_nor_file(tmp_path):
    res = _invoke("plan", "--scene", "shelf_wider", "--start", "0 0 0 0 0 0", "--goal", "0 0 0 0 0 0",
                  "--out", str(tmp_path / "p"))
    assert res.exit_code == 2
    assert res.output.strip().splitlines() == [
        "ertchd plan: error: scene 'shelf_wider' is neither a task (shelf_pick, box_place, hook_hang), a "
        "scene shipped with ertchd (shelf_wide) nor a scene file; give one of those names or a .json "
        "scene file"]
    from ertchd.tasks import load_scene_file
    from ertchd.world import SceneSpecError

    try:
        load_scene_file(tmp_path / "missing.json")
    except SceneSpecError as exc:
        assert str(exc).endswith("give a scene file, or a scene shipped with ertchd by name (shelf_wide)")
    else:
        raise AssertionError("a missing scene file loaded")


# ---------------------------------------------------------------------------- example demos
def test_the_script_and_the_command_call_the_same_library_function(monkeypatch):
    import ertchd.demo

    sys.path.insert(0, str(ROOT / "datasets"))
    try:
        import make_user_demos
    finally:
        sys.path.remove(str(ROOT / "datasets"))
    assert make_user_demos.write_user_demos is ertchd.demo.write_user_demos
    calls = []
    monkeypatch.setattr(make_user_demos, "write_user_demos", lambda *a: calls.append(a) or [])
    assert make_user_demos.main(["out", "--task", "hook_hang", "--demos", "4", "--videos", "1"]) == 0
    assert calls == [(Path("out"), "hook_hang", 4, 1, 0)]


def _fake_writer(calls):
    def write(out, task, n_demos, n_videos, seed=0):
        folder = Path(out) / task
        folder.mkdir(parents=True, exist_ok=True)
        files = [folder / f"take{i:02d}.csv" for i in range(n_demos)] + [folder / "demos.json"]
        for f in files:
            f.write_text("x")
        calls.append((Path(out), task, n_demos, n_videos, seed))
        return files
    return write


def test_example_demos_writes_each_task_and_says_what_to_run_next(tmp_path, monkeypatch):
    import ertchd.demo

    calls = []
    monkeypatch.setattr(ertchd.demo, "write_user_demos", _fake_writer(calls))
    out = tmp_path / "demos"
    res = _invoke("example-demos", "--out", str(out), "--task", "box_place", "--task", "hook_hang",
                  "--demos", "4", "--videos", "1", "--seed", "3")
    assert res.exit_code == 0, res.output
    assert calls == [(out, "box_place", 4, 1, 3), (out, "hook_hang", 4, 1, 3)]
    assert res.output.splitlines() == [
        f"box_place: 5 files in {out / 'box_place'}", f"hook_hang: 5 files in {out / 'hook_hang'}",
        f"next: ertchd run --demos {out} --task box_place --task hook_hang --until experiences "
        "--out runs/mine"]
    owned = json.loads((out / ".ertchd-out.json").read_text())
    assert owned["command"] == "example-demos" and "box_place/take03.csv" in owned["owned"]
    # rerun with fewer takes: the earlier takes go, nothing else in the folder is touched
    (out / "notes.txt").write_text("mine")
    res = _invoke("example-demos", "--out", str(out), "--task", "box_place", "--demos", "2", "--videos", "0")
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in (out / "box_place").iterdir()) == ["demos.json", "take00.csv", "take01.csv"]
    assert (out / "notes.txt").read_text() == "mine" and (out / "hook_hang" / "take03.csv").exists()


def test_example_demos_refuses_bad_counts_and_a_folder_of_other_files_in_one_line(tmp_path, monkeypatch):
    import ertchd.demo

    monkeypatch.setattr(ertchd.demo, "write_user_demos", _fake_writer([]))
    for args, message in (
            (["--demos", "0"], "--demos must be a positive number of demonstrations per task, got 0"),
            (["--demos", "2", "--videos", "3"], "--videos must be between 0 and --demos (2), got 3"),
            (["--task", "shelf"], "unknown task 'shelf'; choose one of shelf_pick, box_place, hook_hang")):
        res = _invoke("example-demos", "--out", str(tmp_path / "d"), *args)
        assert res.exit_code == 2 and len(res.output.strip().splitlines()) == 1, res.output
        assert message in res.output
    mine = tmp_path / "mine"
    (mine / "box_place").mkdir(parents=True)
    (mine / "box_place" / "take00.mp4").write_bytes(b"my video")
    res = _invoke("example-demos", "--out", str(mine), "--task", "box_place")
    assert res.exit_code == 2 and len(res.output.strip().splitlines()) == 1, res.output
    assert res.output.startswith(f"ertchd example-demos: error: --out {mine}")
    assert (mine / "box_place" / "take00.mp4").read_bytes() == b"my video"


def test_example_demos_are_a_folder_ertchd_run_accepts(tmp_path):
    """The real generator (motion capture only, three takes: about 2 s)."""
    from ertchd.demo import scan_user_demonstrations

    out = tmp_path / "demos"
    res = _invoke("example-demos", "--out", str(out), "--task", "box_place", "--demos", "3", "--videos", "0")
    assert res.exit_code == 0, res.output
    found = scan_user_demonstrations(out, ["box_place"])
    assert list(found) == ["box_place"]
    assert sorted(p.name for p in (out / "box_place").iterdir()) == [
        "demos.json", "take00.csv", "take01.csv", "take02.csv"]
