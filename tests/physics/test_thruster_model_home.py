"""The thruster model's one home (issue 32): the scene's actuators and the loop's allocator
are written from one ThrusterResponse, built from a scenario's [thrusters] in one place;
the geometry and the thruster model keep the names users import from their old homes."""

import dataclasses

import numpy as np
import pytest

from lfmujoco import geometry, team
from lfmujoco._mujoco import mujoco
from lfmujoco.controllers import allocation, thruster_model
from lfmujoco.controllers.allocation import team_allocator
from lfmujoco.controllers.thruster_model import ThrusterResponse
from lfmujoco.scenario import load_scenario
from lfmujoco.scene import Scene, build_scene, scene_for
from lfmujoco.thrusters import thrust_allocation_matrix, thruster_ids


def _blob(model) -> np.ndarray:
    buf = np.zeros(mujoco.mj_sizeModel(model), np.uint8)
    mujoco.mj_saveModel(model, None, buf)
    return buf


@pytest.mark.parametrize("changes", [{"thrusters": "realistic"}, {"thrusters.time_constant_s": 0.3,
                                                                  "thrusters.reverse_fraction": 0.6}])
def test_the_scene_s_filter_and_the_allocator_s_lag_are_one_response(changes):
    sc = load_scenario("nominal", {"payload.enabled": False, **changes})
    scene = scene_for(sc)
    g = geometry.team_geometry(sc)
    response = team_allocator([sc], g, thrust_allocation_matrix(scene.model, "leader")).response
    assert response == ThrusterResponse.from_settings(sc.thrusters, sc.thrust_limit)
    acts = thruster_ids(scene.model, scene.hulls)[0].ravel()
    m = scene.model
    assert np.all(m.actuator_dyntype[acts] == mujoco.mjtDyn.mjDYN_FILTEREXACT)
    assert np.all(m.actuator_dynprm[acts, 0] == response.time_constant)
    assert np.all(m.actuator_ctrlrange[acts] == [-response.reverse_fraction * response.limit, response.limit])


def test_a_response_given_builds_the_model_its_keywords_build():
    r = ThrusterResponse(300.0, time_constant=0.2, slew_rate=500.0, dead_band=1.0, reverse_fraction=0.5)
    a = build_scene(2, payload=False, thruster_response=r).model
    b = build_scene(2, payload=False, thruster_time_constant=0.2, reverse_fraction=0.5).model
    assert np.array_equal(_blob(a), _blob(b))
    ideal = build_scene(2, thruster_response=ThrusterResponse(300.0)).model
    assert np.array_equal(_blob(ideal), _blob(build_scene(2).model))


def test_a_response_and_its_keywords_together_or_a_response_of_another_kind_are_refused():
    with pytest.raises(ValueError, match="not both"):
        build_scene(1, payload=False, thruster_response=ThrusterResponse(300.0), thruster_time_constant=0.2)
    with pytest.raises(TypeError, match="thruster_response"):
        build_scene(1, payload=False, thruster_response=0.2)
    with pytest.raises(ValueError, match="reverse_fraction"):
        build_scene(1, payload=False, reverse_fraction=1.5)


def test_the_dead_scene_fields_are_gone():
    names = {f.name for f in dataclasses.fields(Scene)}
    assert "thruster_time_constant" not in names and "reverse_fraction" not in names


def test_the_moved_names_stay_importable_from_their_old_homes():
    for name in ("TeamGeometry", "team_geometry", "shape_offsets", "follower_specs", "hull_vehicles", "vehicle_names",
                 "n_thrusters", "team_lift", "SEABED_Z", "MIN_CABLE_DROP", "MIN_HULL_GAP", "ROPE_STEP_LIMIT",
                 "TeamError", "SettingWarning", "resolved_initial", "resolved_contacts"):
        assert getattr(team, name) is getattr(geometry, name)
    for name in ("ThrusterResponse", "ThrusterFaults", "FAULT_KINDS"):
        assert getattr(allocation, name) is getattr(thruster_model, name)
