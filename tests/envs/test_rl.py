"""The RL interfaces: Gymnasium's and PettingZoo's own checkers, seeded resets, the
documented spaces, rewards and endings, the vector env on the batched engine, and the
project's controller as a policy reproducing the CLI's run."""

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
pytest.importorskip("pettingzoo")

from conftest import run_scenario  # noqa: E402
import lfmujoco.envs  # noqa: E402  (registers the environments)
from lfmujoco.envs.follower import FollowerFormationEnv, FollowerFormationVectorEnv  # noqa: E402
from lfmujoco.envs.policies import ControllerPolicy, RandomPolicy  # noqa: E402
from lfmujoco.envs.team import TeamFormationParallelEnv  # noqa: E402
from lfmujoco.scenario import load_scenario  # noqa: E402

SHORT = load_scenario("current", {"duration": 3.0})


def _roll(env, actions, seed):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, *_ = env.step(a)
        out.append(obs)
    return np.array(out)


# -- the libraries' own checkers ----------------------------------------------------------------
@pytest.mark.parametrize("action", ["wrench", "thrusters"])
def test_gymnasium_check_env_passes(action):
    from gymnasium.utils.env_checker import check_env

    env = FollowerFormationEnv(SHORT, action=action)
    try:
        check_env(env, skip_render_check=True)
    finally:
        env.close()


def test_pettingzoo_parallel_api_test_passes():
    from pettingzoo.test import parallel_api_test

    env = TeamFormationParallelEnv(load_scenario("team3", {"duration": 3.0}))
    try:
        parallel_api_test(env, num_cycles=20)
    finally:
        env.close()


def test_made_through_the_registry_with_its_documented_spaces():
    env = gymnasium.make("lfmujoco/FollowerFormation-v0", scenario=SHORT)
    try:
        names = env.unwrapped.observation_names
        assert env.observation_space.shape == (15 + 2 + 1,) == (len(names),)  # two cables and the tilt
        assert env.observation_space.dtype == np.float64
        # normalised actions; +1 is what the horizontal thrusters reach for each component
        # alone at 300 N (module docstring)
        assert np.array_equal(env.action_space.high, np.ones(3)) and np.array_equal(env.action_space.low, -np.ones(3))
        assert np.allclose(env.unwrapped.action_scale, [591, 404, 172], atol=1.0)
        assert env.unwrapped.frame_skip == SHORT.substeps
        assert env.metadata["render_fps"] == round(1 / SHORT.control_period)
    finally:
        env.close()


def test_thruster_actions_are_bounded_by_the_actuators_ranges():
    env = FollowerFormationEnv(SHORT, action="thrusters")
    try:
        assert env.action_space.shape == (5,)
        assert np.array_equal(env.action_space.high, np.ones(5))
        assert np.allclose(env.action_scale, SHORT.thrust_limit)
        env.reset(seed=0)
        _, _, _, _, info = env.step(np.full(5, 1e4))
        assert info["action_clipped"] is True or info["action_clipped"] == 1
        np.testing.assert_allclose(info["action_newtons"], np.full(5, SHORT.thrust_limit))  # info in newtons
        assert np.all(np.abs(info["forces"]) <= SHORT.thrust_limit + 1e-9)
    finally:
        env.close()


# -- seeds, rewards and endings ---------------------------------------------------------------
def test_a_seeded_reset_is_reproducible_and_seeds_differ():
    env = FollowerFormationEnv(SHORT)
    try:
        actions = RandomPolicy(env.action_space, seed=1)
        acts = [actions() for _ in range(15)]
        a = _roll(env, acts, seed=3)
        b = _roll(env, acts, seed=3)
        c = _roll(env, acts, seed=4)
    finally:
        env.close()
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)  # the disturbance and noise are the seed's


def test_reward_is_its_documented_terms():
    env = FollowerFormationEnv(SHORT, reward_weights={"station": 2.0, "thrust": 0.5})
    try:
        env.reset(seed=0)
        for _ in range(5):
            _, reward, _, _, info = env.step(np.array([100.0, -50.0, 10.0]))
        t = info["reward_terms"]
        assert reward == pytest.approx(2.0 * t["station"] + 1.0 * t["payload"] - 0.5 * t["thrust"])
        assert t["thrust"] == pytest.approx(np.mean((info["forces"] / SHORT.thrust_limit) ** 2))
        assert t["station"] == pytest.approx(-(t["station_error_m"] + t["heading_error_rad"]))
    finally:
        env.close()


