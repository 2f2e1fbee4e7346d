"""The sea and the faults in the pictures: the current's arrow follows the current as it
changes, a failed thruster is drawn dark, thrusters.png shows asked against delivered
with the limits, faults are marked on every time axis, the dashboard shows the energy."""

import numpy as np
import pytest

from lfmujoco import colours
from lfmujoco.loop import simulate
from lfmujoco.render import VideoRecorder, project
from lfmujoco.render.frames import render_logged
from lfmujoco.scenario import load_scenario
from lfmujoco.scene import scene_for
from lfmujoco.sim import Simulation


def _dark(frame: np.ndarray) -> np.ndarray:
    return np.all(frame < 20, axis=-1)


@pytest.mark.slow
@pytest.mark.video
def test_a_failed_thruster_is_drawn_dark_from_its_start(tmp_path):
    base = load_scenario("nominal")
    failed = base.replace(faults=[{"hull": "follower", "thruster": 4, "start_s": 0.0, "kind": "dead"}])
    sim = Simulation(scene_for(base))
    sim.reset()
    frames = {}
    for name, sc in (("healthy", base), ("failed", failed)):
        rec = VideoRecorder(sim, tmp_path / f"{name}.mp4", resolution=(320, 240), overlay=False, trails=False,
                            progress=False, quiet=True, scenario=sc)
        rec.on_step(sim, 0)
        frames[name] = rec.render_frame(sim.data(0)).astype(int)
        data = sim.data(0)
        centres = np.array([data.xpos[sim.model.body(f"{h}/hull").id] for h in sim.hulls])
        px = project(centres, rec._renderer.scene, 320, 240)  # after a render: the camera of the frame
        rec.close()
    changed = np.any(frames["failed"] != frames["healthy"], axis=-1)
    assert changed.sum() >= 15
    assert np.mean(_dark(frames["failed"][changed])) > 0.8  # what changed is black
    ys, xs = np.nonzero(changed)
    near_follower = np.hypot(xs - px[1, 0], ys - px[1, 1]) < np.hypot(xs - px[0, 0], ys - px[0, 1])
    assert near_follower.all()  # on the follower, not the leader
    later = failed.replace(faults=[{"hull": "follower", "thruster": 4, "start_s": 50.0, "kind": "dead"}])
    rec = VideoRecorder(sim, tmp_path / "later.mp4", resolution=(320, 240), overlay=False, trails=False,
                        progress=False, quiet=True, scenario=later)
    rec.on_step(sim, 0)
    np.testing.assert_array_equal(rec.render_frame(sim.data(0)).astype(int), frames["healthy"])  # not yet failed
    rec.close()


def test_a_broken_cable_is_hidden_from_its_break_on(tmp_path):
    from lfmujoco.render import FramePainter, painted_breaks

    base = load_scenario("nominal")
    broken = base.replace(cable_faults=[{"hull": "follower", "start_s": 1.0}])
    scene = scene_for(base)
    assert painted_breaks(broken, scene) == ((1, 1.0),) and painted_breaks(base, scene) == ()
    painter = FramePainter(scene.model, scene.hulls, True, thrust_limit=300.0, tension_scale=100.0,
                           cable_breaks=painted_breaks(broken, scene))
    sim = Simulation(scene)
    sim.reset()
    data = sim.data(0)
    tendon = painter._tendons[1]
    painter.colour_cables(data)  # t = 0: before the break, drawn
    assert painter.model.tendon_rgba[tendon, 3] > 0 and painter.model.tendon_rgba[painter._tendons[0], 3] > 0
    data.time = 1.0
    painter.colour_cables(data)  # from the break on: hidden; the leader's cable stays
    assert painter.model.tendon_rgba[tendon, 3] == 0.0 and painter.model.tendon_rgba[painter._tendons[0], 3] > 0


