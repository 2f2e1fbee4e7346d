"""What the environments share: observations, rewards and endings of a hull, read from
an :class:`lfmujoco.loop.Episode` (the same loop the CLI runs)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from lfmujoco import validation
from lfmujoco.controllers.allocation import HORIZONTAL
from lfmujoco.controllers.formation import desired_follower_pose, formation_state
from lfmujoco.kinematics import earth_to_body, wrap_angle
from lfmujoco.metrics import STABILITY
from lfmujoco.metrics.payload import Payload
from lfmujoco.scenario import Scenario, ScenarioError, load_scenario

__all__ = ["load", "observation_names", "observe", "reward_terms", "endings", "payload_verdict", "wrench_bounds",
           "Frames", "REWARD_DEFAULTS", "LOST_STATION_M", "PAYLOAD_LOST_TILT_DEG", "VERDICT_KEYS"]

#: Reward weights: reward = w_station * station + w_payload * payload - w_thrust * thrust.
REWARD_DEFAULTS = {"station": 1.0, "payload": 1.0, "thrust": 0.1}
LOST_STATION_M = 20.0  # m from station: the follower is lost, the episode ends
PAYLOAD_LOST_TILT_DEG = 45.0  # deg: the payload is lost (tipped over)
PAYLOAD_LOST_SLACK_S = 5.0  # s with every cable slack: the payload is lost
#: The payload's verdicts an episode's last ``info["payload_verdict"]`` holds (lfmujoco.metrics.payload).
VERDICT_KEYS = ("safe", "stable", "rigging_ok", "reasons", "rigging_reasons")


def load(scenario) -> Scenario:
    """A Scenario from a name, a path or a Scenario; the scenario's variants are refused."""
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if sc.variant:
        raise ScenarioError(f"scenario {sc.name!r} has [[variant]] tables; pick one with sc.variants()")
    return sc


def observation_names(names: tuple[str, ...], hull: int, payload: bool) -> list[str]:
    """The names of an agent's observation entries, in order."""
    if hull == 0:
        own = ["x", "y", "psi", "u", "v", "r"]
        other = ["ref_x", "ref_y", "ref_psi", "ref_x_dot", "ref_y_dot", "ref_psi_dot"]
        err = ["error_surge", "error_sway", "error_psi"]
    else:
        own = ["x", "y", "psi", "u", "v", "r"]
        other = ["target_x", "target_y", "target_psi", "target_u", "target_v", "target_r"]
        err = ["formation_error_lambda_x", "formation_error_lambda_y", "formation_error_psi"]
    out = own + other + err
    if payload:
        out += [f"tension_{h}" for h in names] + ["payload_tilt"]
    return out


class Snapshot:
    """The state an agent acts on at this period: every hull's pose and velocity, each
    hull as its followers know it (the truth, or the leader's last KF estimate), and the
    leader's reference."""

    def __init__(self, ep):
        st = ep.sim.hull_states()
        self.eta, self.nu = st.eta, st.nu
        self.told_eta, self.told_nu = self.eta, self.nu
        if ep.leader_told and ep.team.kf is not None:
            x = np.broadcast_to(ep.team.kf.x, (ep.n_runs, 6))
            self.told_eta, self.told_nu = self.eta.copy(), self.nu.copy()
            self.told_eta[:, 0], self.told_nu[:, 0] = x[:, :3], x[:, 3:]
        ks = ep.steps
        if bool((ks == ks[0]).all()):
            self.reference, self.reference_velocity = ep.reference.at(int(ks[0]))
        else:
            self.reference, self.reference_velocity = ep.reference.at_each(ks)
        if ep.geometry.payload:
            self.tensions = ep.sim.cable_tensions()
            self.payload_tilt = ep.sim.body_state("payload").tilt
        self.desired = None
        if ep.n_followers:
            self.desired = desired_follower_pose(self.eta[:, ep.team.targets], ep.chi_d)


