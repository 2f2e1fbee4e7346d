"""Video recording: frame count and timing, what a frame shows (hull colours where the
hulls are, thrust arrows, the reference), no effect on the physics, the GL backends,
argument checks."""

import math
import os
import subprocess
import sys

import imageio.v3 as iio
import numpy as np
import pytest

from conftest import run_scenario
from lfmujoco import colours
from lfmujoco.loop import simulate
from lfmujoco.bench import benchmark_render
from lfmujoco.render import CAMERAS, VideoRecorder, gl_renderer_string, project, select_gl
from lfmujoco.scenario import load_scenario
from lfmujoco.scene import scene_for
from lfmujoco.sim import Simulation

DURATION = 4.0  # s
FPS, SPEEDUP = 10, 1.0  # one frame per 0.1 s of sim time, the control period
WIDTH, HEIGHT = 160, 120


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("nominal").replace(duration=DURATION)


@pytest.fixture(scope="module")
def plain():
    return run_scenario("nominal", duration=DURATION)[0]


@pytest.fixture(scope="module")
def recorded(scenario, plain, tmp_path_factory):
    path = tmp_path_factory.mktemp("video") / "nominal.mp4"
    overlay_calls = []

    def overlay_text(k):
        overlay_calls.append(k)
        return f"step {k}"

    with VideoRecorder(
        scene_for(scenario), path, resolution=(WIDTH, HEIGHT), fps=FPS, speedup=SPEEDUP,
        reference=plain.reference, overlay_text=overlay_text, progress=False, quiet=True,
    ) as rec:
        result = simulate(scenario, progress=False, on_step=rec.on_step)
    return dict(path=path, rec=rec, result=result, frames=iio.imread(path, index=None), overlay_calls=overlay_calls)


@pytest.fixture()
def still():
    """A recorder started on the nominal scene at rest (team in formation), and its sim."""
    sc = load_scenario("nominal")
    sim = Simulation(scene_for(sc))
    sim.reset()
    recorders = []

    def make(path, **kwargs):
        opts = dict(resolution=(320, 240), overlay=False, trails=False, progress=False, quiet=True, scenario=sc)
        rec = VideoRecorder(sim, path, **(opts | kwargs))
        rec.on_step(sim, 0)  # starts the renderer; writes frame 0
        recorders.append(rec)
        return rec

    yield sim, make
    for rec in recorders:
        rec.close()


def _angle_deg(pixels: np.ndarray, rgba) -> np.ndarray:
    """Angle between each pixel's RGB and a colour's: hue and saturation, not brightness
    (lighting and the water's fog scale a colour, they do not turn it)."""
    c = np.asarray(rgba[:3], float)
    p = np.asarray(pixels, float).reshape(-1, 3)
    cos = p @ c / (np.linalg.norm(p, axis=1) * np.linalg.norm(c) + 1e-12)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def _hull_pixels(sim, rec, w, h):
    data = sim.data(0)
    centres = np.array([data.xpos[sim.model.body(f"{name}/hull").id] for name in sim.hulls])
    return project(centres, rec._renderer.scene, w, h)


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


@pytest.mark.slow
@pytest.mark.video
def test_a_short_scenario_renders_through_egl_or_osmesa(tmp_path):
    # Each backend in its own process (PyOpenGL picks its platform once per process).
    worked = {}
    for backend in ("egl", "osmesa"):
        out = tmp_path / backend
        env = dict(os.environ, MUJOCO_GL=backend)
        env.pop("PYOPENGL_PLATFORM", None)
        proc = subprocess.run(
            [sys.executable, "-m", "lfmujoco.run", "--scenario", "nominal", "--duration", "1", "--no-figures",
             "--resolution", "64x48", "--fps", "10", "--speedup", "1", "--out", str(out)],
            env=env, capture_output=True, text=True, timeout=240)
        if proc.returncode == 2 and "cannot" in proc.stderr and backend in proc.stderr:
            worked[backend] = None  # not present on this machine
            continue
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert f"({backend}), 64x48" in proc.stderr  # the backend the recording says it used
        frames = iio.imread(out / "video.mp4", index=None)
        assert frames.shape == (11, 48, 64, 3)
        assert frames.reshape(len(frames), -1).std(axis=1).min() > 5.0
        worked[backend] = True
    assert any(worked.values()), f"neither EGL nor OSMesa could render: {worked}"


