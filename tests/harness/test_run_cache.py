"""The on-disk run cache (tests/runcache.py, docs/testing.md "The run cache"): a key that changes
with the scenario and the code, faithful pickles, one computation for two workers, a corrupted
entry computed again."""

import fcntl
import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import runcache
from conftest import strip_wall
from lfmujoco.loop import simulate
from lfmujoco.scenario import load_scenario

TESTS = Path(__file__).resolve().parents[1]


def _tree(root: Path) -> Path:
    for rel, text in {"lfmujoco/a.py": "x = 1\n", "lfmujoco/_c.c": "int x;\n", "controllers/b.py": "y = 2\n",
                      "models/m.xml": "<mujoco/>\n", "lfmujoco/scenarios/s.toml": "duration = 1.0\n",
                      "lfmujoco/README.md": "not code\n", "docs/d.md": "not code\n"}.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    return root


@pytest.mark.parametrize("changed", ["lfmujoco/a.py", "lfmujoco/_c.c", "controllers/b.py", "models/m.xml",
                                     "lfmujoco/scenarios/s.toml", "lfmujoco/new.py"])
def test_the_code_version_changes_with_every_source_and_nothing_else(tmp_path, changed):
    root = _tree(tmp_path)
    before = runcache.code_version.__wrapped__(root)
    for other in ("lfmujoco/README.md", "docs/d.md", "lfmujoco/__pycache__/a.cpython-311.pyc"):
        (root / other).parent.mkdir(parents=True, exist_ok=True)
        (root / other).write_text("changed\n")
    assert runcache.code_version.__wrapped__(root) == before
    path = root / changed
    path.write_text(path.read_text() + "# changed\n" if path.exists() else "z = 3\n")
    assert runcache.code_version.__wrapped__(root) != before


def test_the_key_changes_with_the_scenario_the_overrides_and_the_variant():
    sc = load_scenario("current", {"duration": 2.0})
    key = runcache.run_key(sc.model_dump_json(), "current", {"duration": 2.0}, None)
    assert key == runcache.run_key(load_scenario("current", {"duration": 2.0}).model_dump_json(), "current",
                                   {"duration": 2.0}, None)
    other = sc.replace(seed=sc.seed + 1).model_dump_json()
    assert len({key, runcache.run_key(other, "current", {"duration": 2.0}, None),
                runcache.run_key(sc.model_dump_json(), "current", {"duration": 2.0, "seed": 0}, None),
                runcache.run_key(sc.model_dump_json(), "current", {"duration": 2.0}, "a variant"),
                runcache.run_key(sc.model_dump_json(), "nominal", {"duration": 2.0}, None)}) == 5


def test_a_run_comes_back_from_its_pickle_as_it_was_computed():
    sc = load_scenario("current", {"duration": 2.0})
    run = simulate(sc, progress=False)
    back = pickle.loads(pickle.dumps(run, protocol=pickle.HIGHEST_PROTOCOL))
    np.testing.assert_array_equal(back.records, run.records)
    assert back.records.dtype == run.records.dtype
    assert back.scenario == run.scenario and back.status == run.status and back.reason == run.reason
    assert json.dumps(back.metrics, sort_keys=True, default=repr) == json.dumps(run.metrics, sort_keys=True,
                                                                                   default=repr)
    assert vars(back.geometry).keys() == vars(run.geometry).keys()
    for name, value in vars(run.geometry).items():
        np.testing.assert_equal(getattr(back.geometry, name), value, err_msg=name)
    for name in ("thrust_limit", "timestep", "control_period", "wall_time_s"):
        assert getattr(back, name) == getattr(run, name), name
    np.testing.assert_array_equal(back.hulls[back.leader].eta, run.hulls[run.leader].eta)


def test_an_entry_is_computed_once_and_then_read(tmp_path):
    calls = []

    def compute():
        calls.append(1)
        return {"x": np.arange(3.0)}

    a = runcache.cached("k", compute, tmp_path)
    b = runcache.cached("k", compute, tmp_path)
    assert len(calls) == 1
    np.testing.assert_array_equal(a["x"], b["x"])


