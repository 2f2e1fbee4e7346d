"""Section 7.2: disturbance, noise, sea current, pose-only sensing and the leader's KF."""

import json

import numpy as np
import pytest

from conftest import run_scenario
from lfmujoco.run import main, run_many
from lfmujoco.scenario import load_scenario

WALL = ("wall_time_s", "realtime_factor")


def _strip(m):
    return {k: v for k, v in m.items() if k not in WALL}


def test_kf_estimate_beats_the_raw_measurement():
    result, m = run_scenario("kf")
    est = m["leader"]["estimate"]
    assert est["position_rmse_m"]["x"] < est["measurement_rmse_m"]["x"]
    assert est["position_rmse_m"]["x"] < 0.6 * est["measurement_rmse_m"]["x"]
    # The pulse really moved the leader, and the filter followed its surge speed.
    u = result.hulls["leader"].nu[:, 0]
    assert u.max() > 0.2
    assert est["velocity_rmse_mps"]["u"] < 0.5 * u.max()


def test_single_run_writes_the_metrics_schema(tmp_path):
    out = tmp_path / "current"
    assert main(["--scenario", "current", "--no-video", "--no-figures", "--seed", "7", "--quiet", "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    for key in ("scenario", "seed", "duration_s", "control_period_s", "timestep_s", "leader", "followers",
                "requirements", "wall_time_s", "realtime_factor"):
        assert key in m
    assert m["scenario"] == "current" and m["seed"] == 7
    assert set(m["leader"]["rmse_m"]) == {"x", "y"} and len(m["leader"]["peak_thrust_N"]) == 5
    assert set(m["leader"]["peak_wrench"]) == {"surge_N", "sway_N", "yaw_Nm"}
    f = m["followers"][0]
    assert f["name"] == "follower" and set(f["velocity_rmse_mps"]) == {"u", "v"}
    assert len(f["peak_thrust_N"]) == 5 and set(f["peak_wrench"]) == {"surge_N", "sway_N", "yaw_Nm"}
    assert set(m["requirements"]) == {"follower_rmse_le_3m", "leader_rmse_le_5m", "thrust_le_300N"}


def test_same_seed_is_bit_identical_and_another_seed_differs():
    _, a = run_scenario("current", seed=3)
    from lfmujoco.loop import simulate
    from lfmujoco.metrics import compute_metrics

    b = compute_metrics(simulate(load_scenario("current").replace(seed=3), progress=False))
    assert json.dumps(_strip(a), sort_keys=True) == json.dumps(_strip(b), sort_keys=True)
    _, c = run_scenario("current", seed=4)
    assert c["leader"]["rmse_m"] != a["leader"]["rmse_m"]


def test_requirements_hold_for_at_least_95_percent_of_20_seeds():
    base = load_scenario("current")
    runs = [(f"seed {s}", base.replace(seed=s), None) for s in range(20)]
    metrics = run_many(runs, jobs=2, progress=False)
    met = [all(m["requirements"].values()) for m in metrics]
    assert np.mean(met) >= 0.95, [m["requirements"] for m in metrics]


def test_zero_current_in_the_file_has_no_effect():
    # Nominal with noise: the current scenario with no current key at all...
    base = load_scenario("current")
    raw = dict(base._raw)
    raw.pop("current")
    from lfmujoco.loop import simulate
    from lfmujoco.metrics import compute_metrics
    from lfmujoco.scenario import parse_scenario

    no_key = compute_metrics(simulate(parse_scenario(raw), progress=False))
    # ...is the same run as one whose file sets it to zero...
    _, zero = run_scenario("current", current=[0.0, 0.0, 0.0])
    assert json.dumps(_strip(no_key), sort_keys=True) == json.dumps(_strip(zero), sort_keys=True)
    # ...while the 0.2 m/s current does change it.
    _, with_current = run_scenario("current")
    assert with_current["leader"]["rmse_m"]["x"] > zero["leader"]["rmse_m"]["x"] + 0.3


def test_current_acts_on_every_body():
    # No thrust at all would leave the hulls to drift; here we check the payload
    # and hulls all see the relative velocity through the one opt.wind vector.
    from lfmujoco.loop import build_for
    from lfmujoco.sim import Simulation

    sc = load_scenario("current")
    with Simulation(build_for(sc), current=sc.current) as sim:
        sim.reset({"leader": (2.12, 0, 0), "follower": (-2.12, 0, 0)})
        sim.step(6000)
        for body in ("leader", "follower", "payload"):
            v = sim.qvel(body)[:3]
            assert v[0] < -0.15, (body, v)


def test_moving_average_remedy_reduces_heading_and_thrust_oscillation():
    _, plain = run_scenario("current", **{"saturation": "clip"})
    _, smooth = run_scenario("current", **{"saturation": "clip", "estimation.moving_average": 10})
    assert smooth["leader"]["heading_error_rms_deg"] < plain["leader"]["heading_error_rms_deg"]
    assert smooth["leader"]["thrust_rate_rms"]["sway_N_per_s"] < plain["leader"]["thrust_rate_rms"]["sway_N_per_s"]


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["--scenario", "current", "--seeds", "0"], "--seeds"),
        (["--scenario", "nominal", "--moving-average", "5"], "--moving-average"),
    ],
)
def test_bad_cli_input_is_rejected_naming_it(argv, needle, capsys, tmp_path):
    with pytest.raises(SystemExit) as info:
        main(argv + ["--out", str(tmp_path / "x"), "--no-video"])
    assert info.value.code == 2
    assert needle in capsys.readouterr().err


def test_a_sensor_set_that_loses_observability_stops_the_run():
    from lfmujoco.controllers.estimation import NotObservableError
    from lfmujoco.loop import simulate

    sc = load_scenario("kf").replace(
        **{"estimation.sensors": ["u", "v", "r"], "estimation.measurement_cov": 1.0,
           "estimation.measurement_std": 0.1}
    )
    with pytest.raises(NotObservableError, match="unobservable"):
        simulate(sc, progress=False)


def test_velocity_sensors_added_to_the_pose_are_used():
    result, m = run_scenario(
        "kf", **{"estimation.sensors": ["x", "y", "psi", "u"], "estimation.measurement_std": [1.0, 1.0, 0.0, 0.05],
                 "estimation.measurement_cov": [1.0, 1.0, 1.0, 0.0025]},
    )
    _, pose_only = run_scenario("kf")
    assert result.leader_measurement.shape[1] == 4
    assert m["leader"]["estimate"]["velocity_rmse_mps"]["u"] < pose_only["leader"]["estimate"]["velocity_rmse_mps"]["u"]


@pytest.mark.parametrize(
    "changes,key",
    [
        ({"estimation.sensors": ["x", "q"]}, "estimation.sensors[1]"),
        ({"estimation.sensors": ["x", "x"]}, "estimation.sensors"),
        ({"estimation.measurement_std": [1.0, 1.0]}, "estimation.measurement_std"),
    ],
)
def test_bad_sensor_settings_are_named(changes, key):
    from lfmujoco.scenario import ScenarioError

    with pytest.raises(ScenarioError, match=key.replace("[", r"\[").replace("]", r"\]")):
        load_scenario("kf").replace(**changes)
