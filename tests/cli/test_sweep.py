"""The sweep command: axes, validation, seeds that depend only on the cell, the local and
Dask engines giving the same rows, resume, and failed runs kept as rows."""

import json

import numpy as np
import pyarrow.parquet as pq
import pytest

from lfmujoco import sweep
from lfmujoco.scenario import ScenarioError, load_scenario

SHORT = {"duration": 15.0}  # long enough to leave the settle window, short enough for CI


@pytest.fixture(scope="module")
def base():
    return load_scenario("current", SHORT)


def _rows(out):
    return pq.read_table(out / "runs.parquet").to_pylist()


def _by_run(rows):
    return {(r["cell_key"], r["seed_index"]): r for r in rows}


def _metrics(row):
    return {k: v for k, v in row.items() if k.startswith("m.") or k in ("status", "reason", "all_requirements")}


# -- axes -------------------------------------------------------------------------------------
@pytest.mark.parametrize("spec, values", [
    ("formation.k=0.5,1,2", [0.5, 1, 2]),
    ("segment_time=20:50:10", [20, 30, 40, 50]),          # stop included when on a step
    ("segment_time=20:45:10", [20, 30, 40]),              # and left out when not
    ("current_speed=0:0.3:0.1", [0.0, 0.1, 0.2, 0.3]),    # float steps without drift
    ("formation.shape=\"vee\",\"column\"", ["vee", "column"]),
    ("follower.kp=[5,5,5],[8,8,8]", [[5, 5, 5], [8, 8, 8]]),
])
def test_axis_values(spec, values):
    key, got = sweep.parse_axis(spec)
    assert key == spec.split("=")[0]
    assert got == values


def test_zipped_axes_make_one_axis_and_the_grid_is_their_product():
    axes = sweep.expand_grid(["current_speed=0,0.2"], ["follower.kp=[5,5,5],[8,8,8]", "follower.kd=[1,1,1],[2,2,2]"])
    assert [len(a) for a in axes] == [2, 2]
    cells = sweep.cells_of(axes)
    assert len(cells) == 4
    assert cells[1] == {"current_speed": 0, "follower.kp": [8, 8, 8], "follower.kd": [2, 2, 2]}


@pytest.mark.parametrize("grid, zipped, message", [
    (["segment_time"], [], "KEY=VALUES"),
    (["segment_time="], [], "no values"),
    (["segment_time=50:20:10"], [], "empty"),
    (["segment_time=1:a"], [], "start:stop"),
    (["formation.k=1", "formation.k=2"], [], "twice"),
    ([], ["follower.kp=[1,1,1],[2,2,2]", "follower.kd=[1,1,1]"], "same number of values"),
])
def test_bad_axes_say_what_is_wrong(grid, zipped, message):
    with pytest.raises(ScenarioError, match=message):
        sweep.expand_grid(grid, zipped)


@pytest.mark.parametrize("cell, message", [
    ({"leader.kp": [-1, 1, 1]}, "leader.kp"),
    ({"formation.bogus": 1}, "formation.bogus"),
    ({"segment_time": -5}, "segment_time"),
    ({"current_speed": -0.1}, "current_speed"),
    ({"spacing": 0}, "spacing"),
])
def test_every_cell_is_validated_with_the_key_named(base, cell, message):
    with pytest.raises(ScenarioError, match=message):
        sweep.resolve(base, cell)


def test_shorthands_resolve_to_scenario_keys(base):
    sc = sweep.resolve(base, {"segment_time": 30, "current_speed": 0.1})
    assert sc.trajectory.segment_times == (30.0,) * len(base.trajectory.segment_times)
    hold = base.duration - base.trajectory.duration
    assert sc.duration == pytest.approx(30.0 * len(base.trajectory.segment_times) + max(hold, 0.0))
    speed = np.linalg.norm(sc.current)
    assert speed == pytest.approx(0.1)
    # the direction of the scenario's own current is kept
    assert np.allclose(np.array(sc.current) / speed, np.array(base.current) / np.linalg.norm(base.current))
    assert sweep.resolve(base, {"trajectory.segment_time": 30}).trajectory.segment_times == sc.trajectory.segment_times


