"""The controller protocol: a controller named by import path is loaded and flown, its bad
parameters are refused naming the key, a class that does not follow the protocol is refused
saying what is missing, and a missing module is one line."""

import dataclasses
import sys
import types

import numpy as np
import pytest

from lfmujoco.controllers.protocol import ProtocolError, check_controller, resolve_controller
from lfmujoco.loop import simulate
from lfmujoco.scenario import ScenarioError, load_scenario


@dataclasses.dataclass(frozen=True)
class _HoldParams:
    """One gain, N/m."""

    gain: float = 50.0

    def __post_init__(self):
        if not isinstance(self.gain, (int, float)) or self.gain <= 0:
            raise ValueError(f"gain must be a number > 0, got {self.gain!r}")


class HoldStation:
    """A follower that flies a spring to its eq. (34) pose (no damping beyond the water's)."""

    Params = _HoldParams

    def __init__(self, params, context):
        self.gain = params.gain
        self.chi = context.chi_desired
        self.desired_velocity = np.full(self.chi.shape, np.nan)
        self.delivered = None  # the last feedback, for the test

    def step(self, target_eta, target_nu, own_eta, own_nu, *, t):
        from lfmujoco.controllers.formation import desired_follower_pose
        from lfmujoco.controllers.follower import body_pose_error

        self.desired_velocity = np.zeros_like(own_nu)
        return self.gain * body_pose_error(desired_follower_pose(target_eta, self.chi), own_eta)

    def feedback(self, delivered):
        self.delivered = np.array(delivered)

    def reset_rows(self, rows):
        pass


class NoStep:
    Params = _HoldParams

    def feedback(self, delivered):
        pass


@pytest.fixture
def plugin_module(monkeypatch):
    mod = types.ModuleType("lfm_test_plugins")
    mod.HoldStation, mod.NoStep = HoldStation, NoStep
    monkeypatch.setitem(sys.modules, "lfm_test_plugins", mod)
    return mod


def test_a_controller_named_by_import_path_flies_the_follower(plugin_module):
    sc = load_scenario("nominal", {"duration": 20.0, "follower.controller": "lfm_test_plugins:HoldStation",
                                   "follower.gain": 400.0})
    r = simulate(sc, progress=False)
    asked = r.hulls["follower"].wrench_requested[:, [0, 1, 5]]
    # the request is the spring on the logged pose error: 400 N/m times eq. (34)'s error in the body frame
    from lfmujoco.controllers.follower import body_pose_error
    from lfmujoco.controllers.formation import desired_follower_pose

    h = r.hulls
    err = body_pose_error(desired_follower_pose(h["leader"].eta, [-4.24, 0.0, 0.0]), h["follower"].eta)
    np.testing.assert_allclose(asked, 400.0 * err, rtol=1e-9, atol=1e-9)
    assert r.status == "completed"


@pytest.mark.parametrize("key, value, named", [
    ("follower.gain", -1.0, "follower.gain"),
    ("follower.gane", 1.0, "follower.gane"),
])
def test_bad_parameters_are_refused_naming_the_key(plugin_module, key, value, named):
    with pytest.raises(ScenarioError, match=named.replace(".", r"\.")):
        load_scenario("nominal", {"follower.controller": "lfm_test_plugins:HoldStation", key: value})


def test_the_lqr_schema_refuses_its_bad_keys():
    with pytest.raises(ScenarioError, match=r"leader\.position_max"):
        load_scenario("nominal", {"leader.controller": "lqr", "leader.position_max": -5.0})
    with pytest.raises(ScenarioError, match=r"follower\.q"):
        load_scenario("nominal", {"follower.controller": "lqr", "follower.q": [1.0, 2.0]})


def test_the_pid_refuses_keys_it_does_not_have():
    with pytest.raises(ScenarioError, match=r"leader\.position_max: unknown key"):
        load_scenario("nominal", {"leader.position_max": 5.0})


def test_a_class_that_does_not_follow_the_protocol_is_refused_saying_what_is_missing(plugin_module):
    with pytest.raises(ScenarioError) as exc:
        load_scenario("nominal", {"follower.controller": "lfm_test_plugins:NoStep"})
    text = str(exc.value)
    assert "follower.controller" in text and "NoStep" in text
    assert "step(target_eta, target_nu, own_eta, own_nu, t=)" in text and "reset_rows(rows)" in text
    assert "feedback" not in text.split("it has no", 1)[1]  # it has feedback


