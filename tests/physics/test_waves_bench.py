"""The cost figures of the waves (lfmujoco.bench --waves, issue 33 part 7): the bench's sea is
the `waves` scenario's own, and the whole-run figure times `waves` against the same scenario
with [sea.waves] removed, the waves really on in one and off in the other."""

import math

import numpy as np
import pytest

from lfmujoco.bench import bench_sea, wave_run_cost, without_waves
from lfmujoco.scenario import load_scenario
from lfmujoco.sea import wave_field


def test_the_bench_s_sea_is_the_waves_scenario_s_field():
    spec, field = bench_sea(64)
    ref = load_scenario("waves").sea.waves
    assert spec == ref
    assert (field.water_depth, field.surface_z) == (40.0, 20.0)
    np.testing.assert_array_equal(field.table(), wave_field(ref, np.random.SeedSequence(0)).table())
    assert 4 * math.sqrt(field.m0()) == pytest.approx(2.0, rel=0.01)  # Hs 2 m
    assert bench_sea(8)[1].table().shape == (8, 6)


def test_without_waves_removes_only_the_waves():
    sc = load_scenario("waves").variants()[0]
    bare = without_waves(sc)
    assert sc.sea.waves is not None and bare.sea is None
    a, b = sc.model_dump(mode="json"), bare.model_dump(mode="json")
    assert {k for k in a if a[k] != b[k]} == {"sea"}
    # a [sea] that holds more than the waves keeps the rest
    kept = without_waves(sc.replace(**{"sea.speed.std": 0.05}))
    assert kept.sea is not None and kept.sea.waves is None and kept.sea.speed.std == 0.05


def test_the_whole_run_figure_times_waves_against_none():
    out = wave_run_cost(repeats=1, duration=2.0)
    assert out["has_sea_waves"] == {"none": False, "waves": True}
    assert out["leader_rmse_x_m"]["none"] != out["leader_rmse_x_m"]["waves"]  # the waves moved the team
    assert out["duration_s"] == 2.0 and out["components"] == 64 and out["variant"] == "head"
    assert out["ratio"] == pytest.approx(out["waves_s"] / out["none_s"])
    assert len(out["times_s"]["none"]) == len(out["times_s"]["waves"]) == 1
