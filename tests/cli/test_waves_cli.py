"""The command line with [sea.waves] (issue 33, parts 2, 6 and 8): bad input exits 2 naming the
key with nothing written; a run with waves writes sea.waves in metrics.json, the wave velocity
at each body in the time series and waves.png; a hull that breaks the surface exits 1 with its
output kept aside, marked partial, as a divergence does.

The runs need the wave field (lfmujoco.waves) and the physics' wave block: they are skipped,
saying so, until lfmujoco.waves can be imported."""

import json

import numpy as np
import pytest

from lfmujoco.outputs import MANIFEST, PARTIAL
from lfmujoco.run import main
from lfmujoco.scenario import MAX_WAVE_COMPONENTS


def _cli(argv, capsys):
    """(exit code, stderr) of a CLI call, whether argparse exits or main returns."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err


def _run(out, *sets, duration="2"):
    argv = ["--scenario", "waves", "--variant", "head", "--duration", duration, "--no-video", "--quiet",
            "--out", str(out)]
    for s in sets:
        argv += ["--set", s]
    return argv


BAD = [
    ("sea.waves.hs_m=0.0", "sea.waves.hs_m"),
    ("sea.waves.hs_m=-2.0", "sea.waves.hs_m"),
    ("sea.waves.hs_m=nan", "sea.waves.hs_m"),
    ("sea.waves.tp_s=0.0", "sea.waves.tp_s"),
    ("sea.waves.tp_s=-8.0", "sea.waves.tp_s"),
    ("sea.waves.gamma=0.9", "sea.waves.gamma"),
    ("sea.waves.gamma=7.1", "sea.waves.gamma"),
    ("sea.waves.spreading_s=-1.0", "sea.waves.spreading_s"),
    ("sea.waves.components=0", "sea.waves.components"),
    (f"sea.waves.components={MAX_WAVE_COMPONENTS + 1}", "sea.waves.components"),
    ("sea.waves.water_depth_m=20.0", "water_depth_m (20 m) must be greater than mission_depth_m (20 m)"),
    ("sea.waves.water_depth_m=12.0", "water_depth_m (12 m) must be greater than mission_depth_m (20 m)"),
    ("sea.waves.mission_depth_m=0.0", "sea.waves.mission_depth_m"),
    ("sea.waves.mission_depth_m=-3.0", "sea.waves.mission_depth_m"),
]


@pytest.mark.parametrize("setting, needle", BAD, ids=[b[0] for b in BAD])
def test_bad_waves_exit_2_naming_the_key_and_write_nothing(setting, needle, tmp_path, capsys):
    out = tmp_path / "out"
    code, err = _cli(_run(out, setting), capsys)
    assert code == 2
    assert needle in err
    assert not out.exists() and not list(tmp_path.iterdir())  # nothing written, no staging left


@pytest.mark.slow
def test_a_waves_run_writes_the_waves_outputs(tmp_path, capsys):
    out = tmp_path / "run"
    code, err = _cli(_run(out, duration="40"), capsys)
    assert code == 0, err
    m = json.loads((out / "metrics.json").read_text())
    w = m["sea"]["waves"]
    assert (w["hs_m"], w["tp_s"]) == (2.0, 8.0)
    assert 1.0 < w["measured_hs_m"] < 3.0  # a 40 s realisation of Hs 2 m
    v = w["orbital_velocity_rms_mps"]
    assert set(v) == {"leader", "follower", "payload"}
    # linear theory at 20 m, Hs 2 m, Tp 8 s: about 0.2 m/s (issue 33); a 40 s record, a loose band
    assert all(0.05 < v[b] < 0.5 for b in v), v
    ts = np.load(out / "timeseries.npz")
    for body in ("leader", "follower", "payload"):
        for q in "xyz":
            assert np.all(np.isfinite(ts[f"{body}_wave_{q}_mps"]))
    assert np.std(ts["wave_elevation_m"]) > 0.1
    speed = np.sqrt(ts["leader_wave_x_mps"] ** 2 + ts["leader_wave_y_mps"] ** 2 + ts["leader_wave_z_mps"] ** 2)
    assert np.sqrt(np.mean(speed**2)) == pytest.approx(v["leader"], rel=1e-6)
    assert (out / "waves.png").stat().st_size > 10_000
    assert "waves.png" in json.loads((out / MANIFEST).read_text())["files"]


@pytest.mark.slow
def test_a_hull_at_the_surface_exits_1_with_partial_output(tmp_path, capsys):
    out = tmp_path / "run"
    # the hulls fly at z = 0, their tops 0.4 m above it: a surface 0.3 m above z = 0 cuts them
    code, err = _cli(_run(out, "sea.waves.mission_depth_m=0.3"), capsys)
    assert code == 1
    assert "broke the surface" in err and "hull 'leader'" in err and "partial" not in err.split("broke")[0]
    assert "marked incomplete" in err
    kept = tmp_path / "run.partial" if (tmp_path / "run.partial").exists() else out
    assert (kept / PARTIAL).is_file()
    m = json.loads((kept / "metrics.json").read_text())
    assert m["status"] == "diverged" and m["partial"] is True
    assert "broke the surface" in m["diverged"]["reason"]
    assert json.loads((kept / MANIFEST).read_text())["partial"] is True
