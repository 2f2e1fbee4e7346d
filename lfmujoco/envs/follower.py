"""A Gymnasium environment in which the agent flies one follower of the team.

## Description

The scene, the team, the leader's controller, the other followers' controllers, the
disturbance, the sensing and the Kalman filter are those of a scenario, run by the
same loop as the command line (:class:`lfmujoco.loop.Episode`). The agent replaces one
follower's controller: each step it sets that hull's body wrench (or its five thruster
forces) for one control period.

## Action space

Spaces are float64, as Gymnasium's MuJoCo observations are: the loop runs in float64, and a
float32 round trip of states and forces is enough to change a run's path.

Actions are normalised: ``Box(-1, 1, (dim,), float64)``, as Gymnasium's checker and
Stable-Baselines3 ask. The environment multiplies each entry by its scale
(``env.unwrapped.action_scale``) to get newtons; ``info["action_newtons"]`` holds that
command, ``info["wrench_applied"]`` and ``info["forces"]`` what the thrusters delivered.

``action = "wrench"`` (default): the body wrench (surge, sway, yaw) in the hull's frame,
scaled by ``b``, what the horizontal thrusters reach for each component alone (591 N,
404 N, 172 N m for Minerva at 300 N): ``+1`` is ``b``. A wrench the thrusters cannot
give all at once is allocated as the scenario allocates (the priority allocator keeps
the yaw moment and scales the forces). The depth and roll hold keep flying the
vertical thrusters.

``action = "thrusters"``: the five thruster forces, scaled by ``L``, the actuators'
control range (the thrust limit, 300 N); the agent flies the vertical thrusters too.

Actions outside the box are clipped to it, and ``info["action_clipped"]`` says so.

## Observation space

``Box(-inf, inf, (15 + n_cables + 1,), float64)`` with a payload, ``(15,)`` without:

| index | observation | unit |
|---|---|---|
| 0-2 | the follower's pose x, y, psi (earth frame) | m, m, rad |
| 3-5 | the follower's body velocity u, v, r | m/s, m/s, rad/s |
| 6-8 | the pose of the hull it follows, as the follower knows it | m, m, rad |
| 9-11 | that hull's body velocity, as the follower knows it | m/s, m/s, rad/s |
| 12-14 | formation error chi - chi_d: lambda_x, lambda_y, psi_LF (eq. 22-26) | m, m, rad |
| 15.. | each cable's tension, leader first | N |
| last | the payload's tilt (its z-axis from the vertical) | rad |

"As the follower knows it" is the truth (``estimation.followers_see = "truth"``, the
paper's Sec. 7) or the leader's last Kalman-filter estimate.

## Rewards

``reward = w_station * station + w_payload * payload - w_thrust * thrust`` with
``station = -(distance from station, m) - (heading error, rad) x 1 m/rad``,
``payload = -5 x (payload tilt, rad)`` and ``thrust = mean((f / limit)^2)`` over the
hull's five thrusters, after the period. Weights default to 1, 1 and 0.1
(``reward_weights``). ``info`` holds each term.

## Starting state

The scenario's: with a payload, the team on station and the payload hanging at rest.

## Episode end

``terminated``: the simulation diverged, two hulls or the payload and a hull touched,
the payload tipped beyond 45 deg or hung on slack cables for 5 s, or a follower is
20 m from its station. ``truncated``: the scenario's duration is reached.

With a payload, the ``info`` of the step that ends an episode holds
``info["payload_verdict"]``: the episode's ``safe``, ``stable``, ``rigging_ok``,
``reasons`` and ``rigging_reasons``, as ``metrics.json`` says them for a run
(docs/payload.md, "The verdict: stable, rigging_ok, safe"). The vector environment's
copies do not carry it.

## Arguments

| argument | default | description |
|---|---|---|
| ``scenario`` | ``"current"`` | built-in name, TOML path or Scenario |
| ``follower`` | the first follower | name of the hull the agent flies |
| ``action`` | ``"wrench"`` | ``"wrench"`` or ``"thrusters"`` |
| ``reward_weights`` | ``{"station": 1, "payload": 1, "thrust": 0.1}`` | reward weights |
| ``frame_skip`` | the scenario's | physics steps per agent step (sets the control period) |
| ``render_mode`` | ``None`` | ``"rgb_array"`` (offscreen) or ``"human"`` (the viewer, a display) |
| ``width``, ``height`` | 640, 480 | rgb_array frame size, px |
| ``camera`` | ``"tracking"`` | ``"tracking"``, ``"top"``, ``"side"``, ``"payload"`` |

## Version history

- v0: first release (lfmujoco 0.2).
"""