@pytest.mark.slow
@pytest.mark.video
def test_frame_count_and_size(recorded):
    # Frames at i * speedup / fps <= duration: 0, 0.1, ..., 4.0 s.
    expected = math.floor(DURATION * FPS / SPEEDUP) + 1
    assert recorded["rec"].frames_written == expected
    assert recorded["frames"].shape == (expected, HEIGHT, WIDTH, 3)


@pytest.mark.slow
@pytest.mark.video
def test_frames_are_taken_at_control_period_boundaries(recorded):
    # The first on_step comes after the first 0.1 s period, so frames 0 and 1 both show t = 0.1 s.
    times = np.array(recorded["rec"].frame_times)
    expected = np.maximum(np.arange(len(times)) * SPEEDUP / FPS, 0.1)
    np.testing.assert_allclose(times, expected, atol=1e-9)


@pytest.mark.slow
@pytest.mark.video
def test_frames_are_not_blank_and_change(recorded):
    frames = recorded["frames"].astype(float)
    assert frames.reshape(len(frames), -1).std(axis=1).min() > 10.0
    first, last = frames[1], frames[-1]
    # the team moves a few metres in 4 s: its trails, arrows and the clock change the view
    # (the panel's "x real time" line is now the simulation's pace, not shown in so short a run)
    assert np.abs(first - last).mean() > 0.5


@pytest.mark.slow
@pytest.mark.video
def test_overlay_text_called_once_per_rendered_step(recorded):
    # One render per control period (each period here is due exactly one new frame, the first two).
    assert recorded["overlay_calls"] == list(range(int(round(DURATION / 0.1))))


@pytest.mark.slow
@pytest.mark.video
def test_recording_leaves_the_run_bit_identical(plain, recorded):
    r = recorded["result"]
    assert r.records.dtype == plain.records.dtype
    assert r.records.tobytes() == plain.records.tobytes()
    for hull in plain.hulls:
        np.testing.assert_array_equal(r.hulls[hull].eta, plain.hulls[hull].eta)
    np.testing.assert_array_equal(r.payload.tension, plain.payload.tension)


@pytest.mark.video
def test_frames_due_matches_schedule(scenario):
    rec = VideoRecorder(scene_for(scenario), "/tmp/unused.mp4", fps=25, speedup=5.0, progress=False)
    # One frame per 0.2 s of sim time, frame 0 at t = 0.
    assert [rec.frames_due(t) for t in (0.0, 0.1, 0.2, 0.39, 0.4, 200.0)] == [1, 1, 2, 2, 3, 1001]
    rec.close()
    assert rec.frames_written == 0


@pytest.mark.video
def test_render_frame_needs_a_started_recording(scenario, tmp_path):
    rec = VideoRecorder(scene_for(scenario), tmp_path / "x.mp4", progress=False, quiet=True)
    with pytest.raises(RuntimeError, match="on_step first"):
        rec.render_frame(None)
    rec.close()


@pytest.mark.video
def test_a_recording_starts_once_and_shows_its_painter(still, tmp_path):
    sim, make = still
    rec = VideoRecorder(sim, tmp_path / "b.mp4", progress=False, quiet=True)
    assert rec.painter is None  # nothing drawn before the recording starts
    rec.close()
    rec = make(tmp_path / "a.mp4")  # its first on_step started it
    assert rec.painter is not None and rec.painter.paths
    with pytest.raises(RuntimeError, match="started already"):
        rec.start(sim)


@pytest.mark.video
def test_each_hull_s_colour_is_where_the_hull_is_projected(still, tmp_path):
    sim, make = still
    rec = make(tmp_path / "a.mp4")
    frame = rec.render_frame(sim.data(0))
    px = _hull_pixels(sim, rec, 320, 240)
    assert np.all(np.isfinite(px)) and np.all((px >= 0) & (px < [320, 240]))
    for i, (u, v) in enumerate(np.round(px).astype(int)):
        window = frame[v - 6: v + 7, u - 6: u + 7]
        own = _angle_deg(window, colours.hull_rgba(i))
        assert np.mean(own < 10.0) > 0.5, (sim.hulls[i], np.median(own))
        for j in range(len(sim.hulls)):  # and not another hull's colour
            if j != i:
                assert np.mean(_angle_deg(window, colours.hull_rgba(j)) < 10.0) < 0.02, (sim.hulls[i], j)


