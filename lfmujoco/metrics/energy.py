"""What every hull's thrusters cost to run: electrical energy, mean and peak power, and
how often they reverse.

The electrical power of one thruster follows from the force it delivers through
actuator-disk momentum theory (Rankine 1865, Froude 1889: the ideal power of a disk of
area A giving thrust F in still water is P = |F|^1.5 / sqrt(2 rho A)), scaled to a
published thruster:

    P(F) = P_max (|F| / F_max)^1.5

with F_max and P_max the forward thrust and the electrical power at full throttle. No
data sheet gives the power of Minerva's own thrusters, so the curve is that of Blue
Robotics' T200 scaled up at the same disk loading (F / A, the same propeller design
made bigger): with A proportional to F_max, momentum theory gives P_max proportional to
F_max, so

    P_max = P_T200 * F_max / F_T200,

T200 at 16 V (Blue Robotics, "T200 Thruster" technical details,
https://bluerobotics.com/store/thrusters/t100-t200-thrusters/t200-thruster-r2-rp/):
5.25 kgf (51.5 N) forward at 390 W. Minerva's F_max is the 340 N maximum thrust the
paper cites (Lysdahl 2010, paper Sec. 3): P_max = 2,575 W per thruster. Scaling at
equal disk loading is our choice (the simplest similarity rule momentum theory
offers); the exponent 1.5 is momentum theory's, and the T200's own curve follows it
within its data's scatter. Reverse thrust costs the same power per |F| here (the T200
gives less reverse thrust per watt; the power curve is the forward one).

The force is the one delivered (``forces`` of the record), held over each control
period: the energy of a period is P(F) dt.

A **reversal** is a thruster's delivered force changing sign (zero does not count as a
sign: +, 0, - is one reversal). Each reversal stops and restarts a propeller, which
wears the thruster and costs its transient energy (not modelled).

Keys, per hull (``leader`` and each of ``followers``) of ``metrics.json``:
``energy_Wh``, ``power_mean_W``, ``power_peak_W`` (the hull's five thrusters summed),
``reversals_per_min`` (the hull's five thrusters together, per minute of run) and
``energy_per_thruster_Wh``; where the run has ``[[faults]]``, ``degraded``: each of
the hull's faults (thruster, kind, from_s, known), so that a verdict says which hull was
degraded and when.

Example
-------
>>> round(float(electrical_power(51.485, f_max=51.485, p_max=390.0)), 6)
390.0
>>> round(float(electrical_power(MINERVA_F_MAX_N)), 1)
2575.6
"""

from __future__ import annotations

import numpy as np

from lfmujoco.geometry import n_thrusters
from lfmujoco.metrics.group import Group, SummaryRow, floats
from lfmujoco.metrics.running import RunningMax, RunningMean

__all__ = ["Energy", "electrical_power", "T200_THRUST_N", "T200_POWER_W", "MINERVA_F_MAX_N", "MINERVA_P_MAX_W"]

G0 = 9.80665  # m/s^2, standard gravity: kgf -> N
T200_THRUST_N = 5.25 * G0  # N, T200 forward thrust at 16 V, full throttle [T200 technical details]
T200_POWER_W = 390.0  # W, T200 electrical power at 16 V, full throttle [T200 technical details]
MINERVA_F_MAX_N = 340.0  # N, Minerva's maximum thrust [paper Sec. 3, citing Lysdahl 2010]
MINERVA_P_MAX_W = T200_POWER_W * MINERVA_F_MAX_N / T200_THRUST_N  # W, the T200 at equal disk loading (our choice)
MOMENTUM_EXPONENT = 1.5  # P ~ |F|^1.5, actuator-disk momentum theory
N_THRUSTERS = 5  # per hull (models/minerva.xml)


def electrical_power(force, *, f_max: float = MINERVA_F_MAX_N, p_max: float = MINERVA_P_MAX_W) -> np.ndarray:
    """Electrical power (W) of a thruster delivering ``force`` (N): ``p_max (|F| / f_max)^1.5``.

    Parameters
    ----------
    force : array_like
        N, any shape.
    f_max, p_max : float
        N and W: the full-throttle forward thrust and its electrical power.
    """
    return p_max * (np.abs(np.asarray(force, dtype=float)) / f_max) ** MOMENTUM_EXPONENT


