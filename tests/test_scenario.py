"""Scenario files: built-ins load, user files parse, bad input is named."""

import pytest

from lfmujoco.scenario import ScenarioError, builtin_scenarios, load_scenario, parse_scenario

GOOD = """
name = "mine"
duration = 20.0
[trajectory]
waypoints = [[0, 0, 0], [5, 5, 0]]
segment_times = [10.0]
[leader]
kp = [10, 20, 5]
"""


def test_every_builtin_scenario_loads_with_its_variants():
    names = set(builtin_scenarios())
    assert {"methods", "nominal", "segment-sweep", "kf", "current"} <= names
    assert [v.label for v in load_scenario("methods").variants()] == ["method1", "method2", "method3"]
    sweep = load_scenario("segment-sweep").variants()
    assert [v.trajectory.segment_times[0] for v in sweep] == [20, 30, 50, 75, 100]
    assert [v.duration for v in sweep] == [110, 140, 200, 275, 350]


def test_user_toml_file(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(GOOD)
    sc = load_scenario(path)
    assert sc.name == "mine" and sc.trajectory.segment_times == (10.0,)
    assert sc.leader.kp == (10.0, 20.0, 5.0) and sc.follower.method == 1


def _raw(text=GOOD):
    import tomllib

    return tomllib.loads(text)


@pytest.mark.parametrize(
    "edit,key",
    [
        (lambda r: r.pop("leader"), "leader"),
        (lambda r: r["leader"].pop("kp"), "leader.kp"),
        (lambda r: r.update(bogus=1), "bogus"),
        (lambda r: r["leader"].update(kq=1), "leader.kq"),
        (lambda r: r["leader"].update(kp=[1, 2]), "leader.kp"),
        (lambda r: r["leader"].update(kp="ten"), "leader.kp"),
        (lambda r: r.update(duration="long"), "duration"),
        (lambda r: r.update(seed=1.5), "seed"),
        (lambda r: r["trajectory"].update(segment_times=[0.0]), "trajectory.segment_times[0]"),
        (lambda r: r["trajectory"].update(segment_times=[-5.0]), "trajectory.segment_times[0]"),
        (lambda r: r["trajectory"].update(waypoints=[[0, 0, 0]]), "trajectory.waypoints"),
        (lambda r: r["trajectory"].update(waypoints=[[0, 0], [1, 1]]), "trajectory.waypoints[0]"),
        (lambda r: r["trajectory"].update(segment_times=[1.0, 2.0]), "trajectory.segment_times"),
        (lambda r: r.update(follower={"method": 4}), "follower.method"),
        (lambda r: r.update(follower={"output": "torque"}), "follower.output"),
        (lambda r: r.update(timestep=0.02), "timestep"),
        (lambda r: r.update(control_period=0.015), "control_period"),
        (lambda r: r.update(estimation={"process_psd": -0.1}), "estimation.process_psd[0]"),
        (lambda r: r.update(estimation={"measurement_cov": [1.0, -1.0, 1.0]}), "estimation.measurement_cov[1]"),
        (lambda r: r.update(current=[float("nan"), 0.0, 0.0]), "current[0]"),
        (lambda r: r.update(current=[float("inf"), 0.0, 0.0]), "current[0]"),
        (lambda r: r.update(payload={"cable_length": 0.0}), "payload.cable_length"),
    ],
)
def test_bad_input_is_rejected_naming_the_key(edit, key):
    raw = _raw()
    edit(raw)
    with pytest.raises(ScenarioError) as info:
        parse_scenario(raw)
    assert key in str(info.value)


def test_unknown_scenario_lists_the_valid_ones():
    with pytest.raises(ScenarioError, match="nominal"):
        load_scenario("no-such-scenario")


def test_not_toml_is_reported(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("name = \n")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(path)


def test_variants_override_only_what_they_name():
    base = load_scenario("methods")
    m2 = base.variants()[1]
    assert m2.follower.method == 2 and m2.follower.kd == (5.0, 5.0, 5.0)
    assert m2.leader == base.leader and m2.formation.k == (0.5, 0.5, 0.5)