def test_truncated_at_the_scenario_duration():
    env = FollowerFormationEnv(SHORT)
    policy = ControllerPolicy(env)
    try:
        obs, info = env.reset(seed=0)
        steps, terminated, truncated = 0, False, False
        for steps in range(1, 2 * SHORT.n_steps + 1):  # bounded: a missed truncation fails, not hangs
            obs, _, terminated, truncated, info = env.step(policy(obs, info))
            if terminated or truncated:
                break
        assert truncated and not terminated
        assert steps == round(SHORT.duration / SHORT.control_period)
        assert info["time_s"] == pytest.approx(SHORT.duration)
    finally:
        env.close()


def test_terminated_when_the_follower_rams_the_leader():
    env = FollowerFormationEnv(SHORT.replace(duration=60.0))
    try:
        env.reset(seed=0)
        full_ahead = np.array([env.action_space.high[0], 0.0, 0.0])
        for _ in range(600):
            _, _, terminated, truncated, info = env.step(full_ahead)
            if terminated or truncated:
                break
        assert terminated and not truncated
        assert info["ended_because"] == "hull contact"
        assert info["time_s"] < 10.0  # 4.24 m astern of the leader, at full surge
    finally:
        env.close()


def test_a_blow_up_terminates_the_episode_with_its_reason():
    env = FollowerFormationEnv(SHORT.replace(current=(200.0, 0.0, 0.0)))
    try:
        env.reset(seed=0)
        _, _, terminated, truncated, info = env.step(np.zeros(3))
        assert terminated and not truncated
        assert info["ended_because"].startswith("diverged")
    finally:
        env.close()


@pytest.mark.parametrize("kwargs, message", [
    ({"action": "torque"}, "action must be one of"),
    ({"follower": "leader"}, "follower must be one of"),
    ({"reward_weights": {"speed": 1.0}}, "reward_weights keys"),
    ({"reward_weights": {"thrust": -1.0}}, "reward_weights"),
    ({"frame_skip": 0}, "frame_skip"),
    ({"render_mode": "video"}, "render_mode"),
])
def test_bad_arguments_name_the_argument(kwargs, message):
    with pytest.raises(ValueError, match=message):
        FollowerFormationEnv(SHORT, **kwargs)


@pytest.mark.parametrize("make, allowed", [
    (lambda mode: FollowerFormationEnv(SHORT, render_mode=mode), ["rgb_array", "human"]),
    (lambda mode: FollowerFormationVectorEnv(2, SHORT, render_mode=mode), ["rgb_array"]),
    (lambda mode: TeamFormationParallelEnv("team3", render_mode=mode), ["rgb_array"]),
])
def test_every_env_refuses_a_render_mode_it_does_not_offer(make, allowed):
    # issue 37: Gymnasium's convention, a render_mode not in metadata["render_modes"] is refused
    # (the vector and team environments took "bogus" silently, and render() then returned None)
    with pytest.raises(ValueError, match="render_mode") as info:
        make("bogus")
    assert str(allowed) in str(info.value) and "'bogus'" in str(info.value)
    if "human" not in allowed:
        with pytest.raises(ValueError, match="render_mode"):
            make("human")  # a mode of the single env, not of this one


def test_step_before_reset_and_bad_actions_are_refused():
    env = FollowerFormationEnv(SHORT)
    try:
        with pytest.raises(RuntimeError, match="reset"):
            env.step(np.zeros(3))
        env.reset(seed=0)
        with pytest.raises(ValueError, match="3 entries"):
            env.step(np.zeros(5))
        with pytest.raises(ValueError, match="finite"):
            env.step(np.array([np.nan, 0.0, 0.0]))
    finally:
        env.close()


