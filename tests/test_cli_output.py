"""What ``ertchd run`` says when it has finished: every recording by name, the store, Prefect."""

from pathlib import Path

from ertchd.cli._run import _print_outputs


def test_the_closing_summary_lists_every_recording_and_where_the_caches_are(tmp_path, monkeypatch, capsys):
    run = tmp_path / "run"
    names = ["demonstrations/box_place-rgb/recordings/demonstrations.rrd",
             "plans/plan_box_place.rrd", "report/recordings/statistics.rrd"]
    for name in names:
        (run / name).parent.mkdir(parents=True, exist_ok=True)
        (run / name).write_bytes(b"rrd")
        (run / name).with_suffix(".mcap").write_bytes(b"mcap")
    monkeypatch.setenv("ERTCHD_STORE", str(tmp_path / "store"))
    monkeypatch.setenv("PREFECT_HOME", str(tmp_path / "prefect"))
    _print_outputs({"run_dir": str(run), "report": str(run / "report" / "report.md")})
    out = capsys.readouterr().out
    assert "3 Rerun recordings" in out and "3 MCAP files" in out
    for name in names:  # the plans and the statistics recording too, not only */*/recordings
        assert f"  {Path(name)}\n" in out, out
    assert f"store:       {tmp_path / 'store'}" in out
    assert f"PREFECT_HOME={tmp_path / 'prefect'} prefect server start" in out
    assert f"ertchd verify {run}" in out