def test_a_corrupted_entry_is_computed_again(tmp_path):
    runcache.cached("k", lambda: [1, 2, 3], tmp_path)
    (tmp_path / "k.pkl").write_bytes(b"\x80\x05 not a pickle")
    assert runcache.cached("k", lambda: [4, 5], tmp_path) == [4, 5]
    assert runcache.cached("k", lambda: [6], tmp_path) == [4, 5]  # and stored again


def test_a_value_that_does_not_pickle_is_returned_as_computed(tmp_path):
    value = {"f": lambda: 0}
    assert runcache.cached("k", lambda: value, tmp_path) is value
    assert not list(tmp_path.glob("*.pkl")) and not list(tmp_path.glob("*.tmp"))


WORKER = """
import os, sys, time
sys.path.insert(0, {tests!r})
import runcache
def compute():
    with open({log!r}, "a") as f:
        f.write(str(os.getpid()) + "\\n")
    time.sleep(0.5)
    return ("computed by", os.getpid())
print(runcache.cached("shared", compute, runcache.Path({where!r}))[1])
"""


def test_two_workers_asking_at_once_compute_once_and_read_the_same(tmp_path):
    log, where = tmp_path / "computed.txt", tmp_path / "cache"
    code = WORKER.format(tests=str(TESTS), log=str(log), where=str(where))
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=60)[0].strip() for p in procs]
    assert [p.returncode for p in procs] == [0, 0]
    assert len(log.read_text().split()) == 1  # one computed, the other waited and read
    assert outs[0] == outs[1] == log.read_text().strip()


def test_a_run_makes_its_own_folder_and_deletes_those_of_runs_that_are_over(tmp_path, monkeypatch):
    monkeypatch.delenv(runcache.RUN_ENV, raising=False)
    (tmp_path / "oldversion-0123").mkdir()  # a run that is over: nobody holds its .alive
    (tmp_path / "oldversion-0123" / ".alive").write_bytes(b"")
    (tmp_path / "oldversion-0123" / "x.pkl").write_bytes(b"")
    (tmp_path / "no-alive-file").mkdir()
    going = tmp_path / f"{runcache.code_version()}-going"  # another run still going: its .alive is locked
    going.mkdir()
    with open(going / ".alive", "a+b") as held:
        fcntl.flock(held, fcntl.LOCK_SH)
        folder = runcache.start_run(tmp_path)
        assert folder.parent == tmp_path and folder.name.startswith(runcache.code_version() + "-")
        assert os.environ[runcache.RUN_ENV] == folder.name
        assert sorted(p.name for p in tmp_path.iterdir()) == sorted([folder.name, going.name])
    assert runcache.prune(tmp_path) == [going.name]  # over now; this process still holds its own run's
    assert [p.name for p in tmp_path.iterdir()] == [folder.name]
    runcache.end_run(folder)  # the run ends: its folder goes
    assert not list(tmp_path.iterdir())


def test_the_cache_can_be_turned_off(monkeypatch):
    monkeypatch.setenv(runcache.ENV, "off")
    assert runcache.cache_root() is None
    assert runcache.cached("never stored", lambda: 7) == 7
    monkeypatch.setenv(runcache.ENV, "/some/where")
    assert runcache.cache_root() == Path("/some/where")
    monkeypatch.delenv(runcache.ENV)
    assert runcache.cache_root() == runcache.ROOT / ".pytest_cache" / "lfmujoco-runs"


def test_a_cached_scenario_run_is_the_run_computed_afresh(monkeypatch, tmp_path):
    from conftest import cached_run

    monkeypatch.setenv(runcache.ENV, str(tmp_path))
    monkeypatch.delenv(runcache.RUN_ENV, raising=False)
    first = cached_run("current", {"duration": 2.0})
    again = cached_run("current", {"duration": 2.0})
    assert len(list(tmp_path.glob("*/*.pkl"))) == 1
    fresh = simulate(load_scenario("current", {"duration": 2.0}), progress=False)
    runcache.end_run(runcache.run_dir())
    for got in (first, again):
        np.testing.assert_array_equal(got.records, fresh.records)
        assert json.dumps(strip_wall(got.metrics), sort_keys=True, default=repr) == \
            json.dumps(strip_wall(fresh.metrics), sort_keys=True, default=repr)
