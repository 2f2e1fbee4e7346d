"""The run command: listing, errors with usage, output folders, files written."""

import json

import pytest

import lfmujoco.run as run
from lfmujoco.run import main
from lfmujoco.scenario import builtin_scenarios


def test_list_prints_one_line_per_scenario(capsys):
    assert main(["--list"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == len(builtin_scenarios())
    assert [line.split()[0] for line in lines] == sorted(builtin_scenarios())


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["--scenario", "nope"], "nominal"),  # lists the valid names
        (["--scenario", "nominal", "--bogus"], "unrecognized arguments"),
        (["--scenario", "nominal", "--resolution", "641x480"], "--resolution"),
        (["--scenario", "nominal", "--fps", "0"], "--fps"),
        (["--scenario", "methods", "--variant", "method9"], "method1"),
        ([], "--scenario"),
    ],
)
def test_bad_arguments_fail_with_usage(argv, needle, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "usage:" in err and needle in err


def _short(out, *extra):
    return ["--scenario", "nominal", "--duration", "2", "--no-video", "--quiet", "--out", str(out), *extra]


def test_out_is_respected_and_never_silently_mixed(tmp_path):
    out = tmp_path / "run"
    assert main(_short(out)) == 0
    assert {"metrics.json", "summary.md", "timeseries.npz", "timeseries.csv", "plane.png"} <= {
        p.name for p in out.iterdir()
    }
    with pytest.raises(SystemExit, match="--force"):
        main(_short(out))
    (out / "stale.txt").write_text("from an earlier run")
    assert main(_short(out, "--force")) == 0
    assert not (out / "stale.txt").exists()
    stranger = tmp_path / "someone-elses"
    stranger.mkdir()
    (stranger / "thesis.tex").write_text("precious")
    with pytest.raises(SystemExit, match="does not look like"):
        main(_short(stranger, "--force"))
    assert (stranger / "thesis.tex").exists()


def test_default_folder_gets_a_fresh_sibling(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # outputs default to ./renders/ under the current folder
    args = ["--scenario", "nominal", "--duration", "1", "--no-video", "--no-figures", "--quiet"]
    assert main(args) == 0 and main(args) == 0
    assert (tmp_path / "renders" / "nominal" / "metrics.json").is_file()
    assert (tmp_path / "renders" / "nominal-2" / "metrics.json").is_file()


def test_no_payload_flag_removes_the_payload(tmp_path):
    out = tmp_path / "np"
    assert main(_short(out, "--no-payload", "--no-figures")) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["payload_enabled"] is False and "payload" not in m


def test_video_and_figures_from_the_cli(tmp_path):
    import imageio.v3 as iio

    out = tmp_path / "vid"
    argv = ["--scenario", "kf", "--duration", "4", "--quiet", "--out", str(out),
            "--resolution", "160x120", "--fps", "10", "--speedup", "2"]
    assert main(argv) == 0
    frames = iio.imread(out / "video.mp4", index=None)
    assert frames.shape[1:] == (120, 160, 3)
    assert len(frames) == 4 * 10 // 2 + 1  # frames at t = 0, 0.2, ..., 4.0 s
    for name in ("plane.png", "surge_sway.png", "thrust.png", "heading.png", "kf.png"):
        assert (out / name).stat().st_size > 1000