def test_a_step_with_the_wrong_arguments_is_refused():
    class OldLeader:
        Params = dict

        def step(self, eta, eta_ref):
            return eta

        def feedback(self, delivered):
            pass

        def reset_rows(self, rows):
            pass

    with pytest.raises(ProtocolError, match=r"step\(eta, eta_ref, nu=, eta_ref_rate=, t=\)"):
        check_controller(OldLeader, "leader")


def test_a_missing_module_is_reported_in_one_line():
    with pytest.raises(ScenarioError) as exc:
        load_scenario("nominal", {"leader.controller": "no_such_package.ctrl:Leader"})
    text = str(exc.value)
    assert "\n" not in text
    assert "leader.controller" in text and "cannot import module 'no_such_package.ctrl'" in text


def test_a_name_without_a_class_is_refused():
    with pytest.raises(ProtocolError, match="package.module:Class"):
        resolve_controller("lfmujoco.controllers.lqr", "leader")
    with pytest.raises(ProtocolError, match="has no 'Nothing'"):
        resolve_controller("lfmujoco.controllers.lqr:Nothing", "leader")


def test_the_feedback_gets_the_delivered_wrench(plugin_module):
    from lfmujoco.loop import Episode

    sc = load_scenario("nominal", {"duration": 1.0, "follower.controller": "lfm_test_plugins:HoldStation"})
    with Episode([sc], log=None) as ep:
        out = ep.apply(ep.decide())
        np.testing.assert_array_equal(ep.team.followers.delivered, out.wrench_applied[:, 1:][..., [0, 1, 5]])


# -- the protocol's controllers fly the RL environment too (lfmujoco.envs.policies.ProtocolPolicy) --
@pytest.mark.slow
def test_the_lqr_flies_the_environment_as_it_flies_the_loop():
    pytest.importorskip("gymnasium")
    from lfmujoco.envs.follower import FollowerFormationEnv
    from lfmujoco.envs.policies import ProtocolPolicy

    # A rope that does not snap (45 kN, docs/payload.md's fix): the default rope's snaps
    # amplify the agent's round-off (its actions pass through [-1, 1]) from 1e-13 m to 1 mm
    # within 20 s, which says nothing about the requests being the same.
    sc = load_scenario("lqr", {"duration": 20.0, "cables.EA_N": 45e3})
    loop = simulate(sc, progress=False).hulls["follower"].eta
    env = FollowerFormationEnv(sc)
    policy = ProtocolPolicy(env)  # the scenario's own follower.controller = "lqr"
    poses = []
    try:
        obs, info = env.reset(seed=sc.seed)
        for _ in range(sc.n_steps + 1):  # bounded: a missed truncation fails, not hangs
            obs, _, terminated, truncated, info = env.step(policy(obs, info))
            poses.append(obs[:3])
            if terminated or truncated:
                break
    finally:
        env.close()
    assert truncated and not terminated
    # the same requests from the same states: the agent's hull flies the loop's path (the
    # loop logs each period's start, the environment observes each period's end)
    assert len(poses) == len(loop)
    np.testing.assert_allclose(np.array(poses[:-1]), loop[1:], rtol=0, atol=1e-9)


def test_the_protocol_policy_refuses_what_it_cannot_fly(plugin_module):
    pytest.importorskip("gymnasium")
    from lfmujoco.controllers.protocol import ControllerParamsError
    from lfmujoco.envs.follower import FollowerFormationEnv
    from lfmujoco.envs.policies import ProtocolPolicy

    sc = load_scenario("current", {"duration": 2.0})
    env = FollowerFormationEnv(sc)
    try:
        with pytest.raises(ValueError, match="ControllerPolicy"):
            ProtocolPolicy(env)  # the scenario's follower is the PID
        with pytest.raises(ControllerParamsError, match="^gain: "):
            ProtocolPolicy(env, "lfm_test_plugins:HoldStation", {"gain": -1.0})
        with pytest.raises(ProtocolError, match="no step"):
            ProtocolPolicy(env, "lfm_test_plugins:NoStep")
        ProtocolPolicy(env, "lfm_test_plugins:HoldStation", {"gain": 10.0})
    finally:
        env.close()
    thrusters = FollowerFormationEnv(sc, action="thrusters")
    try:
        with pytest.raises(ValueError, match="action='wrench'"):
            ProtocolPolicy(thrusters, "lqr")
    finally:
        thrusters.close()