def observe(ep, snap: Snapshot, hull: int) -> np.ndarray:
    """(n_runs, dim) observation of ``hull`` in every run, float64 (see observation_names)."""
    eta, nu = snap.eta[:, hull], snap.nu[:, hull]
    if hull == 0:
        other = np.concatenate([snap.reference, snap.reference_velocity], axis=1)
        e_xy = earth_to_body(eta[:, 2], snap.reference[:, :2] - eta[:, :2])
        err = np.concatenate([e_xy, wrap_angle(snap.reference[:, 2] - eta[:, 2])[:, None]], axis=1)
    else:
        t = ep.team.targets[hull - 1]
        other = np.concatenate([snap.told_eta[:, t], snap.told_nu[:, t]], axis=1)
        err = formation_state(snap.told_eta[:, t], eta) - ep.chi_d[:, hull - 1]
        err[:, 2] = wrap_angle(err[:, 2])
    parts = [eta, nu, other, err]
    if ep.geometry.payload:
        parts += [snap.tensions, snap.payload_tilt[:, None]]
    return np.concatenate(parts, axis=1).astype(np.float64)


def station_error(ep, snap: Snapshot, hull: int) -> tuple[np.ndarray, np.ndarray]:
    """(distance m, heading error rad) of a follower from its station (eq. 34 from the
    true pose of the hull it follows), or of the leader from its reference."""
    eta = snap.eta[:, hull]
    want = snap.reference if hull == 0 else snap.desired[:, hull - 1]
    return np.linalg.norm(eta[:, :2] - want[:, :2], axis=1), np.abs(wrap_angle(eta[:, 2] - want[:, 2]))


def reward_terms(ep, snap: Snapshot, hull: int, forces: np.ndarray, weights: dict) -> dict:
    """The reward of ``hull`` in every run after a period, and its terms (each (n_runs,)).

    - ``station`` = -(distance from station, m) - (heading error, rad) x 1 m/rad;
    - ``payload`` = -(payload tilt, rad) x 5 (0 without a payload);
    - ``thrust`` = mean over the hull's five thrusters of (force / limit)^2.

    reward = w_station station + w_payload payload - w_thrust thrust.
    """
    dist, head = station_error(ep, snap, hull)
    station = -(dist + head)
    payload = -5.0 * snap.payload_tilt if ep.geometry.payload else np.zeros(ep.n_runs)
    thrust = np.mean(np.square(forces[:, hull] / ep.sim.thrust_limit), axis=1)
    reward = weights["station"] * station + weights["payload"] * payload - weights["thrust"] * thrust
    return {"reward": reward, "station": station, "payload": payload, "thrust": thrust,
            "station_error_m": dist, "heading_error_rad": head}


def endings(ep, snap: Snapshot, hulls, diverged: list[int], slack_steps: np.ndarray) -> tuple[np.ndarray, list]:
    """(terminated (n_runs,), reasons): divergence, a contact, a lost payload or hull."""
    done = np.zeros(ep.n_runs, bool)
    why: list = [None] * ep.n_runs
    for r in diverged:
        done[r], why[r] = True, f"diverged ({ep.reasons[r]})"
    sim = ep.sim
    if ep.n_followers:
        contact = sim.hull_clearances().min(axis=1) <= 0.0
        for r in np.flatnonzero(contact & ~done):
            done[r], why[r] = True, "hull contact"
    if ep.geometry.payload:
        touch = sim.payload_clearances().min(axis=1) <= 0.0
        for r in np.flatnonzero(touch & ~done):
            done[r], why[r] = True, "payload touched a hull"
        tilt = np.degrees(snap.payload_tilt)
        for r in np.flatnonzero((tilt > PAYLOAD_LOST_TILT_DEG) & ~done):
            done[r], why[r] = True, f"payload lost (tilt {tilt[r]:.0f} deg)"
        for r in np.flatnonzero((slack_steps * ep.period > PAYLOAD_LOST_SLACK_S) & ~done):
            done[r], why[r] = True, "payload lost (every cable slack)"
    for h in hulls:
        if h == 0:
            continue
        dist, _ = station_error(ep, snap, h)
        for r in np.flatnonzero((dist > LOST_STATION_M) & ~done):
            done[r], why[r] = True, f"{ep.geometry.names[h]} lost its station ({dist[r]:.0f} m)"
    return done, why