def test_spacing_scales_the_nearest_pair(base):
    from lfmujoco.team import team_geometry

    for name in ("current", "team3", "chain3"):
        sc = sweep.resolve(load_scenario(name, SHORT), {"spacing": 7.5})
        xy = team_geometry(sc).stations[:, :2]
        d = min(np.linalg.norm(xy[i] - xy[j]) for i in range(len(xy)) for j in range(i + 1, len(xy)))
        assert d == pytest.approx(7.5, rel=1e-6), name


# -- seeds --------------------------------------------------------------------------------
def test_seeds_depend_on_the_cell_and_index_only():
    a = sweep.cell_seeds(7, {"current_speed": 0.2, "formation.k": 1}, 3)
    b = sweep.cell_seeds(7, {"formation.k": 1, "current_speed": 0.2}, 5)  # other order, more seeds
    assert [s.generate_state(4).tolist() for s in a] == [s.generate_state(4).tolist() for s in b[:3]]
    other_cell = sweep.cell_seeds(7, {"current_speed": 0.1, "formation.k": 1}, 3)
    other_base = sweep.cell_seeds(8, {"current_speed": 0.2, "formation.k": 1}, 3)
    states = {tuple(s.generate_state(4)) for s in [*a, *other_cell, *other_base]}
    assert len(states) == 9


# -- running ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def local_sweep(base, tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    axes = sweep.expand_grid(["current_speed=0,0.2", "formation.k=0.5,1"], [])
    summary = sweep.run_sweep(base, axes, 2, out, progress=False, jobs=2)
    return out, summary


@pytest.mark.slow
def test_local_sweep_writes_a_row_per_run_and_a_summary_per_cell(local_sweep):
    out, summary = local_sweep
    assert summary["runs"] == summary["finished"] == 8 and not summary["interrupted"]
    rows = _rows(out)
    assert len(rows) == 8
    assert {(r["grid.current_speed"], r["grid.formation.k"]) for r in rows} == {(0, 0.5), (0, 1), (0.2, 0.5), (0.2, 1)}
    for r in rows:
        assert r["status"] == "completed", r["reason"]
        assert r["m.leader.rmse_m.x"] is not None and r["m.leader.rmse_m.x"] > 0
        assert isinstance(r["all_requirements"], bool) and isinstance(r["payload_stable"], bool)
    # the runs of a cell differ (their own noise), and the CSV holds the same table
    cell0 = [r for r in rows if r["cell"] == 0]
    assert cell0[0]["m.leader.rmse_m.x"] != cell0[1]["m.leader.rmse_m.x"]
    assert len((out / "runs.csv").read_text().strip().splitlines()) == 9
    cells = pq.read_table(out / "cells.parquet").to_pylist()
    assert len(cells) == 4
    assert all(c["runs"] == 2 for c in cells)
    for c in cells:
        assert 0.0 <= c["pass.all_requirements"] <= 1.0
    for i in range(4):
        saved = json.loads((out / "scenarios" / f"cell-{i:04d}.json").read_text())
        assert "scenario" in saved and "cell" in saved
    assert (out / "cells.md").read_text().count("\n") >= 6
    assert (out / "heatmap_all_requirements.png").stat().st_size > 0
    assert (out / "distributions.png").stat().st_size > 0


@pytest.mark.slow
def test_one_cell_rerun_alone_reproduces_its_rows_bit_for_bit(base, local_sweep, tmp_path):
    out, _ = local_sweep
    alone = sweep.run_sweep(base, sweep.expand_grid(["current_speed=0.2", "formation.k=1"], []), 2, tmp_path,
                            progress=False, jobs=1)
    assert alone["finished"] == 2
    full = _by_run(_rows(out))
    for key, row in _by_run(_rows(tmp_path)).items():
        assert _metrics(row) == _metrics(full[key])


@pytest.mark.slow
def test_rerunning_skips_finished_runs(base, local_sweep):
    out, _ = local_sweep
    before = _rows(out)
    again = sweep.run_sweep(base, sweep.expand_grid(["current_speed=0,0.2", "formation.k=0.5,1"], []), 2, out,
                            progress=False)
    assert again["skipped_finished"] == 8 and again["finished"] == 8
    assert [_metrics(r) for r in _rows(out)] == [_metrics(r) for r in before]


