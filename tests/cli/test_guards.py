"""What the commands refuse before a long wait: an unreachable Dask scheduler, a team too
large for the budget guard (issue 25, defects 1 and 2)."""

import time

import pytest

from lfmujoco import sweep
from lfmujoco.cli import Budget, team_size_problem
from lfmujoco.run import main as run_main
from lfmujoco.scenario import load_scenario


def _vee(followers):
    return load_scenario("nominal", {"formation.shape": "vee", "formation.count": followers})


@pytest.mark.slow
def test_an_unreachable_scheduler_is_one_line_and_exit_2_after_the_timeout_asked(tmp_path, capsys):
    t0 = time.perf_counter()
    code = sweep.main(["--scenario", "nominal", "--grid", "seed=1,2", "--set", "duration=1", "--quiet",
                       "--address", "tcp://127.0.0.1:9", "--connect-timeout", "1", "--out", str(tmp_path)])
    waited = time.perf_counter() - t0
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert err == [err[-1]] and "Traceback" not in err[-1]  # one line, no traceback
    assert "--address tcp://127.0.0.1:9: no Dask scheduler answered within 1 s" in err[-1]
    assert "dask scheduler" in err[-1] and "--connect-timeout" in err[-1]
    assert waited < 20  # the 1 s asked for, plus start-up; not the 30 s default
    assert not (tmp_path / "cells.md").exists()  # nothing summarised: nothing ran


def test_the_team_size_guard_is_at_its_limit_exactly():
    limit = Budget.MAX_HULLS
    assert team_size_problem([_vee(limit - 1)]) is None  # the leader and limit - 1 followers: at the limit
    msg = team_size_problem([_vee(limit)])  # one hull beyond
    assert msg.startswith(f"formation.count makes a team of {limit + 1} hulls, beyond the budget guard's {limit}")


def test_a_listed_team_beyond_the_guard_names_formation_followers():
    followers = [{"name": f"f{i}", "offset": [-5.0 * (i + 1), 0.0, 0.0]} for i in range(Budget.MAX_HULLS)]
    sc = load_scenario("nominal", {"formation.followers": followers})
    assert team_size_problem([sc]).startswith("formation.followers makes a team of")


def test_a_team_of_500_is_refused_at_once_naming_the_key_and_allow_long_goes_ahead(tmp_path, capsys):
    t0 = time.perf_counter()
    args = ["--scenario", "nominal", "--set", 'formation.shape="vee"', "--set", "formation.count=500",
            "--no-video", "--no-figures", "--quiet", "--out", str(tmp_path / "big")]
    assert run_main(args) == 2
    assert time.perf_counter() - t0 < 10  # before the team's geometry is built (15 s for 500 hulls)
    err = capsys.readouterr().err
    assert "formation.count makes a team of 501 hulls, beyond the budget guard's 64" in err
    assert "--allow-long" in err and " min " in err  # the estimate, in minutes
    assert not (tmp_path / "big").exists()
    # --allow-long lets it past the guard, saying how long it will take (here to the next
    # check, an --out that is a file; a team of 80 keeps the geometry quick, and flies without the
    # payload, which 80 hulls in a vee would hang through the seabed, a refusal of its own)
    (tmp_path / "a-file").write_text("")
    args = ["--scenario", "nominal", "--set", 'formation.shape="vee"', "--set", "formation.count=80",
            "--set", "payload.enabled=false",
            "--duration", "2000", "--no-video", "--quiet", "--allow-long", "--out", str(tmp_path / "a-file")]
    assert run_main(args) == 2
    err = capsys.readouterr().err
    assert "lfmujoco: estimated" in err and "of up to 81 hulls" in err and "budget guard's" not in err


@pytest.mark.parametrize("followers, seconds", [(1, 2 * 20000 * 70e-6), (95, 96 * 20000 * 70e-6 * 2 ** 0.4)])
def test_the_estimate_is_the_measured_cost_per_hull_and_step(followers, seconds):
    from lfmujoco.cli import estimated_seconds

    assert estimated_seconds(_vee(followers)) == pytest.approx(seconds, rel=1e-12)