def payload_verdict(ep, r: int) -> dict | None:
    """Run ``r``'s payload verdicts over its episode so far, as the CLI's ``metrics.json``
    says them (:data:`VERDICT_KEYS`), or None without a payload.

    The records still buffered are handed to the metrics first; the episode is meant to
    have ended (a vector environment's copies, restarted on their own, share one set of
    metrics, so this is for the single-episode environments)."""
    if not ep.geometry.payload:
        return None
    ep.writer.flush()
    group = next(g for g in ep.metrics.groups if isinstance(g, Payload))
    p = group.result(r, ep.status[r])["payload"]
    return {k: p[k] for k in VERDICT_KEYS}


def all_slack(ep) -> np.ndarray:
    """(n_runs,) whether every cable is slack now."""
    if not ep.geometry.payload:
        return np.zeros(ep.n_runs, bool)
    length = np.linalg.norm(ep.sim.cable_vectors(), axis=-1)
    return (length < ep.geometry.cable_lengths[None] - STABILITY["slack_m"]).all(axis=1)


def wrench_bounds(matrix: np.ndarray, limit: float) -> np.ndarray:
    """Per component (surge N, sway N, yaw N m): the largest magnitude the horizontal
    thrusters reach for that component alone (each pushing its own way, at the limit)."""
    rows, cols = HORIZONTAL
    block = matrix[np.ix_(rows, cols)]
    return np.abs(block).sum(axis=1) * limit


def with_frame_skip(sc: Scenario, frame_skip) -> Scenario:
    """``sc`` with a control period of ``frame_skip`` physics timesteps (an integer >= 1),
    or as it is for ``None``."""
    if frame_skip is None:
        return sc
    frame_skip = validation.integer(frame_skip, "frame_skip", minimum=1)
    return sc.replace(control_period=float(frame_skip) * sc.timestep)


def check_render_mode(render_mode, metadata: dict):
    """``render_mode`` if it is None or one of ``metadata["render_modes"]`` (Gymnasium's
    convention), else a ValueError naming it and the modes offered."""
    allowed = list(metadata["render_modes"])
    if render_mode is not None and render_mode not in allowed:
        raise ValueError(f"render_mode must be one of {allowed} or None, got {render_mode!r}")
    return render_mode


def check_weights(weights) -> dict:
    """REWARD_DEFAULTS with the given ``reward_weights`` (each a finite number >= 0) in place."""
    out = dict(REWARD_DEFAULTS)
    for k, v in (weights or {}).items():
        if k not in REWARD_DEFAULTS:
            raise ValueError(f"reward_weights keys must be among {sorted(REWARD_DEFAULTS)}, got {k!r}")
        out[k] = validation.non_negative(v, f"reward_weights[{k!r}]")
    return out


class Frames:
    """Offscreen frames of run 0 of an episode, with the video's physics drawn in (no overlay
    text): what ``render()`` returns in ``"rgb_array"`` mode, for either environment."""

    def __init__(self, ep, scenario, width, height, camera):
        from lfmujoco.render import VideoRecorder  # OpenGL: only when an environment renders

        self._tmp = tempfile.TemporaryDirectory()
        self.rec = VideoRecorder(ep.sim, Path(self._tmp.name) / "unused.mp4", resolution=(width, height),
                                 camera=camera, scenario=scenario, overlay=False, progress=False, quiet=True)
        self.rec.start(ep.sim)

    def render(self, ep) -> np.ndarray:
        data = ep.sim.data(0)
        self.rec.painter.record(data)
        return self.rec.render_frame(data).copy()

    def close(self):
        self.rec.close()
        self._tmp.cleanup()
