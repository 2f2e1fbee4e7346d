"""Scenario files: built-ins load, user files parse, defaults are the documented ones,
overrides go in before validation, bad input is named by its dotted key, and the
schema and reference describe every key."""

import tomllib

import pytest

from lfmujoco.scenario import (
    Scenario,
    ScenarioError,
    builtin_scenarios,
    load_scenario,
    parse_scenario,
    read_scenario_file,
    scenario_json_schema,
    scenario_reference_markdown,
)
from lfmujoco.team import TeamError, team_geometry

GOOD = """
name = "mine"
duration = 20.0
[trajectory]
waypoints = [[0, 0, 0], [5, 5, 0]]
segment_times = [10.0]
[leader]
kp = [10, 20, 5]
"""
PAPER = ("nominal", "methods", "segment-sweep", "kf", "current")
TEAMS = ("team3", "abreast", "chain3")


def test_every_builtin_scenario_loads_with_its_variants():
    names = set(builtin_scenarios())
    assert set(PAPER) | set(TEAMS) <= names
    for name in names:
        sc = load_scenario(name)
        assert sc.name == name and sc.description
        team_geometry(sc)  # every built-in team can be flown
    assert [v.label for v in load_scenario("methods").variants()] == ["method1", "method2", "method3"]
    sweep = load_scenario("segment-sweep").variants()
    assert [v.trajectory.segment_times[0] for v in sweep] == [20, 30, 50, 75, 100]
    assert [v.duration for v in sweep] == [110, 140, 200, 275, 350]
    # A scenario without [[variant]] is its own single run.
    nominal = load_scenario("nominal")
    assert nominal.variants() == [nominal]


def test_the_paper_scenarios_set_the_paper_s_saturation_and_hydrodynamics():
    for name in ("nominal", "methods", "segment-sweep"):
        assert load_scenario(name).saturation == "clip", name  # the paper's per-thruster clip
    assert load_scenario("current").saturation == "priority"  # the file says why
    for name in ("nominal", "methods", "segment-sweep", "current"):
        assert load_scenario(name).hydro.coriolis == "paper", name  # eq. (11), assumption 3
    for name in TEAMS:
        sc = load_scenario(name)
        assert (sc.saturation, sc.hydro.coriolis) == ("priority", "full"), name  # the defaults


