"""Teams of any size and shape: geometry checked by hand, N = 2-4 carrying the payload,
lateral offsets, chains, and the negative controls of anti-windup and the allocator."""

import math

import numpy as np
import pytest

from conftest import run_scenario
from lfmujoco.loop import simulate
from lfmujoco.scenario import ScenarioError, load_scenario, parse_scenario
from lfmujoco.team import TeamError, shape_offsets, team_geometry

BASE = {"name": "t", "trajectory": {"goal": [0.0, 0.0, 0.0]}, "leader": {"kp": 1.0}}


def _geometry(formation=None, payload=None):
    raw = dict(BASE, formation=formation or {}, payload=payload or {})
    return team_geometry(parse_scenario(raw))


def test_the_paper_pair_hangs_the_payload_at_45_deg_on_3_m_cables():
    g = _geometry()  # Table 2: 4.24 m behind; Sec. 5: 3 m cables at 45 deg
    np.testing.assert_allclose(g.stations, [[0, 0, 0], [-4.24, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(g.payload_centre, [-2.12, 0.0], atol=1e-12)
    np.testing.assert_allclose(g.cable_lengths, 2.12 * math.sqrt(2), rtol=1e-12)  # 2.998 m
    assert g.drop == pytest.approx(2.12)
    np.testing.assert_allclose(np.degrees(g.design_angles), 45.0)


def test_named_shapes_by_hand():
    s = 5.0
    assert shape_offsets("column", 2, s) == [(-5.0, 0.0, 0.0), (-10.0, 0.0, 0.0)]
    assert shape_offsets("abreast", 3, s) == [(0.0, -5.0, 0.0), (0.0, 5.0, 0.0), (0.0, -10.0, 0.0)]
    vee = np.array(shape_offsets("vee", 2, s))
    # an equilateral triangle: every side 5 m
    pts = np.vstack([[0.0, 0.0], vee[:, :2]])
    sides = [np.linalg.norm(pts[i] - pts[j]) for i, j in ((0, 1), (0, 2), (1, 2))]
    np.testing.assert_allclose(sides, s)
    with pytest.raises(TeamError, match="shape"):
        shape_offsets("blob", 1, s)


def test_a_chain_composes_offsets_in_each_hull_s_frame():
    g = _geometry({"followers": [{"name": "a", "offset": [-4.0, 0.0, math.pi / 2]},
                                 {"name": "b", "offset": [-3.0, 0.0, 0.0], "follows": "a"}]})
    # a is 4 m behind the leader, turned -90 deg (psi_LF = +90 deg); b is 3 m behind a, in a's frame
    np.testing.assert_allclose(g.stations[1], [-4.0, 0.0, -math.pi / 2], atol=1e-12)
    np.testing.assert_allclose(g.stations[2], [-4.0, 3.0, -math.pi / 2], atol=1e-12)
    assert g.targets.tolist() == [-1, 0, 1]


@pytest.mark.parametrize(
    "formation, payload, needle",
    [
        ({"offset": [-1.0, 0.0, 0.0]}, {}, "'leader' and 'follower' would overlap"),
        ({"offset": [0.0, 0.5, 0.0]}, {}, "overlap"),
        ({"followers": [{"name": "a", "offset": [-5, 0, 0], "follows": "b"},
                        {"name": "b", "offset": [-5, 0, 0], "follows": "a"}]}, {}, "cycle"),
        ({"followers": [{"name": "a", "offset": [-5, 0, 0], "follows": "nobody"}]}, {}, "'nobody'"),
        ({"followers": [{"name": "a", "offset": [-5, 0, 0]}, {"name": "a", "offset": [5, 0, 0]}]}, {}, "unique"),
        ({}, {"cable_length": 2.0}, "cannot reach"),
        ({}, {"cable_lengths": [2.9, 3.0]}, "cable_lengths\\[0\\] = 2.9 m for 'leader' cannot reach"),
        ({}, {"cable_lengths": [3.0]}, "one length per hull"),
        ({}, {"swing_angle_deg": 5.0}, "clearance"),
    ],
)
def test_geometry_errors_name_the_hull_and_the_numbers(formation, payload, needle):
    with pytest.raises(TeamError, match=needle):
        _geometry(formation, payload)


def test_the_overlap_check_is_at_the_hull_boxes():
    # 1.44 m long hulls one behind the other: 1.45 m between centres is clear, 1.43 m is not
    _geometry({"offset": [-1.45, 0.0, 0.0]}, {"enabled": False})
    with pytest.raises(TeamError, match="overlap"):
        _geometry({"offset": [-1.43, 0.0, 0.0]}, {"enabled": False})
    # side by side they are 0.82 m wide
    _geometry({"offset": [0.0, 0.83, 0.0]}, {"enabled": False})
    with pytest.raises(TeamError, match="overlap"):
        _geometry({"offset": [0.0, 0.81, 0.0]}, {"enabled": False})


@pytest.mark.slow
@pytest.mark.parametrize("n", [2, 3, 4])
def test_teams_of_2_to_4_carry_the_payload(n):
    result, m = run_scenario("nominal", **{"formation.shape": "vee" if n > 2 else "column", "formation.count": n - 1,
                                           "formation.spacing": 4.5, "payload.padeye_spread": 0.15,
                                           "saturation": "priority", "duration": 120.0})
    assert len(m["followers"]) == n - 1 and m["team"]["hulls"] == list(result.geometry.names)
    assert all(m["requirements"].values()), m["requirements"]
    assert m["payload"]["stable"], m["payload"]["reasons"]
    for f in m["followers"]:
        assert f["station_keeping"]["max_error_m"] < 0.5
    # the team started in formation: no dash from the origin, so no request beyond the limit at start
    assert max(max(f["peak_requested_thrust_N"]) for f in m["followers"]) < 1000.0


@pytest.mark.slow
@pytest.mark.parametrize("offset", [[0.0, 3.0, 0.0], [-3.0, 3.0, 0.0], [-3.0, -4.0, 0.5]])
def test_lateral_offsets_keep_station_and_heading(offset):
    _, m = run_scenario("nominal", **{"formation.offset": offset, "duration": 120.0})
    f = m["followers"][0]
    assert f["station_keeping"]["kept"] is True
    assert f["station_keeping"]["max_heading_error_deg"] < 2.0
    assert m["payload"]["stable"], m["payload"]["reasons"]


@pytest.mark.slow
def test_a_chain_of_three_follows_the_hull_ahead():
    result, m = run_scenario("chain3", duration=120.0)
    assert [f["follows"] for f in m["followers"]] == ["leader", "middle"]
    assert all(m["requirements"].values()) and m["payload"]["stable"], (m["requirements"], m["payload"]["reasons"])
    # the rear hull's station is 4.24 m behind the middle one, in the middle one's frame
    mid, rear = result.hulls["middle"].eta[-1], result.desired_pose["rear"][-1]
    np.testing.assert_allclose(rear[:2], mid[:2] + 4.24 * np.array([-math.cos(mid[2]), -math.sin(mid[2])]),
                               atol=1e-9)


@pytest.mark.slow
def test_anti_windup_off_reproduces_the_divergent_second_follower():
    over = {"payload.enabled": False, "formation.shape": "column", "formation.count": 2}
    _, off = run_scenario("nominal", **over, **{"follower.anti_windup": False})
    _, on = run_scenario("nominal", **over)
    second_off, second_on = off["followers"][1], on["followers"][1]
    assert max(second_off["rmse_m"].values()) > 3.0  # requirement 1 fails, as before the fix
    assert second_off["station_keeping"]["max_error_m"] > 5.0 and off["requirements"]["station_keeping"] is False
    assert max(second_on["rmse_m"].values()) < 1.5 and on["requirements"]["station_keeping"] is True


@pytest.mark.slow
def test_the_clipping_allocator_loses_the_follower_s_heading_and_station_keeping_says_so():
    # abreast on a faster mission, with the paper's weak leader yaw gains and no noise
    over = {"trajectory.segment_times": [25.0, 25.0, 25.0], "estimation.enabled": False,
            "leader.kp": [20.0, 40.0, 5.0], "leader.kd": [30.0, 30.0, 1.0], "duration": 125.0}
    _, clip = run_scenario("abreast", saturation="clip", **over)
    _, priority = run_scenario("abreast", saturation="priority", **over)
    assert clip["followers"][0]["station_keeping"]["max_heading_error_deg"] > 10.0
    assert clip["requirements"]["station_keeping"] is False
    assert priority["followers"][0]["station_keeping"]["max_heading_error_deg"] < 2.0
    assert priority["requirements"]["station_keeping"] is True


@pytest.mark.slow
def test_every_follower_is_in_the_summary_and_the_metrics():
    from lfmujoco.run import summary_markdown

    result, m = run_scenario("team3", duration=40.0)
    text = summary_markdown([m], result.scenario)
    for name in ("follower1", "follower2"):
        assert name in text
        assert name in {f["name"] for f in m["followers"]}
    assert "start-up" in text and m["payload"]["startup"]["until_s"] == 30.0


def test_contacts_are_on_and_the_start_is_physical():
    result, m = run_scenario("team3", duration=5.0)
    assert result.scenario.hull_contacts == "auto"
    from lfmujoco.scene import scene_for

    scene = scene_for(result.scenario)
    assert scene.hull_contacts and scene.model.npair == 3  # every pair of three hulls
    # at t = 0 each hull is on its station, the payload below their centroid at rest
    np.testing.assert_allclose(result.hulls["follower1"].eta[0], result.desired_pose["follower1"][0], atol=1e-9)
    assert np.linalg.norm(result.payload.velocity[0]) < 1e-6
    assert m["payload"]["startup"]["max_tilt_deg"] < 10.0


def test_no_payload_can_rescue_a_file_only_valid_without_it(tmp_path):
    path = tmp_path / "origin.toml"
    path.write_text('name = "o"\ninitial = "origin"\n[trajectory]\ngoal = [0.0, 0.0, 0.0]\n[leader]\nkp = 1.0\n')
    with pytest.raises(TeamError, match="origin"):
        team_geometry(load_scenario(path)) and __import__("lfmujoco.team").team.resolved_initial(load_scenario(path))
    sc = load_scenario(path, {"payload.enabled": False})
    from lfmujoco.team import resolved_initial

    assert resolved_initial(sc) == "origin"


@pytest.mark.slow
def test_runs_of_other_formations_in_one_batch_are_the_runs_alone():
    # one structure, three formations: each run hangs its own payload under its own team
    base = load_scenario("current", {"duration": 20.0})
    offsets = ([-4.24, 0.0, 0.0], [0.0, 4.24, 0.0], [3.0, -3.0, 0.0])
    runs = [base.replace(**{"formation.offset": o}) for o in offsets]
    together = simulate(runs, progress=False, log=None)
    for sc, res in zip(runs, together):
        alone = simulate(sc, progress=False, log=None)
        assert res.status == alone.status == "completed"
        assert res.metrics["followers"][0]["rmse_m"] == alone.metrics["followers"][0]["rmse_m"]
        assert res.metrics["payload"]["max_tilt_deg"] == alone.metrics["payload"]["max_tilt_deg"]


@pytest.mark.parametrize("name", ["payload", "est", "ref", "meas", "t"])
def test_names_the_model_or_the_time_series_use_are_refused(name):
    with pytest.raises(ScenarioError, match=f"'{name}' is reserved"):
        load_scenario("current", {"formation.followers": [{"name": name, "offset": [-4.24, 0.0, 0.0]}]})


def test_the_seabed_the_rigging_is_checked_against_is_the_scenes():
    from lfmujoco.scene import build_scene
    from lfmujoco.team import SEABED_Z

    m = build_scene(2, payload=False).model
    assert m.geom("seabed").pos[2] == SEABED_Z == -20.0


def test_a_station_whose_cable_would_hang_the_payload_through_the_seabed_is_refused_by_its_key():
    # issue 37: formation.offset = [-1000, 0, 0] ran, and diverged at t = 0.10 s (bad qacc): the payload
    # below the pair's centroid, 500 m from each hull, hung on 707 m cables 500 m down, through the seabed
    # 20 m down (models/scene.xml). With the hulls at z = 0 the payload's bottom (0.40 m hull half-height
    # + drop + 0.5 m side) must stay above z = -20: at 45 deg a station at most 19.10 m from its padeye.
    with pytest.raises(TeamError, match=r"formation\.offset puts 'follower' 500\.00 m from its padeye "
                                        r"horizontally, and its 707\.11 m cable .* bottom at z = -500\.90 m.*"
                                        r"within 19\.10 m of their padeyes"):
        team_geometry(load_scenario("current", {"formation.offset": [-1000.0, 0.0, 0.0]}))
    team_geometry(load_scenario("current", {"formation.offset": [-2 * 19.09, 0.0, 0.0]}))  # just inside
    with pytest.raises(TeamError, match="through the seabed"):
        team_geometry(load_scenario("current", {"formation.offset": [-2 * 19.11, 0.0, 0.0]}))  # just outside
    # any team: the follower that is too far is named by its own key; the leader's station is the origin
    far = {"formation.followers": [{"name": "a", "offset": [-4.24, 0.0, 0.0]},
                                   {"name": "b", "offset": [-60.0, 0.0, 0.0]}]}
    with pytest.raises(TeamError, match=r"formation\.followers\[1\]\.offset puts 'b'"):
        team_geometry(load_scenario("team3", far))
    with pytest.raises(TeamError, match=r"payload\.cable_length must be at most 19\.22 m"):
        team_geometry(load_scenario("current", {"payload.cable_length": 30.0}))  # a given cable, too long
    # without a payload there are no cables: nothing to refuse
    assert not team_geometry(load_scenario("current", {"formation.offset": [-1000.0, 0.0, 0.0],
                                                       "payload.enabled": False})).payload
