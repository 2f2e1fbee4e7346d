"""How much do the ropes' own weight and drag move the payload? A lumped estimate (docs/payload.md).

The ropes are massless in lfmujoco. This script runs a scenario twice through the same
loop (:class:`lfmujoco.loop.Episode`): as it is, and with each rope's weight in water and
its normal drag added as loads, lumped half at each of its ends (the rope as one
segment): each control period the load of each taut or slack rope is computed from the
relative flow at its midpoint (the sea current less the mean of its two ends' velocities),
its component normal to the rope, 0.5 rho C_D d L |v_n| v_n, and its weight in water per
metre times its length, and held over the period through ``xfrc_applied`` (the payload's
half at its padeye, with the moment about its centre of mass; each hull's half at its
centre). It prints the payload's tilt, each cable's angle deviation and tension, both ways.

    python examples/rope_loads.py current

A lumped, one-segment rope: not the segmented rope that issue 26's item 5 describes (its
shape, and the loads along it, are not modelled), so read it as an order of magnitude.
"""

from __future__ import annotations

import argparse

import numpy as np

from lfmujoco import kinematics
from lfmujoco.loop import Episode
from lfmujoco.scenario import load_scenario

RHO = 1025.0  # kg/m^3, sea water
CD = 1.2  # a circular cylinder normal to the flow, Re 1e3-1e4
WET_MASS_PER_M = 0.115 * (1 - RHO / 1380.0)  # kg/m: 12 mm polyester, 0.115 kg/m in air, 1380 kg/m^3


class RopeLoads:
    """The ropes' lumped loads, written into ``xfrc_applied`` after each period's disturbance."""

    def __init__(self, ep, diameter: float):
        sim, m = ep.sim, ep.scene.model
        self.ep, self.d = ep, diameter
        self.lengths = np.array([g.cable_lengths for g in ep.geometries])  # (n_runs, n_hulls)
        self.pay = sim._body_id["payload"]
        self.hulls = [sim._body_id[h] for h in sim.hulls]
        self.ipos = m.body_ipos[m.body("payload/container").id].copy()  # the centre of mass in the body frame

    def loads(self):
        """(payload force, payload torque (world), hull forces (n_runs, n_hulls, 3)), N, N m."""
        sim = self.ep.sim
        vec = sim.cable_vectors()  # (n, H, 3) padeye -> hull site
        L = np.linalg.norm(vec, axis=-1, keepdims=True)
        t = vec / np.maximum(L, 1e-9)
        v_pay = sim.payload_velocity()[:, None, :]
        v_hull = np.stack([sim.qvel(h)[:, :3] for h in sim.hulls], axis=1)
        v_rel = sim.current[:, None, :] - 0.5 * (v_pay + v_hull)
        v_n = v_rel - np.sum(v_rel * t, axis=-1, keepdims=True) * t
        length = self.lengths[..., None]
        drag = 0.5 * RHO * CD * self.d * length * np.linalg.norm(v_n, axis=-1, keepdims=True) * v_n
        weight = np.zeros_like(drag)
        weight[..., 2] = -WET_MASS_PER_M * length[..., 0] * 9.807
        half = 0.5 * (drag + weight)  # (n, H, 3), each end's share
        padeye = sim._site_xpos[:, sim._padeyes]  # (n, H, 3)
        q = sim.qpos("payload")
        com = q[:, :3] + np.einsum("nij,j->ni", kinematics.quat_to_mat(q[:, 3:7]), self.ipos)
        force = half.sum(axis=1)
        torque = np.cross(padeye - com[:, None, :], half).sum(axis=1)
        return force, torque, half

    def apply(self):
        xf = self.ep.sim._xfrc
        force, torque, half = self.loads()
        xf[:, self.pay, :3], xf[:, self.pay, 3:] = force, torque
        noisy = self.ep.team.noise is not None
        for i, b in enumerate(self.hulls):
            if i == 0 and noisy:  # the leader's x, y force and yaw moment are the disturbance's: add to them
                xf[:, b, :2] += half[:, i, :2]
                xf[:, b, 2] = half[:, i, 2]
            else:
                xf[:, b, :3] = half[:, i]


def run(sc, ropes: bool) -> dict:
    ep = Episode([sc], log=None)
    with ep:
        loads = RopeLoads(ep, sc.cables.diameter_m) if ropes else None
        while not ep.done:
            ep.apply(ep.decide())
            if loads is not None:
                loads.apply()
            ep.advance()
    return ep.finish()[0].metrics


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--duration", type=float, help="s (default: the scenario's)")
    args = ap.parse_args(argv)
    sc = load_scenario(args.scenario).replace(seed=args.seed)
    if args.duration is not None:
        sc = sc.replace(duration=args.duration)
    a, b = run(sc, False), run(sc, True)
    pa, pb = a["payload"], b["payload"]
    print("| quantity | massless ropes | with the ropes' weight and drag (lumped) | change |\n|---|---|---|---|")
    print(f"| payload max tilt (deg) | {pa['max_tilt_deg']:.2f} | {pb['max_tilt_deg']:.2f} | "
          f"{pb['max_tilt_deg'] - pa['max_tilt_deg']:+.2f} deg |")
    print(f"| cable angle, greatest deviation (deg) | {pa['cable_angle_deviation_deg']:.2f} | "
          f"{pb['cable_angle_deviation_deg']:.2f} | {pb['cable_angle_deviation_deg'] - pa['cable_angle_deviation_deg']:+.2f} deg |")
    for i, (ca, cb) in enumerate(zip(pa["cables"], pb["cables"])):
        ma, mb = pa["mean_tension_N"][i], pb["mean_tension_N"][i]
        print(f"| {ca['hull']}'s cable: mean tension (N) | {ma:.2f} | {mb:.2f} | {mb / ma - 1:+.1%} |")
        print(f"| {ca['hull']}'s cable: peak tension (N) | {ca['peak_N']:.0f} | {cb['peak_N']:.0f} | "
              f"{cb['peak_N'] / ca['peak_N'] - 1:+.1%} |")
        print(f"| {ca['hull']}'s cable: slack time | {ca['slack_fraction']:.1%} | {cb['slack_fraction']:.1%} | |")


if __name__ == "__main__":
    main()
