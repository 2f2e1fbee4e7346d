"""The run command: listing, errors with usage or in one line, exit codes, staged output
folders with a manifest, partial outputs, the files written."""

import json

import numpy as np
import pytest

import lfmujoco.sim
from lfmujoco.run import MANIFEST, Budget, main
from lfmujoco.scenario import builtin_scenarios, load_scenario

FIGURES = ("plane.png", "position.png", "heading.png", "wrench.png", "thrusters.png", "dashboard.png")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
# A leader alone, 100 m from its goal with a 1e5 N/m gain and no real thrust limit:
# it passes 50 m/s within the first period.
DIVERGING = """
name = "boom"
duration = 2.0
thrust_limit = 1e7
# a step fine enough for the timestep guard at this thrust (lfmujoco.vehicles.check_timestep):
# the run diverges in its control loop, not in the integrator
timestep = 0.0005
[trajectory]
goal = [100.0, 0.0, 0.0]
[leader]
kp = 1e5
[formation]
followers = []
[payload]
enabled = false
"""


def _error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    lines = [line for line in err if ": error: " in line]
    assert len(lines) == 1, err
    return lines[0]


def _manifest(folder) -> dict:
    return json.loads((folder / MANIFEST).read_text())


def _files(folder) -> set:
    return {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file()}