from __future__ import annotations

import os

import gymnasium
import numpy as np
from gymnasium import spaces

from lfmujoco import validation
from lfmujoco.envs import _core
from lfmujoco.geometry import team_geometry
from lfmujoco.kinematics import SURGE_SWAY_YAW
from lfmujoco.loop import Episode

__all__ = ["FollowerFormationEnv", "FollowerFormationVectorEnv"]


class _Flyer:
    """An Episode with one follower (or several copies of it) flown from outside."""

    def __init__(self, scenario, follower, action, reward_weights, frame_skip, n_runs, seed, nthread=1):
        sc = _core.with_frame_skip(_core.load(scenario), frame_skip)
        g = team_geometry(sc)
        if g.n_hulls < 2:
            raise ValueError(f"scenario {sc.name!r} has no follower to fly (a leader alone)")
        if follower is None:
            follower = g.names[1]
        if follower not in g.names[1:]:
            raise ValueError(f"follower must be one of the followers {list(g.names[1:])}, got {follower!r}")
        self.action_mode = validation.choice(action, "action", ("wrench", "thrusters"))
        self.weights = _core.check_weights(reward_weights)
        self.scenario = sc
        self.hull = g.names.index(follower)
        self.name = follower
        self.n_runs = n_runs
        base = sc.seed if seed is None else seed
        seeds = [np.random.SeedSequence(base)] if n_runs == 1 else np.random.SeedSequence(base).spawn(n_runs)
        self.ep = Episode([sc] * n_runs, seeds=seeds, log=None, nthread=nthread)
        self.ep.sim.__enter__()
        self.limit = float(self.ep.sim.thrust_limit)
        self.bounds = _core.wrench_bounds(self.ep.matrix, self.limit)
        m = self.ep.scene.model
        act = [m.actuator(f"{follower}/thruster{i}").id for i in range(1, 6)]
        self.ctrlrange = m.actuator_ctrlrange[act]
        # N (or N m) per unit of action: the agent acts in [-1, 1], the loop in newtons
        self.scale = (self.bounds if self.action_mode == "wrench"
                      else np.abs(self.ctrlrange).max(axis=1)).astype(np.float64)
        self.obs_names = _core.observation_names(g.names, self.hull, g.payload)
        self.slack = np.zeros(n_runs, int)

    def spaces(self):
        obs = spaces.Box(-np.inf, np.inf, (len(self.obs_names),), np.float64)
        return obs, spaces.Box(-1.0, 1.0, self.scale.shape, np.float64)

    def observe(self):
        snap = _core.Snapshot(self.ep)
        return snap, _core.observe(self.ep, snap, self.hull)

    def act(self, actions: np.ndarray, act_space):
        """One period of every run with ``actions`` (n_runs, dim); returns step outputs."""
        ep = self.ep
        a = np.asarray(actions, dtype=np.float64).reshape(self.n_runs, -1)
        if a.shape[1] != act_space.shape[0]:
            raise ValueError(f"action must have {act_space.shape[0]} entries, got {a.shape[1]}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {a.tolist()}")
        low, high = act_space.low.astype(np.float64), act_space.high.astype(np.float64)
        clipped = np.any((a < low) | (a > high), axis=1)
        a = np.clip(a, low, high) * self.scale  # N, N m
        req = ep.decide()
        forces = None
        if self.action_mode == "wrench":
            req.horizontal[:, self.hull] = a
        else:
            forces = np.full((self.n_runs, ep.n_hulls, 5), np.nan)
            forces[:, self.hull] = a
        out = ep.apply(req, forces)
        diverged = ep.advance()
        self.slack = np.where(_core.all_slack(ep), self.slack + 1, 0)
        snap, obs = self.observe()
        terms = _core.reward_terms(ep, snap, self.hull, out.forces, self.weights)
        terminated, why = _core.endings(ep, snap, [self.hull], diverged, self.slack)
        truncated = (ep.steps >= ep.n_steps) & ~terminated
        info = {"reward_terms": {k: v for k, v in terms.items() if k != "reward"},
                "wrench_applied": out.wrench_applied[:, self.hull][:, SURGE_SWAY_YAW],
                "forces": out.forces[:, self.hull], "action_newtons": a, "action_clipped": clipped, "ended_because": why,
                "time_s": ep.steps * ep.period}
        return obs, terms["reward"], terminated, truncated, info


