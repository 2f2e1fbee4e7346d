"""What each follower heard of the hull it follows, and how well it knew it.

Per follower, with a real link or the followers' own navigation (:mod:`lfmujoco.knowledge`):

- ``link``: messages ``sent`` to it, ``delivered`` and ``lost``; the age of its newest
  information about its target, its mean and largest (``age_mean_s``, ``age_max_s``);
  ``longest_gap_s``, the longest time between two deliveries (the start, when every
  follower knows its target by plan, counts as one; the end of the run closes the
  last gap); and ``heard``, false when nothing reached it: it flew on its prediction;
- ``target_estimate_rmse``: the RMS error of its estimate of its target against the
  target's true state, ``x_m``, ``y_m``, ``psi_deg``, ``u_mps``, ``v_mps``;
- ``own_estimate_rmse``: the same of its estimate of itself (the truth without its own
  navigation: zeros).

Sent = delivered + lost + those still on their way when the run ends.
"""

from __future__ import annotations

import numpy as np

from lfmujoco.kinematics import wrap_angle
from lfmujoco.knowledge import needed
from lfmujoco.metrics.group import Group, SummaryRow, degrees, floats
from lfmujoco.metrics.running import RunLength, RunningMax, RunningMean, RunningRMS

__all__ = ["FollowerLink"]


def _rmse(values) -> dict:
    e = floats(values)
    return {"x_m": e[0], "y_m": e[1], "psi_deg": degrees(e[2]), "u_mps": e[3], "v_mps": e[4]}


class FollowerLink(Group):
    """The link and the estimates of every follower (parameters: :class:`Group`)."""

    cell_stats = {
        "m.followers.*.link.age_mean_s": "max",
        "m.followers.*.link.longest_gap_s": "max",
        "m.followers.*.link.lost": "max",
        "m.followers.*.target_estimate_rmse.x_m": "max",
        "m.followers.*.target_estimate_rmse.y_m": "max",
    }

    summary_rows = (  # each follower's, after its station keeping (section 20)
        SummaryRow("{follower} age of information, mean (s)", "followers.*.link.age_mean_s", (20, 10)),
        SummaryRow("{follower} longest gap between messages (s)", "followers.*.link.longest_gap_s", (20, 11)),
        SummaryRow("{follower} estimate of its target, error x (m)", "followers.*.target_estimate_rmse.x_m", (20, 12)),
        SummaryRow("{follower} estimate of its target, error y (m)", "followers.*.target_estimate_rmse.y_m", (20, 13)),
    )

    @classmethod
    def applies(cls, scenarios, geometries) -> bool:
        return geometries[0].n_hulls > 1 and needed(scenarios[0])

    def __init__(self, scenarios, geometries, clock):
        super().__init__(scenarios, geometries, clock)
        R, F = self.n_runs, self.n_followers
        self.targets = np.asarray(geometries[0].targets[1:])  # the hull each follower follows
        self.sent = np.zeros((R, F), int)  # messages that left for each follower
        self.delivered = np.zeros((R, F), int)  # messages that reached it
        self.lost = np.zeros((R, F), int)  # messages the channel lost
        self.age = RunningMean((R, F))  # s, age of the newest information, per period
        self.age_max = RunningMax((R, F))  # s
        self.silence = RunLength((R, F))  # periods without a delivery
        self.target_rms = RunningRMS((R, F, 5))  # m, m, rad, m/s, m/s: estimate of the target
        self.own_rms = RunningRMS((R, F, 5))  # the same of itself

    def update(self, record, mask) -> None:
        fol = record["follower"]  # (R, T, F)
        hull = record["hull"]
        m = mask[..., None]
        self.sent += (fol["sent"] & m).sum(axis=1)
        self.delivered += np.where(m, fol["delivered"], 0).sum(axis=1)
        self.lost += (fol["lost"] & m).sum(axis=1)
        self.age.update(fol["age_s"], mask)
        self.age_max.update(fol["age_s"], mask)
        self.silence.update(fol["delivered"] == 0, mask)
        for stat, truth_of in ((self.target_rms, self.targets), (self.own_rms, np.arange(1, self.n_hulls))):
            truth = np.concatenate([hull["eta"][:, :, truth_of], hull["nu"][:, :, truth_of]], axis=-1)
            est = fol["target_estimate" if stat is self.target_rms else "own_estimate"]
            err = (est - truth)[..., :5]
            err[..., 2] = wrap_angle(err[..., 2])
            stat.update(err, mask)

    def result(self, r: int, status: str) -> dict:
        dt = self.clock.dt
        followers = []
        for i in range(self.n_followers):
            gap = (self.silence.longest[r, i] + 1) * dt  # the start counts as a delivery
            followers.append({
                "link": {"sent": int(self.sent[r, i]), "delivered": int(self.delivered[r, i]),
                         "lost": int(self.lost[r, i]), "age_mean_s": float(self.age.value()[r, i]),
                         "age_max_s": float(self.age_max.value()[r, i]), "longest_gap_s": float(gap),
                         "heard": bool(self.delivered[r, i] > 0)},
                "target_estimate_rmse": _rmse(self.target_rms.value()[r, i]),
                "own_estimate_rmse": _rmse(self.own_rms.value()[r, i]),
            })
        return {"followers": followers}
