"""The acoustic link: what each follower hears of the hull it follows, and when.

The paper (Sec. 1, item 3; Sec. 7) names underwater communication as the field's
defining constraint, "low bit rates, dropouts, and delays", and ignores it; its
conclusion proposes a Kalman filter on the follower to estimate the leader. This module
is the channel; :mod:`lfmujoco.controllers.target_filter` is the follower's estimate.

The model, per run (every array leads with the run axis):

- **Senders.** Every hull that some follower follows (the leader; in a chain, the
  followers ahead) broadcasts its own estimate of its pose and body velocity, stamped
  with its send time. The leader sends its Kalman filter's estimate, a follower its own
  navigation estimate (``estimation.followers``), or the truth where a hull has none.
- **Schedule.** A sender broadcasts once every ``period_s`` (0: every control period),
  at the first control period at or after its due time. With ``tdma`` the senders share
  one channel in slots of ``slot_s`` (or ``message_bits / bit_rate_bps``): sender ``j``
  sends in slot ``j`` of every cycle, and the cycle is the longer of ``period_s`` and
  ``n_senders * slot_s``, so that a larger team hears each sender less often.
- **Delay.** A message sent at ``t_s`` arrives at ``t_s + latency_s + range / c``
  (plus ``message_bits / bit_rate_bps`` of transmission when a bit rate is given), with
  the range from sender to receiver at send time and ``c = sound_speed_mps``. It is
  used at the first control period at or after its arrival.
- **Loss.** Each message to each receiver is lost or not through a two-state
  Gilbert-Elliott channel, stepped once per message: in the good state a message is
  lost with ``loss_in_good``, in the bad with ``loss_in_bad``. A plain ``loss`` with
  ``burst_length_s = 0`` is independent losses; with ``burst_length_s`` the bad state
  lasts that long on average (``burst_length_s / cycle`` of one sender's messages, the
  cycle with TDMA's slots: :func:`tdma_cycle`), and the long-run loss is still ``loss``.
  Every channel starts good.
- **Quantisation.** Each field is rounded to its resolution, as a fixed-size message
  would carry it.

Every random draw comes from the link's own generator per run, made from its own
stream of the run's ``SeedSequence`` (:func:`link_seed`), two uniforms per receiver per
control period whether a message is sent or not: adding the link changes no other
random draw, and a run draws the same alone and inside any batch.

Sources: the WHOI Micro-Modem's rates (80 bps FH-FSK to 5.4 kbps PSK; Freitag et al.
2005, "The WHOI Micro-Modem: an acoustic communications and navigation system for
multiple platforms", OCEANS 2005); TDMA sharing of one acoustic channel by a team and
its cycle of several seconds (Stojanovic & Preisig 2009, "Underwater acoustic
communication channels: propagation models and statistical characterization", IEEE
Commun. Mag. 47(1)); the Gilbert-Elliott burst-loss channel (Gilbert 1960, Bell Syst.
Tech. J. 39(5); Elliott 1963, ibid. 42(5)); HoloOcean's ``AcousticBeaconSensor``
(messages between agents with range and bearing).

Example
-------
>>> import numpy as np
>>> link = AcousticLink(LinkParams(period_s=1.0, latency_s=0.3), targets=[0], n_hulls=2, dt=0.1,
...                     rngs=[np.random.default_rng(0)])
>>> states = np.zeros((1, 2, 6)); positions = np.array([[[0.0, 0, 0], [-15.0, 0, 0]]])
>>> link.step(np.zeros(1), states, positions).delivered.tolist()   # sent at t = 0, on its way
[[False]]
>>> [bool(link.step(np.full(1, k * 0.1), states, positions).delivered[0, 0]) for k in range(1, 5)]
[False, False, False, True]
>>> round(float(link.last_stamp[0, 0]), 3), round(float(link.last_arrival[0, 0]), 3)   # 0.3 s + 15 m / 1500 m/s
(0.0, 0.31)
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lfmujoco import validation

__all__ = ["LinkParams", "AcousticLink", "Deliveries", "LinkWarning", "link_seed", "link_slot", "tdma_cycle",
           "LINK_STREAM", "USBL_STREAM"]

#: Spawn-key suffixes of the link's own random streams (see :func:`link_seed`).
LINK_STREAM = 0x4C494E4B  # "LINK"
USBL_STREAM = 0x5553424C  # "USBL"
#: Slack on "at or after" comparisons of times that are sums of floats, s.
_EPS = 1e-9


class LinkWarning(UserWarning):
    """A link setting that the schedule changes: a TDMA cycle longer than ``link.period_s``."""


def tdma_cycle(period_s: float, control_period: float, *, tdma: bool = False, slot_s: float = 0.0,
               n_senders: int = 1) -> float:
    """The time between two messages of one sender, s.

    ``period_s`` (0: every control period, ``control_period``); with ``tdma`` the longer of
    that and ``n_senders`` slots of ``slot_s``, since each sender waits for the others' slots.
    """
    return max(period_s or control_period, n_senders * slot_s if tdma else 0.0)


def link_slot(link) -> tuple[float, float]:
    """(transmit_s, slot_s) of a :class:`lfmujoco.scenario.Link` section, s: one message's
    time on the water (``message_bits / bit_rate_bps``, 0 without a bit rate) and the TDMA
    slot (``slot_s``, or that time when 0)."""
    transmit = link.message_bits / link.bit_rate_bps if link.bit_rate_bps else 0.0
    return transmit, (link.slot_s if link.slot_s else transmit)


def link_seed(seed: np.random.SeedSequence, stream: int = LINK_STREAM) -> np.random.SeedSequence:
    """The run's own child stream for the link: ``seed``'s entropy and spawn key plus
    ``stream``, made without spawning from ``seed`` (which would change its later children)."""
    return np.random.SeedSequence(seed.entropy, spawn_key=tuple(seed.spawn_key) + (stream,))


@dataclasses.dataclass(frozen=True)
class LinkParams:
    """The link's settings (the scenario's ``[link]`` table), in SI units.

    Attributes
    ----------
    period_s : float
        Each sender broadcasts once per period, s; 0 is every control period.
    latency_s : float
        Fixed processing delay, s.
    sound_speed_mps : float
        Speed of sound, m/s; the propagation time is range / c.
    loss_in_good, loss_in_bad : float
        Probability that a message is lost in the Gilbert-Elliott channel's good and bad
        state.
    p_good_to_bad, p_bad_to_good : float
        Per-message transition probabilities of the channel.
    tdma : bool
        The senders share one channel in slots.
    slot_s : float
        TDMA slot, s.
    transmit_s : float
        Time on the water of one message (message_bits / bit_rate_bps), s; 0 without a bit rate.
    quantisation : tuple of 6 floats
        Resolution of x, y (m), psi (rad), u, v (m/s), r (rad/s); 0 keeps a field exact.
    ideal : bool
        The paper's link: every period, no delay, no loss; the follower reads the sent
        state in the same period, and no range delay is applied.
    """

    period_s: float = 0.0
    latency_s: float = 0.0
    sound_speed_mps: float = 1500.0
    loss_in_good: float = 0.0
    loss_in_bad: float = 1.0
    p_good_to_bad: float = 0.0
    p_bad_to_good: float = 1.0
    tdma: bool = False
    slot_s: float = 0.0
    transmit_s: float = 0.0
    quantisation: tuple = (0.0,) * 6
    ideal: bool = False

    @classmethod
    def from_settings(cls, link, control_period: float, n_senders: int) -> "LinkParams":
        """From a validated :class:`lfmujoco.scenario.Link` section, for a team in which
        ``n_senders`` hulls broadcast (the TDMA cycle, and so the spacing of a sender's
        messages in which ``burst_length_s`` is counted, depends on it)."""
        transmit, slot = link_slot(link)
        if link.gilbert_elliott is not None:  # the channel given: its four keys are ours
            channel = link.gilbert_elliott.model_dump()
        else:
            # the channel steps once per message: a burst of burst_length_s is that many cycles
            cycle = tdma_cycle(link.period_s, control_period, tdma=link.tdma, slot_s=slot, n_senders=n_senders)
            p_gb, p_bg = burst_transitions(link.loss, link.burst_length_s, cycle)
            channel = {"p_good_to_bad": p_gb, "p_bad_to_good": p_bg, "loss_in_good": 0.0, "loss_in_bad": 1.0}
        q = link.quantisation
        computed = {"slot_s": slot, "transmit_s": transmit, "ideal": link.ideal, **channel,
                    "quantisation": (q.position_m, q.position_m, q.heading_rad, q.velocity_mps, q.velocity_mps,
                                     q.yaw_rate_radps)}
        # every other setting is the section's key of the same name (an AttributeError names a new one without)
        named = {f.name: getattr(link, f.name) for f in dataclasses.fields(cls) if f.name not in computed}
        return cls(**named, **computed)


def burst_transitions(loss: float, burst_length_s: float, period_s: float) -> tuple[float, float]:
    """Gilbert-Elliott transitions (p_good_to_bad, p_bad_to_good) per message that give a
    long-run loss ``loss`` in bursts of ``burst_length_s`` on average (a lost message in the
    bad state, none in the good), for messages ``period_s`` apart.

    ``burst_length_s = 0`` gives independent losses (both states equally likely next).
    The mean burst is ``1 / p_bad_to_good`` messages, at least one.

    Raises
    ------
    ValueError
        If no such channel exists: bursts too short for so much loss (``p_good_to_bad`` > 1).
    """
    loss = validation.real(loss, "link.loss")
    if not 0.0 <= loss <= 1.0:
        raise ValueError(f"link.loss must be within [0, 1], got {loss}")
    if loss == 1.0:
        return 1.0, 0.0
    if burst_length_s == 0.0:
        return loss, 1.0 - loss  # P(bad next) = loss from either state: independent losses
    messages = max(1.0, burst_length_s / period_s)
    p_bg = 1.0 / messages
    p_gb = loss * p_bg / (1.0 - loss)  # stationary P(bad) = p_gb / (p_gb + p_bg) = loss
    if p_gb > 1.0:
        raise ValueError(f"link.burst_length_s = {burst_length_s} s ({messages:g} messages, one every {period_s:g} s) "
                         f"is too short for link.loss = {loss}: bursts must last at least {loss / (1 - loss):.3g} "
                         "messages")
    return p_gb, p_bg


@dataclasses.dataclass
class Deliveries:
    """One control period of the link, for every run and receiver (follower).

    Attributes
    ----------
    sent : ndarray of bool, (n_runs, n_followers)
        A message to this receiver left its sender this period.
    lost : ndarray of bool, (n_runs, n_followers)
        That message is lost.
    delivered : ndarray of bool, (n_runs, n_followers)
        At least one message arrived this period.
    messages : list of list of list of (stamp, arrival, state)
        ``messages[r][i]``: what arrived for receiver ``i`` of run ``r``, oldest first;
        ``state`` is the quantised (6,) pose and body velocity at ``stamp``.
    """

    sent: np.ndarray
    lost: np.ndarray
    delivered: np.ndarray
    messages: list


class AcousticLink:
    """The acoustic channel of a batch of runs: senders, schedule, delays, losses.

    Parameters
    ----------
    params : LinkParams or sequence of LinkParams
        The link's settings, one for all runs or one per run.
    targets : sequence of int, (n_followers,)
        The hull each follower (hull ``i + 1``) follows.
    n_hulls : int
    dt : float
        Control period, s.
    rngs : sequence of numpy.random.Generator
        One per run, from :func:`link_seed`.

    Attributes
    ----------
    senders : ndarray of int
        The hulls that broadcast, in hull order (their TDMA slots).
    last_stamp, last_arrival : ndarray, (n_runs, n_followers)
        Send and arrival time of the newest message each receiver has, s (the start's
        shared knowledge is stamped 0).
    """

    def __init__(self, params, targets, n_hulls: int, dt: float, rngs):
        self.rngs = list(rngs)
        n_runs = len(self.rngs)
        if n_runs == 0:
            raise ValueError("rngs must hold one generator per run")
        params = [params] * n_runs if isinstance(params, LinkParams) else list(params)
        if len(params) != n_runs:
            raise ValueError(f"params must be one LinkParams or one per run ({n_runs}), got {len(params)}")
        self.params = params
        self.targets = np.asarray(targets, dtype=int)
        self.n_runs, self.n_followers = n_runs, len(self.targets)
        self.dt = validation.positive(dt, "dt")
        self.senders = np.unique(self.targets)
        # per run: cycle and each sender's first slot, s
        self._cycle = np.array([tdma_cycle(p.period_s, self.dt, tdma=p.tdma, slot_s=p.slot_s,
                                           n_senders=len(self.senders)) for p in params])
        slots = np.array([[j * p.slot_s if p.tdma else 0.0 for j in range(len(self.senders))] for p in params])
        self._first_slot = np.zeros((n_runs, n_hulls))
        self._first_slot[:, self.senders] = slots
        self._fixed_delay = np.array([p.latency_s + p.transmit_s for p in params])
        self._c = np.array([p.sound_speed_mps for p in params])
        self._quant = np.array([p.quantisation for p in params], dtype=float)  # (n_runs, 6)
        self._loss = np.array([[p.loss_in_good, p.loss_in_bad] for p in params])
        self._stay = np.array([[1.0 - p.p_good_to_bad, 1.0 - p.p_bad_to_good] for p in params])
        # the channel's state, per run and receiver; reset() starts each run over
        R, F = n_runs, self.n_followers
        self._next_send = np.zeros_like(self._first_slot)  # s, each sender's next broadcast
        self._bad = np.zeros((R, F), bool)  # the Gilbert-Elliott state
        self._pending: list[list[list]] = [[[] for _ in range(F)] for _ in range(R)]  # messages in flight
        self.last_stamp, self.last_arrival = np.zeros((R, F)), np.zeros((R, F))
        self._block = np.empty((R, 0, F, 2))  # the uniforms drawn ahead, per run
        self._next = np.zeros(R, int)
        self.reset(np.ones(n_runs, bool))

    # -- state --------------------------------------------------------------------------
    def reset(self, rows, rngs=None) -> None:
        """Start the runs of the mask ``rows`` over (new generators ``rngs`` if given, one
        per run, the others ignored): nothing in flight, every channel good, next sends at
        each sender's first slot, the start's knowledge stamped 0."""
        rows = np.asarray(rows, bool)
        for r in np.flatnonzero(rows):
            if rngs is not None and rngs[r] is not None:
                self.rngs[r] = rngs[r]
            self._next_send[r] = self._first_slot[r]
            self._bad[r] = False
            self._pending[r] = [[] for _ in range(self.n_followers)]
            self.last_stamp[r] = self.last_arrival[r] = 0.0
            self._next[r] = -1  # draw a fresh block on the next period
        if self._block.shape[1] == 0:
            self._block = np.empty((self.n_runs, _CHUNK, self.n_followers, 2))

    def _uniforms(self) -> np.ndarray:
        """(n_runs, n_followers, 2) this period's uniforms, each run from its own generator."""
        for r in np.flatnonzero((self._next < 0) | (self._next >= _CHUNK)):
            self._block[r] = self.rngs[r].random((_CHUNK, self.n_followers, 2))
            self._next[r] = 0
        u = self._block[np.arange(self.n_runs), self._next]
        self._next += 1
        return u

    def quantise(self, states: np.ndarray) -> np.ndarray:
        """``states`` (n_runs, ..., 6) rounded to each run's field resolutions."""
        q = self._quant.reshape((self.n_runs,) + (1,) * (states.ndim - 2) + (6,))
        return np.where(q > 0, np.round(states / np.where(q > 0, q, 1.0)) * q, states)

    # -- one period ---------------------------------------------------------------------
    def step(self, t: np.ndarray, states: np.ndarray, positions: np.ndarray) -> Deliveries:
        """Send what is due, lose what the channel loses, deliver what has arrived.

        Parameters
        ----------
        t : ndarray, (n_runs,)
            Each run's time, s.
        states : ndarray, (n_runs, n_hulls, 6)
            What each hull would send: its own estimate of (x, y, psi, u, v, r).
        positions : ndarray, (n_runs, n_hulls, 3)
            True positions now, m (for the range).
        """
        t = np.asarray(t, dtype=float)
        u = self._uniforms()
        due = t[:, None] >= self._next_send - _EPS  # (R, H)
        sent = due[:, self.targets]  # (R, F)
        # the channel steps once per message: stay in its state or change
        stay = u[..., 0] < self._stay[np.arange(self.n_runs)[:, None], self._bad.astype(int)]
        self._bad = np.where(sent, self._bad == stay, self._bad)
        p_lost = np.where(self._bad, self._loss[:, 1:2], self._loss[:, 0:1])
        lost = sent & (u[..., 1] < p_lost)
        if sent.any():
            message = self.quantise(states)
            rng = np.linalg.norm(positions[:, self.targets] - positions[:, 1:], axis=-1)  # (R, F), m
            arrival = t[:, None] + self._fixed_delay[:, None] + rng / self._c[:, None]
            for r, i in zip(*np.nonzero(sent & ~lost)):
                self._pending[r][i].append((float(t[r]), float(arrival[r, i]), message[r, self.targets[i]].copy()))
        while due.any():  # the next due time of each sender that sent (a cycle shorter than dt sends once)
            self._next_send = np.where(due, self._next_send + self._cycle[:, None], self._next_send)
            due = due & (t[:, None] >= self._next_send - _EPS)
        arrived = [[[] for _ in range(self.n_followers)] for _ in range(self.n_runs)]
        delivered = np.zeros_like(sent)
        for r in range(self.n_runs):
            for i in range(self.n_followers):
                queue = self._pending[r][i]
                if queue and queue[0][1] <= t[r] + _EPS:
                    now = [m for m in queue if m[1] <= t[r] + _EPS]
                    self._pending[r][i] = [m for m in queue if m[1] > t[r] + _EPS]
                    arrived[r][i] = sorted(now, key=lambda m: m[0])
                    delivered[r, i] = True
                    newest = arrived[r][i][-1]
                    if newest[0] >= self.last_stamp[r, i]:
                        self.last_stamp[r, i], self.last_arrival[r, i] = newest[0], newest[1]
        return Deliveries(sent, lost, delivered, arrived)

    def age(self, t: np.ndarray) -> np.ndarray:
        """(n_runs, n_followers) the age of each receiver's newest information, s."""
        return np.asarray(t, dtype=float)[:, None] - self.last_stamp


_CHUNK = 256  # periods of uniforms drawn at once per run
