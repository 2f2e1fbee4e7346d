"""A PettingZoo ``ParallelEnv`` in which every hull of the team is an agent, the leader included.

Same scene, loop and conventions as :class:`lfmujoco.envs.follower.FollowerFormationEnv`:

- **Agents** are the hull names (``"leader"``, ``"follower"`` or ``"follower1"``, ...).
- **Actions**: each agent's body wrench, ``Box(-b, b, (3,), float64)`` (surge N, sway N,
  yaw N m), allocated within the thrust limits; the depth and roll hold fly the vertical
  thrusters. Actions beyond the box are clipped (``infos[agent]["action_clipped"]``).
- **Observations**: a follower's are the single-agent environment's (its state, the hull
  it follows as it knows it, the formation error, cable tensions, payload tilt); the
  leader's are its pose and velocity, its reference pose and rate, its body-frame
  tracking error, the tensions and the tilt (``observation_names(agent)``).
- **Rewards**: per agent, ``w_station station + w_payload payload - w_thrust thrust``, the
  leader's station being its reference.
- **Endings**: the episode ends for every agent at once: terminated (a divergence, a
  contact, a lost payload or follower) or truncated (the scenario's duration). With a
  payload, each agent's last ``infos[agent]["payload_verdict"]`` holds the episode's
  payload verdicts (``safe``, ``stable``, ``rigging_ok`` and their reasons, as
  ``metrics.json``'s).

| argument | default | description |
|---|---|---|
| ``scenario`` | ``"team3"`` | built-in name, TOML path or Scenario |
| ``reward_weights`` | ``{"station": 1, "payload": 1, "thrust": 0.1}`` | reward weights |
| ``frame_skip`` | the scenario's | physics steps per step |
| ``render_mode`` | ``None`` | ``"rgb_array"`` |

Version history: v0, first release (lfmujoco 0.2).
"""

from __future__ import annotations

import functools

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from lfmujoco.envs import _core
from lfmujoco.geometry import team_geometry
from lfmujoco.loop import Episode

__all__ = ["TeamFormationParallelEnv"]


class TeamFormationParallelEnv(ParallelEnv):
    """Every hull an agent; see the module docstring."""

    metadata = {"name": "lfmujoco_team_formation_v0", "render_modes": ["rgb_array"], "is_parallelizable": True}

    def __init__(self, scenario="team3", *, reward_weights=None, frame_skip=None, render_mode=None,
                 width=640, height=480, camera="tracking"):
        _core.check_render_mode(render_mode, self.metadata)
        sc = _core.with_frame_skip(_core.load(scenario), frame_skip)
        if sc.pulse is not None:
            raise ValueError(f"scenario {sc.name!r} flies the leader open loop (a [pulse]); choose another")
        self.scenario = sc
        self.weights = _core.check_weights(reward_weights)
        g = team_geometry(sc)
        self.possible_agents = list(g.names)
        self.agents = []
        self.render_mode = render_mode
        self._ep = Episode([sc], seeds=[np.random.SeedSequence(sc.seed)], log=None)
        self._ep.sim.__enter__()
        limit = float(self._ep.sim.thrust_limit)
        self._bounds = _core.wrench_bounds(self._ep.matrix, limit).astype(np.float64)
        self._names = {a: _core.observation_names(g.names, i, g.payload) for i, a in enumerate(g.names)}
        self._slack = np.zeros(1, int)
        self._render_args = (int(width), int(height), camera)
        self._frames = None
        self._started = False
        self._seeds = None  # the stream unseeded resets draw from

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        return spaces.Box(-np.inf, np.inf, (len(self._names[agent]),), np.float64)

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent):
        return spaces.Box(-self._bounds, self._bounds, (3,), np.float64)

    def observation_names(self, agent) -> list[str]:
        return list(self._names[agent])

    def _observe(self):
        snap = _core.Snapshot(self._ep)
        return snap, {a: _core.observe(self._ep, snap, i)[0] for i, a in enumerate(self.possible_agents)}

    def reset(self, seed=None, options=None):
        # a seed starts a reproducible stream of episodes: each unseeded reset draws the
        # next episode's seed from it (as Gymnasium's np_random does)
        if seed is not None:
            self._seeds = np.random.default_rng(int(seed))
        elif self._seeds is None:
            self._seeds = np.random.default_rng(self.scenario.seed)
            seed = self.scenario.seed
        if seed is None:
            seed = int(self._seeds.integers(2**31))
        self._started = True
        self._ep.restart([np.random.SeedSequence(int(seed))])
        self._slack[:] = 0
        self.agents = list(self.possible_agents)
        _, obs = self._observe()
        return obs, {a: {"time_s": 0.0} for a in self.agents}

    def step(self, actions):
        if not self.agents:
            raise RuntimeError("the episode is over: call reset()")
        ep = self._ep
        req = ep.decide()
        clipped = {}
        for i, a in enumerate(self.possible_agents):
            if a not in actions:
                raise ValueError(f"actions needs one entry per agent {self.agents}; {a!r} is missing")
            act = np.asarray(actions[a], dtype=np.float64).reshape(-1)
            if act.shape != (3,) or not np.all(np.isfinite(act)):
                raise ValueError(f"actions[{a!r}] must be 3 finite numbers (surge N, sway N, yaw N m), got {act}")
            low, high = -self._bounds.astype(np.float64), self._bounds.astype(np.float64)
            clipped[a] = bool(np.any((act < low) | (act > high)))
            req.horizontal[0, i] = np.clip(act, low, high)
        out = ep.apply(req)
        diverged = ep.advance()
        self._slack = np.where(_core.all_slack(ep), self._slack + 1, 0)
        snap, obs = self._observe()
        hulls = list(range(len(self.possible_agents)))
        terminated, why = _core.endings(ep, snap, hulls, diverged, self._slack)
        truncated = bool(ep.steps[0] >= ep.n_steps[0]) and not terminated[0]
        rewards, infos = {}, {}
        for i, a in enumerate(self.possible_agents):
            terms = _core.reward_terms(ep, snap, i, out.forces, self.weights)
            rewards[a] = float(terms["reward"][0])
            infos[a] = {"reward_terms": {k: float(v[0]) for k, v in terms.items() if k != "reward"},
                        "action_clipped": clipped[a], "ended_because": why[0], "time_s": float(ep.steps[0] * ep.period)}
        terms_d = {a: bool(terminated[0]) for a in self.possible_agents}
        truncs = {a: truncated for a in self.possible_agents}
        if terminated[0] or truncated:
            self.agents = []
            verdict = _core.payload_verdict(ep, 0)
            if verdict is not None:
                for a in self.possible_agents:
                    infos[a]["payload_verdict"] = dict(verdict)
        return obs, rewards, terms_d, truncs, infos

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._frames is None:
            self._frames = _core.Frames(self._ep, self.scenario, *self._render_args)
        return self._frames.render(self._ep)

    def state(self) -> np.ndarray:
        """Every hull's pose and velocity, (n_hulls * 6,)."""
        snap = _core.Snapshot(self._ep)
        return np.concatenate([snap.eta[0], snap.nu[0]], axis=1).reshape(-1).astype(np.float64)

    def close(self):
        if self._frames is not None:
            self._frames.close()
            self._frames = None
        self._ep.sim.__exit__(None, None, None)