def test_user_toml_file_gets_the_documented_defaults(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(GOOD)
    sc = load_scenario(path)
    assert sc.name == "mine" and sc.trajectory.segment_times == (10.0,)
    assert sc.leader.kp == (10.0, 20.0, 5.0) and sc.leader.ki == (0.0, 0.0, 0.0)
    assert sc.follower.method == 1 and sc.follower.output == "acceleration"
    assert sc.leader.anti_windup is True and sc.follower.anti_windup is True
    assert (sc.control_period, sc.timestep, sc.seed, sc.thrust_limit, sc.settle_time) == (0.1, 0.01, 0, 300.0, 30.0)
    assert (sc.initial, sc.hull_contacts, sc.saturation) == ("auto", "auto", "priority")
    assert sc.hydro.coriolis == "full" and sc.current == (0.0, 0.0, 0.0)
    r = sc.requirements
    assert (r.follower_rmse_m, r.leader_rmse_m, r.station_error_m, r.heading_error_deg) == (3.0, 5.0, 1.0, 10.0)
    p = sc.payload
    assert p.enabled and p.swing_angle_deg == 45.0 and p.cable_length is None and p.padeye_spread == 0.0
    assert sc.formation.k == (1.0, 1.0, 1.0) and sc.formation.offset is None
    assert not sc.estimation.enabled and sc.pulse is None
    assert (sc.substeps, sc.n_steps) == (10, 200)
    # The default team: one follower 4.24 m behind (Table 2), 3 m cables at 45 deg (Sec. 5).
    g = team_geometry(sc)
    assert g.names == ("leader", "follower")
    assert g.stations[1].tolist() == pytest.approx([-4.24, 0.0, 0.0])
    assert g.cable_lengths.tolist() == pytest.approx([2.998, 2.998], abs=1e-3)


def test_a_single_number_stands_for_every_axis():
    sc = parse_scenario(_raw() | {"formation": {"k": 0.5}, "follower": {"kp": 2.0}})
    assert sc.formation.k == (0.5, 0.5, 0.5) and sc.follower.kp == (2.0, 2.0, 2.0)


def test_scenarios_are_frozen():
    sc = load_scenario("nominal")
    with pytest.raises(ValueError):
        sc.duration = 5.0
    with pytest.raises(ValueError):
        sc.payload.enabled = False
    assert sc.duration == 200.0 and sc.payload.enabled


def _raw(text=GOOD):
    return tomllib.loads(text)


@pytest.mark.parametrize(
    "edit,key",
    [
        (lambda r: r.pop("leader"), "leader"),
        (lambda r: r["leader"].pop("kp"), "leader.kp"),
        (lambda r: r.update(bogus=1), "bogus"),
        (lambda r: r.update(followers=[{"offset": [-4.24, 0, 0]}]), "unknown key followers"),  # not top level
        (lambda r: r["leader"].update(kq=1), "leader.kq"),
        (lambda r: r["leader"].update(kp=[1, 2]), "leader.kp"),
        (lambda r: r["leader"].update(kp="ten"), "leader.kp"),
        (lambda r: r.update(duration="long"), "duration"),
        (lambda r: r.update(seed=1.5), "seed"),
        (lambda r: r["trajectory"].update(segment_times=[0.0]), "trajectory.segment_times.0"),
        (lambda r: r["trajectory"].update(segment_times=[-5.0]), "trajectory.segment_times.0"),
        (lambda r: r["trajectory"].update(waypoints=[[0, 0, 0]]), "trajectory.waypoints"),
        (lambda r: r["trajectory"].update(waypoints=[[0, 0], [1, 1]]), "trajectory.waypoints.0"),
        (lambda r: r["trajectory"].update(segment_times=[1.0, 2.0]), "trajectory.segment_times"),
        (lambda r: r["trajectory"].update(goal=[1.0, 1.0, 0.0]), "trajectory.goal"),
        (lambda r: r.update(follower={"method": 4}), "follower.method"),
        (lambda r: r.update(follower={"output": "torque"}), "follower.output"),
        (lambda r: r.update(timestep=0.02), "timestep"),
        (lambda r: r.update(control_period=0.015), "control_period"),
        (lambda r: r.update(duration=0.05), "duration"),
        (lambda r: r.update(estimation={"process_psd": -0.1}), "estimation.process_psd.0"),
        (lambda r: r.update(estimation={"measurement_cov": [1.0, -1.0, 1.0]}), "estimation.measurement_cov.1"),
        (lambda r: r.update(current=[float("nan"), 0.0, 0.0]), "current.0"),
        (lambda r: r.update(current=[float("inf"), 0.0, 0.0]), "current.0"),
        (lambda r: r.update(payload={"cable_length": 0.0}), "payload.cable_length"),
        (lambda r: r.update(payload={"cable_length": 3.0, "swing_angle_deg": 45.0}), "payload.swing_angle_deg"),
        (lambda r: r.update(payload={"swing_angle_deg": 90.0}), "payload.swing_angle_deg"),
        (lambda r: r.update(payload={"padeye_spread": 0.3}), "payload.padeye_spread"),
        (lambda r: r.update(payload={"cog_below_cob": 0.25}), "payload.cog_below_cob"),
        (lambda r: r.update(payload={"cable_lengths": [3.0, -1.0]}), "payload.cable_lengths.1"),
        (lambda r: r.update(payload={"net_buoyancy_fraction": -1.0}), "payload.net_buoyancy_fraction"),
        (lambda r: r.update(formation={"k": [-1.0, 1.0, 1.0]}), "formation.k.0"),
        (lambda r: r.update(formation={"offset": [-4.24, 0, 0], "shape": "vee"}), "formation.shape"),
        (lambda r: r.update(formation={"count": 2}), "formation.count"),
        (lambda r: r.update(formation={"spacing": 5.0}), "formation.spacing"),
        (lambda r: r.update(formation={"shape": "circle"}), "formation.shape"),
        (lambda r: r.update(formation={"followers": [{"name": "a"}]}), "formation.followers.0.offset"),
        (lambda r: r.update(formation={"followers": [{"name": "1a", "offset": [-4, 0, 0]}]}),
         "formation.followers.0.name"),
        (lambda r: r.update(hydro={"coriolis": "half"}), "hydro.coriolis"),
        (lambda r: r.update(requirements={"station_error_m": 0.0}), "requirements.station_error_m"),
        (lambda r: r.update(requirements={"heading_deg": 5.0}), "requirements.heading_deg"),
        (lambda r: r.update(initial="nowhere"), "initial"),
        (lambda r: r.update(saturation="soft"), "saturation"),
        (lambda r: r.update(pulse={"wrench": [1, 0, 0], "start": 5.0, "stop": 1.0}), "pulse.stop"),
        (lambda r: r.update(variant=[{"duration": 5.0}]), "variant.0.label"),
    ],
)
def test_bad_input_is_rejected_naming_the_key(edit, key):
    raw = _raw()
    edit(raw)
    with pytest.raises(ScenarioError) as info:
        parse_scenario(raw)
    assert key in str(info.value)
    assert isinstance(info.value, ValueError)


def test_an_error_says_what_is_allowed_and_what_was_given():
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_raw() | {"formation": {"k": [-1.0, 1.0, 1.0]}})
    assert str(info.value) == "formation.k.0: input should be greater than 0, got -1.0"
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_raw() | {"hydro": {"coriolis": "half"}})
    assert str(info.value) == "hydro.coriolis: input should be 'full' or 'paper', got 'half'"
    with pytest.raises(ScenarioError, match=r"allowed keys in this table: \['anti_windup', 'derivative'"):
        parse_scenario(_raw() | {"leader": {"kp": 1.0, "kq": 1.0}})


