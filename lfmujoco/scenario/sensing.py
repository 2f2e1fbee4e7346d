"""Sensing and the link: the leader's and followers' estimation (Section 7.2), and the
acoustic link with its quantisation and its burst channel."""

from __future__ import annotations

from typing import Literal, Optional

from pydantic import model_validator

from lfmujoco.controllers.estimation import STATE_NAMES
from lfmujoco.link import link_slot
from lfmujoco.scenario.fields import (
    NonNegative,
    NonNegativeInt,
    Positive,
    Probability,
    Section,
    Vec6NonNegative,
    Vec6Positive,
    one_or_per_sensor,
    per_run,
    shared,
    table,
)


class Estimation(Section):
    """Section 7.2: disturbance, noise, pose-only sensing and the leader's Kalman filter."""

    enabled: bool = shared(False, description="disturbance w(t), noise v(t) and the leader's KF")
    process_psd: Vec6Positive = shared((0.1,) * 6, description="V_d for the filter design, per state "
                                       "[Paper Table 8]; docs/estimation.md", when="estimation.enabled")
    sensors: tuple[Literal[STATE_NAMES], ...] = shared(("x", "y", "psi"), description=f"measured states from "
                                                       f"{list(STATE_NAMES)} [Paper eq. (21): the pose]",
                                                       when="estimation.enabled")
    measurement_cov: one_or_per_sensor(Positive) = shared(
        1.0, description="V_n per sensor, filter design [Paper Table 8]", when="estimation.enabled", via="per_sensor")
    disturbance_std: Vec6NonNegative = per_run((0.01,) * 6, description="simulated w(t), std per state and period")
    # shared through its normal form (pose_disturbance_layout): "water" needs a scene with room for a
    # current per body; jumps and kicks share a batch, as they always did
    pose_disturbance: Literal["jump", "kick", "water"] = shared(
        "jump", description="how w(t)'s pose part moves the leader each period: 'jump' displaces its pose by w dt "
        "at once (the paper's discrete model, eq. 17); 'kick' adds w_k - w_(k-1) to its velocity, so that it drifts "
        "by about w dt over the period, which a rope can carry; 'water' makes its x, y part a water velocity "
        "u_w = (w_x, w_y, 0) m/s at the leader's hull, added to its current and felt through its drag, and "
        "jumps its heading by w_psi dt (docs/estimation.md, docs/payload.md)",
        when="estimation.enabled", via="pose_disturbance_layout")
    measurement_std: one_or_per_sensor(NonNegative) = per_run(
        (1.0, 1.0, 0.0), description="simulated v(t), std per sensor (m, m, rad) [Paper Table 8]")
    moving_average: NonNegativeInt = shared(0, description="window of the Section 8 filter, samples; 0 is off",
                                            when="estimation.enabled")
    followers_see: Literal["truth", "estimate"] = shared(
        "truth", description="what the followers know of the leader [Paper Sec. 7: communication ignored]")
    followers: bool = shared(False, description="each follower measures its own pose with noise and runs its own "
                             "filter, instead of reading the truth [Paper Sec. 8, future work]", when="knowledge")
    follower_sensors: tuple[Literal[STATE_NAMES], ...] = shared(("x", "y", "psi"), description="what each follower "
                                                                "measures of itself; default pose-only, as the leader",
                                                                when="knowledge")
    follower_measurement_std: one_or_per_sensor(NonNegative) = per_run(
        (1.0, 1.0, 0.0), description="simulated noise of a follower's own measurement, std per follower_sensors "
        "entry [Paper Table 8]")
    follower_measurement_cov: one_or_per_sensor(Positive) = shared(
        1.0, description="V_n of a follower's own filter, per follower_sensors entry [Paper Table 8]",
        when="knowledge", via="per_sensor")
    follower_process_psd: Vec6Positive = shared((0.1,) * 6, description="V_d of a follower's own filter, per state "
                                                "[Paper Table 8, as the leader's]", when="knowledge")
    target_model: Literal["linear", "constant_velocity"] = shared(
        "linear", description="how a follower predicts the hull it follows between messages: its body velocity "
        "decaying through the linear damping of eq. (19) (its thrust unknown), or held", when="knowledge")
    target_process_psd: Vec6Positive = shared((1e-4, 1e-4, 1e-4, 1e-3, 1e-3, 1e-4), description="V_d of a "
                                              "follower's filter of its target, per state, (state unit)^2/s "
                                              "(docs/communication.md)", when="knowledge")
    message_cov: Vec6Positive = shared((0.25, 0.25, 1e-4, 0.01, 0.01, 1e-4), description="covariance of a received "
                                       "state (the sender's own estimate error), per state: 0.5 m, 0.01 rad, "
                                       "0.1 m/s, 0.01 rad/s", when="knowledge")
    compensate_delay: bool = shared(True, description="apply each message at its send time and carry it forward; "
                                    "false: as if it were sent now", when="knowledge")

    @model_validator(mode="after")
    def _check_sensors(self):
        if not self.sensors:
            raise ValueError("estimation.sensors must name at least one state")
        if len(set(self.sensors)) != len(self.sensors):
            raise ValueError(f"estimation.sensors lists a state twice: {list(self.sensors)}")
        self._one_per_sensor(("measurement_cov", "measurement_std"), self.sensors, "sensor")
        if not self.follower_sensors or len(set(self.follower_sensors)) != len(self.follower_sensors):
            raise ValueError(f"estimation.follower_sensors must name each state once, got {list(self.follower_sensors)}")
        self._one_per_sensor(("follower_measurement_cov", "follower_measurement_std"), self.follower_sensors,
                             "follower sensor")
        return self

    def _one_per_sensor(self, keys, sensors, what: str) -> None:
        """Each of ``keys`` a number, or a list with one entry per sensor."""
        for name in keys:
            value = getattr(self, name)
            if isinstance(value, tuple) and len(value) != len(sensors):
                raise ValueError(f"estimation.{name} must have one entry per {what} {list(sensors)}, "
                                 f"got {len(value)}")

    def pose_disturbance_layout(self, name: str) -> bool:
        """What runs of one batch share of ``pose_disturbance``: whether it is moving water
        (the scene then has room for a current per body, lfmujoco.scene.scene_for)."""
        return getattr(self, name) == "water"

    def per_sensor(self, name: str) -> tuple[float, ...]:
        value = getattr(self, name)
        n = len(self.follower_sensors if name.startswith("follower_") else self.sensors)
        return tuple(value) if isinstance(value, tuple) else (float(value),) * n


