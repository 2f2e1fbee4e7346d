"""Bad input, everywhere a user can give it: the CLI, TOML files and the Python API.

Each case asserts how it ends (the exit code, or the exception) and that the message
names the culprit. Then the failure paths that must not lose anything: divergence,
--force after a failing run, strict JSON, and Ctrl-C in a subprocess.
"""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from lfmujoco.run import main
from lfmujoco.scenario import ScenarioError, load_scenario, parse_scenario

ROOT = Path(__file__).resolve().parents[2]
SHORT = ["--duration", "2", "--no-video", "--no-figures", "--quiet"]


def _cli(argv, capsys):
    """(exit code, stderr) of a CLI call, whether argparse exits or main returns."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err


def _toml(tmp_path, text, name="s.toml"):
    """A scenario file: ``text`` first (top-level keys, then its tables), then what it lacks."""
    path = tmp_path / name
    tail = "" if "[trajectory]" in text else "\n[trajectory]\ngoal = [0.0, 0.0, 0.0]\n"
    path.write_text('name = "s"\n' + text + tail + "\n[leader]\nkp = 1.0\n")
    return path


# -- the command line -----------------------------------------------------------------------
CLI_CASES = [
    (["--scenario", "nope"], "unknown scenario 'nope'"),
    (["--scenario", "missing.toml"], "missing.toml not found"),
    (["--scenario", "nominal", "--duration", "0"], "--duration"),
    (["--scenario", "nominal", "--duration", "-5"], "--duration"),
    (["--scenario", "nominal", "--duration", "nan"], "--duration"),
    (["--scenario", "nominal", "--duration", "1e9"], "--duration"),
    (["--scenario", "nominal", "--set", "timestep=1e-7"], "timestep"),
    (["--scenario", "current", "--seeds", "0"], "--seeds"),
    (["--scenario", "current", "--jobs", "0"], "--jobs"),
    (["--scenario", "nominal", "--resolution", "641x480"], "--resolution"),
    (["--scenario", "nominal", "--resolution", "big"], "--resolution"),
    (["--scenario", "nominal", "--fps", "0"], "--fps"),
    (["--scenario", "nominal", "--speedup", "-1"], "--speedup"),
    (["--scenario", "nominal", "--camera", "nope"], "--camera"),
    (["--scenario", "methods", "--variant", "method9"], "method1"),
    (["--scenario", "methods", "--seeds", "3"], "--variant"),
    (["--scenario", "nominal", "--moving-average", "5"], "--moving-average"),
    (["--scenario", "nominal", "--set", "formation.k"], "--set needs KEY=VALUE"),
    (["--scenario", "nominal", "--set", "formation.k=-1"], "formation.k.0"),
    (["--scenario", "nominal", "--set", "formation.offset=[-1.0, 0.0, 0.0]"], "'leader' and 'follower' would overlap"),
    (["--scenario", "nominal", "--set", "payload.cable_length=2.0"], "cannot reach"),
    (["--scenario", "nominal", "--set", "nosuchkey=1"], "unknown key nosuchkey"),
    (["--scenario", "nominal", "--set", "trajectory.segment_times=[50.0]"], "trajectory.segment_times"),
    (["--scenario", "kf", "--set", 'estimation.sensors=["x", "q"]'], "estimation.sensors.1"),
    (["--scenario", "nominal", "--set", 'leader.kp="10"'], "leader.kp"),
    (["--scenario", "nominal", "--set", "duration=true"], "duration"),
    (["--scenario", "nominal", "--set", "initial=\"origin\""], "initial = 'origin' cannot hang a payload"),
    ([], "--scenario"),
]


@pytest.mark.parametrize("argv, needle", CLI_CASES)
def test_cli_rejects_bad_arguments_naming_them(argv, needle, capsys, tmp_path):
    code, err = _cli(argv + ["--out", str(tmp_path / "o"), "--no-video", "--quiet"], capsys)
    assert code == 2, err
    assert needle in err, err
    assert "Traceback" not in err
    assert not (tmp_path / "o").exists()  # nothing written for a refused run


def test_the_budget_guard_names_the_estimate_and_the_override(capsys, tmp_path):
    code, err = _cli(["--scenario", "nominal", "--duration", "1e7", "--out", str(tmp_path / "o"), *SHORT[2:]], capsys)
    assert code == 2 and "--duration" in err and "--allow-long" in err and ("days" in err or " h " in err)


def test_cli_rejects_bad_scenario_files_naming_the_path(capsys, tmp_path):
    binary = tmp_path / "latin1.toml"
    binary.write_bytes('name = "caf\xe9"\n'.encode("latin-1"))
    folder = tmp_path / "folder.toml"
    folder.mkdir()
    broken = _toml(tmp_path, "[formation\n", "broken.toml")
    unknown = _toml(tmp_path, "colour = 3\n", "unknown.toml")
    for path, needle in ((binary, "not UTF-8"), (folder, "is not a file"), (broken, "not valid TOML"),
                         (unknown, "unknown key colour")):
        code, err = _cli(["--scenario", str(path), "--out", str(tmp_path / "o"), *SHORT], capsys)
        assert code == 2 and needle in err and str(path.name) in err, err


def test_out_that_cannot_be_written_is_one_line(capsys, tmp_path):
    a_file = tmp_path / "some_file"
    a_file.write_text("x")
    for out, needle in ((a_file / "sub", "is a file"), (Path("/proc/lfmujoco-test"), "/proc")):
        code, err = _cli(["--scenario", "nominal", "--out", str(out), *SHORT], capsys)
        assert code == 2 and needle in err, err
        assert len(err.strip().splitlines()) <= 2 and "Traceback" not in err


def test_out_that_is_not_ours_is_never_cleared(capsys, tmp_path):
    stranger = tmp_path / "thesis"
    stranger.mkdir()
    (stranger / "thesis.tex").write_text("precious")
    (stranger / "metrics.json").write_text("{}")  # looks like an output, but no manifest
    code, err = _cli(["--scenario", "nominal", "--out", str(stranger), *SHORT], capsys)
    assert code == 2 and "--force" in err
    code, err = _cli(["--scenario", "nominal", "--out", str(stranger), "--force", *SHORT], capsys)
    assert code == 2 and "does not look like an lfmujoco output folder" in err
    assert (stranger / "thesis.tex").read_text() == "precious"


def test_payload_camera_without_a_payload_is_named(capsys, tmp_path):
    code, err = _cli(["--scenario", "nominal", "--no-payload", "--camera", "payload", "--duration", "1",
                      "--quiet", "--no-figures", "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and "camera 'payload'" in err


# -- scenario files and the schema --------------------------------------------------------
TOML_CASES = [
    ("[trajectory]\nwaypoints = [[0, 0, 0]]\nsegment_times = []\n", "waypoints"),
    ("control_period = 0.015\n", "control_period"),
    ("duration = 0.05\n", "duration"),
    ("timestep = 0.02\n", "timestep"),
    ("[formation]\nk = 0.0\n", "formation.k.0"),
    ("[formation]\noffset = [-5.0, 0.0, 0.0]\nshape = 'vee'\n", "one of formation.offset"),
    ("[formation]\ncount = 2\n", "formation.count only applies"),
    ("[follower]\nmethod = 4\n", "follower.method"),
    ("[payload]\ncog_below_cob = 0.3\n", "cog_below_cob"),
    ("[payload]\npadeye_spread = 0.4\n", "padeye_spread"),
    ("[payload]\ncable_length = 4.0\nswing_angle_deg = 30.0\n", "not both"),
    ("[pulse]\nwrench = [1.0, 0.0, 0.0]\nstart = 5.0\nstop = 1.0\n", "pulse.stop"),
    ("[estimation]\nsensors = ['x', 'x']\n", "lists a state twice"),
    ("[estimation]\nmeasurement_std = [1.0, 1.0]\n", "estimation.measurement_std"),
    ("seed = -1\n", "seed"),
    ("current = [0.0, 'a', 0.0]\n", "current.1"),
    ("[[variant]]\nduration = 5.0\n", "variant.0.label"),
]


@pytest.mark.parametrize("text, needle", TOML_CASES)
def test_scenario_files_are_rejected_naming_the_key(text, needle, tmp_path):
    with pytest.raises(ScenarioError, match=needle.replace(".", r"\.").replace("[", r"\[")):
        load_scenario(_toml(tmp_path, text))


def test_both_goal_and_waypoints_is_one_error():
    with pytest.raises(ScenarioError, match="not both"):
        parse_scenario({"name": "s", "leader": {"kp": 1.0},
                        "trajectory": {"goal": [0, 0, 0], "waypoints": [[0, 0, 0], [1, 0, 0]], "segment_times": [1.0]}})


# -- the Python API ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def sim():
    from lfmujoco.scene import build_scene
    from lfmujoco.sim import Simulation

    s = Simulation(build_scene(2, payload=True))
    with s:
        s.reset()
        yield s


@pytest.mark.parametrize(
    "call, exc, needle",
    [
        (lambda s: s.apply_thrust({"leader": [0] * 5}, duration=math.inf), ValueError, "duration"),
        (lambda s: s.apply_thrust({"leader": [0] * 5}, duration=1e-5), ValueError, "duration"),
        (lambda s: s.apply_thrust({"leader": [0] * 5}, duration=-1.0), ValueError, "duration"),
        (lambda s: s.step(0), ValueError, "nstep"),
        (lambda s: s.step(-5), ValueError, "nstep"),
        (lambda s: s.step(1.5), TypeError, "nstep"),
        (lambda s: s.reset({"leader": (1.0, 2.0)}), ValueError, "poses\\['leader'\\]"),
        (lambda s: s.reset({"leader": (math.nan, 0.0, 0.0)}), ValueError, "poses\\['leader'\\]"),
        (lambda s: s.reset({"nobody": (0.0, 0.0, 0.0)}), ValueError, "nobody"),
        (lambda s: s.reset(depth=math.nan), ValueError, "depth"),
        (lambda s: s.set_pose("leader", [math.nan, 0, 0]), ValueError, "position"),
        (lambda s: s.set_pose("leader", [0, 0, 0], [0, 0, 0, 0]), ValueError, "quaternion"),
        (lambda s: s.set_thrust("leader", [0, 0, math.inf, 0, 0]), ValueError, "forces for 'leader'"),
        (lambda s: s.set_thrust("leader", [0, 0, 0]), ValueError, "forces for 'leader'"),
        (lambda s: s.set_thrust("nobody", [0] * 5), ValueError, "hull"),
        (lambda s: s.qpos("nobody"), ValueError, "body"),
        (lambda s: s.data(5), ValueError, "run"),
    ],
)
def test_the_api_rejects_bad_values_naming_the_argument(sim, call, exc, needle):
    with pytest.raises(exc, match=needle):
        call(sim)


def test_apply_thrust_is_atomic(sim):
    sim.set_thrust("leader", [0.0] * 5)
    with pytest.raises(ValueError, match="forces for 'follower'"):
        sim.apply_thrust({"leader": [10.0] * 5, "follower": [400.0] * 5}, duration=1.0)
    np.testing.assert_array_equal(sim.thrust("leader"), 0.0)  # nothing applied


def test_construction_rejects_bad_values():
    from lfmujoco.controllers.allocation import ThrustAllocator
    from lfmujoco.controllers.pid import PID
    from lfmujoco.scene import build_scene
    from lfmujoco.sim import Simulation

    scene = build_scene(1, payload=False)
    for call, needle in (
        (lambda: Simulation(scene, current=(math.nan, 0, 0)), "current"),
        (lambda: Simulation(scene, current=(0, 0)), "current"),
        (lambda: Simulation(scene, n_runs=0), "n_runs"),
        (lambda: build_scene(2, coriolis="most"), "coriolis"),
        (lambda: PID(1.0, 0.0, 0.0, dt=0.0), "dt"),
        (lambda: ThrustAllocator(np.eye(6, 5), saturation="squash"), "saturation"),
    ):
        with pytest.raises(ValueError, match=needle):
            call()


# -- failures that must not lose anything ------------------------------------------------------
@pytest.mark.slow
def test_a_blow_up_is_caught_reported_and_marked(capsys, tmp_path):
    out = tmp_path / "boom"
    code, err = _cli(["--scenario", "nominal", "--set", "current=[200.0, 0.0, 0.0]", "--duration", "20",
                      "--no-video", "--quiet", "--out", str(out)], capsys)
    assert code == 1, err
    assert "diverged at t = " in err
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "diverged" and m["partial"] is True
    assert m["simulated_s"] < 20.0
    assert all(v is False for v in m["requirements"].values() if v is not None)
    assert m["payload"]["stable"] is False and (out / "PARTIAL").exists()


def test_the_api_flags_a_blow_up_instead_of_resetting_silently():
    from lfmujoco.loop import simulate

    r = simulate(load_scenario("nominal", {"current": [200.0, 0.0, 0.0], "duration": 20.0}), progress=False)
    assert r.status == "diverged" and r.reason
    assert r.metrics["requirements"]["leader_rmse"] is False


def test_force_after_a_failing_run_keeps_the_earlier_output(capsys, tmp_path):
    out = tmp_path / "run"
    assert _cli(["--scenario", "nominal", "--out", str(out), *SHORT], capsys)[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    (out / "notes.txt").write_text("mine")
    code, err = _cli(["--scenario", "nominal", "--out", str(out), "--force", "--duration", "2", "--quiet",
                      "--resolution", "10000x10000"], capsys)
    assert code == 2 and "offscreen buffer" in err
    after = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file() and p.name != "notes.txt"}
    assert after == before
    # a good --force run replaces lfmujoco's files and only those
    assert _cli(["--scenario", "nominal", "--out", str(out), "--force", *SHORT], capsys)[0] == 0
    assert (out / "notes.txt").read_text() == "mine"
    assert not list(tmp_path.glob(".run.*"))  # no staging folder left behind


def test_metrics_json_is_strict_json_for_a_run_shorter_than_the_settle_time(capsys, tmp_path):
    out = tmp_path / "short"
    assert _cli(["--scenario", "nominal", "--out", str(out), *SHORT], capsys)[0] == 0
    text = (out / "metrics.json").read_text()

    def reject(token):
        raise ValueError(f"not strict JSON: {token}")

    m = json.loads(text, parse_constant=reject)
    assert m["leader"]["peak_thrust_after_settle_N"] == [None] * 5  # NaN became null


def _subprocess_env(**extra):
    env = dict(os.environ, PYTHONUNBUFFERED="1", **extra)
    env.pop("DISPLAY", None)
    return env


def _one_line_error(proc):
    err = proc.stderr.strip().splitlines()
    return [line for line in err if "error" in line.lower()]


@pytest.mark.slow
@pytest.mark.parametrize("value", ["bogus", "glfw"])
def test_an_unusable_mujoco_gl_fails_in_one_line_naming_the_fix(value, tmp_path):
    cmd = [sys.executable, "-m", "lfmujoco.run", "--scenario", "nominal", "--duration", "1", "--quiet",
           "--out", str(tmp_path / value)]
    proc = subprocess.run(cmd, env=_subprocess_env(MUJOCO_GL=value), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "MUJOCO_GL" in proc.stderr and ("libosmesa6" in proc.stderr or "osmesa" in proc.stderr)


@pytest.mark.slow
def test_disabled_gl_still_runs_without_video_and_refuses_video(tmp_path):
    base = [sys.executable, "-m", "lfmujoco.run", "--scenario", "nominal", "--duration", "1", "--quiet",
            "--no-figures"]
    env = _subprocess_env(MUJOCO_GL="disable")
    ok = subprocess.run(base + ["--no-video", "--out", str(tmp_path / "a")], env=env, capture_output=True,
                        text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    bad = subprocess.run(base + ["--out", str(tmp_path / "b")], env=env, capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert "libosmesa6" in bad.stderr and "MUJOCO_GL=egl" in bad.stderr
    assert not (tmp_path / "b").exists()


def test_viewer_without_a_display_is_one_line(capsys, tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    code, err = _cli(["--scenario", "nominal", "--viewer", "--no-video", "--out", str(tmp_path / "v"), *SHORT[:2]],
                     capsys)
    assert code == 2 and "--viewer: the interactive viewer needs a display" in err


@pytest.mark.slow
def test_viewer_without_a_display_is_one_line_from_the_command_itself(tmp_path):
    # run as `python -m lfmujoco.run`: the module is __main__ then, and an error class
    # imported back from lfmujoco.run would be another class that main() does not catch
    env = {k: v for k, v in _subprocess_env().items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run([sys.executable, "-m", "lfmujoco.run", "--scenario", "nominal", "--viewer", "--duration",
                           "1", "--out", str(tmp_path / "v")], env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines()[-1].endswith("(drop --viewer)")


def _interrupt(cmd, tmp_path, wait_for: str, timeout: float = 120.0):
    """Start ``cmd``, wait until its stderr shows ``wait_for``, send SIGINT; (exit code, stderr)."""
    proc = subprocess.Popen(cmd, env=_subprocess_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            cwd=tmp_path)
    seen = b""
    deadline = time.monotonic() + timeout
    os.set_blocking(proc.stderr.fileno(), False)
    while wait_for.encode() not in seen and time.monotonic() < deadline and proc.poll() is None:
        chunk = proc.stderr.read()
        if chunk:
            seen += chunk
        time.sleep(0.05)
    assert wait_for.encode() in seen, seen.decode(errors="replace")
    time.sleep(1.5)
    proc.send_signal(signal.SIGINT)
    os.set_blocking(proc.stderr.fileno(), True)
    _, err = proc.communicate(timeout=timeout)
    return proc.returncode, (seen + (err or b"")).decode(errors="replace")


@pytest.mark.slow
@pytest.mark.video
def test_ctrl_c_prints_one_line_and_keeps_a_marked_partial_output(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "lfmujoco.run", "--scenario", "current", "--duration", "2000", "--allow-long",
           "--no-figures", "--out", str(out)]
    code, err = _interrupt(cmd, tmp_path, "simulate current")
    assert code == 130, err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if "interrupted" in line]
    assert len(lines) == 1
    assert (out / "PARTIAL").exists() and json.loads((out / "metrics.json").read_text())["partial"] is True
    assert (out / "video.partial.mp4").exists() and not (out / "video.mp4").exists()


@pytest.mark.slow
def test_ctrl_c_in_a_monte_carlo_keeps_the_finished_seeds(tmp_path):
    out = tmp_path / "mc"
    cmd = [sys.executable, "-m", "lfmujoco.run", "--scenario", "current", "--seeds", "8", "--jobs", "2",
           "--duration", "2000", "--allow-long", "--out", str(out)]
    code, err = _interrupt(cmd, tmp_path, "simulate")
    assert code == 130, err
    assert "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary) == 8 and all(m["partial"] for m in summary)
    assert (out / "PARTIAL").exists()


@pytest.mark.slow
@pytest.mark.video
def test_ctrl_c_while_the_video_renders_beside_the_figures_keeps_a_marked_partial_video(tmp_path):
    # the video is rendered in the background while the figures are drawn: a Ctrl-C then stops it.
    # Dropped once as flaky (723a040): a SIGINT that landed in a weakref finalizer was swallowed and
    # the run exited 0; the CLI's handler now only sets a flag (lfmujoco.interrupt, issue 37 item 7).
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "lfmujoco.run", "--scenario", "current", "--duration", "120", "--out", str(out)]
    code, err = _interrupt(cmd, tmp_path, "writing figures")
    assert code == 130, err
    assert "Traceback" not in err and "Exception ignored" not in err
    assert (out / "video.partial.mp4").exists() and not (out / "video.mp4").exists(), err
    # the run itself had finished: its metrics are whole, the folder is marked partial
    assert (out / "PARTIAL").exists() and json.loads((out / "metrics.json").read_text())["simulated_s"] == 120.0
    assert (out / "timeseries.npz").exists() and not (out / "timeseries.rec").exists()


@pytest.mark.parametrize("dead_band, limit", [(400.0, 300.0), (300.0, 300.0), (339.0, 338.0)])
def test_a_dead_band_at_or_beyond_the_thrust_limit_is_refused_naming_its_key(dead_band, limit, tmp_path, capsys):
    # issue 37: the scenario loaded, and the run then stopped on ThrusterResponse's "dead_band
    # must be in [0, limit) N", which names no scenario key
    with pytest.raises(ScenarioError, match=r"thrusters\.dead_band_N .*thrust_limit"):
        load_scenario("current", {"thrusters.dead_band_N": dead_band, "thrust_limit": limit})
    path = _toml(tmp_path, f"thrust_limit = {limit}\n[thrusters]\npreset = \"realistic\"\ndead_band_N = {dead_band}\n")
    code, err = _cli(["--scenario", str(path), *SHORT], capsys)
    assert code == 2 and "thrusters.dead_band_N" in err and "Traceback" not in err, err
    # just below the limit is a dead band, if a silly one
    assert load_scenario("current", {"thrusters.dead_band_N": limit - 1.0,
                                     "thrust_limit": limit}).thrusters.dead_band_N == limit - 1.0


@pytest.mark.parametrize("key, value, needs", [
    ("estimation.target_process_psd", [1e-4, 1e-4, 1e-4], 6),  # issue 37: "missing required key ...psd.3"
    ("estimation.target_process_psd", [1e-4] * 7, 6),
    ("estimation.target_process_psd", [], 6),
    ("formation.k", [1.0, 1.0], 3),
    ("leader.kp", [1.0, 1.0, 1.0, 1.0], 3),  # an Optional fixed-length list
])
def test_a_fixed_length_list_of_the_wrong_length_says_how_many_values_it_needs(key, value, needs):
    with pytest.raises(ScenarioError) as info:
        load_scenario("current", {key: value})
    msg = str(info.value)
    assert msg.endswith(f"{key} needs {needs} values, got {len(value)}: {value!r}"), msg
    assert "missing required key" not in msg and "more" not in msg


def test_a_wrong_length_is_said_first_and_a_bad_entry_too():
    with pytest.raises(ScenarioError) as info:
        load_scenario("current", {"estimation.target_process_psd": [1e-4, -1.0, 1e-4]})
    msg = str(info.value)
    first, _, rest = msg.partition(" (and 1 more: ")
    assert first.endswith("estimation.target_process_psd needs 6 values, got 3: [0.0001, -1.0, 0.0001]"), msg
    assert rest.startswith("estimation.target_process_psd.1: input should be greater than 0, got -1.0"), msg


@pytest.mark.parametrize("argv, needles", [
    # issue 37: a station 1,000 m astern ran, and stopped as "diverged at t = 0.10 s"
    (["--scenario", "current", "--set", "formation.offset=[-1000.0, 0.0, 0.0]"],
     ["formation.offset", "'follower' 500.00 m from its padeye", "707.11 m cable", "seabed"]),
    # issue 37: a depth profile's seabed above the hulls ran, every body in zero current
    (["--scenario", "sea", "--variant", "profile", "--set", "sea.profile.seabed_z_m=5.0",
      "--set", "sea.profile.reference_z_m=10.0"],
     ["sea.profile.seabed_z_m (5 m)", "the hulls fly at z = 0 m", "the payload's bottom hangs at z = -3.02 m"]),
])
def test_a_payload_or_a_profile_below_the_seabed_is_refused_before_the_run(argv, needles, capsys, tmp_path):
    code, err = _cli(argv + ["--out", str(tmp_path / "o"), *SHORT], capsys)
    assert code == 2, err
    for needle in needles:
        assert needle in err, (needle, err)
    assert "Traceback" not in err and "diverged" not in err
    assert not (tmp_path / "o").exists()  # refused before the run: nothing written


@pytest.mark.parametrize("role", ["leader", "follower"])
def test_an_lqr_with_all_state_weights_zero_is_refused_naming_its_key(role, tmp_path, capsys):
    # issue 37: q = 0 makes the LQR's gain 0 (u = 0, the hull uncontrolled); the run went ahead, exit 0
    code, err = _cli(["--scenario", "lqr", "--set", f"{role}.q=[0, 0, 0, 0, 0, 0, 0, 0, 0]", *SHORT,
                      "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and f"{role}.q: must weight some state" in err and "Traceback" not in err, err
    assert not (tmp_path / "o").exists()


# -- issue 34: the rope's keys ([cables], lfmujoco.ropes) -------------------------------------------


@pytest.mark.parametrize("key, value, needles", [
    ("cables.material", "kevlar", ["cables.material", "'polyester', 'nylon', 'hmpe' or 'wire'", "'kevlar'"]),
    ("cables.diameter_m", 0.0, ["cables.diameter_m", "greater than 0"]),
    ("cables.diameter_m", -0.012, ["cables.diameter_m", "greater than 0"]),
    ("cables.EA_N", 0.0, ["cables.EA_N", "greater than 0"]),
    ("cables.EA_N", -4.5e5, ["cables.EA_N", "greater than 0"]),
    ("cables.safety_factor", 0.99, ["cables.safety_factor", "greater than or equal to 1"]),
    ("cables.safety_factor", -5.0, ["cables.safety_factor", "greater than or equal to 1"]),
    ("cables.soft_element", {"stiffness_N_per_m": 0.0, "stroke_m": 0.05},
     ["cables.soft_element.stiffness_N_per_m", "greater than 0"]),
    ("cables.soft_element", {"stiffness_N_per_m": -2e3, "stroke_m": 0.05},
     ["cables.soft_element.stiffness_N_per_m", "greater than 0"]),
    ("cables.soft_element", {"stiffness_N_per_m": 2e3, "stroke_m": 0.0}, ["cables.soft_element.stroke_m", "greater than 0"]),
    ("cables.soft_element", {"stiffness_N_per_m": 2e3, "stroke_m": -0.1}, ["cables.soft_element.stroke_m", "greater than 0"]),
    ("cables.soft_element", {"stiffness_N_per_m": 2e3}, ["missing required key cables.soft_element.stroke_m"]),
    ("cables.soft_element", {"stroke_m": 0.1, "travel_m": 0.1}, ["cables.soft_element.travel_m",
                                                                   "['stiffness_N_per_m', 'stroke_m']"]),
])
def test_a_bad_rope_key_is_refused_naming_the_key(key, value, needles, tmp_path):
    with pytest.raises(ScenarioError) as info:
        load_scenario("current", {key: value})
    for needle in needles:
        assert needle in str(info.value), (needle, str(info.value))
    # and the same from a file: [cables] and its [cables.soft_element] table
    leaf = key.split(".", 1)[1]
    body = (f"[cables.soft_element]\n" + "".join(f"{k} = {v!r}\n" for k, v in value.items())
            if isinstance(value, dict) else f"[cables]\n{leaf} = {value!r}\n").replace("'", '"')
    with pytest.raises(ScenarioError) as info:
        load_scenario(str(_toml(tmp_path, body)))
    for needle in needles:
        assert needle in str(info.value), (needle, str(info.value))


def test_an_unknown_material_on_the_command_line_is_refused_with_the_allowed_ones(capsys, tmp_path):
    code, err = _cli(["--scenario", "current", "--set", "cables.material=kevlar", *SHORT,
                      "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and "cables.material" in err and "'hmpe'" in err and "Traceback" not in err, err
    assert not (tmp_path / "o").exists()


# -- issue 34: a payload whose static tension is above the rope's WLL (the lift plan) ---------------


def test_an_overloading_payload_is_refused_before_the_run_with_the_numbers_unless_allowed(capsys, tmp_path):
    # a safety factor of 1000 puts the 12 mm rope's WLL at 22.6 N, under the 27.48 N each cable holds
    argv = ["--scenario", "current", "--set", "cables.safety_factor=1000", *SHORT, "--out", str(tmp_path / "o")]
    code, err = _cli(argv, capsys)
    assert code == 2 and "Traceback" not in err, err
    for needle in ("27.48 N", "WLL 22.6 N", "cables.diameter_m", "cables.material", "payload.net_buoyancy_fraction",
                   "--allow-overload", "'leader'", "'follower'"):
        assert needle in err, (needle, err)
    assert not (tmp_path / "o").exists() and not (tmp_path / "o.partial").exists()
    code, err = _cli([*argv, "--allow-overload"], capsys)
    assert code == 0, err
    metrics = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert metrics["rigging"]["overloaded"] == ["leader", "follower"]


def test_the_plan_reports_an_overload_and_one_it_cannot_plan_with_the_key(capsys):
    from lfmujoco.plan import main as plan_main

    assert plan_main(["--scenario", "current", "--set", "cables.safety_factor=1000"]) == 0  # a plan, not a refusal
    out = capsys.readouterr().out
    assert "above its WLL 22.6 N" in out and "cables.diameter_m" in out
    assert plan_main(["--scenario", "current", "--set", "cables.material=kevlar"]) == 2
    err = capsys.readouterr().err
    assert "cables.material" in err and "Traceback" not in err
