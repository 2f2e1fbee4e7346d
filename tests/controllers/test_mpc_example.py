"""The example MPC plug-in (examples/mpc_follower.py) flies the follower from its TOML file
through the controller protocol, on a short mission, within the thrusters' box."""

import warnings
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("osqp")

from lfmujoco.loop import simulate  # noqa: E402
from lfmujoco.scenario import load_scenario  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_the_mpc_keeps_station_within_the_thrust_box(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES))
    sc = load_scenario(EXAMPLES / "mpc_follower.toml", {"duration": 20.0, "estimation.enabled": False})
    r = simulate(sc, progress=False)
    f = r.hulls["follower"]
    limit = sc.thrust_limit
    # it asks only for what the thrusters can give: nothing is cut by the allocator
    assert np.abs(f.forces_requested).max() <= limit * (1 + 1e-6)
    assert not f.saturated.any()
    # and it holds its station behind the leader
    assert r.metrics["followers"][0]["rmse_m"]["x"] < 0.5
    assert r.status == "completed"


def test_its_bad_parameters_are_refused_naming_the_key(monkeypatch):
    from lfmujoco.scenario import ScenarioError

    monkeypatch.syspath_prepend(str(EXAMPLES))
    with pytest.raises(ScenarioError, match=r"follower\.horizon"):
        load_scenario(EXAMPLES / "mpc_follower.toml", {"follower.horizon": 0})


def test_it_uses_osqp_s_current_settings_without_a_deprecation_warning(monkeypatch):
    # osqp 1.0 renamed warm_start to warm_starting and warns on the old name: any warning of
    # osqp's that a version deprecates is an error here, so the old name cannot come back.
    monkeypatch.syspath_prepend(str(EXAMPLES))
    sc = load_scenario(EXAMPLES / "mpc_follower.toml", {"duration": 0.5, "estimation.enabled": False})
    with warnings.catch_warnings():
        for kind in (DeprecationWarning, PendingDeprecationWarning, FutureWarning):
            warnings.filterwarnings("error", category=kind, module="osqp")
        r = simulate(sc, progress=False)  # its first step sets every follower's problem up
    assert r.status == "completed" and len(r.t) > 1