@pytest.mark.slow
@pytest.mark.video
def test_the_video_s_current_arrow_follows_the_current(tmp_path):
    sc = load_scenario("current").replace(duration=3.0, **{
        "sea.speed.std": 0.1, "sea.speed.time_constant_s": 1.0, "sea.horizontal_angle_deg.std": 60.0,
        "sea.horizontal_angle_deg.time_constant_s": 1.0})
    with VideoRecorder(scene_for(sc), tmp_path / "v.mp4", resolution=(160, 120), fps=10, speedup=1.0,
                       progress=False, quiet=True, scenario=sc, trails=False) as rec:
        result = simulate(sc, progress=False, on_step=rec.on_step)
        snap = rec._logged()
        cur = snap["current"]  # (n_frames, 3), as logged at each frame
        # each frame is logged after its control period k's physics, in which k's current acted
        logged = result.records["current"][:, 0]
        np.testing.assert_allclose(cur, logged[snap["k"]], atol=1e-12)
        assert np.ptp(np.degrees(np.arctan2(cur[:, 1], cur[:, 0]))) > 10.0  # it turned
        maker = rec._maker
        a = render_logged(maker, snap, 5).astype(int)
        snap2 = dict(snap, current=np.tile([0.0, 0.4, 0.0], (len(cur), 1)))
        b = render_logged(maker, snap2, 5).astype(int)
        changed = np.any(a != b, axis=-1)
        assert changed.sum() > 10  # the arrow (and the panel's text) moved with the current


@pytest.fixture(scope="module")
def stormy():
    """6 s of the faults mission in a moving sea, the follower's sway thruster dead at 3 s."""
    sc = load_scenario("faults").variants()[0].replace(
        duration=6.0, faults=[{"hull": "follower", "thruster": 1, "start_s": 3.0, "kind": "dead"}],
        **{"sea.speed.std": 0.05, "sea.speed.time_constant_s": 2.0, "sea.horizontal_angle_deg.std": 20.0})
    return simulate(sc, progress=False)


def test_faults_are_marked_on_every_time_axis(stormy):
    from lfmujoco.plots import FIGURES

    for name, make in FIGURES:
        if name in ("plane", "link", "waves"):  # no time axis; no acoustic link, no waves here
            continue
        fig = make(stormy)
        timed = [ax for ax in fig.axes if ax.axison and ax.get_title() != "Horizontal plane (earth frame)"]
        assert timed, name
        for ax in timed:
            marks = [line for line in ax.get_lines() if line.get_gid() == "fault"]
            assert [list(m.get_xdata()) for m in marks] == [[3.0, 3.0]], (name, ax.get_title())
            labels = [t.get_text() for t in ax.texts if t.get_gid() == "fault"]
            assert labels == [" follower thruster 1 dead"], (name, ax.get_title())


def test_no_marks_without_faults():
    from lfmujoco.plots import plot_position

    r = simulate(load_scenario("nominal").replace(duration=1.0), progress=False)
    fig = plot_position(r)
    assert not [line for ax in fig.axes for line in ax.get_lines() if line.get_gid() == "fault"]


@pytest.mark.slow
def test_current_png_shows_the_current_at_each_hull_with_its_limits(stormy, tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    from lfmujoco.plots import plot_current, save_figures

    fig = plot_current(stormy)
    ax_s, ax_d = fig.axes
    c = stormy.records["current"]
    for i, hull in enumerate(stormy.hulls):
        got = {line.get_label(): line for line in ax_s.get_lines()}[f"at the {hull}"]
        np.testing.assert_array_equal(got.get_ydata(), np.linalg.norm(c[:, i], axis=1))
    assert ax_s.get_ylabel() == "speed (m/s)" and ax_d.get_xlabel() == "time (s)"
    names = [p.name for p in save_figures(stormy, tmp_path)]
    assert "current.png" in names and names.index("current.png") == names.index("dashboard.png") - 1
    plain = simulate(load_scenario("nominal").replace(duration=1.0), progress=False)
    with pytest.raises(ValueError, match=r"\[sea\]"):
        plot_current(plain)
    with monkeypatch.context() as m:  # which figures save_figures writes, not their pixels (drawn above)
        m.setattr(Figure, "savefig", lambda self, *args, **kwargs: None)
        assert "current.png" not in [p.name for p in save_figures(plain, tmp_path / "plain")]


def test_the_dashboard_gives_each_hull_s_energy_and_the_sea(stormy):
    from lfmujoco.plots import plot_dashboard

    fig = plot_dashboard(stormy)
    text = "\n".join(t.get_text() for ax in fig.axes for t in ax.texts)
    m = stormy.metrics
    for h in (m["leader"], *m["followers"]):
        assert f"{h['name']} {h['energy_Wh']:,.1f} Wh" in text
        assert f"peak {h['power_peak_W']:,.0f} W" in text
    assert f"sea current at the leader: {m['sea']['speed_mps']['mean']:,.3f} m/s mean" in text
