"""The parallel video: frames rendered in worker processes from the logged states are the
serial renderer's, pixel for pixel; the acoustic link's events are drawn only where a run
has a real link."""

import imageio.v3 as iio
import numpy as np
import pytest

from lfmujoco.loop import simulate
from lfmujoco.render import LINK_DELIVERED, LinkPainter, VideoRecorder
from lfmujoco.scenario import load_scenario
from lfmujoco.scene import scene_for

WIDTH, HEIGHT = 160, 120
FPS, SPEEDUP = 10, 1.0  # a frame per control period


def _still() -> float:
    """The panel's "x real time" reads the recorder's wall clock: fixed, so two renderings can match."""
    return 0.0


def _record(name, duration, tmp, *, jobs=(1, 2), link=False, **options):
    """One run recorded by a recorder per entry of ``jobs``, and today's frames: each frame
    rendered straight from the live simulation as it is taken (the serial path)."""
    sc = load_scenario(name).replace(duration=duration)
    scene = scene_for(sc)
    opts = dict(resolution=(WIDTH, HEIGHT), fps=FPS, speedup=SPEEDUP, scenario=sc, progress=False, quiet=True,
                overlay_text=lambda k: f"step {k}", clock=_still) | options
    recs = [VideoRecorder(scene, tmp / f"jobs{j}.mp4", render_jobs=j, **opts) for j in jobs]
    live = []

    def on_step(sim, k):
        for rec in recs:
            rec.on_step(sim, k)
        if len(recs[0].frame_times) > sum(n for _, n in live):
            due = len(recs[0].frame_times) - sum(n for _, n in live)
            live.append((recs[0].render_frame(sim.data(0), k).copy(), due))

    result = simulate(sc, progress=False, on_step=on_step)
    if link:
        for rec in recs:
            rec.draw_link(result.records)
    return recs, live, result


def _frames(rec):
    return [(f.copy(), n) for f, n in rec.frames()]


@pytest.fixture(scope="module")
def nominal(tmp_path_factory):
    recs, live, result = _record("nominal", 2.0, tmp_path_factory.mktemp("parallel"), link=True)
    yield recs, live, result
    for rec in recs:
        rec.close()


@pytest.mark.slow
@pytest.mark.video
def test_parallel_frames_are_the_serial_frames_pixel_for_pixel(nominal):
    recs, live, _ = nominal
    assert len(live) == 20 and {n for _, n in live} == {1, 2}  # frame 0 and 1 both show the first period
    for rec in recs:
        got = _frames(rec)
        assert len(got) == len(live)
        for i, ((a, na), (b, nb)) in enumerate(zip(got, live)):
            assert na == nb
            np.testing.assert_array_equal(a, b, err_msg=f"render_jobs={rec.render_jobs}, frame {i}")
    # trails, thrust arrows and the panel are in them: frames differ from one another
    assert np.abs(live[-1][0].astype(int) - live[1][0].astype(int)).mean() > 0.5


@pytest.mark.slow
@pytest.mark.video
def test_a_run_without_a_link_is_drawn_as_before(nominal):
    # nominal has the ideal link: its records carry no link fields and draw_link draws nothing
    recs, live, result = nominal
    assert "target_estimate" not in result.records["follower"].dtype.names
    assert all(rec._link is None for rec in recs)  # and the frames are today's (the test above)


@pytest.mark.slow
@pytest.mark.video
def test_the_mp4_holds_the_same_frames_whatever_the_number_of_workers(tmp_path):
    recs, live, _ = _record("nominal", 1.0, tmp_path, jobs=(1, 3))
    for rec in recs:
        rec.close()
    serial, parallel = (iio.imread(rec.path, index=None) for rec in recs)
    assert serial.shape == (11, HEIGHT, WIDTH, 3)
    np.testing.assert_array_equal(serial, parallel)


def test_link_events_follow_the_records():
    period = 0.1
    rec = np.zeros(8, dtype=[("follower", [("target_estimate", float, 6), ("lost", bool), ("delivered", int)], (1,))])
    rec["follower"]["target_estimate"][:, 0, :3] = np.arange(8)[:, None] * [1.0, 2.0, 0.1]
    rec["follower"]["delivered"][[1, 7], 0] = 1
    rec["follower"]["lost"][3, 0] = True
    ev = LinkPainter.events(rec, period)[:, 0]
    np.testing.assert_allclose(ev["x"], np.arange(8))
    np.testing.assert_allclose(ev["psi"], 0.1 * np.arange(8))
    # ages since the event, up to _PULSE_S (0.6 s): 6 periods
    np.testing.assert_allclose(ev["pulse_age"], [np.nan, 0, .1, .2, .3, .4, .5, 0], equal_nan=True, atol=1e-12)
    np.testing.assert_allclose(ev["flash_age"], [np.nan] * 3 + [0, .1, .2, .3, .4], equal_nan=True, atol=1e-12)


def _angle_deg(pixels, rgba):
    c = np.asarray(rgba[:3], float)
    p = np.asarray(pixels, float).reshape(-1, 3)
    cos = p @ c / (np.linalg.norm(p, axis=1) * np.linalg.norm(c) + 1e-12)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