class Quantisation(Section):
    """The resolution of each field of a link message; 0 keeps a field exact."""

    position_m: NonNegative = per_run(0.0, description="x and y, m")
    heading_rad: NonNegative = per_run(0.0, description="psi, rad")
    velocity_mps: NonNegative = per_run(0.0, description="u and v, m/s")
    yaw_rate_radps: NonNegative = per_run(0.0, description="r, rad/s")


class GilbertElliott(Section):
    """A two-state burst-loss channel, stepped once per message (Gilbert 1960; Elliott 1963)."""

    p_good_to_bad: Probability = per_run(description="per message, from the good state to the bad")
    p_bad_to_good: Probability = per_run(description="per message, from the bad state to the good")
    loss_in_good: Probability = per_run(0.0, description="probability that a message is lost in the good state")
    loss_in_bad: Probability = per_run(1.0, description="probability that a message is lost in the bad state")


class Link(Section):
    """The acoustic link from each hull to its followers (lfmujoco.link; docs/communication.md).

    Every key at its default is the paper's ideal link (Sec. 7: "these limitations were
    ignored"): the follower reads the state of the hull it follows in the same period."""

    period_s: NonNegative = per_run(0.0, description="each sender broadcasts once per period, s; 0: every control "
                                    "period")
    latency_s: NonNegative = per_run(0.0, description="fixed processing delay, s")
    sound_speed_mps: Positive = per_run(1500.0, description="m/s; range / c is added to the delay [sea water: "
                                        "1450-1550 m/s]")
    loss: Probability = per_run(0.0, description="probability that a message is lost")
    burst_length_s: NonNegative = per_run(0.0, description="mean length of a burst of losses, s; 0: independent "
                                          "losses")
    gilbert_elliott: Optional[GilbertElliott] = table(None, description="the burst channel given directly, instead "
                                                      "of loss and burst_length_s")
    tdma: bool = per_run(False, description="the senders share one channel in slots: sender j sends in slot j of each "
                         "cycle of max(period_s, n_senders x slot)")
    slot_s: NonNegative = per_run(0.0, description="TDMA slot, s; 0: message_bits / bit_rate_bps")
    bit_rate_bps: NonNegative = per_run(0.0, description="bits/s; with message_bits, the time on the water is added to "
                                        "the delay [WHOI Micro-Modem: 80-5400 bps]")
    message_bits: NonNegativeInt = per_run(0, description="bits in one message")
    quantisation: Quantisation = table(Quantisation(), description="field resolutions of a message")
    usbl_period_s: NonNegative = per_run(0.0, description="a USBL-like range and bearing of the target from the "
                                         "follower every period, s; 0: none")
    usbl_range_std_m: NonNegative = per_run(0.1, description="m, std of the USBL range")
    usbl_bearing_std_rad: NonNegative = per_run(0.01, description="rad, std of the USBL bearing")

    @model_validator(mode="after")
    def _consistent(self):
        if self.gilbert_elliott is not None and self.model_fields_set & {"loss", "burst_length_s"}:
            raise ValueError("give link.gilbert_elliott or link.loss (with link.burst_length_s), not both")
        if self.message_bits and not self.bit_rate_bps:
            raise ValueError("link.message_bits needs link.bit_rate_bps")
        if self.bit_rate_bps and not self.message_bits:
            raise ValueError("link.bit_rate_bps needs link.message_bits")
        if self.tdma and not (self.slot_s or self.bit_rate_bps):
            raise ValueError("link.tdma needs link.slot_s, or link.bit_rate_bps and link.message_bits")
        if self.tdma:
            self._check_slot()
        # bursts that fit the loss are checked by Scenario._check_link: they are counted in
        # cycles, which depend on the control period and the team's senders
        return self

    def _check_slot(self) -> None:
        """A message that fits its TDMA slot, and a slot that fits the period."""
        transmit, slot = link_slot(self)
        if self.slot_s and transmit > self.slot_s + 1e-12:
            raise ValueError(f"link.message_bits ({self.message_bits}) at link.bit_rate_bps ({self.bit_rate_bps:g}) "
                             f"is {transmit * 1e3:.4g} ms on the water, longer than its TDMA slot, link.slot_s "
                             f"({self.slot_s * 1e3:.4g} ms): give link.slot_s >= {transmit:.4g} s, fewer bits or a "
                             "faster bit rate")
        if self.period_s and slot > self.period_s + 1e-12:
            what = (f"link.slot_s ({self.slot_s:g} s)" if self.slot_s else
                    f"link.message_bits / link.bit_rate_bps ({transmit:.4g} s, the TDMA slot with link.slot_s = 0)")
            raise ValueError(f"{what} is longer than link.period_s ({self.period_s:g} s): one slot would stretch "
                             "every sender's cycle past the period; give a slot no longer than link.period_s, or a "
                             "longer link.period_s")

    @property
    def ideal(self) -> bool:
        """Every key at its default (the sound speed aside): the paper's link."""
        return (self.period_s == 0 and self.latency_s == 0 and self.loss == 0 and self.gilbert_elliott is None
                and not self.tdma and not self.bit_rate_bps and self.usbl_period_s == 0
                and self.quantisation == Quantisation())
