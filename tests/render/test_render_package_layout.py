"""The render package (issue 32.4): every name importable where it was, the workers' entry
points found by their module path, benchmark_render at its new home and at its old one."""

import pickle

import lfmujoco.render as render
from lfmujoco import bench, loop, result
from lfmujoco.controllers import trajectory
from lfmujoco.render import painters, recorder, workers


def test_today_s_names_stay_importable_from_lfmujoco_render():
    for name in render.__all__:
        assert getattr(render, name) is not None
    assert render.benchmark_render is bench.benchmark_render  # lazily, from the bench
    assert render._tension_scale is painters.tension_scale  # the tests' old names
    assert render._painted_breaks is painters.painted_breaks


def test_the_workers_entry_points_pickle_by_their_module_path():
    for fn in (workers.worker_start, workers.worker_ready, workers.worker_render):
        assert pickle.loads(pickle.dumps(fn)) is fn
        assert fn.__module__ == "lfmujoco.render.workers"


def test_setting_the_package_s_clock_sets_the_recorder_s():
    saved = recorder._clock
    try:
        render._clock = lambda: 0.0
        assert recorder._clock is render._clock
    finally:
        render._clock = saved
    assert recorder._clock is saved


def test_the_loop_re_exports_the_names_that_moved_out_of_it():
    assert loop.SimResult is result.SimResult and loop.HullLog is result.HullLog
    assert loop.PayloadLog is result.PayloadLog
    assert loop.ReferencePath is trajectory.ReferencePath