def test_list_prints_one_line_per_scenario(capsys):
    assert main(["--list"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == len(builtin_scenarios())
    assert [line.split()[0] for line in lines] == sorted(builtin_scenarios())
    current = next(line for line in lines if line.startswith("current "))
    assert current.split(None, 1)[1] == load_scenario("current").description.splitlines()[0]


def test_schema_and_reference_are_printed(capsys):
    assert main(["--schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert schema["title"] == "lfmujoco scenario" and "formation" in schema["properties"]
    assert main(["--reference"]) == 0
    assert capsys.readouterr().out.startswith("# Scenario reference")


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["--scenario", "nope"], "nominal"),  # lists the valid names
        (["--scenario", "nominal", "--bogus"], "unrecognized arguments"),
        (["--scenario", "nominal", "--resolution", "641x480"], "--resolution"),
        (["--scenario", "nominal", "--fps", "0"], "--fps"),
        (["--scenario", "nominal", "--camera", "fish-eye"], "--camera"),
        (["--scenario", "methods", "--variant", "method9"], "method1"),
        (["--scenario", "methods", "--seeds", "3"], "--variant"),
        (["--scenario", "nominal", "--set", "formation.k"], "KEY=VALUE"),
        (["--scenario", "nominal", "--set", "formation.k=-1.0"], "formation.k.0"),
        (["--scenario", "nominal", "--set", "payload.cable_length=2.0"], "cannot reach"),  # a TeamError
        (["--scenario", "nominal", "--set", "initial=origin"], "cannot hang a payload"),
        ([], "--scenario"),
    ],
)
def test_bad_arguments_fail_with_usage(argv, needle, capsys, tmp_path):
    with pytest.raises(SystemExit) as info:
        main(argv + ["--out", str(tmp_path / "out")])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "usage:" in err and needle in err
    assert not (tmp_path / "out").exists()


def _short(out, *extra, scenario="nominal"):
    return ["--scenario", scenario, "--duration", "2", "--no-video", "--quiet", "--out", str(out), *extra]


@pytest.mark.slow
def test_out_is_respected_and_never_silently_mixed(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(_short(out)) == 0
    written = _files(out)
    assert {"metrics.json", "summary.md", "timeseries.npz", "timeseries.csv", "payload.png", MANIFEST,
            *FIGURES} == written
    manifest = _manifest(out)
    assert manifest["partial"] is False and set(manifest["files"]) == written
    assert not list(tmp_path.glob(".run.*"))  # no staging folder left behind
    capsys.readouterr()
    # A second run into the same folder is refused in one line, and touches nothing.
    before = (out / "metrics.json").read_bytes()
    assert main(_short(out, "--seed", "1")) == 2
    assert "--force" in _error_line(capsys)
    assert (out / "metrics.json").read_bytes() == before


@pytest.mark.slow
def test_force_replaces_only_what_the_old_manifest_lists(tmp_path):
    out = tmp_path / "run"
    assert main(_short(out)) == 0
    (out / "notes.txt").write_text("mine, not lfmujoco's")
    # Without figures this time: the old figures (listed) go, the note (not listed) stays.
    assert main(_short(out, "--force", "--no-figures", "--seed", "1")) == 0
    assert (out / "notes.txt").read_text() == "mine, not lfmujoco's"
    assert not any((out / f).exists() for f in FIGURES)
    assert json.loads((out / "metrics.json").read_text())["seed"] == 1
    assert set(_manifest(out)["files"]) == _files(out) - {"notes.txt"}


def test_force_refuses_a_folder_lfmujoco_did_not_write(tmp_path, capsys):
    stranger = tmp_path / "someone-elses"
    stranger.mkdir()
    (stranger / "thesis.tex").write_text("precious")
    assert main(_short(stranger, "--force")) == 2
    assert "does not look like an lfmujoco output folder" in _error_line(capsys)
    assert _files(stranger) == {"thesis.tex"} and (stranger / "thesis.tex").read_text() == "precious"


def test_out_that_is_a_file_is_refused(tmp_path, capsys):
    target = tmp_path / "a-file"
    target.write_text("x")
    assert main(_short(target)) == 2
    assert "is a file, not a folder" in _error_line(capsys)


def test_default_folder_gets_a_fresh_sibling(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # outputs default to ./renders/ under the current folder
    args = ["--scenario", "nominal", "--duration", "1", "--no-video", "--no-figures", "--quiet"]
    assert main(args) == 0 and main(args) == 0
    assert (tmp_path / "renders" / "nominal" / "metrics.json").is_file()
    assert (tmp_path / "renders" / "nominal-2" / "metrics.json").is_file()
    assert sorted(p.name for p in (tmp_path / "renders").iterdir()) == ["nominal", "nominal-2"]


@pytest.mark.slow
def test_force_without_out_replaces_the_default_folder(tmp_path, monkeypatch):
    # issue 37, item 6: --force used to be ignored without --out (renders/nominal-2, -3, ...)
    monkeypatch.chdir(tmp_path)
    args = ["--scenario", "nominal", "--duration", "1", "--no-video", "--quiet"]
    default = tmp_path / "renders" / "nominal"
    assert main(args) == 0
    (default / "notes.txt").write_text("mine, not lfmujoco's")
    assert main(args + ["--force", "--no-figures", "--seed", "1"]) == 0
    assert main(args + ["--force", "--no-figures", "--seed", "2"]) == 0
    assert sorted(p.name for p in (tmp_path / "renders").iterdir()) == ["nominal"]
    assert json.loads((default / "metrics.json").read_text())["seed"] == 2
    # the same rules as --out: the old run's figures (listed in its manifest) went, the note stayed
    assert (default / "notes.txt").read_text() == "mine, not lfmujoco's"
    assert not any((default / f).exists() for f in FIGURES)
    assert set(_manifest(default)["files"]) == _files(default) - {"notes.txt"}


@pytest.mark.slow
def test_force_without_out_replaces_only_after_the_new_run_finished(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "boom.toml"
    path.write_text(DIVERGING)
    default = tmp_path / "renders" / "boom"
    assert main(["--scenario", str(path), "--set", "thrust_limit=300.0", "--no-video", "--quiet"]) == 0
    before = {f: (default / f).read_bytes() for f in _files(default)}
    assert main(["--scenario", str(path), "--no-video", "--quiet", "--force"]) == 1  # diverges
    assert {f: (default / f).read_bytes() for f in _files(default)} == before
    assert (tmp_path / "renders" / "boom.partial" / "PARTIAL").is_file()


def test_force_without_out_refuses_a_default_folder_lfmujoco_did_not_write(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    stranger = tmp_path / "renders" / "nominal"
    stranger.mkdir(parents=True)
    (stranger / "thesis.tex").write_text("precious")
    args = ["--scenario", "nominal", "--duration", "1", "--no-video", "--no-figures", "--quiet"]
    assert main(args + ["--force"]) == 2
    line = _error_line(capsys)
    assert str(stranger) in line and "does not look like an lfmujoco output folder" in line
    assert _files(stranger) == {"thesis.tex"}
    assert sorted(p.name for p in (tmp_path / "renders").iterdir()) == ["nominal"]  # no -2 either


def test_no_payload_flag_removes_the_payload(tmp_path):
    out = tmp_path / "np"
    assert main(_short(out, "--no-payload", "--no-figures")) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["payload_enabled"] is False and "payload" not in m


def _nominal_with(tmp_path, extra_payload_line: str):
    text = builtin_scenarios()["nominal"].read_text()
    path = tmp_path / "short.toml"
    path.write_text(text.replace("[payload]\n", f"[payload]\n{extra_payload_line}\n", 1))
    return path


def test_no_payload_rescues_a_file_only_valid_without_it(tmp_path, capsys):
    # 2 m cables cannot reach hulls 4.24 m apart; without the payload nothing hangs.
    path = _nominal_with(tmp_path, "cable_length = 2.0")
    with pytest.raises(SystemExit) as info:
        main(_short(tmp_path / "with", scenario=str(path)))
    assert info.value.code == 2 and "payload.cable_length = 2.0 m cannot reach" in capsys.readouterr().err
    assert main(_short(tmp_path / "without", "--no-payload", "--no-figures", scenario=str(path))) == 0
    assert json.loads((tmp_path / "without" / "metrics.json").read_text())["payload_enabled"] is False


def test_set_overrides_a_key(tmp_path):
    out = tmp_path / "set"
    assert main(_short(out, "--no-figures", "--set", "requirements.station_error_m=0.5",
                       "--set", "settle_time=1.0", "--set", "formation.shape=\"column\"")) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["requirement_limits"]["station_error_m"] == 0.5
    assert m["formation"]["settle_time_s"] == 1.0
    assert m["followers"][0]["station_keeping"]["kept"] is True  # judged: the run is longer than 1 s


def test_the_budget_guard_refuses_runs_beyond_an_hour_or_4_GB(tmp_path, capsys):
    assert main(_short(tmp_path / "long", "--duration", "1e7")) == 2
    line = _error_line(capsys)
    assert "beyond the 60 min budget" in line and "--allow-long" in line
    # 0.01 s control periods for 6 h of simulated time: a small run for the CPU, not the disk.
    assert main(_short(tmp_path / "disk", "--duration", "21600", "--set", "control_period=0.01")) == 2
    line = _error_line(capsys)
    assert "GB on disk" in line and "--allow-long" in line
    assert not (tmp_path / "long").exists() and not (tmp_path / "disk").exists()
    # --allow-long lets it past the guard (here to the next check, an --out that is a file).
    (tmp_path / "a-file").write_text("x")
    assert main(_short(tmp_path / "a-file", "--duration", "1e7", "--allow-long")) == 2
    assert "is a file" in _error_line(capsys)
    # What the guard estimates: a normal run is well inside it.
    assert Budget.of([load_scenario("current")], keep_logs=True).problem() is None


@pytest.mark.slow
def test_a_diverged_run_exits_1_and_is_marked_partial(tmp_path, capsys):
    path = tmp_path / "boom.toml"
    path.write_text(DIVERGING)
    out = tmp_path / "new"
    assert main(["--scenario", str(path), "--no-video", "--quiet", "--out", str(out)]) == 1
    assert "diverged at t = 0.10 s" in capsys.readouterr().err
    assert (out / "PARTIAL").is_file()
    m = json.loads((out / "metrics.json").read_text())
    assert (m["status"], m["complete"], m["partial"]) == ("diverged", False, True)
    assert m["diverged"]["at_s"] == pytest.approx(0.1) and "50 m/s" in m["diverged"]["reason"]
    assert m["requirements"]["thrust"] is False and m["requirements"]["leader_rmse"] is False
    assert _manifest(out)["partial"] is True


@pytest.mark.slow
def test_a_diverged_run_leaves_the_earlier_output_untouched(tmp_path):
    path = tmp_path / "boom.toml"
    path.write_text(DIVERGING)
    out = tmp_path / "run"
    assert main(["--scenario", str(path), "--set", "thrust_limit=300.0", "--no-video", "--quiet",
                 "--out", str(out)]) == 0
    before = {f: (out / f).read_bytes() for f in _files(out)}
    assert main(["--scenario", str(path), "--no-video", "--quiet", "--out", str(out), "--force"]) == 1
    assert {f: (out / f).read_bytes() for f in _files(out)} == before
    partial = tmp_path / "run.partial"
    assert (partial / "PARTIAL").is_file() and json.loads((partial / "metrics.json").read_text())["partial"]


def test_ctrl_c_exits_130_with_what_was_logged_marked_partial(tmp_path, capsys, monkeypatch):
    step = lfmujoco.sim.Simulation.step
    calls = []

    def interrupted_step(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == 30:  # in the 30th control period
            raise KeyboardInterrupt
        return step(self, *args, **kwargs)

    monkeypatch.setattr(lfmujoco.sim.Simulation, "step", interrupted_step)
    out = tmp_path / "intr"
    assert main(_short(out, "--duration", "10")) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert [line for line in err if "interrupted" in line] == [
        f"python -m lfmujoco.run: interrupted at t = 3.0 s; what finished is in {out} (marked partial)"]
    m = json.loads((out / "metrics.json").read_text())
    assert (m["status"], m["partial"]) == ("interrupted", True)
    assert m["simulated_s"] == pytest.approx(3.0)
    assert (out / "PARTIAL").is_file()


def _ctrl_c_in_a_finalizer() -> None:
    """A SIGINT that Python delivers inside a weakref finalizer, where a KeyboardInterrupt
    raised by Python's own handler is reported ("Exception ignored") and dropped."""
    import signal
    import weakref

    class Garbage:
        pass

    thing = Garbage()
    weakref.finalize(thing, signal.raise_signal, signal.SIGINT)  # raise_signal runs the handler at once
    del thing


def test_a_ctrl_c_inside_a_finalizer_stops_the_simulation(tmp_path, capsys, monkeypatch):
    # issue 37, item 7: such a Ctrl-C was lost, and the run went on to exit 0
    import signal

    step = lfmujoco.sim.Simulation.step
    calls = []

    def step_and_ctrl_c(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == 30:  # in the 30th control period
            _ctrl_c_in_a_finalizer()
        return step(self, *args, **kwargs)

    monkeypatch.setattr(lfmujoco.sim.Simulation, "step", step_and_ctrl_c)
    handler = signal.getsignal(signal.SIGINT)
    out = tmp_path / "intr"
    assert main(_short(out, "--duration", "10")) == 130
    assert signal.getsignal(signal.SIGINT) is handler  # the CLI's handler is only in place while it runs
    err = capsys.readouterr().err
    assert "Exception ignored" not in err
    m = json.loads((out / "metrics.json").read_text())
    assert (m["status"], m["partial"]) == ("interrupted", True)
    assert m["simulated_s"] == pytest.approx(3.0)  # stopped at the end of the period it landed in


def test_a_ctrl_c_inside_a_finalizer_while_the_figures_are_drawn_keeps_the_finished_run(tmp_path, capsys,
                                                                                         monkeypatch):
    import lfmujoco.plots

    save = lfmujoco.plots._save
    drawn = []

    def save_then_ctrl_c(fig, path, dpi):
        save(fig, path, dpi)
        drawn.append(path.name)
        if len(drawn) == 1:
            _ctrl_c_in_a_finalizer()

    monkeypatch.setattr(lfmujoco.plots, "_save", save_then_ctrl_c)
    out = tmp_path / "intr"
    assert main(_short(out, "--duration", "3")) == 130
    err = capsys.readouterr().err
    assert "Exception ignored" not in err and "interrupted at t = 3.0 s" in err
    assert drawn == ["plane.png"]  # no figure drawn after the Ctrl-C
    # the run itself had finished: its metrics are whole, the folder is marked partial
    assert (out / "PARTIAL").is_file() and _manifest(out)["partial"] is True
    assert json.loads((out / "metrics.json").read_text())["simulated_s"] == pytest.approx(3.0)
    assert (out / "timeseries.npz").is_file() and not (out / "timeseries.rec").exists()


@pytest.mark.slow
@pytest.mark.video
def test_video_and_figures_from_the_cli(tmp_path):
    import imageio.v3 as iio

    out = tmp_path / "vid"
    argv = ["--scenario", "current", "--duration", "4", "--quiet", "--out", str(out),
            "--resolution", "160x120", "--fps", "10", "--speedup", "2", "--camera", "top"]
    assert main(argv) == 0
    frames = iio.imread(out / "video.mp4", index=None)
    assert frames.shape[1:] == (120, 160, 3)
    assert len(frames) == 4 * 10 // 2 + 1  # frames at t = 0, 0.2, ..., 4.0 s
    assert frames.reshape(len(frames), -1).std(axis=1).min() > 5.0  # not blank
    # Every figure of a run with a payload and estimation, and nothing else.
    for name in (*FIGURES, "payload.png", "kf.png"):
        data = (out / name).read_bytes()
        assert len(data) > 1000 and data.startswith(PNG_MAGIC), name
    assert {p.name for p in out.glob("*.png")} == {*FIGURES, "payload.png", "kf.png"}
    assert "video.mp4" in _manifest(out)["files"]


def test_seeds_write_a_monte_carlo_summary(tmp_path):
    out = tmp_path / "mc"
    assert main(["--scenario", "current", "--seeds", "3", "--seed", "4", "--duration", "5", "--no-video",
                 "--quiet", "--out", str(out)]) == 0
    assert (out / "seeds.png").read_bytes().startswith(PNG_MAGIC)
    stats = json.loads((out / "monte_carlo.json").read_text())
    assert stats["seeds"] == [4, 5, 6]
    per_seed = [json.loads((out / f"seed-{s}" / "metrics.json").read_text()) for s in (4, 5, 6)]
    assert [m["seed"] for m in per_seed] == [4, 5, 6]
    x = np.array([m["leader"]["rmse_m"]["x"] for m in per_seed])
    assert stats["leader_rmse_m"]["x"]["mean"] == pytest.approx(x.mean(), rel=1e-12)
    assert stats["leader_rmse_m"]["x"]["std"] == pytest.approx(x.std(ddof=1), rel=1e-12)
    assert stats["leader_rmse_m"]["x"]["worst"] == x.max()
    assert stats["statuses"] == {"completed": 3, "diverged": 0, "interrupted": 0}
    # 5 s is shorter than the 30 s settle time: station keeping is not judged.
    assert stats["requirements_met_fraction"]["station_keeping"] is None
    assert json.loads((out / "summary.json").read_text())[0]["variant"] == "seed 4"


# -- issue 34: the lift plan (lfmujoco.rigging, lfmujoco.plan) -------------------------------------
def test_plan_prints_the_lift_plan_without_simulating(capsys, monkeypatch):
    from lfmujoco.rigging import lift_plan

    def no_run(*args, **kwargs):
        raise AssertionError("the plan must not simulate")

    monkeypatch.setattr("lfmujoco.loop.simulate_batch", no_run)
    assert main(["plan", "--scenario", "current"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines() == lift_plan(load_scenario("current")).lines()
    assert "will go slack" in out and "static    27.5 N" in out and "snap ~   460 N" in out


def test_plan_json_is_the_runs_rigging_object(capsys):
    from lfmujoco.metrics import to_json
    from lfmujoco.rigging import lift_plan

    assert main(["plan", "--scenario", "team3", "--set", "payload.net_buoyancy_fraction=-0.1", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    want = lift_plan(load_scenario("team3", {"payload.net_buoyancy_fraction": -0.1})).as_dict()
    assert got == json.loads(to_json(want))
    assert [c["hull"] for c in got["cables"]] == ["leader", "follower1", "follower2"]


def test_plan_of_a_scenario_without_a_payload_exits_2(capsys):
    assert main(["plan", "--scenario", "kf"]) == 2
    line = _error_line(capsys)
    assert "no payload" in line and "payload.enabled" in line


@pytest.mark.slow
def test_plan_as_a_module(tmp_path):
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", "lfmujoco.plan", "--scenario", "nominal"], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("lift plan: payload 132.1 kg") and "will stay taut" in done.stdout


def test_a_run_prints_its_lift_plan_first_and_writes_it_as_rigging(tmp_path, capsys):
    from lfmujoco.metrics import to_json
    from lfmujoco.rigging import lift_plan

    out = tmp_path / "run"
    assert main(["--scenario", "current", "--duration", "2", "--no-video", "--no-figures", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    plan = lift_plan(load_scenario("current", {"duration": 2.0}))
    assert f"lfmujoco: {plan.lines()[0]}" in err.splitlines()
    assert err.index("lift plan:") < err.index("lfmujoco: scenario 'current' ->")  # before the run
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["rigging"] == json.loads(to_json(plan.as_dict()))
    assert main(["--scenario", "current", "--duration", "2", "--no-video", "--no-figures", "--quiet",
                 "--out", str(tmp_path / "quiet")]) == 0
    assert "lift plan" not in capsys.readouterr().err
    assert main(["--scenario", "current", "--no-payload", "--duration", "2", "--no-video", "--no-figures",
                 "--out", str(tmp_path / "bare")]) == 0
    assert "lift plan" not in capsys.readouterr().err
    assert "rigging" not in json.loads((tmp_path / "bare" / "metrics.json").read_text())
