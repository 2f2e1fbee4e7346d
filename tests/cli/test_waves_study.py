"""examples/waves_study.py and its sweep file examples/waves_study.toml (issue 33 part 5,
docs/sea.md "The study"): the base loads, the grid expands to the stated cells (Hs 0.5,
1, 2, 3 m x mission depth 10, 20, 40 m x heading astern, beam), every cell validates, and the
calm baseline is the same mission without [sea.waves]. Nothing is run."""

import importlib.util
import itertools
from pathlib import Path

import pytest

from lfmujoco.bench import without_waves
from lfmujoco.scenario import load_scenario
from lfmujoco.sweep import cells_of, plan

ROOT = Path(__file__).parents[2]


@pytest.fixture(scope="module")
def study():
    spec = importlib.util.spec_from_file_location("waves_study", ROOT / "examples/waves_study.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_grid_is_the_stated_one(study):
    axes = study.study_axes()
    assert [a.keys for a in axes] == [("sea.waves.hs_m",), ("sea.waves.mission_depth_m",), ("sea.waves.heading_deg",)]
    cells = cells_of(axes)
    assert len(cells) == 24 and study.SEEDS == 10
    expected = itertools.product((0.5, 1, 2, 3), (10, 20, 40), (0, 90))
    assert [(c["sea.waves.hs_m"], c["sea.waves.mission_depth_m"], c["sea.waves.heading_deg"]) for c in cells] \
        == list(expected)
    # the file's header gives the same command, for a user who runs the sweep by hand
    header = (ROOT / "examples/waves_study.toml").read_text()
    for arg in study.grid_args():
        assert f"--grid {arg}" in header


def test_every_cell_validates_with_the_scene_s_seabed_and_the_waves_scenario_s_sea(study):
    waves, calm = study.scenarios()
    assert not waves.variant and waves.sea.waves.water_depth_m is None
    cells, jobs = plan(waves, study.study_axes(), 1)
    assert len(cells) == len(jobs) == 24
    ref = load_scenario("waves").sea.waves
    for c in cells:
        w = c["scenario"].sea.waves
        assert (w.hs_m, w.mission_depth_m, w.heading_deg) == tuple(c["cell"].values())
        assert w.water_depth == w.mission_depth_m + 20.0  # the seabed 20 m below the team
        assert (w.spectrum, w.tp_s, w.gamma, w.components, w.spreading_s) == (
            ref.spectrum, ref.tp_s, ref.gamma, ref.components, ref.spreading_s)


def test_the_headings_are_the_waves_scenario_s_astern_and_beam(study):
    by_label = {v.label: v.sea.waves.heading_deg for v in load_scenario("waves").variants()}
    assert {name: by_label[name] for name in study.HEADINGS.values()} == {v: k for k, v in study.HEADINGS.items()}


def test_the_calm_baseline_is_the_same_mission_without_waves(study):
    waves, calm = study.scenarios()
    assert calm.sea is None
    a = without_waves(waves).model_dump(mode="json")
    b = calm.model_dump(mode="json")
    assert {k for k in a if a[k] != b[k]} == {"name", "description"}
    # the default `waves` scenario (20 m, Hs 2) is the study's cell of the same values
    w20 = waves.replace(**{"sea.waves.heading_deg": 0.0}).model_dump(mode="json")
    astern = load_scenario("waves").variants()[1].model_dump(mode="json")
    assert astern["sea"]["waves"].pop("water_depth_m") == 40.0
    w20["sea"]["waves"].pop("water_depth_m")
    assert {k for k in w20 if w20[k] != astern[k]} == {"name", "description", "label"}


def test_a_shortened_study_keeps_the_grid(study):
    waves, calm = study.scenarios(60.0)
    assert waves.duration == calm.duration == 60.0
    assert len(cells_of(study.study_axes())) == 24


def test_the_table_puts_the_calm_row_first_at_every_depth(study):
    metrics = {key: 1.0 for _, key, _, _ in study.METRICS}
    rows = [{"cell": 0, "status": "completed", **metrics}]
    calm = study.cells_from_rows(rows, hs=0.0)
    waves = study.cells_from_rows([{"cell": i, "status": "completed", "grid.sea.waves.hs_m": hs,
                                    "grid.sea.waves.mission_depth_m": d, "grid.sea.waves.heading_deg": h, **metrics}
                                   for i, (hs, d, h) in enumerate(itertools.product((0.5,), (10.0, 20.0, 40.0),
                                                                                    (0.0, 90.0)))])
    lines = study.table(calm + waves).splitlines()[2:]
    assert len(lines) == 3 * 3
    assert [ln.split("|")[1:4] for ln in lines[:3]] == [[" 10 ", " 0 (calm) ", " - "], [" 10 ", " 0.5 ", " astern "],
                                                        [" 10 ", " 0.5 ", " beam "]]
