"""One pre-flight (issue 23, item 3): ``ertchd run`` checks a run's inputs once and passes the
frozen result to the flow, which checks nothing again; a flow given plain parameters (a served
run) runs the same function itself; a Dask cluster is probed once.

No pipeline runs here: the flow's body and the cluster are stand-ins.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from typer.testing import CliRunner

import flows._preflight as preflight_mod
from ertchd.cli import app
from flows._preflight import Preflight, preflight


@pytest.fixture
def isolated_store(tmp_path, monkeypatch):
    monkeypatch.setenv("ERTCHD_HOME", str(tmp_path / "home"))
    monkeypatch.setenv("ERTCHD_STORE", str(tmp_path / "store"))
    return tmp_path / "store"


def test_preflight_returns_what_it_checked_frozen(tmp_path, isolated_store):
    checked = preflight("tiny", seed=3, out=tmp_path / "run", until="experiences")
    assert isinstance(checked, Preflight)
    assert (checked.profile.name, checked.seed, checked.until) == ("tiny", 3, "experiences")
    assert checked.run_dir == (tmp_path / "run").absolute() and checked.run_dir.is_absolute()
    assert checked.store == str(isolated_store) and checked.user is None and checked.scenes == {}
    assert checked.cluster == () and checked.dask_address is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        checked.seed = 4  # type: ignore[misc]
    assert not (tmp_path / "run").exists() and not isolated_store.exists()  # nothing written


@pytest.mark.parametrize(("kwargs", "needle"), [
    ({"seed": -1}, "--seed must be an integer >= 0, got -1"),
    ({"until": "trials"}, "--until 'trials': choose experiences or report"),
    ({"workers": 0}, "--workers must be a positive number"),
])
def test_preflight_refuses_in_one_line(kwargs, needle, tmp_path, isolated_store):
    with pytest.raises(ValueError, match="^" + needle.replace("(", r"\(")) as err:
        preflight("tiny", out=tmp_path / "run", **kwargs)
    assert "\n" not in str(err.value)


def _fake_flow(monkeypatch, calls):
    """``flows.pipeline.pipeline`` as a stand-in that records its arguments."""
    import flows.pipeline

    def fake(**kwargs):
        calls.append(kwargs)
        return {"run_dir": str(kwargs["checked"].run_dir), "report": None, "stages": {}}

    monkeypatch.setattr(flows.pipeline, "pipeline", fake)


def test_run_checks_once_and_hands_the_result_to_the_flow(tmp_path, isolated_store, monkeypatch):
    """`ertchd run` calls the pre-flight once, probes the cluster once, and the flow gets the
    Preflight it returned (and nothing else)."""
    checks, probes, flows_called = [], [], []
    real = preflight_mod.preflight

    def counted(*args, **kwargs):
        checks.append(kwargs)
        return real(*args, **kwargs)

    monkeypatch.setattr(preflight_mod, "preflight", counted)
    monkeypatch.setattr(preflight_mod, "check_dask_address", lambda address: address)
    monkeypatch.setattr(preflight_mod, "probe_cluster",
                        lambda *a, **kw: probes.append(a) or ["tls://127.0.0.1:1"])
    _fake_flow(monkeypatch, flows_called)
    out = tmp_path / "run"
    res = CliRunner().invoke(app, ["run", "--profile", "tiny", "--out", str(out), "--seed", "2",
                                   "--dask-address", "tcp://127.0.0.1:8786"])
    assert res.exit_code == 0, res.output
    assert len(checks) == 1 and len(probes) == 1
    (call,) = flows_called
    assert set(call) == {"checked"}
    checked = call["checked"]
    assert isinstance(checked, Preflight) and checked.seed == 2 and checked.run_dir == out.absolute()
    assert checked.cluster == ("tls://127.0.0.1:1",) and checked.dask_address == "tcp://127.0.0.1:8786"


def test_the_flow_checks_nothing_again_when_given_a_preflight(tmp_path, isolated_store, monkeypatch):
    import flows.pipeline

    checked = preflight("tiny", out=tmp_path / "run")
    monkeypatch.setattr(flows.pipeline, "preflight", lambda *a, **kw: pytest.fail("checked twice"))
    seen = []

    def body(*args):
        seen.append((args, Path(args[2], ".ertchd-run.json").is_file()))  # the run recorded first
        return {"ok": True}

    monkeypatch.setattr(flows.pipeline, "_pipeline_body", body)
    assert flows.pipeline.pipeline.fn(checked=checked) == {"ok": True}
    (prof, seed, run_dir, dask_address, workers, user, until, scenes), recorded = seen[0]
    assert (prof, seed, run_dir, until, recorded) == (checked.profile, 0, checked.run_dir, "report", True)


def test_a_flow_given_plain_parameters_runs_the_same_preflight(tmp_path, isolated_store, monkeypatch):
    """A served run: its parameters come from the deployment, so the flow checks them itself,
    with its own Prefect API for the cluster probe."""
    import logging

    import flows._dask
    import flows.pipeline

    calls = []

    def counted(*args, **kwargs):
        calls.append(kwargs)
        return preflight(*args, **{k: v for k, v in kwargs.items() if k not in ("api", "log")})

    monkeypatch.setattr(flows.pipeline, "preflight", counted)
    monkeypatch.setattr(flows._dask, "run_api_url", lambda: ("http://127.0.0.1:4200/api", False))
    monkeypatch.setattr(flows.pipeline, "get_run_logger", lambda: logging.getLogger("test"))
    monkeypatch.setattr(flows.pipeline, "_pipeline_body", lambda *a: {"ok": True})
    assert flows.pipeline.pipeline.fn(profile="tiny", seed=1, out=str(tmp_path / "run")) == {"ok": True}
    (call,) = calls
    assert call["api"] == ("http://127.0.0.1:4200/api", False) and call["seed"] == 1
    with pytest.raises(ValueError, match="--until 'nope'"):
        flows.pipeline.pipeline.fn(profile="tiny", out=str(tmp_path / "run2"), until="nope")


def test_the_trials_do_not_probe_the_cluster_again(monkeypatch):
    import flows._checks
    import flows._dask
    from flows._running import _workers_share_this_api

    monkeypatch.setattr(flows._checks, "check_cluster", lambda *a, **kw: pytest.fail("probed twice"))
    monkeypatch.setattr(flows._dask, "run_api_url", lambda: ("http://127.0.0.1:4200/api", False))
    with _workers_share_this_api("tcp://127.0.0.1:8786"):
        pass