# -- consistency with the CLI -----------------------------------------------------------------
@pytest.mark.slow
def test_the_controller_policy_reproduces_the_cli_follower_rmse_within_1_percent():
    sc = load_scenario("current")
    cli = run_scenario("current")[1]["followers"][0]["rmse_m"]  # the CLI's run, shared through the run cache
    env = FollowerFormationEnv(sc)
    policy = ControllerPolicy(env)
    err = []
    try:
        obs, info = env.reset(seed=sc.seed)
        for _ in range(sc.n_steps + 1):  # bounded: a missed truncation fails, not hangs
            obs, _, terminated, truncated, info = env.step(policy(obs, info))
            err.append(obs[12:14])  # formation error lambda_x, lambda_y
            if terminated or truncated:
                break
    finally:
        env.close()
    assert truncated and not terminated
    err = np.array(err)
    settle = int(round(sc.settle_time / sc.control_period))
    rmse = np.sqrt(np.mean(err[settle - 1:] ** 2, axis=0)) if sc.settle_time else np.sqrt(np.mean(err ** 2, axis=0))
    # The observation's error is in the target's frame, the CLI's per-axis RMSE in the earth's
    # frame: along the turning path their components differ (x by 5 %), the distance does not.
    # Compared on the distance (11 mm here) with a relative 1 %, no absolute floor: an abs=1e-3
    # floor was a tenth of the quantity and let a 5 % disagreement through.
    assert np.hypot(*rmse) == pytest.approx(np.hypot(cli["x"], cli["y"]), rel=0.01, abs=0), (rmse, cli)
    assert np.hypot(cli["x"], cli["y"]) > 5e-3


# -- the vector env ---------------------------------------------------------------------------
def test_vector_env_steps_copies_together_and_resets_them_in_the_same_step():
    env = gymnasium.make_vec("lfmujoco/FollowerFormation-v0", num_envs=3, scenario=load_scenario("current",
                             {"duration": 1.0}))
    try:
        assert isinstance(env.unwrapped if hasattr(env, "unwrapped") else env, FollowerFormationVectorEnv)
        obs, _ = env.reset(seed=5)
        assert obs.shape == (3, 18)
        first = obs.copy()
        zero = np.zeros((3, 3))
        ends = 0
        for _ in range(10):
            obs, reward, terminated, truncated, info = env.step(zero)
            assert reward.shape == (3,) and terminated.shape == (3,)
            ends += int(truncated.sum())
        assert ends == 3 and truncated.all()  # 1 s at 0.1 s: all three end on the tenth step
        assert "final_obs" in info and info["final_obs"].shape == (3, 18)
        assert not np.array_equal(info["final_obs"], obs)  # the returned obs is the new episode's first
        again, _ = env.reset(seed=5)
        assert np.array_equal(again, first)
    finally:
        env.close()


def test_vector_copies_match_single_envs_run_on_the_same_seed():
    sc = load_scenario("current", {"duration": 2.0})
    vec = FollowerFormationVectorEnv(2, sc)
    single = FollowerFormationEnv(sc)
    acts = RandomPolicy(vec.action_space, seed=2)
    try:
        vec.reset(seed=9)
        seqs = np.random.SeedSequence(9).spawn(2)
        trace = [acts() for _ in range(8)]
        v_obs = [vec.step(a)[0] for a in trace]
        for i in (0, 1):
            single.reset(seed=0)
            single.episode.restart([seqs[i]])  # the copy's spawned seed
            s_obs = [single.step(a[i])[0] for a in trace]
            assert np.allclose(np.array(s_obs), np.array(v_obs)[:, i], rtol=0, atol=1e-9), i
    finally:
        vec.close()
        single.close()


# -- the team env ---------------------------------------------------------------------------------
def test_team_env_has_every_hull_as_an_agent_and_resets_by_seed():
    sc = load_scenario("team3", {"duration": 2.0})
    env = TeamFormationParallelEnv(sc)
    try:
        obs, infos = env.reset(seed=1)
        assert env.agents == ["leader", "follower1", "follower2"] == list(obs)
        acts = {a: env.action_space(a).sample() * 0.1 for a in env.agents}
        o1, r1, *_ = env.step(acts)
        env.reset(seed=1)
        o2, r2, *_ = env.step(acts)
        for a in env.agents:
            assert np.array_equal(o1[a], o2[a]) and r1[a] == r2[a]
    finally:
        env.close()


@pytest.mark.video
def test_rgb_array_frames_show_the_scene():
    from lfmujoco._gl import require_gl

    try:
        require_gl()
    except Exception as exc:  # no GL on this machine: the render tests elsewhere say so too
        pytest.skip(f"no offscreen GL: {exc}")
    env = FollowerFormationEnv(SHORT, render_mode="rgb_array", width=160, height=120)
    try:
        env.reset(seed=0)
        frame = env.render()
        assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
        assert frame.std() > 5  # not blank
    finally:
        env.close()


@pytest.mark.slow
def test_the_example_runs_and_the_pid_policy_beats_the_random_one():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "policies.py"
    spec = importlib.util.spec_from_file_location("policies_example", path)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    env = gymnasium.make("lfmujoco/FollowerFormation-v0", scenario=load_scenario("current", {"duration": 20.0}))
    try:
        random_return, steps, why, _ = example.episode(env, RandomPolicy(env.action_space, seed=0))
        pid_return, _, _, err = example.episode(env, ControllerPolicy(env))
    finally:
        env.close()
    assert steps == 200 and why == "the scenario's duration"
    assert pid_return > random_return and err < 0.1