@pytest.mark.slow
def test_a_partly_finished_sweep_resumes_where_it_stopped(base, tmp_path):
    axes = sweep.expand_grid(["current_speed=0,0.2"], [])
    sweep.run_sweep(base, sweep.expand_grid(["current_speed=0"], []), 1, tmp_path, progress=False)
    resumed = sweep.run_sweep(base, axes, 1, tmp_path, progress=False)
    assert resumed["skipped_finished"] == 1 and resumed["finished"] == 2


@pytest.mark.slow
def test_a_failed_run_is_a_row_with_its_reason_and_the_sweep_goes_on(base, tmp_path, monkeypatch):
    import lfmujoco.loop

    real = lfmujoco.loop.simulate_batch

    def flaky(scenarios, **kw):
        if any(s.formation.k[0] == 2 for s in scenarios):
            raise RuntimeError("solver blew up\nsecond line")
        return real(scenarios, **kw)

    monkeypatch.setattr(lfmujoco.loop, "simulate_batch", flaky)
    summary = sweep.run_sweep(base, sweep.expand_grid(["formation.k=1,2"], []), 1, tmp_path, progress=False,
                              chunk=1)
    rows = {r["grid.formation.k"]: r for r in _rows(tmp_path)}
    assert summary["finished"] == 2
    assert rows[1]["status"] == "completed"
    assert rows[2]["status"] == "failed" and rows[2]["reason"] == "RuntimeError: solver blew up"
    assert rows[2]["all_requirements"] is False


@pytest.mark.slow
def test_a_diverged_run_is_a_row_with_its_reason_beside_the_good_ones(base, tmp_path):
    # a 200 m/s current throws the hulls past the divergence speed at once
    summary = sweep.run_sweep(base, sweep.expand_grid(["current_speed=0.2,200"], []), 1, tmp_path, progress=False)
    rows = {r["grid.current_speed"]: r for r in _rows(tmp_path)}
    assert summary["finished"] == 2
    assert rows[0.2]["status"] == "completed"
    assert rows[200]["status"] == "diverged" and rows[200]["reason"]
    assert rows[200]["all_requirements"] is False and rows[200]["payload_stable"] is False
    md = (tmp_path / "cells.md").read_text()
    assert "0/1" in md  # the diverged cell shows no completed run


@pytest.mark.slow
def test_dask_local_cluster_gives_the_local_rows(base, local_sweep, tmp_path):
    pytest.importorskip("distributed")
    out, _ = local_sweep
    axes = sweep.expand_grid(["current_speed=0,0.2", "formation.k=0.5,1"], [])
    summary = sweep.run_sweep(base, axes, 2, tmp_path, engine="dask", jobs=2, chunk=3, progress=False)
    assert summary["engine"] == "dask" and summary["finished"] == 8
    local, dask = _by_run(_rows(out)), _by_run(_rows(tmp_path))
    assert local.keys() == dask.keys()
    for key in local:
        assert _metrics(dask[key]) == _metrics(local[key]), key


# -- the command ------------------------------------------------------------------------------
@pytest.mark.slow
def test_cli_writes_the_tables_and_prints_the_cells(tmp_path, capsys):
    rc = sweep.main(["--scenario", "current", "--set", "duration=15", "--grid", "current_speed=0,0.2",
                     "--seeds", "1", "--out", str(tmp_path), "--quiet"])
    assert rc == 0
    assert "current_speed" in capsys.readouterr().out
    assert len(_rows(tmp_path)) == 2