@pytest.mark.video
def test_project_puts_the_view_axis_at_the_image_centre(still, tmp_path):
    sim, make = still
    rec = make(tmp_path / "a.mp4")
    rec.render_frame(sim.data(0))
    cam = rec._renderer.scene.camera[0]
    pos, forward = np.array(cam.pos), np.array(cam.forward)
    ahead, behind = pos + 5.0 * forward, pos - 5.0 * forward
    got = project(np.array([ahead, behind]), rec._renderer.scene, 320, 240)
    # A symmetric frustum: the view axis is the image centre.
    assert cam.frustum_center == pytest.approx(0.0) and cam.frustum_top == pytest.approx(-cam.frustum_bottom)
    np.testing.assert_allclose(got[0], [160.0, 120.0], atol=0.5)
    assert np.all(np.isnan(got[1]))


@pytest.mark.video
def test_thrust_arrows_appear_when_thrust_is_applied(still, tmp_path):
    sim, make = still
    rec = make(tmp_path / "a.mp4")
    idle = rec.render_frame(sim.data(0)).astype(int)
    px = _hull_pixels(sim, rec, 320, 240)
    sim.set_thrust("leader", [0.0, 0.0, 0.0, 150.0, 150.0])  # half the limit on the axial pair
    sim.set_thrust("follower", [300.0, 0.0, 0.0, 0.0, 0.0])  # the transverse thruster at its limit
    pushed = rec.render_frame(sim.data(0)).astype(int)
    changed = np.any(pushed != idle, axis=-1)
    ys, xs = np.nonzero(changed)
    thrust = _angle_deg(pushed[changed], colours.THRUST) < 8.0
    at_limit = _angle_deg(pushed[changed], colours.THRUST_SATURATED) < 8.0
    near = [np.hypot(xs - u, ys - v) < 40 for u, v in px]
    assert thrust[near[0]].sum() >= 10  # yellow arrows at the leader
    assert at_limit[near[1]].sum() >= 10  # a pink one at the follower, at the limit
    assert thrust[near[1]].sum() == 0 and at_limit[near[0]].sum() == 0
    # Arrows are drawn above the hull: none of the changed pixels lies below its centre
    # further than the hull is tall on screen.
    assert np.all(ys[near[0]] < px[0, 1] + 10)
    sim.set_thrust(None, np.zeros((1, 2, 5)))
    np.testing.assert_array_equal(rec.render_frame(sim.data(0)).astype(int), idle)  # gone again


@pytest.mark.video
def test_reference_trail_is_drawn(still, tmp_path):
    sim, make = still
    reference = np.array([[-3.0, -3.0, 0.0], [6.0, 3.0, 0.0]])  # a line through the formation
    with_ref = make(tmp_path / "a.mp4", reference=reference)
    without = make(tmp_path / "b.mp4", reference=np.array([[100.0, 100.0, 0.0], [101.0, 100.0, 0.0]]))
    assert gl_renderer_string()
    a = with_ref.render_frame(sim.data(0)).astype(int)
    b = without.render_frame(sim.data(0)).astype(int)
    changed = np.any(a != b, axis=-1)
    assert changed.sum() > 20
    # The changed pixels are the trail's green.
    assert np.mean(_angle_deg(a[changed], colours.REFERENCE) < 15.0) > 0.8


@pytest.mark.slow
@pytest.mark.video
def test_every_camera_renders_its_own_view(still, tmp_path):
    sim, make = still
    frames = {}
    for name in CAMERAS:
        rec = make(tmp_path / f"{name}.mp4", camera=name, resolution=(160, 120))
        frames[name] = rec.render_frame(sim.data(0)).astype(float)
        assert frames[name].std() > 5.0, name
    names = list(frames)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert np.abs(frames[a] - frames[b]).mean() > 2.0, (a, b)