@pytest.mark.parametrize(
    "edit, key",
    [
        (lambda r: r.update(estimation={"measurement_cov": [1.0, -1.0, 1.0]}), "estimation.measurement_cov.1"),
        (lambda r: r.update(hull_contacts="sometimes"), "hull_contacts"),
    ],
)
def test_a_union_error_names_the_key_not_pydantic_s_branch(edit, key):
    # A value that may be a number or a list (or a bool or "auto") fails one branch of
    # the union; the message's first problem must be at the key the user wrote, not at
    # a pydantic branch tag such as "constrained-float" or "bool".
    raw = _raw()
    edit(raw)
    with pytest.raises(ScenarioError) as info:
        parse_scenario(raw)
    first = str(info.value).split(" (and ")[0]
    assert first.split(":")[0] == key, f"the error's key is {first.split(':')[0]!r}, not {key!r}: {info.value}"


@pytest.mark.parametrize(
    "changes, needle",
    [
        ({"formation.offset": [-1.0, 0.0, 0.0]}, r"'leader' and 'follower' would overlap: their stations are 1\.00 m"),
        ({"formation.followers": [{"name": "a", "offset": [-4.24, 0, 0], "follows": "b"},
                                  {"name": "b", "offset": [-4.24, 0, 0], "follows": "a"}]}, r"\['a', 'b'\].*cycle"),
        ({"formation.followers": [{"name": "a", "offset": [-4.24, 0, 0], "follows": "zed"}]}, "'zed', which is not"),
        ({"formation.followers": [{"name": "a", "offset": [-4.24, 0, 0], "follows": "a"}]}, "cannot follow itself"),
        ({"formation.followers": [{"name": "leader", "offset": [-4.24, 0, 0]}]}, "'leader' is taken"),
        ({"payload.cable_length": 2.0}, r"'leader' is 2\.12 m"),
        ({"payload.cable_lengths": [3.0, 2.9]}, r"'follower' cannot reach its padeye 2\.998 m away"),
        ({"payload.cable_lengths": [3.0]}, "one length per hull"),
    ],
)
def test_teams_that_cannot_be_flown_are_named(changes, needle):
    sc = load_scenario("nominal", changes)  # a valid file...
    with pytest.raises(TeamError, match=needle) as info:
        team_geometry(sc)  # ...whose team geometry is not
    assert isinstance(info.value, ValueError)


def test_unknown_scenario_lists_the_valid_ones():
    with pytest.raises(ScenarioError, match="nominal") as info:
        load_scenario("no-such-scenario")
    for name in TEAMS:
        assert name in str(info.value)


