"""The render package (issue 32.4): its public names importable from it, the workers' entry
points found by their module path, no name left for the tests alone, benchmark_render at the bench."""

import pickle
import types

import lfmujoco.render as render
from lfmujoco import bench, loop, result
from lfmujoco.controllers import trajectory
from lfmujoco.render import painters, recorder, workers


def test_today_s_names_stay_importable_from_lfmujoco_render():
    for name in render.__all__:
        assert getattr(render, name) is not None
    assert render.tension_scale is painters.tension_scale and render.painted_breaks is painters.painted_breaks
    assert render.VideoRecorder is recorder.VideoRecorder
    assert callable(bench.benchmark_render)  # the render floor's home


def test_the_package_keeps_no_alias_for_the_tests():
    # the tests import the public names (the recorder takes its wall clock as an argument)
    assert type(render) is types.ModuleType
    for name in ("_tension_scale", "_painted_breaks", "_render_logged", "_clock", "benchmark_render"):
        assert not hasattr(render, name), name
    assert not hasattr(recorder, "_clock")


def test_the_workers_entry_points_pickle_by_their_module_path():
    for fn in (workers.worker_start, workers.worker_ready, workers.worker_render):
        assert pickle.loads(pickle.dumps(fn)) is fn
        assert fn.__module__ == "lfmujoco.render.workers"


def test_the_loop_re_exports_the_names_that_moved_out_of_it():
    assert loop.SimResult is result.SimResult and loop.HullLog is result.HullLog
    assert loop.PayloadLog is result.PayloadLog
    assert loop.ReferencePath is trajectory.ReferencePath