@pytest.mark.video
def test_overlay_labels_each_hull_in_its_colour(still, tmp_path):
    sim, make = still
    bare = make(tmp_path / "a.mp4").render_frame(sim.data(0)).astype(int)
    labelled = make(tmp_path / "b.mp4", overlay=True).render_frame(sim.data(0)).astype(int)
    changed = np.any(labelled != bare, axis=-1)
    assert changed.mean() > 0.01  # the panel, the labels, the legend, the scale bar
    for i in range(len(sim.hulls)):
        assert np.sum(_angle_deg(labelled[changed], colours.hull_rgba(i)) < 5.0) > 10


@pytest.mark.video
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
        (dict(camera="nope"), "'tracking', 'top', 'side', 'payload'"),
        (dict(samples=3.5), "samples"),
        (dict(samples=17), "samples"),
        (dict(crf=52), "crf"),
        (dict(overlay_text="step"), "overlay_text"),
        (dict(reference=np.zeros((5, 4))), "reference"),
        (dict(clock=0.0), "clock"),
    ],
)
def test_invalid_arguments_name_themselves(scenario, kwargs, name):
    with pytest.raises(ValueError, match=name):
        VideoRecorder(scene_for(scenario), "/tmp/x.mp4", **kwargs)


@pytest.mark.video
def test_the_payload_camera_needs_a_payload(scenario):
    scene = scene_for(scenario.replace(**{"payload.enabled": False}))
    with pytest.raises(ValueError, match="has none"):
        VideoRecorder(scene, "/tmp/x.mp4", camera="payload")
    VideoRecorder(scene_for(scenario), "/tmp/x.mp4", camera="payload").close()  # with one it is there


@pytest.mark.video
def test_bad_path_rejected(scenario, tmp_path):
    with pytest.raises(ValueError, match="mp4"):
        VideoRecorder(scene_for(scenario), tmp_path / "x.avi")
    with pytest.raises(ValueError, match="does not exist"):
        VideoRecorder(scene_for(scenario), tmp_path / "missing" / "x.mp4")
    with pytest.raises(TypeError, match="sim"):
        VideoRecorder(object(), tmp_path / "x.mp4")


@pytest.mark.slow
@pytest.mark.video
def test_close_is_idempotent_and_final(recorded):
    rec = recorded["rec"]
    assert rec.closed
    rec.close()  # second close after __exit__: no error
    with pytest.raises(RuntimeError, match="closed"):
        rec.on_step(None, 0)


@pytest.mark.slow
@pytest.mark.video
def test_benchmark_render_smoke():
    """Smoke test: the benchmark runs and reports positive rates."""
    out = benchmark_render(n_frames=5, resolution=(WIDTH, HEIGHT))
    assert out["frames_written"] == 5
    assert out["render_fps"] > 0 and out["render_encode_fps"] > 0
    assert out["backend"] == select_gl()


_KEPT_ALIVE = """
from lfmujoco.loop import simulate
from lfmujoco.render import VideoRecorder
from lfmujoco.scenario import load_scenario
from lfmujoco.scene import scene_for

sc = load_scenario("nominal").replace(duration=0.3)
rec = VideoRecorder(scene_for(sc), {path!r}, resolution=(64, 48), fps=10, speedup=1.0, progress=False, quiet=True)
simulate(sc, progress=False, on_step=rec.on_step)  # the first step made its renderer
frame = rec.render_frame(rec._maker._data)
print(frame.shape)
"""  # ... and the script ends without rec.close(): the renderer is still alive at exit


