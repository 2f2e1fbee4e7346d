"""Video recording: frame count and timing, decoded content, no effect on the physics, argument checks."""

import math
import os

import imageio.v3 as iio
import numpy as np
import pytest

from lfmujoco.loop import build_for, simulate
from lfmujoco.render import VideoRecorder, benchmark_render, gl_renderer_string, select_gl
from lfmujoco.scenario import load_scenario
from lfmujoco.sim import Simulation

DURATION = 4.0  # s
FPS, SPEEDUP = 10, 1.0  # one frame per 0.1 s of sim time, the control period
WIDTH, HEIGHT = 160, 120


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("nominal").replace(duration=DURATION)


@pytest.fixture(scope="module")
def plain(scenario):
    return simulate(scenario, progress=False)


@pytest.fixture(scope="module")
def recorded(scenario, plain, tmp_path_factory):
    path = tmp_path_factory.mktemp("video") / "nominal.mp4"
    overlay_calls = []

    def overlay_text(k):
        overlay_calls.append(k)
        return f"step {k}"

    with VideoRecorder(
        build_for(scenario), path, resolution=(WIDTH, HEIGHT), fps=FPS, speedup=SPEEDUP,
        reference=plain.reference, overlay_text=overlay_text, progress=False, quiet=True,
    ) as rec:
        result = simulate(scenario, progress=False, on_step=rec.on_step)
    return dict(path=path, rec=rec, result=result, frames=iio.imread(path), overlay_calls=overlay_calls)


def test_backend_choice_writes_no_environment_variable(monkeypatch):
    from lfmujoco import _gl

    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.setattr(_gl, "_egl_available", lambda: False)
    assert _gl.choose_backend() == "osmesa" and "MUJOCO_GL" not in os.environ
    monkeypatch.setattr(_gl, "_egl_available", lambda: True)
    assert _gl.choose_backend() == "egl"
    monkeypatch.setenv("DISPLAY", ":0")
    assert _gl.choose_backend() == "glfw" and "MUJOCO_GL" not in os.environ
    monkeypatch.setenv("MUJOCO_GL", "OSMesa")
    assert _gl.choose_backend() == "osmesa"
    monkeypatch.setenv("MUJOCO_GL", "disable")
    with pytest.raises(_gl.GLConfigError, match="MUJOCO_GL='disable'"):
        _gl.choose_backend()


def test_frame_count_and_size(recorded):
    # Frames at i * speedup / fps <= duration: 0, 0.1, ..., 4.0 s.
    expected = math.floor(DURATION * FPS / SPEEDUP) + 1
    assert recorded["rec"].frames_written == expected
    assert recorded["frames"].shape == (expected, HEIGHT, WIDTH, 3)


def test_frames_are_taken_at_control_period_boundaries(recorded):
    # The first on_step comes after the first 0.1 s period, so frames 0 and 1 both show t = 0.1 s.
    times = np.array(recorded["rec"].frame_times)
    expected = np.maximum(np.arange(len(times)) * SPEEDUP / FPS, 0.1)
    np.testing.assert_allclose(times, expected, atol=1e-9)


def test_frames_are_not_blank_and_change(recorded):
    frames = recorded["frames"].astype(float)
    assert frames.reshape(len(frames), -1).std(axis=1).min() > 10.0
    first, last = frames[1], frames[-1]
    assert np.abs(first - last).mean() > 1.0


def test_overlay_text_called_once_per_rendered_step(recorded):
    # One render per control period (each period here is due exactly one new frame, the first two).
    assert recorded["overlay_calls"] == list(range(int(round(DURATION / 0.1))))


def test_recording_leaves_the_run_bit_identical(plain, recorded):
    r = recorded["result"]
    for hull in plain.hulls:
        np.testing.assert_array_equal(r.hulls[hull].eta, plain.hulls[hull].eta)
        np.testing.assert_array_equal(r.hulls[hull].forces, plain.hulls[hull].forces)
        np.testing.assert_array_equal(r.hulls[hull].wrench_applied, plain.hulls[hull].wrench_applied)
    np.testing.assert_array_equal(r.payload.position, plain.payload.position)
    np.testing.assert_array_equal(r.payload.tension, plain.payload.tension)


def test_frames_due_matches_schedule(scenario):
    rec = VideoRecorder(build_for(scenario), "/tmp/unused.mp4", fps=25, speedup=5.0, progress=False)
    # One frame per 0.2 s of sim time, frame 0 at t = 0.
    assert [rec.frames_due(t) for t in (0.0, 0.1, 0.2, 0.39, 0.4, 200.0)] == [1, 1, 2, 2, 3, 1001]
    rec.close()
    assert rec.frames_written == 0


def test_reference_trail_is_drawn(scenario, tmp_path):
    scene = build_for(scenario)
    sim = Simulation(scene)
    sim.reset()
    reference = np.array([[-3.0, -3.0, 0.0], [6.0, 3.0, 0.0]])  # a line through the formation
    opts = dict(resolution=(WIDTH, HEIGHT), overlay=False, trails=False, progress=False, quiet=True)
    with VideoRecorder(sim, tmp_path / "a.mp4", reference=reference, **opts) as with_ref, \
            VideoRecorder(sim, tmp_path / "b.mp4", **opts) as without:
        with_ref.on_step(sim, 0)
        without.on_step(sim, 0)
        assert gl_renderer_string()
        a = with_ref.render_frame(sim.data).astype(int)
        b = without.render_frame(sim.data).astype(int)
    changed = np.any(a != b, axis=-1)
    assert changed.sum() > 20
    # The changed pixels are the trail's green.
    g, r, bl = a[changed, 1], a[changed, 0], a[changed, 2]
    assert np.mean(g > np.maximum(r, bl)) > 0.8


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(resolution=(161, 120)), "even"),
        (dict(resolution=(160, 121)), "even"),
        (dict(resolution=(4000, 2000)), "offscreen"),
        (dict(resolution=(0, 120)), "resolution"),
        (dict(resolution="640x480"), "resolution"),
        (dict(fps=0), "fps"),
        (dict(fps=-25), "fps"),
        (dict(speedup=0.0), "speedup"),
        (dict(speedup=float("nan")), "speedup"),
        (dict(camera="nope"), "'tracking', 'top'"),
        (dict(samples=3.5), "samples"),
        (dict(reference=np.zeros((5, 4))), "reference"),
    ],
)
def test_invalid_arguments_name_themselves(scenario, kwargs, name):
    with pytest.raises(ValueError, match=name):
        VideoRecorder(build_for(scenario), "/tmp/x.mp4", **kwargs)


def test_bad_path_rejected(scenario, tmp_path):
    with pytest.raises(ValueError, match="mp4"):
        VideoRecorder(build_for(scenario), tmp_path / "x.avi")
    with pytest.raises(ValueError, match="does not exist"):
        VideoRecorder(build_for(scenario), tmp_path / "missing" / "x.mp4")
    with pytest.raises(TypeError, match="sim"):
        VideoRecorder(object(), tmp_path / "x.mp4")


def test_close_is_idempotent_and_final(recorded, scenario):
    rec = recorded["rec"]
    assert rec.closed
    rec.close()  # second close after __exit__: no error
    with pytest.raises(RuntimeError, match="closed"):
        rec.on_step(None, 0)


def test_benchmark_render_smoke():
    """Smoke test: the benchmark runs and reports positive rates."""
    out = benchmark_render(n_frames=5, resolution=(WIDTH, HEIGHT))
    assert out["frames_written"] == 5
    assert out["render_fps"] > 0 and out["render_encode_fps"] > 0
    assert out["backend"] == select_gl()
