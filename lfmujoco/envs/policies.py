"""Policies for the environments: the project's own follower controller, a controller of
the protocol (the LQR, or a plug-in), and a random one.

:class:`ControllerPolicy` flies a follower with the same controller the scenario gives
it (its method, gains, gain reading, derivative filter and anti-windup), from the
environment's observation. Driving :class:`~lfmujoco.envs.follower.FollowerFormationEnv`
with it reproduces the scenario's run, a check that the environment is the CLI's
simulator and not a second one.

Example
-------
>>> import gymnasium, lfmujoco.envs
>>> from lfmujoco.envs.follower import FollowerFormationEnv
>>> from lfmujoco.envs.policies import ControllerPolicy
>>> env = FollowerFormationEnv("nominal", frame_skip=10)
>>> policy = ControllerPolicy(env)
>>> obs, info = env.reset(seed=0)
>>> for _ in range(5):
...     obs, reward, terminated, truncated, info = env.step(policy(obs, info))
>>> bool(reward < 0)
True
>>> env.close()
"""

from __future__ import annotations

import numpy as np

from lfmujoco.controllers.follower import FollowerMethod1, FollowerMethod2, FollowerMethod3, StationKeeping
from lfmujoco.controllers.formation import FormationController
from lfmujoco.controllers.pid import PID
from lfmujoco.controllers.protocol import ControllerContext, resolve_controller, validate_params
from lfmujoco.geometry import team_geometry
from lfmujoco.params import MINERVA

__all__ = ["ControllerPolicy", "ProtocolPolicy", "RandomPolicy"]


class ControllerPolicy:
    """The scenario's follower controller as a policy for a ``"wrench"`` environment.

    Parameters
    ----------
    env : FollowerFormationEnv
    """

    def __init__(self, env):
        fly = env.unwrapped.flyer
        if fly.action_mode != "wrench":
            raise ValueError("ControllerPolicy gives wrenches: make the environment with action='wrench'")
        sc = fly.scenario
        f = sc.follower
        g = team_geometry(sc)
        cls = {1: FollowerMethod1, 2: FollowerMethod2, 3: FollowerMethod3}[f.method]
        if not f.formation_control:
            cls = StationKeeping
        axes = () if cls is FollowerMethod1 else (2,)
        pid = PID(np.array(f.kp), np.array(f.ki), np.array(f.kd), sc.control_period, first_step=f.first_step,
                  derivative_filter_tau=f.derivative_filter_tau or None, angle_axes=axes,
                  anti_windup=f.anti_windup)
        self.controller = cls(pid, FormationController(np.array(sc.formation.k), g.offsets[fly.hull]),
                              output=f.output, mass=MINERVA.planar_mass)
        self.bounds = fly.bounds
        self._stepped = False

    def reset(self) -> None:
        self.controller.reset()
        self._stepped = False

    def __call__(self, obs, info=None) -> np.ndarray:
        """The action (the wrench over the action scale) for observation ``obs``; ``info``
        of the last step gives the delivered wrench (anti-windup)."""
        if info is not None and "wrench_applied" in info and self._stepped:
            self.controller.feedback(np.asarray(info["wrench_applied"], dtype=float))
        if info is not None and "wrench_applied" not in info:  # a reset's info: a new episode
            self.reset()
        obs = np.asarray(obs, dtype=float)
        own_eta, own_nu, tgt_eta, tgt_nu = obs[0:3], obs[3:6], obs[6:9], obs[9:12]
        wrench = self.controller.step(tgt_eta, tgt_nu, own_eta, own_nu)
        self._stepped = True
        return (wrench / self.bounds).astype(np.float64)


class RandomPolicy:
    """Uniform random actions from the action space (a baseline, and a smoke test)."""

    def __init__(self, action_space, seed: int | None = None):
        self.space = action_space
        self.space.seed(seed)

    def __call__(self, obs=None, info=None):
        return self.space.sample()


class ProtocolPolicy:
    """A follower controller of the protocol (:mod:`lfmujoco.controllers.protocol`) as a
    policy for a ``"wrench"`` environment: the LQR, or a plug-in, flies the agent's hull.

    Parameters
    ----------
    env : FollowerFormationEnv
    controller : str, optional
        ``"lqr"`` or ``"package.module:Class"``; default the scenario's
        ``follower.controller`` (for the PID's, use :class:`ControllerPolicy`).
    params : dict, optional
        The controller's parameters, checked by its own schema; default the scenario's
        ``[follower]`` keys when ``controller`` is the scenario's, else none (its defaults).

    Raises
    ------
    ValueError
        If the environment's action is not ``"wrench"``, or the controller is ``"pid"``.
    lfmujoco.controllers.protocol.ProtocolError
        If the controller cannot be imported or does not follow the protocol.
    lfmujoco.controllers.protocol.ControllerParamsError
        If a parameter is refused; the message names it.
    """

    def __init__(self, env, controller: str | None = None, params: dict | None = None):
        fly = env.unwrapped.flyer
        if fly.action_mode != "wrench":
            raise ValueError("ProtocolPolicy gives wrenches: make the environment with action='wrench'")
        sc = fly.scenario
        name = sc.follower.controller if controller is None else controller
        if name == "pid":
            raise ValueError("controller must be 'lqr' or 'package.module:Class' (the PID's policy is "
                             "ControllerPolicy), got 'pid'")
        cls = resolve_controller(name, "follower", "controller")
        if params is None:
            params = sc.follower.controller_params() if name == sc.follower.controller else {}
        chi = np.asarray(team_geometry(sc).offsets[fly.hull], dtype=float).reshape(1, 1, 3)
        context = ControllerContext("follower", sc.control_period, 1, 1, MINERVA.planar_mass,
                                    MINERVA.planar_linear_damping, MINERVA.planar_quadratic_damping,
                                    fly.limit, np.asarray(fly.ep.matrix), chi)
        self.controller = cls(validate_params(cls, dict(params)), context)  # one run, one follower
        self.bounds = fly.bounds
        self._stepped = False

    def reset(self) -> None:
        self.controller.reset_rows(np.ones(1, dtype=bool))
        self._stepped = False

    def __call__(self, obs, info=None) -> np.ndarray:
        """The action (the wrench over the action scale) for observation ``obs``; ``info``
        of the last step gives the delivered wrench (``feedback``) and the time."""
        if info is not None and "wrench_applied" in info and self._stepped:
            self.controller.feedback(np.asarray(info["wrench_applied"], dtype=float).reshape(1, 1, 3))
        if info is not None and "wrench_applied" not in info:  # a reset's info: a new episode
            self.reset()
        obs = np.asarray(obs, dtype=float)
        own_eta, own_nu, tgt_eta, tgt_nu = (obs[i:i + 3].reshape(1, 1, 3) for i in (0, 3, 6, 9))
        t = np.array([float((info or {}).get("time_s", 0.0))])
        wrench = self.controller.step(tgt_eta, tgt_nu, own_eta, own_nu, t=t)[0, 0]
        self._stepped = True
        return (wrench / self.bounds).astype(np.float64)