class Energy(Group):
    """Energy, power and reversals of every hull's thrusters (parameters: :class:`Group`)."""

    # every hull's column, leader and followers alike ("*" also spans "followers.0")
    cell_stats = {"m.*.energy_Wh": "max", "m.*.power_peak_W": "max", "m.*.reversals_per_min": "max"}
    summary_rows = (
        SummaryRow("leader thruster energy (Wh)", "leader.energy_Wh", (10, 6)),
        SummaryRow("leader peak power (W)", "leader.power_peak_W", (10, 7)),
        SummaryRow("leader thrust reversals (1/min)", "leader.reversals_per_min", (10, 8)),
        SummaryRow("{follower} thruster energy (Wh)", "followers.*.energy_Wh", (20, 21)),
        SummaryRow("{follower} peak power (W)", "followers.*.power_peak_W", (20, 22)),
        SummaryRow("{follower} thrust reversals (1/min)", "followers.*.reversals_per_min", (20, 23)),
    )

    def __init__(self, scenarios, geometries, clock):
        super().__init__(scenarios, geometries, clock)
        R, H = self.n_runs, self.n_hulls
        N_THRUSTERS = n_thrusters(scenarios[0])  # noqa: N806: per hull, 5 for Minerva's
        self.names = geometries[0].names  # the hulls, the leader first
        self.energy = np.zeros((R, H, N_THRUSTERS))  # J, each thruster's electrical energy so far
        self.power_mean = RunningMean((R, H))  # W, the hull's five thrusters summed
        self.power_peak = RunningMax((R, H))  # W, the same, its largest
        self.reversals = np.zeros((R, H), int)  # sign changes of the delivered force, the hull's thrusters together
        self.last_sign = np.zeros((R, H, N_THRUSTERS))  # the last non-zero sign of each force; 0 before one

    def update(self, record, mask) -> None:
        f = record["hull"]["forces"]  # (R, T, H, 5) N, delivered
        p = electrical_power(f)  # W
        counts = mask[:, :, None, None]
        self.energy += np.where(counts, p, 0.0).sum(axis=1) * self.clock.dt  # E = sum P dt
        hull_p = p.sum(axis=-1)  # (R, T, H)
        self.power_mean.update(hull_p, mask)
        self.power_peak.update(hull_p, mask)
        sign = np.sign(f)
        for t in range(f.shape[1]):  # a reversal compares with the last non-zero sign, across zeros and blocks
            s = np.where(counts[:, t], sign[:, t], 0.0)
            flipped = (s != 0) & (self.last_sign != 0) & (s != self.last_sign)
            self.reversals += flipped.sum(axis=-1)
            self.last_sign = np.where(s != 0, s, self.last_sign)

    def _hull(self, r: int, h: int) -> dict:
        minutes = self.clock.steps[r] * self.clock.dt / 60.0
        return {
            "energy_Wh": float(self.energy[r, h].sum() / 3600.0),
            "energy_per_thruster_Wh": floats(self.energy[r, h] / 3600.0),
            "power_mean_W": float(self.power_mean.value()[r, h]),
            "power_peak_W": float(self.power_peak.value()[r, h]),
            "reversals_per_min": float(self.reversals[r, h] / minutes) if minutes > 0 else float("nan"),
        }

    def _degraded(self, r: int, name: str) -> list[dict]:
        """The faults of run ``r`` on hull ``name``: which thruster, how and from when."""
        return [{"thruster": f.thruster, "kind": f.kind, "from_s": f.start_s, "known": f.known,
                 **({"value_N": f.value_N} if f.kind == "stuck" else {}),
                 **({"fraction": f.fraction} if f.kind == "weak" else {})}
                for f in self.scenarios[r].faults if f.hull == name]

    def result(self, r: int, status: str) -> dict:
        hulls = [self._hull(r, h) for h in range(self.n_hulls)]
        if self.scenarios[r].faults:  # which hull was degraded, and when: only where a run has faults
            for h, d in enumerate(hulls):
                d["degraded"] = self._degraded(r, self.names[h])
        return {"leader": hulls[0], "followers": hulls[1:]}
