"""Section 7.2: disturbance, noise, sea current, pose-only sensing and the leader's KF;
seeds, batches and the metrics file of a noisy run."""

import json
import math

import numpy as np
import pytest

from conftest import run_scenario, strip_wall
from lfmujoco.loop import run_seeds, simulate, simulate_batch
from lfmujoco.metrics import to_json
from lfmujoco.run import main
from lfmujoco.scenario import ScenarioError, load_scenario, parse_scenario, read_scenario_file
from lfmujoco.scene import scene_for
from lfmujoco.sim import Simulation


def _same_json(a: dict, b: dict) -> bool:
    return to_json(strip_wall(a), sort_keys=True) == to_json(strip_wall(b), sort_keys=True)


@pytest.mark.slow
def test_kf_estimate_beats_the_raw_measurement():
    result, m = run_scenario("kf")
    est = m["leader"]["estimate"]
    assert est["position_rmse_m"]["x"] < est["measurement_rmse_m"]["x"]
    assert est["position_rmse_m"]["x"] < 0.6 * est["measurement_rmse_m"]["x"]
    # The measurement error is the Table 8 noise, 1 m std, recomputed from the log.
    z, truth = result.leader_measurement, result.hulls["leader"].eta
    raw = np.sqrt(np.mean((z[:, 0] - truth[:, 0]) ** 2))
    assert est["measurement_rmse_m"]["x"] == pytest.approx(raw, rel=1e-9)
    assert raw == pytest.approx(1.0, abs=0.1)  # 500 samples of N(0, 1): within 3 standard errors
    # The pulse really moved the leader, and the filter followed its surge speed.
    u = result.hulls["leader"].nu[:, 0]
    assert u.max() > 0.2
    assert est["velocity_rmse_mps"]["u"] < 0.5 * u.max()


@pytest.mark.slow
def test_kf_run_without_a_reference_leaves_requirement_2_unjudged():
    # The open-loop pulse tracks no reference, and there are no followers: nothing to judge.
    _, m = run_scenario("kf")
    assert m["followers"] == [] and m["team"] == {"hulls": ["leader"], "follows": {}}
    assert m["requirements"] == {"follower_rmse": None, "leader_rmse": None, "thrust": True,
                                 "station_keeping": None}


@pytest.mark.slow
def test_single_run_writes_the_metrics_schema(tmp_path):
    out = tmp_path / "current"
    assert main(["--scenario", "current", "--no-video", "--no-figures", "--seed", "7", "--quiet", "--out", str(out)]) == 0
    text = (out / "metrics.json").read_text()

    def no_bare_constants(name):
        raise AssertionError(f"metrics.json holds a bare {name}: not strict JSON")

    m = json.loads(text, parse_constant=no_bare_constants)
    for key in ("scenario", "variant", "seed", "status", "complete", "partial", "diverged", "duration_s",
                "simulated_s", "control_period_s", "timestep_s", "payload_enabled", "team", "leader", "followers",
                "formation", "requirements", "requirement_limits", "payload", "wall_time_s", "realtime_factor"):
        assert key in m, key
    assert m["scenario"] == "current" and m["seed"] == 7
    assert (m["status"], m["complete"], m["partial"], m["diverged"]) == ("completed", True, False, None)
    assert m["simulated_s"] == pytest.approx(m["duration_s"]) == pytest.approx(200.0)
    assert m["team"] == {"hulls": ["leader", "follower"], "follows": {"follower": "leader"}}
    assert set(m["leader"]["rmse_m"]) == {"x", "y"} and len(m["leader"]["peak_thrust_N"]) == 5
    assert set(m["leader"]["peak_wrench"]) == {"surge_N", "sway_N", "yaw_Nm"}
    assert set(m["leader"]["estimate"]) >= {"position_rmse_m", "velocity_rmse_mps", "measurement_rmse_m", "sensors"}
    f = m["followers"][0]
    assert f["name"] == "follower" and f["follows"] == "leader" and set(f["velocity_rmse_mps"]) == {"u", "v"}
    assert len(f["peak_thrust_N"]) == 5 and set(f["peak_wrench"]) == {"surge_N", "sway_N", "yaw_Nm"}
    assert set(f["station_keeping"]) == {"max_error_m", "max_heading_error_deg", "kept"}
    assert set(m["requirements"]) == {"follower_rmse", "leader_rmse", "thrust", "station_keeping"}
    assert set(m["requirement_limits"]) == {"follower_rmse_m", "leader_rmse_m", "thrust_N", "station_error_m",
                                            "heading_error_deg"}
    # The file is the run's metrics: the same seed run here gives the same numbers.
    _, again = run_scenario("current", seed=7)
    assert json.loads(to_json(strip_wall(again))) == strip_wall(m)


