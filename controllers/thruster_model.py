"""The thruster model: how each thruster's force follows its command, and how it fails.

One home for both halves of a thruster that is not ideal (docs/thrusters.md):

- :class:`ThrusterResponse`: the first-order lag, the slew limit, the dead band and
  the reverse limit. The loop asks it each period's reachable range and the command
  for a planned force; the scene writes MuJoCo's actuator filter from the same
  object (:meth:`ThrusterResponse.actuator`), so the physics' lag and the
  allocator's ``alpha`` come from one time constant and cannot disagree. A scenario's
  ``[thrusters]`` section gives it (:meth:`ThrusterResponse.from_settings`).
- :class:`ThrusterFaults` and :data:`FAULT_KINDS`: dead, stuck and weak thrusters.

Where this sits: pure NumPy, like the rest of ``controllers/``; the allocators
(:mod:`lfmujoco.controllers.allocation`, which re-exports these names) plan within the
ranges it gives, and :mod:`lfmujoco.scene` reads it to build the model.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from lfmujoco import validation

__all__ = ["ThrusterResponse", "ThrusterFaults", "FAULT_KINDS"]


@dataclasses.dataclass(frozen=True)
class ThrusterResponse:
    """How a thruster's force follows its command over one control period.

    The model, per thruster, with the command u held over the period (a zero-order hold):

    - a first-order lag, dF/dt = (u - F) / tau (Yoerger, Cooke and Slotine 1990 reduce
      their thruster model to this at its simplest; UUV Simulator's
      ``ThrusterDynamicsFirstOrder``); over a period T it gives
      F(T) = F0 + (u - F0) alpha, alpha = 1 - exp(-T / tau) (alpha = 1 for tau = 0);
    - a slew limit S: |dF/dt| = |u - F| / tau <= S is kept at every instant by
      |u - F0| <= S tau (|u - F| only shrinks over a period); with tau = 0 the force
      jumps, and the limit bounds the change per period, |u - F0| <= S T;
    - the limits: -reverse_fraction * limit <= u <= limit (a propeller gives less in
      reverse; "forward" is the thruster's +z, its efficient side);
    - a dead band: a force of magnitude below dead_band cannot be held (the ESC does
      not turn the propeller for so small a command, and a held command is the force it
      settles at), so a *requested* end-of-period force inside the dead band is replaced
      by zero before the command is worked out. The command itself is then a lead over
      the lag, kept within the slew and the limits like any other: one that lies inside
      the dead band while the force runs down to zero, or at the slew bound, is sent as
      it is (zeroing it would change the force faster than the slew limit,
      docs/thrusters.md). The allocator does not plan for the dead band (it would make
      the reachable set non-convex); the delivered-force feedback tells the controllers.

    Parameters
    ----------
    limit : float
        N, the forward limit.
    time_constant : float
        s, tau >= 0.
    slew_rate : float
        N/s, > 0; ``inf``: none.
    dead_band : float
        N, in [0, limit): a requested force of smaller magnitude is zero.
    reverse_fraction : float
        In (0, 1].

    Example
    -------
    >>> r = ThrusterResponse(300.0, time_constant=0.2, slew_rate=500.0)
    >>> lo, hi = r.reachable(np.array([0.0]), 0.1)
    >>> round(float(hi[0]), 2)   # 100 N of command at most, 39 % of it reached in 0.1 s
    39.35
    """

    limit: float
    time_constant: float = 0.0
    slew_rate: float = float("inf")
    dead_band: float = 0.0
    reverse_fraction: float = 1.0

    def __post_init__(self):
        validation.positive(self.limit, "limit")
        if not (np.isfinite(self.time_constant) and self.time_constant >= 0):
            raise ValueError(f"time_constant must be a finite number >= 0 s, got {self.time_constant!r}")
        if not (self.slew_rate > 0):
            raise ValueError(f"slew_rate must be > 0 N/s (inf for none), got {self.slew_rate!r}")
        if not (np.isfinite(self.dead_band) and 0 <= self.dead_band < self.limit):
            raise ValueError(f"dead_band must be in [0, limit = {self.limit!r}) N, got {self.dead_band!r}")
        if not (0 < self.reverse_fraction <= 1):
            raise ValueError(f"reverse_fraction must be in (0, 1], got {self.reverse_fraction!r}")

    @classmethod
    def from_settings(cls, thrusters, limit: float) -> "ThrusterResponse":
        """The response of a scenario's validated ``[thrusters]`` section for thrusters of forward
        ``limit`` N (its ``thrust_limit``); no ``slew_rate_N_per_s`` is no slew limit (``inf``).
        The one reading of the section: the scene's actuators and the loop's allocator both take it.

        Example
        -------
        >>> from lfmujoco.scenario import load_scenario
        >>> sc = load_scenario("nominal", {"thrusters": "realistic"})
        >>> r = ThrusterResponse.from_settings(sc.thrusters, sc.thrust_limit)
        >>> r.time_constant, r.slew_rate
        (0.2, 500.0)
        """
        return cls(limit, time_constant=thrusters.time_constant_s,
                   slew_rate=float("inf") if thrusters.slew_rate_N_per_s is None else thrusters.slew_rate_N_per_s,
                   dead_band=thrusters.dead_band_N, reverse_fraction=thrusters.reverse_fraction)

    def actuator(self, forward: float, reverse: float | None = None) -> dict:
        """The MJCF attributes of a thruster actuator that follows this response, in the order
        they are set: ``ctrlrange``, ``[-reverse_fraction * reverse, forward]`` N (``reverse``:
        the thruster's own reverse limit, ``forward`` where not given), and where it lags,
        MuJoCo's ``filterexact`` dynamics with ``dynprm = [time_constant]``.

        Yoerger et al. (1990)'s thruster is a first-order lag in its simplest form (UUV
        Simulator's ThrusterDynamicsFirstOrder): dF/dt = (ctrl - F) / tau. MuJoCo's
        filterexact integrates it exactly over each timestep, and the actuator's force is the
        filter's state times the unit gain: over a control period of held commands it reaches
        :meth:`alpha` of the step, the fraction the allocator plans with. Without a lag the
        actuator keeps MuJoCo's default dynamics (none): the ideal thruster's very model.

        Example
        -------
        >>> ThrusterResponse(300.0, time_constant=0.2, reverse_fraction=0.5).actuator(300.0)
        {'ctrlrange': [-150.0, 300.0], 'dyntype': 'filterexact', 'dynprm': [0.2]}
        """
        attributes = {"ctrlrange": [-float(self.reverse_fraction) * (forward if reverse is None else reverse), forward]}
        if self.time_constant > 0:
            attributes.update(dyntype="filterexact", dynprm=[float(self.time_constant)])
        return attributes

    @property
    def ideal(self) -> bool:
        """Whether the force follows the command at once, within +-limit (the paper's thruster)."""
        return (self.time_constant == 0 and self.slew_rate == float("inf") and self.dead_band == 0
                and self.reverse_fraction == 1)

    def alpha(self, period: float) -> float:
        """The fraction of a held command's step reached in ``period`` s."""
        return 1.0 if self.time_constant == 0 else -math.expm1(-period / self.time_constant)

    def command_bounds(self, f0, period: float) -> tuple[np.ndarray, np.ndarray]:
        """(lowest, highest) command (N) from the delivered force ``f0`` (N, any shape)."""
        f0 = np.asarray(f0, dtype=float)
        step = self.slew_rate * (self.time_constant if self.time_constant > 0 else period)  # N
        lo = np.maximum(-self.reverse_fraction * self.limit, f0 - step)
        hi = np.minimum(self.limit, f0 + step)
        return lo, hi

    def reachable(self, f0, period: float) -> tuple[np.ndarray, np.ndarray]:
        """(lowest, highest) force (N) the thruster can deliver at the end of the next
        ``period`` s, from the force ``f0`` it delivers now."""
        f0 = np.asarray(f0, dtype=float)
        lo, hi = self.command_bounds(f0, period)
        a = self.alpha(period)
        return f0 + (lo - f0) * a, f0 + (hi - f0) * a

    def command_for(self, f_end, f0, period: float) -> np.ndarray:
        """The command (N) to hold over ``period`` for the force ``f_end`` at its end, or
        for zero where ``|f_end|`` is inside the dead band; always within the command
        bounds (the slew and the limits), which nothing after the clip may undo."""
        f0 = np.asarray(f0, dtype=float)
        lo, hi = self.command_bounds(f0, period)
        a = self.alpha(period)
        f_end = np.asarray(f_end, dtype=float)
        if self.dead_band > 0:  # a force inside the dead band cannot be held: ask for none
            f_end = np.where(np.abs(f_end) < self.dead_band, 0.0, f_end)
        return np.clip(f_end if a == 1.0 else f0 + (f_end - f0) / a, lo, hi)  # without lag the plan is the command

    def delivered(self, u, f0, period: float) -> np.ndarray:
        """The force (N) at the end of ``period`` s of the command ``u`` held, from ``f0``."""
        a = self.alpha(period)
        u = np.asarray(u, dtype=float)
        return u.copy() if a == 1.0 else f0 + (u - np.asarray(f0, dtype=float)) * a



#: What a failed thruster does: ``dead`` gives nothing; ``stuck`` holds one force whatever
#: it is asked; ``weak`` gives a fraction of what it would.
FAULT_KINDS = ("dead", "stuck", "weak")
_DEAD, _STUCK, _WEAK = 1, 2, 3


class ThrusterFaults:
    """Every run's thruster faults, as arrays over (run, hull, thruster).

    Parameters
    ----------
    n_runs, n_hulls : int
    faults : sequence of sequences of dict
        Per run, its faults: ``hull`` (index), ``thruster`` (1 to 5), ``start_s``,
        ``kind`` (:data:`FAULT_KINDS`), ``value`` (N, for ``stuck``), ``fraction`` (for
        ``weak``) and ``known`` (the allocator is told).

    Example
    -------
    >>> f = ThrusterFaults(1, 2, [[dict(hull=1, thruster=1, start_s=80.0, kind="dead")]])
    >>> f.effective(np.full((1, 2, 5), 100.0), np.array([90.0]))[0, 1]
    array([  0., 100., 100., 100., 100.])
    """

    def __init__(self, n_runs: int, n_hulls: int, faults):
        shape = (n_runs, n_hulls, 5)
        self.start = np.full(shape, np.inf)  # s, when each thruster fails; inf: never
        self.kind = np.zeros(shape, np.int8)  # 0 healthy, else 1 + FAULT_KINDS.index(kind)
        self.value = np.zeros(shape)  # N for stuck, the fraction for weak
        self.known = np.zeros(shape, bool)  # whether the allocator is told
        if len(faults) != n_runs:
            raise ValueError(f"faults must hold one list per run ({n_runs}), got {len(faults)}")
        for r, run in enumerate(faults):
            for f in run:
                h, i = int(f["hull"]), int(f["thruster"]) - 1
                if not (0 <= h < n_hulls and 0 <= i < 5):
                    raise ValueError(f"fault on hull {h}, thruster {i + 1}: no such thruster")
                kind = validation.choice(f["kind"], "kind", FAULT_KINDS)
                self.start[r, h, i] = float(f["start_s"])
                self.kind[r, h, i] = 1 + FAULT_KINDS.index(kind)
                self.value[r, h, i] = {"dead": 0.0, "stuck": float(f.get("value", 0.0)),
                                       "weak": float(f.get("fraction", 1.0))}[kind]
                self.known[r, h, i] = bool(f.get("known", False))

    def active(self, t) -> np.ndarray:
        """(R, H, 5) the thrusters failed at time ``t`` (R,) s."""
        return self.kind.astype(bool) & (self.start <= np.asarray(t, dtype=float)[:, None, None])

    def effective(self, command, t) -> np.ndarray:
        """What the thrusters do of ``command`` (R, H, 5) N at ``t``: the physics' input."""
        on = self.active(t)
        u = np.asarray(command, dtype=float)
        return np.where(on & (self.kind == _DEAD), 0.0,
                        np.where(on & (self.kind == _STUCK), self.value,
                                 np.where(on & (self.kind == _WEAK), self.value * u, u)))

    def held(self, t) -> tuple[np.ndarray, np.ndarray]:
        """(mask, force): the dead and stuck thrusters at ``t`` and the force they hold (N)."""
        on = self.active(t) & ((self.kind == _DEAD) | (self.kind == _STUCK))
        return on, self.value

    def known_bounds(self, lower, upper, t) -> tuple[np.ndarray, np.ndarray]:
        """The reachable range with every known fault in it: a dead or stuck thruster's
        range is its one force; a weak one's is scaled by its fraction."""
        told = self.active(t) & self.known
        fixed = told & (self.kind != _WEAK)
        weak = told & (self.kind == _WEAK)
        lo = np.where(fixed, self.value, np.where(weak, self.value * lower, lower))
        hi = np.where(fixed, self.value, np.where(weak, self.value * upper, upper))
        return lo, hi

    def target(self, forces, t) -> np.ndarray:
        """The healthy thruster's force that a known weak one turns into ``forces``."""
        weak = self.active(t) & self.known & (self.kind == _WEAK) & (self.value > 0)
        return np.where(weak, np.asarray(forces, dtype=float) / np.where(weak, self.value, 1.0), forces)