def _one(info: dict, i: int = 0) -> dict:
    out = {}
    for k, v in info.items():
        if isinstance(v, dict):
            out[k] = _one(v, i)
        elif isinstance(v, np.ndarray):
            out[k] = v[i].item() if v[i].ndim == 0 else v[i]
        elif isinstance(v, list):
            out[k] = v[i]
        else:
            out[k] = v
    return out


class FollowerFormationEnv(gymnasium.Env):
    """The agent flies one follower; see the module docstring for every space and argument."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(self, scenario="current", *, follower=None, action="wrench", reward_weights=None,
                 frame_skip=None, render_mode=None, width=640, height=480, camera="tracking"):
        _core.check_render_mode(render_mode, self.metadata)
        self._fly = _Flyer(scenario, follower, action, reward_weights, frame_skip, 1, None)
        self.scenario = self._fly.scenario
        self.frame_skip = self.scenario.substeps
        self.observation_space, self.action_space = self._fly.spaces()
        self.render_mode = render_mode
        self.metadata = dict(self.metadata, render_fps=round(1.0 / self.scenario.control_period))
        self._render_args = (int(width), int(height), camera)
        self._frames = None
        self._viewer = None
        self._started = False

    @property
    def observation_names(self) -> list[str]:
        return list(self._fly.obs_names)

    @property
    def action_scale(self) -> np.ndarray:
        """N (or N m) per unit of action, per entry: ``newtons = action * action_scale``."""
        return self._fly.scale.copy()

    @property
    def episode(self):
        """The :class:`lfmujoco.loop.Episode` underneath."""
        return self._fly.ep

    @property
    def flyer(self) -> _Flyer:
        """What flies the agent's hull: its scenario, hull index, action mode, action bounds
        and thrust limit, and the episode (what a policy built for this environment reads)."""
        return self._fly

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is None:
            seed = self.scenario.seed if not self._started else int(self.np_random.integers(2**31))
        self._started = True
        self._fly.ep.restart([np.random.SeedSequence(int(seed))])
        self._fly.slack[:] = 0
        _, obs = self._fly.observe()
        return obs[0], {"time_s": 0.0, "seed": int(seed)}

    def step(self, action):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        obs, reward, term, trunc, info = self._fly.act(np.asarray(action)[None], self.action_space)
        if self.render_mode == "human":
            self.render()
        info = _one(info)
        if (term[0] or trunc[0]) and self._fly.ep.geometry.payload:
            info["payload_verdict"] = _core.payload_verdict(self._fly.ep, 0)
        return obs[0], float(reward[0]), bool(term[0]), bool(trunc[0]), info

    def render(self):
        if self.render_mode is None:
            gymnasium.logger.warn("render() without a render_mode: pass render_mode='rgb_array' or 'human'")
            return None
        ep = self._fly.ep
        if self.render_mode == "human":
            if self._viewer is None:
                from lfmujoco.viewer import LiveViewer, require_viewer  # OpenGL and a display: only for "human"

                require_viewer()
                self._viewer = LiveViewer(ep.scene, scenario=self.scenario)
            self._viewer.on_step(ep.sim, int(ep.steps[0]))
            return None
        if self._frames is None:
            self._frames = _core.Frames(ep, self.scenario, *self._render_args)
        return self._frames.render(ep)

    def close(self):
        if self._frames is not None:
            self._frames.close()
            self._frames = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
        if self._fly is not None:
            self._fly.ep.sim.__exit__(None, None, None)
        super().close()


class FollowerFormationVectorEnv(gymnasium.vector.VectorEnv):
    """``num_envs`` copies of :class:`FollowerFormationEnv` stepped together on the batched
    engine (one ``mujoco.batch`` and one set of controllers for all of them).

    Copies that end are reset in the same step (``AutoresetMode.SAME_STEP``): the
    observation returned is the new episode's first; ``infos["final_obs"]`` and
    ``infos["final_info"]`` hold the last of the old one. Each copy's seed is spawned
    from the reset seed (``numpy.random.SeedSequence.spawn``).

    Parameters
    ----------
    num_envs : int
    nthread : int, optional
        Threads stepping the copies' physics (default: cores, at most ``num_envs``); the
        copies' results do not depend on it.
    **kwargs
        As :class:`FollowerFormationEnv` (``render_mode`` may be ``"rgb_array"``: copy 0).
    """

    metadata = {"autoreset_mode": gymnasium.vector.AutoresetMode.SAME_STEP, "render_modes": ["rgb_array"]}

    def __init__(self, num_envs: int = 2, scenario="current", *, follower=None, action="wrench",
                 reward_weights=None, frame_skip=None, render_mode=None, width=640, height=480, camera="tracking",
                 nthread=None):
        self.num_envs = validation.integer(num_envs, "num_envs", minimum=1)
        _core.check_render_mode(render_mode, self.metadata)
        nthread = min(self.num_envs, os.cpu_count() or 1) if nthread is None else validation.integer(
            nthread, "nthread", minimum=1)
        scenario = _core.load(scenario)
        if scenario.estimation.enabled and scenario.estimation.moving_average > 0:
            raise ValueError("estimation.moving_average must be 0 in a vector environment: its copies restart on "
                             "their own, and the moving average cannot restart one run of a batch")
        self._fly = _Flyer(scenario, follower, action, reward_weights, frame_skip, self.num_envs, None, nthread)
        single_obs, single_act = self._fly.spaces()
        self.single_observation_space, self.single_action_space = single_obs, single_act
        self.observation_space = gymnasium.vector.utils.batch_space(single_obs, self.num_envs)
        self.action_space = gymnasium.vector.utils.batch_space(single_act, self.num_envs)
        self.render_mode = render_mode
        self._render_args = (int(width), int(height), camera)
        self._frames = None
        self._seed_root = None
        self._spawned = 0

    def _seeds(self, n: int):
        seqs = self._seed_root.spawn(n)
        return seqs

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None or self._seed_root is None:
            self._seed_root = np.random.SeedSequence(int(seed if seed is not None else self._fly.scenario.seed))
        # an unseeded reset goes on with the root's next children: new episodes, reproducibly
        self._fly.ep.restart(self._seeds(self.num_envs))
        self._fly.slack[:] = 0
        _, obs = self._fly.observe()
        return obs, {}

    def step(self, actions):
        if self._seed_root is None:
            raise RuntimeError("call reset() before step()")
        obs, reward, term, trunc, info = self._fly.act(actions, self.single_action_space)
        done = term | trunc
        if done.any():
            info["final_obs"] = np.where(done[:, None], obs, 0.0).astype(np.float64)
            info["final_info"] = {"ended_because": [w if d else None for w, d in zip(info["ended_because"], done)]}
            seeds = [None] * self.num_envs
            new = iter(self._seeds(int(done.sum())))
            for r in np.flatnonzero(done):
                seeds[r] = next(new)
            self._fly.ep.reset_runs(done, seeds)
            self._fly.slack[done] = 0
            _, fresh = self._fly.observe()
            obs = np.where(done[:, None], fresh, obs)
        info["ended_because"] = np.array([w or "" for w in info["ended_because"]])
        return obs, reward.astype(np.float64), term, trunc, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._frames is None:
            self._frames = _core.Frames(self._fly.ep, self._fly.scenario, *self._render_args)
        return self._frames.render(self._fly.ep)

    def close_extras(self, **kwargs):
        if self._frames is not None:
            self._frames.close()
        self._fly.ep.sim.__exit__(None, None, None)