@pytest.mark.slow
def test_same_seed_is_bit_identical_and_another_seed_differs():
    a, ma = run_scenario("current", seed=3)
    b = simulate(load_scenario("current").replace(seed=3), progress=False)
    assert _same_json(ma, b.metrics)
    assert a.records.tobytes() == b.records.tobytes()
    c, mc = run_scenario("current", seed=4)
    assert mc["leader"]["rmse_m"] != ma["leader"]["rmse_m"]
    assert not np.array_equal(c.leader_measurement, a.leader_measurement)


@pytest.mark.slow
def test_a_run_alone_equals_the_same_run_inside_a_batch():
    alone, _ = run_scenario("current", seed=3)
    base = load_scenario("current")
    batch = simulate_batch([base.replace(seed=s) for s in (5, 3, 4)], progress=False)
    assert batch[1].records.tobytes() == alone.records.tobytes()
    assert _same_json(batch[1].metrics, alone.metrics)
    # simulate() of a list groups the runs into one batch, run_seeds too: the same bits.
    assert simulate([base.replace(seed=3)], progress=False)[0].records.tobytes() == alone.records.tobytes()
    assert run_seeds(base, [4, 3], progress=False)[1].records.tobytes() == alone.records.tobytes()
    # The default noise stream of a run is numpy's SeedSequence(seed).
    given = simulate(base.replace(seed=3), progress=False, seeds=[np.random.SeedSequence(3)])
    assert given.records.tobytes() == alone.records.tobytes()
    other = simulate(base.replace(seed=3), progress=False, seeds=[np.random.SeedSequence(4)])
    assert other.records.tobytes() != alone.records.tobytes()


@pytest.mark.slow
def test_requirements_hold_for_at_least_95_percent_of_20_seeds():
    results = run_seeds(load_scenario("current"), range(20), progress=False, log=None)
    assert [r.scenario.seed for r in results] == list(range(20))
    assert all(r.status == "completed" for r in results)
    met = [all(v is True for v in r.metrics["requirements"].values()) for r in results]
    assert np.mean(met) >= 0.95, [r.metrics["requirements"] for r in results]
    stable = [r.metrics["payload"]["stable"] for r in results]
    assert np.mean(stable) >= 0.95, [r.metrics["payload"]["reasons"] for r in results]


@pytest.mark.slow
def test_zero_current_in_the_file_has_no_effect():
    # Nominal with noise: the current scenario with no current key at all...
    raw, _ = read_scenario_file("current")
    raw.pop("current")
    no_key = simulate(parse_scenario(raw), progress=False)
    assert no_key.scenario.current == (0.0, 0.0, 0.0)  # the default
    # ...is the same run as one whose file sets it to zero...
    zero, mz = run_scenario("current", current=[0.0, 0.0, 0.0])
    assert _same_json(no_key.metrics, mz)
    assert no_key.records.tobytes() == zero.records.tobytes()
    # ...while the 0.2 m/s current does change it.
    _, with_current = run_scenario("current")
    assert with_current["leader"]["rmse_m"]["x"] > mz["leader"]["rmse_m"]["x"] + 0.3


def test_current_acts_on_every_body():
    # No thrust at all: each body drifts until its velocity relative to the water is
    # zero, i.e. towards the current's -0.2 m/s, through the one opt.wind vector. The
    # same scene in a still sea, in the same batch, does not move sideways.
    sc = load_scenario("current")
    with Simulation(scene_for(sc), 2, current=[sc.current, (0.0, 0.0, 0.0)]) as sim:
        sim.reset()
        sim.step(6000)  # 60 s
        for body in ("leader", "follower", "payload"):
            v = sim.qvel(body)[:, :3]  # world frame
            assert -0.2 < v[0, 0] < -0.18, (body, v[0])
            assert abs(v[1, 0]) < 1e-3, (body, v[1])
            assert np.all(np.abs(v[:, 1]) < 1e-6)
    assert sc.current == (-0.2, 0.0, 0.0)


