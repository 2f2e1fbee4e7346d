"""Reinforcement-learning interfaces over the same scene, controllers and metrics as the CLI.

- :class:`~lfmujoco.envs.follower.FollowerFormationEnv`: a Gymnasium environment in
  which the agent flies one follower; ``gymnasium.make("lfmujoco/FollowerFormation-v0",
  scenario="current")``.
- :class:`~lfmujoco.envs.follower.FollowerFormationVectorEnv`: many copies stepped
  together on the batched engine, a ``gymnasium.vector.VectorEnv``;
  ``gymnasium.make_vec("lfmujoco/FollowerFormation-v0", num_envs=8)``.
- :class:`~lfmujoco.envs.team.TeamFormationParallelEnv`: a PettingZoo ``ParallelEnv`` in
  which every hull is an agent, the leader included.
- :mod:`lfmujoco.envs.policies`: the project's own controllers as policies, and a random one.

They need the ``[rl]`` extra: ``pip install "lfmujoco[rl]"``. Importing this package
registers the environments with Gymnasium, so either of these works::

    import gymnasium, lfmujoco.envs
    env = gymnasium.make("lfmujoco/FollowerFormation-v0", scenario="current")
    env = gymnasium.make("lfmujoco.envs:lfmujoco/FollowerFormation-v0")  # imports it for you
"""

from __future__ import annotations

__all__ = ["register_envs", "ENV_ID"]

ENV_ID = "lfmujoco/FollowerFormation-v0"


def register_envs() -> None:
    """Register the lfmujoco environments with Gymnasium (idempotent)."""
    import gymnasium

    if ENV_ID in gymnasium.registry:
        return
    gymnasium.register(
        id=ENV_ID,
        entry_point="lfmujoco.envs.follower:FollowerFormationEnv",
        vector_entry_point="lfmujoco.envs.follower:FollowerFormationVectorEnv",
        disable_env_checker=False,
    )


register_envs()