@pytest.mark.parametrize("argv, message", [
    (["--grid", "leader.kp=-1"], "leader.kp"),
    (["--grid", "nope=1,2"], "unknown key nope"),
    (["--grid", "current_speed=0,0.1", "--heatmap", "current_speed,formation.k"], "--heatmap"),
    (["--seeds", "0"], "--seeds"),
    (["--engine", "spark"], "--engine"),
])
def test_cli_bad_input_exits_2_naming_the_argument(argv, message, capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        sweep.main(["--scenario", "current", "--out", str(tmp_path), *argv])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


@pytest.mark.slow
def test_an_axis_of_numbers_and_lists_is_written_as_json_text(base, tmp_path):
    # a scalar means "the same for every sensor", a list one value per sensor
    summary = sweep.run_sweep(base, sweep.expand_grid(["estimation.measurement_cov=1.0,[1.0,2.0,0.5]"], []), 1,
                              tmp_path, progress=False)
    assert summary["finished"] == 2
    values = sorted(r["grid.estimation.measurement_cov"] for r in _rows(tmp_path))
    assert values == ["1.0", "[1.0, 2.0, 0.5]"]
    assert len(pq.read_table(tmp_path / "cells.parquet")) == 2


@pytest.mark.slow
def test_a_part_file_cut_short_is_resumed_by_rerunning_the_torn_run(base, tmp_path, capsys):
    axes = sweep.expand_grid(["current_speed=0,0.2"], [])
    sweep.run_sweep(base, axes, 1, tmp_path, progress=False, chunk=1)
    part = sorted((tmp_path / "parts").glob("*.jsonl"))[-1]
    part.write_text(part.read_text()[:-40])  # a worker killed mid-write
    again = sweep.run_sweep(base, axes, 1, tmp_path, progress=False)
    assert again["finished"] == 2 and again["skipped_finished"] == 1
    assert "unreadable line" in capsys.readouterr().err


# -- the payload's verdicts in the cells (docs/payload.md, "The verdict: stable, rigging_ok, safe") --
@pytest.mark.slow
def test_each_run_row_carries_the_safe_and_rigging_verdicts_of_its_metrics(local_sweep):
    out, _ = local_sweep
    rows = _rows(out)
    for r in rows:
        assert r["payload_safe"] is r["m.payload.safe"] and r["payload_rigging_ok"] is r["m.payload.rigging_ok"]
        assert r["payload_safe"] is (r["payload_stable"] and r["payload_rigging_ok"])
    cells = pq.read_table(out / "cells.parquet").to_pylist()
    for c in cells:
        mine = [r for r in rows if r["cell"] == c["cell"]]
        for col in ("payload_safe", "payload_stable", "payload_rigging_ok"):
            assert c[f"pass.{col}"] == pytest.approx(np.mean([r[col] for r in mine]), abs=0)
    # current's default rig snaps in every run (issue 34): its ride may pass, its rigging does not
    assert all(not r["payload_rigging_ok"] for r in rows)
    assert (out / "heatmap_payload_safe.png").stat().st_size > 0
    head = (out / "cells.md").read_text().splitlines()[2]
    assert "| payload safe | payload stable | rigging ok |" in head


@pytest.mark.slow
def test_a_sweep_over_payload_weight_finds_the_taut_rig_safe(tmp_path):
    # nominal's first 15 s on its ropes (measured): 10 % heavy goes slack and snaps (DAF 2.8, 68 snaps),
    # 30 % heavy stays taut (DAF 1.6, no snap)
    base = load_scenario("nominal", SHORT)
    sweep.run_sweep(base, sweep.expand_grid(["payload.net_buoyancy_fraction=-0.1,-0.3"], []), 1, tmp_path,
                    progress=False, jobs=1)
    rows = {r["grid.payload.net_buoyancy_fraction"]: r for r in _rows(tmp_path)}
    assert (rows[-0.1]["payload_stable"], rows[-0.1]["payload_rigging_ok"], rows[-0.1]["payload_safe"]) == \
        (True, False, False)
    assert (rows[-0.3]["payload_stable"], rows[-0.3]["payload_rigging_ok"], rows[-0.3]["payload_safe"]) == \
        (True, True, True)
    md = (tmp_path / "cells.md").read_text()
    assert "| 100% | 100% | 100% |" in md and "| 0% | 100% | 0% |" in md  # safe | stable | rigging, per cell


def test_a_diverged_run_row_is_neither_safe_nor_sound(base, tmp_path):
    sweep.run_sweep(base, sweep.expand_grid(["current_speed=200"], []), 1, tmp_path, progress=False)
    (row,) = _rows(tmp_path)
    assert row["status"] == "diverged"
    assert (row["payload_safe"], row["payload_rigging_ok"], row["payload_stable"]) == (False, False, False)
