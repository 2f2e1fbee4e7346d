"""Fly a follower with a random policy and with the project's own PID, in a few lines.

    python examples/policies.py            # needs the [rl] extra: pip install "lfmujoco[rl]"

The environment is the CLI's simulator (same scene, controllers, estimation and
metrics); the PID policy is the scenario's own follower controller, so its episode is
the `current` run's. A random policy scores far lower: the cables keep its follower near
the team, but its station error and wasted thrust cost it every step.
"""

import gymnasium
import numpy as np

import lfmujoco.envs  # noqa: F401  (registers lfmujoco/FollowerFormation-v0)
from lfmujoco.envs.policies import ControllerPolicy, RandomPolicy


def episode(env, policy, seed=0, max_steps=100_000):
    obs, info = env.reset(seed=seed)
    total, steps, done = 0.0, 0, False
    while not done and steps < max_steps:
        obs, reward, terminated, truncated, info = env.step(policy(obs, info))
        total, steps, done = total + reward, steps + 1, terminated or truncated
    why = info["ended_because"] or "the scenario's duration"
    return total, steps, why, np.hypot(*obs[12:14])


if __name__ == "__main__":
    env = gymnasium.make("lfmujoco/FollowerFormation-v0", scenario="current")
    for name, policy in (("random", RandomPolicy(env.action_space, seed=0)), ("PID", ControllerPolicy(env))):
        total, steps, why, err = episode(env, policy)
        print(f"{name:>6}: return {total:9.1f} over {steps:4d} steps ({steps * 0.1:5.1f} s), ended by {why}; "
              f"formation error at the end {err:.2f} m")
    env.close()

    # many copies on the batched engine, reset in the same step as they end
    vec = gymnasium.make_vec("lfmujoco/FollowerFormation-v0", num_envs=8, scenario="current")
    obs, _ = vec.reset(seed=1)
    for _ in range(50):
        obs, reward, terminated, truncated, info = vec.step(vec.action_space.sample())
    print(f"vector: 8 copies x 50 steps, mean reward of the last step {reward.mean():.2f}")
    vec.close()