def test_not_toml_is_reported(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("name = \n")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(path)
    with pytest.raises(ScenarioError, match="not found"):
        load_scenario(tmp_path / "missing.toml")


def test_variants_override_only_what_they_name():
    base = load_scenario("methods")
    m2 = base.variants()[1]
    assert m2.follower.method == 2 and m2.follower.kd == (5.0, 5.0, 5.0)
    assert m2.leader == base.leader and m2.formation.k == (0.5, 0.5, 0.5)
    assert m2.label == "method2" and m2.variant == ()


def test_overrides_go_in_before_validation(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(GOOD.replace("duration = 20.0", "duration = -1.0"))
    with pytest.raises(ScenarioError, match="duration"):
        load_scenario(path)
    assert load_scenario(path, {"duration": 5.0}).duration == 5.0  # the override rescues the file
    # ...and they reach every variant.
    assert [v.payload.enabled for v in load_scenario("methods", {"payload.enabled": False}).variants()] == [False] * 3
    assert all(v.duration == 10.0 for v in load_scenario("segment-sweep", {"duration": 10.0}).variants())


def test_replace_revalidates():
    sc = load_scenario("nominal")
    assert sc.replace(**{"payload.enabled": False}).payload.enabled is False
    assert sc.payload.enabled is True  # a copy
    with pytest.raises(ScenarioError, match="duration"):
        sc.replace(duration=-1.0)
    with pytest.raises(ScenarioError, match="formation.k.0"):
        sc.replace(**{"formation.k": -1.0})


@pytest.mark.parametrize("how", ["load", "replace"])
def test_an_override_of_the_team_replaces_the_others(how):
    # nominal gives formation.offset; a shape or a list of followers replaces it.
    changes = {"formation.shape": "abreast"}
    sc = load_scenario("nominal", changes) if how == "load" else load_scenario("nominal").replace(**changes)
    assert sc.formation.offset is None and sc.formation.shape == "abreast"
    assert team_geometry(sc).stations[1].tolist() == pytest.approx([0.0, -4.24, 0.0])  # to starboard
    chain = [{"name": "mid", "offset": [-4.24, 0, 0]}, {"name": "rear", "offset": [-4.24, 0, 0], "follows": "mid"}]
    changes = {"formation.followers": chain}
    sc = load_scenario("team3", changes) if how == "load" else load_scenario("team3").replace(**changes)
    assert (sc.formation.shape, sc.formation.count) == (None, 1)  # count and spacing went with the shape
    g = team_geometry(sc)
    assert g.names == ("leader", "mid", "rear") and g.targets.tolist() == [-1, 0, 1]
    assert g.stations[2].tolist() == pytest.approx([-8.48, 0.0, 0.0])
    # And a cable length replaces the swing angle (not both, as in a file).
    sc = load_scenario("nominal").replace(**{"payload.swing_angle_deg": 50.0}).replace(**{"payload.cable_length": 3.5})
    assert sc.payload.cable_length == 3.5


def test_named_shapes_and_chains_place_the_stations():
    vee = team_geometry(load_scenario("team3"))
    # An equilateral triangle: the followers 4.24 m from the leader and from each other.
    assert vee.names == ("leader", "follower1", "follower2")
    for i, j in ((0, 1), (0, 2), (1, 2)):
        d = ((vee.stations[i, :2] - vee.stations[j, :2]) ** 2).sum() ** 0.5
        assert d == pytest.approx(4.24, abs=1e-9)
    chain = team_geometry(load_scenario("chain3"))
    assert chain.names == ("leader", "middle", "rear") and chain.targets.tolist() == [-1, 0, 1]
    abreast = team_geometry(load_scenario("abreast"))
    assert abreast.stations[1].tolist() == pytest.approx([0.0, -4.24, 0.0])


def test_no_raw_dict_is_kept_on_a_scenario():
    # The file's own table comes from read_scenario_file; a Scenario holds only its fields.
    raw, source = read_scenario_file("current")
    assert raw["name"] == "current" and "current" in source
    assert not hasattr(load_scenario("current"), "_raw")


# -- schema and reference ---------------------------------------------------------------
def _schema_tables():
    schema = scenario_json_schema()
    defs = schema["$defs"]
    out = {"": schema}
    for key, prop in schema["properties"].items():
        ref = prop.get("$ref") or next((p["$ref"] for p in prop.get("anyOf", []) if "$ref" in p), None)
        if ref:
            out[key] = defs[ref.rsplit("/", 1)[-1]]
    return schema, out


def test_the_json_schema_declares_every_key_and_forbids_others():
    schema, tables = _schema_tables()
    assert schema["$schema"].startswith("https://json-schema.org/")
    assert set(schema["properties"]) == set(Scenario.model_fields)
    assert set(schema["required"]) == {"name", "trajectory", "leader"}
    for name, table in tables.items():
        assert table.get("additionalProperties") is False, name
    assert tables["hydro"]["properties"]["coriolis"]["enum"] == ["full", "paper"]
    # Every built-in file uses only keys the schema declares.
    for name in builtin_scenarios():
        raw, _ = read_scenario_file(name)
        for key, value in raw.items():
            assert key in schema["properties"], (name, key)
            if isinstance(value, dict):
                assert set(value) <= set(tables[key]["properties"]), (name, key)


def test_the_reference_lists_every_key():
    text = scenario_reference_markdown()
    assert text.startswith("# Scenario reference")
    _, tables = _schema_tables()
    for section, table in tables.items():
        for key in table["properties"]:
            if section == "" and key in tables:
                continue
            dotted = f"{section}.{key}" if section else key
            assert f"| `{dotted}` |" in text, dotted
    for key in ("name", "offset", "follows"):
        assert f"| `formation.followers.{key}` |" in text


def test_the_committed_scenario_reference_is_the_schema_s():
    from pathlib import Path

    from lfmujoco.scenario import scenario_reference_markdown

    doc = Path(__file__).resolve().parents[2] / "docs" / "scenario-reference.md"
    assert doc.read_text() == scenario_reference_markdown(), \
        "docs/scenario-reference.md is stale: regenerate it with python -m lfmujoco.run --reference"