@pytest.mark.slow
@pytest.mark.video
def test_a_renderer_left_open_at_exit_is_closed_without_an_error(tmp_path):
    # issue 37, item 8: mujoco.Renderer.__del__ ran at interpreter exit, after OSMesa's module
    # was torn down, and printed an AttributeError ("Exception ignored in: Renderer.__del__")
    env = dict(os.environ, MUJOCO_GL="osmesa")
    env.pop("PYOPENGL_PLATFORM", None)
    proc = subprocess.run([sys.executable, "-c", _KEPT_ALIVE.format(path=str(tmp_path / "unused.mp4"))], env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "(48, 64, 3)"  # it did render
    assert "AttributeError" not in proc.stderr and "Exception ignored" not in proc.stderr, proc.stderr[-2000:]


@pytest.mark.video
def test_a_slack_cable_s_colour_is_none_of_the_tension_scale_s(scenario):
    # Issue 34: the video tells a slack cable (no tension: the sim's slack test, tension <= 0)
    # from a taut one. A taut cable keeps today's colour, however small its load; a slack one
    # gets a hue the scale never takes, so that lighting and fog (which scale a colour's
    # brightness, _angle_deg) cannot make one look like the other.
    from lfmujoco.render import tension_scale

    scale = tension_scale(scene_for(scenario))
    assert colours.cable_rgba(0.0, scale) == colours.CABLE_SLACK
    assert colours.cable_rgba(-0.0, scale) == colours.CABLE_SLACK
    for tension in (1e-9, 0.5, 27.5, scale, 10 * scale):
        assert colours.cable_rgba(tension, scale) == colours.tension_rgba(tension / scale)
    scale_colours = np.array([colours.tension_rgba(f)[:3] for f in np.linspace(0.0, 1.0, 1001)])
    assert _angle_deg(scale_colours, colours.CABLE_SLACK).min() > 30.0
    assert np.linalg.norm(scale_colours - colours.CABLE_SLACK[:3], axis=1).min() > 0.5
    # nor a hull's, the reference's or the current arrow's
    for rgba in colours.HULLS + (colours.REFERENCE, colours.CURRENT, colours.THRUST, colours.THRUST_SATURATED):
        assert _angle_deg(np.array([rgba[:3]]), colours.CABLE_SLACK)[0] > 15.0, rgba


def _segment_distance_px(points, a, b) -> np.ndarray:
    """Distance in pixels from each (x, y) of ``points`` to the segment ``a``-``b``."""
    ab = b - a
    s = np.clip(((points - a) @ ab) / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(points - (a + s[:, None] * ab), axis=1)


@pytest.mark.video
def test_a_frame_draws_the_slack_cable_in_the_slack_colour_and_the_taut_one_as_before(still, tmp_path):
    sim, make = still
    rec = make(tmp_path / "a.mp4", camera="payload")
    data = sim.data(0)
    model = sim.model
    adr = [model.sensor(f"cable_{h}_tension").adr[0] for h in sim.hulls]
    assert np.all(data.sensordata[adr] > 0)  # at rest in formation: both cables carry the payload
    taut = rec.render_frame(data).astype(int)
    slack_hull = 1
    load = float(data.sensordata[adr[slack_hull]])  # N
    data.sensordata[adr[slack_hull]] = 0.0  # the follower's cable slack, its geometry unchanged
    slack = rec.render_frame(data).astype(int)
    changed = np.any(slack != taut, axis=-1)
    ys, xs = np.nonzero(changed)
    assert len(xs) > 30
    # the changed pixels are the follower's cable: along its projected path
    t = model.tendon(f"cable_{sim.hulls[slack_hull]}").id
    ends = data.wrap_xpos.reshape(-1, 3)[data.ten_wrapadr[t]: data.ten_wrapadr[t] + data.ten_wrapnum[t]]
    a, b = project(ends[[0, -1]], rec._renderer.scene, 320, 240)
    assert np.all(np.isfinite([a, b]))
    assert np.percentile(_segment_distance_px(np.c_[xs, ys].astype(float), a, b), 95) < 4.0
    # ... and cyan there, where they were the taut cable's colour
    taut_rgba = colours.tension_rgba(load / _tension_scale_of(sim))
    to_slack = _angle_deg(slack[changed], colours.CABLE_SLACK)
    to_taut = _angle_deg(slack[changed], taut_rgba)
    assert np.mean(to_slack < to_taut) > 0.9 and np.median(to_slack) < 12.0, (np.median(to_slack), np.median(to_taut))
    assert np.median(_angle_deg(taut[changed], taut_rgba)) < np.median(_angle_deg(taut[changed], colours.CABLE_SLACK))
    # nothing else drawn differently: taut again, the frame is the first one again
    data.sensordata[adr[slack_hull]] = load
    np.testing.assert_array_equal(rec.render_frame(data).astype(int), taut)


def _tension_scale_of(sim) -> float:
    from lfmujoco.render import tension_scale

    return tension_scale(sim.scene)