@pytest.mark.slow
def test_moving_average_remedy_reduces_heading_and_thrust_oscillation():
    _, plain = run_scenario("current", saturation="clip")
    _, smooth = run_scenario("current", **{"saturation": "clip", "estimation.moving_average": 10})
    assert smooth["leader"]["heading_error_rms_deg"] < plain["leader"]["heading_error_rms_deg"]
    assert smooth["leader"]["thrust_rate_rms"]["sway_N_per_s"] < plain["leader"]["thrust_rate_rms"]["sway_N_per_s"]


@pytest.mark.slow
def test_the_paper_s_clip_saturation_breaks_station_keeping_and_the_payload_in_current():
    # The reason the current scenario uses the priority allocator (its file says why):
    # with the clip a saturated sway thruster adds an unasked yaw moment.
    _, clip = run_scenario("current", saturation="clip")
    assert clip["requirements"]["station_keeping"] is False
    assert not clip["payload"]["stable"] and "tilt" in clip["payload"]["reasons"]
    _, priority = run_scenario("current")
    assert load_scenario("current").saturation == "priority"
    assert priority["requirements"]["station_keeping"] is True and priority["payload"]["stable"]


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
    assert not (tmp_path / "x").exists()


def test_a_sensor_set_that_loses_observability_stops_the_run():
    from lfmujoco.controllers.estimation import NotObservableError

    sc = load_scenario("kf").replace(
        **{"estimation.sensors": ["u", "v", "r"], "estimation.measurement_cov": 1.0,
           "estimation.measurement_std": 0.1}
    )
    with pytest.raises(NotObservableError, match="unobservable") as info:
        simulate(sc, progress=False)
    assert isinstance(info.value, ValueError) and "'x', 'y', 'psi'" in str(info.value)


@pytest.mark.slow
def test_velocity_sensors_added_to_the_pose_are_used():
    result, m = run_scenario(
        "kf", **{"estimation.sensors": ["x", "y", "psi", "u"], "estimation.measurement_std": [1.0, 1.0, 0.0, 0.05],
                 "estimation.measurement_cov": [1.0, 1.0, 1.0, 0.0025]},
    )
    _, pose_only = run_scenario("kf")
    assert result.leader_measurement.shape[1] == 4 and result.leader_sensors == ("x", "y", "psi", "u")
    assert m["leader"]["estimate"]["velocity_rmse_mps"]["u"] < pose_only["leader"]["estimate"]["velocity_rmse_mps"]["u"]
    # The u sensor's noise is the 0.05 m/s asked for.
    u_err = result.leader_measurement[:, 3] - result.hulls["leader"].nu[:, 0]
    assert np.std(u_err) == pytest.approx(0.05, rel=0.15)


@pytest.mark.parametrize(
    "changes,key",
    [
        ({"estimation.sensors": ["x", "q"]}, "estimation.sensors.1"),
        ({"estimation.sensors": ["x", "x"]}, "estimation.sensors"),
        ({"estimation.sensors": []}, "estimation.sensors"),
        ({"estimation.measurement_std": [1.0, 1.0]}, "estimation.measurement_std"),
        ({"estimation.measurement_cov": [1.0, 1.0, 1.0, 1.0]}, "estimation.measurement_cov"),
        ({"estimation.moving_average": -1}, "estimation.moving_average"),
    ],
)
def test_bad_sensor_settings_are_named(changes, key):
    with pytest.raises(ScenarioError) as info:
        load_scenario("kf").replace(**changes)
    assert key in str(info.value)


def test_to_json_is_strict():
    text = to_json({"a": math.nan, "b": [math.inf, 1.0], "c": np.float64(2.5), "d": np.bool_(True)})
    assert json.loads(text) == {"a": None, "b": [None, 1.0], "c": 2.5, "d": True}