def test_unseeded_resets_go_on_reproducibly_from_the_last_seed():
    sc = load_scenario("team3", {"duration": 2.0})
    traces = []
    for _ in range(2):
        env = TeamFormationParallelEnv(sc)
        try:
            env.reset(seed=7)
            env.reset()  # the next episode of seed 7's stream
            acts = {a: np.zeros(env.action_space(a).shape) for a in env.agents}
            traces.append([env.step(acts)[0]["follower1"] for _ in range(5)])
        finally:
            env.close()
    np.testing.assert_array_equal(traces[0], traces[1])
    vec = FollowerFormationVectorEnv(2, SHORT)
    try:
        first, _ = vec.reset(seed=3)
        z = np.zeros((2, 3))
        a = [vec.step(z)[0] for _ in range(3)]
        vec.reset()  # new episodes, not a replay of the last
        b = [vec.step(z)[0] for _ in range(3)]
        assert not np.array_equal(a, b)
    finally:
        vec.close()


def test_a_vector_env_refuses_the_moving_average_up_front():
    with pytest.raises(ValueError, match="moving_average"):
        FollowerFormationVectorEnv(2, SHORT.replace(**{"estimation.moving_average": 5}))


# -- the payload's verdicts at an episode's end (docs/payload.md, "The verdict: stable, rigging_ok, safe") --
VERDICT_KEYS = {"safe", "stable", "rigging_ok", "reasons", "rigging_reasons"}


def test_the_last_info_of_an_episode_holds_the_cli_s_payload_verdict():
    sc = load_scenario("current", {"duration": 20.0})
    cli = run_scenario("current", duration=20.0)[1]["payload"]  # the CLI's run, shared through the run cache
    env = FollowerFormationEnv(sc)
    policy = ControllerPolicy(env)
    seen = []
    try:
        obs, info = env.reset(seed=sc.seed)
        for _ in range(sc.n_steps + 1):
            obs, _, terminated, truncated, info = env.step(policy(obs, info))
            seen.append("payload_verdict" in info)
            if terminated or truncated:
                break
    finally:
        env.close()
    assert truncated and seen[-1] and not any(seen[:-1])  # the step that ends the episode, and it alone
    v = info["payload_verdict"]
    assert set(v) == VERDICT_KEYS
    # the controller as a policy flies the CLI's run (within 1 %, above): the same verdicts, for the same
    # reasons: a stable ride on slings that go slack and snap (issue 34)
    assert v == {k: cli[k] for k in VERDICT_KEYS}
    assert (v["stable"], v["rigging_ok"], v["safe"]) == (True, False, False)
    assert {"slack_sling", "snaps"} <= set(v["rigging_reasons"])


def test_a_diverged_episode_ends_with_no_verdict_that_holds():
    env = FollowerFormationEnv(SHORT.replace(current=(200.0, 0.0, 0.0)))
    try:
        env.reset(seed=0)
        _, _, terminated, _, info = env.step(np.zeros(3))
    finally:
        env.close()
    assert terminated
    assert info["payload_verdict"] == {"safe": False, "stable": False, "rigging_ok": False,
                                       "reasons": ["diverged"], "rigging_reasons": ["diverged"]}


def test_team_env_gives_every_agent_the_episode_s_payload_verdict_and_none_without_a_payload():
    for payload in (True, False):
        sc = load_scenario("team3", {"duration": 2.0, "payload.enabled": payload})
        env = TeamFormationParallelEnv(sc)
        try:
            env.reset(seed=1)
            zero = {a: np.zeros(3) for a in env.agents}
            while env.agents:
                _, _, terms, truncs, infos = env.step(zero)
        finally:
            env.close()
        assert all(t or u for t, u in zip(terms.values(), truncs.values()))  # it ended, one way or the other
        if not payload:
            assert all("payload_verdict" not in i for i in infos.values())
            continue
        verdicts = [i["payload_verdict"] for i in infos.values()]
        assert all(v == verdicts[0] for v in verdicts) and set(verdicts[0]) == VERDICT_KEYS
        v = verdicts[0]
        assert v["safe"] is (v["stable"] and v["rigging_ok"])
        assert v["rigging_ok"] is (v["rigging_reasons"] == [])