@pytest.mark.slow
@pytest.mark.video
def test_the_acoustic_link_draws_its_pulses_and_ghost(tmp_path):
    recs, live, result = _record("acoustic", 3.0, tmp_path, jobs=(1, 2), link=True, overlay=False,
                                 camera="top", overlay_text=None)
    fol = result.records["follower"]
    assert "target_estimate" in fol.dtype.names and fol["delivered"].sum() >= 1
    drawn = [_frames(rec) for rec in recs]
    for a, b in zip(*drawn):  # the workers draw the link as the serial renderer does
        np.testing.assert_array_equal(a[0], b[0])
    frames = np.array([f for f, _ in drawn[0]]).astype(int)
    plain = np.array([f for f, _ in live]).astype(int)  # no draw_link: today's frames
    assert frames.shape == plain.shape
    changed = np.any(frames != plain, axis=-1)
    assert changed.any(axis=(1, 2)).all()  # the ghost is in every frame
    ev = LinkPainter.events(result.records, result.scenario.control_period)[:, 0]
    k = np.array([s[5] for s in recs[0]._states])
    pulse = np.isfinite(ev["pulse_age"][k])
    cyan = np.array([(_angle_deg(f[c], LINK_DELIVERED) < 12).sum() if c.any() else 0
                     for f, c in zip(frames, changed)])
    assert pulse.any() and cyan[pulse].min() > cyan[~pulse].max()  # the pulse's colour, only while it travels
    for rec in recs:
        rec.close()


def _short_recording(tmp_path, jobs, name="video.mp4"):
    sc = load_scenario("nominal").replace(duration=1.0)
    rec = VideoRecorder(scene_for(sc), tmp_path / name, resolution=(WIDTH, HEIGHT), fps=FPS, speedup=SPEEDUP,
                        scenario=sc, progress=False, quiet=True, render_jobs=jobs, clock=_still)
    simulate(sc, progress=False, on_step=rec.on_step)
    return rec


@pytest.mark.slow
@pytest.mark.video
def test_the_workers_start_with_the_recording_ignore_ctrl_c_and_share_the_cores(tmp_path, monkeypatch):
    import os
    import signal

    monkeypatch.delenv("LP_NUM_THREADS", raising=False)
    # Python's own handler, whatever this process was started with (a shell's background job
    # starts with SIGINT ignored): the recording must give back the handler it found
    saved = signal.signal(signal.SIGINT, signal.default_int_handler)
    rec = _short_recording(tmp_path, 2)
    try:
        assert rec._pool is not None  # started by the first on_step, before close
        assert rec._pool.submit(signal.getsignal, signal.SIGINT).result() == signal.SIG_IGN
        threads = rec._pool.submit(os.getenv, "LP_NUM_THREADS").result()
        assert threads == str(max(1, (os.cpu_count() or 1) // 2))
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # this process's is restored
        # what they draw waits in a file, not in the spawn pipe (whose write held the simulation)
        path, _ = rec._pool._initargs
        assert isinstance(path, str) and os.path.getsize(path) > 100_000
    finally:
        rec.close()
        signal.signal(signal.SIGINT, saved)
    assert not os.path.exists(path)  # removed once the workers are shut down


@pytest.mark.slow
@pytest.mark.video
def test_a_video_rendered_in_the_background_is_the_serial_video(tmp_path):
    serial = _short_recording(tmp_path, 1, "serial.mp4")
    serial.close()
    rec = _short_recording(tmp_path, 2, "background.mp4")
    rec.render_in_background()
    with pytest.raises(RuntimeError, match="closed"):
        rec.on_step(None, 0)  # recording ended when the background rendering started
    rec.close()
    assert rec.frames_written == serial.frames_written == 11
    np.testing.assert_array_equal(iio.imread(serial.path, index=None), iio.imread(rec.path, index=None))


@pytest.mark.slow
@pytest.mark.video
def test_a_stopped_background_rendering_encodes_no_further_frame(tmp_path):
    rec = _short_recording(tmp_path, 2)
    rec._stop.set()  # as close(stop=True) does when the CLI is interrupted
    rec.render_in_background()
    rec.close(stop=True)
    # issue 37: the first logged state is kept (a playable video.partial.mp4 for the CLI), nothing after
    # it; it stands for frames 0 and 1 (t = 0 and 0.1 s: frame 0 shows the state after the first period)
    assert rec.frames_written == 2 and rec.closed and rec._pool is None
    assert len(iio.imread(rec.path, index=None)) == 2


@pytest.mark.slow
@pytest.mark.video
def test_a_ctrl_c_ends_a_finished_run_s_video_at_the_next_frame_and_not_an_interrupted_run_s(tmp_path):
    # issue 37, item 7: under the CLI's handler a Ctrl-C only sets a flag (lfmujoco.interrupt),
    # which the encoding reads before each frame: in the background, or in close() itself
    import signal

    from lfmujoco import interrupt

    finished, cut, background = (_short_recording(tmp_path, j, f"{n}.mp4")
                                 for j, n in ((1, "finished"), (1, "cut"), (2, "background")))
    with interrupt.handling_sigint():
        signal.raise_signal(signal.SIGINT)
        assert interrupt.requested()
        cut.close()  # a finished run's video: it ends at the Ctrl-C
        background.render_in_background()
        background.close()
        finished.close(stop=True)  # an interrupted run's: every frame it logged is rendered
    assert not interrupt.requested()  # cleared on leaving
    assert cut.frames_written == background.frames_written == 2  # the first logged state's frames, kept
    assert finished.frames_written == 11
