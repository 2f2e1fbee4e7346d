"""The lift plan: what a rig will do, worked out from the scenario alone, before any run
(docs/payload.md, "The lift plan").

For each cable it gives the static tension (:func:`lfmujoco.cables.static_hang_of`), the
static stretch of rope and soft element, the working load limit and its utilisation; for the
rig, the payload's axial (vertical) and pendulum periods with its added mass; the snap load
of DNV-RP-N103 (2017), F_snap = v_snap sqrt(K (M + A)), for the jitter the scenario's
disturbance puts on the cable ends; whether the cables will go slack; and warnings that each
name their fix.

**The end jitter and the snap velocity.** With ``estimation.enabled`` the leader's pose is
moved by w dt each control period dt, w ~ N(0, disturbance_std) (docs/estimation.md): its
cable end moves by delta = sigma_h dt cos(theta_0) along its cable (sigma_h the horizontal
disturbance std, theta_0 the leader's cable angle below the horizontal), a random walk of
one step a period. Over the time 1 / omega in which a payload of mass and added mass M + A
answers on a cable of axial stiffness k (omega = sqrt(k / (M + A))), such a walk moves the
end at an RMS speed delta sqrt(omega / dt) relative to the payload; the greatest over a run
is :data:`SNAP_PEAK_FACTOR` times that:

    v_snap = c delta sqrt(omega / dt),   F_snap = v_snap sqrt(k (M + A)) = c k delta / sqrt(omega dt)

The form and c = 7 were measured on ``current`` (seed 0, 200 s) and its variants (four rope
stiffnesses, three payload weights, two control periods, two disturbance levels: docs/payload.md
has the table).
The payload carries the leader's jitter to every cable, so every cable gets the same delta.

Example
-------
>>> from lfmujoco.scenario import load_scenario
>>> plan = lift_plan(load_scenario("current"))
>>> [round(c.static_N, 2) for c in plan.cables], plan.predicts_slack
([27.48, 27.48], True)
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import brentq

from lfmujoco.cables import payload_parameters, rope_of, static_hang_of, water_of
from lfmujoco.geometry import team_geometry

__all__ = ["LiftPlan", "CablePlan", "lift_plan", "SNAP_PEAK_FACTOR", "snap_load", "snap_velocity",
           "disturbance_band", "wave_band"]

#: c: the greatest relative end speed of a 200 s run over the RMS speed of the end's random
#: walk seen on the payload's time scale 1 / omega; measured on ``current``'s leader's cable
#: (docs/payload.md, "The lift plan": 5.8 to 7.9 in ten of twelve variants of rope, weight,
#: control period, disturbance level and damping; 4.6 with the kick, 10.3 on the stiffest rope).
SNAP_PEAK_FACTOR = 7.0

#: What a warning or a refusal names as the keys to change.
_FIX_SLACK = ("a heavier payload (payload.net_buoyancy_fraction), a softer rope (cables.material, cables.EA_N) "
              "or a soft element ([cables.soft_element])")
_FIX_OVERLOAD = ("a thicker or stronger rope (cables.diameter_m, cables.material), or a payload lighter in water "
                 "(payload.net_buoyancy_fraction)")


def snap_load(v_snap, stiffness, mass):
    """DNV-RP-N103's snap load F_snap = v_snap sqrt(K (M + A)), N, for a snap velocity ``v_snap``
    (m/s), the line's stiffness ``stiffness`` (K, N/m) and the payload's mass with its added mass
    ``mass`` (M + A, kg). Arrays broadcast.

    >>> round(float(snap_load(0.1, 150e3, 216.0)), 1)
    569.2
    """
    return np.asarray(v_snap, float) * np.sqrt(np.asarray(stiffness, float) * np.asarray(mass, float))


def snap_velocity(end_jitter, omega, period):
    """m/s, the expected greatest speed of a cable end relative to the payload, c delta sqrt(omega / dt):
    :data:`SNAP_PEAK_FACTOR` times the RMS speed, over the payload's time scale 1 / ``omega``
    (rad/s), of an end that random-walks ``end_jitter`` m (delta, RMS along the cable) every
    control ``period`` s (dt).

    >>> round(float(snap_velocity(1e-3, 25.0, 0.1)), 4)
    0.1107
    """
    return SNAP_PEAK_FACTOR * np.asarray(end_jitter, float) * np.sqrt(np.asarray(omega, float) / period)


def disturbance_band(sc) -> tuple[float, float] | None:
    """The periods (s) the scenario's disturbance excites, or None without one: w is drawn once
    per control period dt and held (docs/estimation.md), white up to its Nyquist frequency, so
    every period above 2 dt, (2 dt, inf)."""
    if not _disturbed(sc):
        return None
    return (2.0 * sc.control_period, math.inf)


def wave_band(sc) -> tuple[float, float] | None:
    """The periods (s) the waves excite: None, as lfmujoco has no waves yet. The hook where a
    wave spectrum's band goes (its peak period +- its spread), so that :func:`lift_plan` warns
    of a natural period inside it as it does for the disturbance's."""
    return None


def _disturbed(sc) -> bool:
    """Whether the leader's pose is disturbed (``estimation`` on, horizontal w not zero)."""
    return bool(sc.estimation.enabled) and _sigma_horizontal(sc) > 0.0


def _sigma_horizontal(sc) -> float:
    """m/s, the RMS of the disturbance's x and y std (the jump is along both)."""
    s = np.asarray(sc.estimation.disturbance_std, float)[:2]
    return float(np.sqrt(np.mean(s**2)))


@dataclasses.dataclass(frozen=True)
class CablePlan:
    """One cable of a lift plan (units in the names; see :func:`lift_plan`)."""

    hull: str
    length_m: float
    angle_deg: float  # below the horizontal, at the design hang
    static_N: float
    stretch_m: float  # of rope and soft element under the static tension
    wll_N: float
    utilisation: float  # static / WLL
    stiffness_N_per_m: float  # axial, at the static tension (rope and soft element in series)
    axial_period_s: float  # 2 pi sqrt((M + A) / k): the payload on this cable alone
    excursion_m: float  # v_snap / omega: the end's expected greatest move from the payload, along the cable
    snap_velocity_mps: float
    snap_load_N: float  # the dynamic load above static: DNV-RP-N103's F_snap (linear rope)
    peak_N: float  # static + snap load
    dynamic_unloading_N: float  # how far the jitter unloads it
    steady_unloading_N: float  # how far the payload's drag unloads it
    least_N: float  # static less both, combined root-sum-square (0: slack)
    slack: bool  # predicted to fail the slack-sling criterion

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class LiftPlan:
    """The lift plan of one scenario (:func:`lift_plan`).

    Attributes
    ----------
    cables : tuple of CablePlan
        Leader's first.
    dry_mass_kg, added_mass_kg, net_weight_N : float
        The payload's mass, its added mass C_A rho a^3 (C_A 0.67, a cube [DNV-RP-H103]) and
        its weight less buoyancy.
    vertical_stiffness_N_per_m, vertical_period_s : float
        K = sum k_i sin^2(theta_i) and the payload's heave period 2 pi sqrt((M + A) / K): the
        rig's axial natural period.
    pendulum_length_m, pendulum_period_s : float
        The payload's centre below the hull sites, and its swing period under its net weight,
        2 pi sqrt((M + A) L / W_net) (inf for a payload that is not heavy).
    end_jitter_m : float
        delta, the RMS move of a cable end along its cable each control period (0: no disturbance).
    snap_velocity_mps, snap_load_N : float
        The worst cable's (:attr:`CablePlan.snap_velocity_mps`, :attr:`CablePlan.snap_load_N`).
    predicts_slack : bool
        Some cable is expected to fail the slack-sling criterion: "will go slack".
    warnings : list of str
        Each names its fix.
    """

    scenario: str
    variant: str
    rope: dict
    cables: tuple[CablePlan, ...]
    dry_mass_kg: float
    added_mass_kg: float
    net_weight_N: float
    vertical_stiffness_N_per_m: float
    vertical_period_s: float
    pendulum_length_m: float
    pendulum_period_s: float
    control_period_s: float
    disturbance: str | None  # "jump", "kick" or "water": how w moves the leader; None: no disturbance
    end_jitter_m: float
    disturbance_band_s: tuple[float, float] | None
    wave_band_s: tuple[float, float] | None
    slack_sling_fraction: float
    snap_velocity_mps: float
    snap_load_N: float
    predicts_slack: bool
    overloaded: tuple[str, ...]  # hulls whose cable's static tension is above its WLL
    warnings: list = dataclasses.field(default_factory=list)
    notes: list = dataclasses.field(default_factory=list)

    @property
    def prediction(self) -> str:
        return "will go slack" if self.predicts_slack else "will stay taut"

    def as_dict(self) -> dict:
        """The ``metrics.json`` ``rigging`` object: floats, lists, strings; an infinite period or
        band's end as None (null)."""
        # a cycle at the top: lfmujoco.metrics (its __init__) -> metrics.accumulator -> lfmujoco.rigging
        from lfmujoco.metrics.strict_json import finite
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out["cables"] = [c.as_dict() for c in self.cables]
        for key in ("disturbance_band_s", "wave_band_s"):
            out[key] = None if out[key] is None else list(out[key])
        out["overloaded"] = list(self.overloaded)
        out["warnings"], out["notes"] = list(self.warnings), list(self.notes)
        out["prediction"] = self.prediction
        out["snap_peak_factor"] = SNAP_PEAK_FACTOR
        return finite(out)

    def lines(self, max_cables: int = 6) -> list[str]:
        """A few lines for the console: the payload and rope, each cable (the worst
        ``max_cables`` of a large team), the rig's periods, the prediction, the warnings."""
        r = self.rope
        soft = r["soft_element"]
        rope = (f"{r['material'] or 'default'} rope {r['diameter_m'] * 1e3:g} mm, EA {r['EA_N'] / 1e3:.4g} kN, "
                f"WLL {r['wll_N'] / 1e3:.3g} kN"
                + (f", soft element {soft['stiffness_N_per_m']:.4g} N/m x {soft['stroke_m'] * 1e3:g} mm" if soft
                   else ""))
        out = [f"lift plan: payload {self.dry_mass_kg:.1f} kg (+{self.added_mass_kg:.1f} kg added), "
               f"{self.net_weight_N:.1f} N in water, on {len(self.cables)} cable(s) of {rope}"]
        order = sorted(range(len(self.cables)), key=lambda i: -self.cables[i].peak_N)[:max_cables]
        for i in sorted(order):
            c = self.cables[i]
            out.append(f"  {c.hull:<10} static {c.static_N:7.1f} N  stretch {c.stretch_m * 1e3:7.2f} mm  "
                       f"{c.utilisation:6.1%} of WLL  axial period {c.axial_period_s:5.2f} s  "
                       f"snap ~{c.snap_load_N:6.0f} N  least ~{c.least_N:6.1f} N"
                       + ("  SLACK" if c.slack else ""))
        if len(self.cables) > len(order):
            out.append(f"  ... and {len(self.cables) - len(order)} more cable(s) (metrics.json 'rigging')")
        jitter = (f"end jitter {self.end_jitter_m * 1e3:.2f} mm per {self.control_period_s:g} s period "
                  f"(the leader's pose disturbance, {self.disturbance})" if self.disturbance else "no disturbance")
        out.append(f"  rig: vertical period {self.vertical_period_s:.2f} s "
                   f"(K {self.vertical_stiffness_N_per_m / 1e3:.4g} kN/m), pendulum {self.pendulum_period_s:.1f} s; "
                   f"{jitter}")
        out.append(f"  prediction: {self.prediction}; snap load ~{self.snap_load_N:.0f} N "
                   f"(DNV-RP-N103, v_snap {self.snap_velocity_mps:.3f} m/s)")
        out += [f"  warning: {w}" for w in self.warnings]
        return out


def lift_plan(sc, geometry=None) -> LiftPlan:
    """The lift plan of scenario ``sc`` (one run: a variant or a scenario without variants),
    from the scenario alone (docs/payload.md, "The lift plan").

    Parameters
    ----------
    sc : Scenario
    geometry : lfmujoco.team.TeamGeometry, optional
        ``team_geometry(sc)``, where the caller has it already.

    Raises
    ------
    ValueError
        For a scenario without a payload (``payload.enabled = false``): there is nothing to lift.
    """
    if not sc.payload.enabled:
        raise ValueError(f"scenario {sc.name!r} has no payload (payload.enabled = false): a lift plan needs one")
    g = team_geometry(sc) if geometry is None else geometry
    rope, payload, water = rope_of(sc), payload_parameters(sc), water_of(sc)
    hang = static_hang_of(sc, g)
    static = np.asarray(hang.tensions, float)
    lengths = np.asarray(g.cable_lengths, float)
    theta = np.asarray(g.design_angles, float)
    dry, added = payload.dry_mass(water), payload.added_mass(water)
    mass = dry + added  # M + A, kg
    k = np.asarray(rope.axial_stiffness(lengths, tension=static), float) * np.ones(len(lengths))
    stretch = np.asarray(rope.stretch(static, lengths), float) * np.ones(len(lengths))
    omega = np.sqrt(k / mass)
    dt = sc.control_period
    disturbed = _disturbed(sc)
    # the leader's jump along its own cable; the payload carries it to the others
    # (a cable hanging straight down, cos = 6e-17, is not stretched by a horizontal jump: 0)
    along = math.cos(theta[0]) if abs(math.cos(theta[0])) > 1e-9 else 0.0
    delta = _sigma_horizontal(sc) * dt * along if disturbed else 0.0
    v_snap = snap_velocity(delta, omega, dt)
    energy = 0.5 * mass * v_snap**2  # J, the payload's motion relative to the end that the cable takes up
    peak = np.array([_loaded(rope, L, T0, e) for L, T0, e in zip(lengths, static, energy)])
    least_dyn = np.array([_unloaded(rope, L, T0, e) for L, T0, e in zip(lengths, static, energy)])
    steady = _steady_unloading(sc, g, k, payload, water)
    unloading = np.sqrt((static - least_dyn) ** 2 + steady**2)
    least = np.maximum(static - unloading, 0.0)
    fraction = float(sc.requirements.slack_sling_fraction)
    slack = (static <= 0.0) | (unloading > fraction * static)
    wll = rope.wll_N
    k_vertical = float(np.sum(k * np.sin(theta) ** 2))
    drop = float(np.mean(lengths * np.sin(theta))) + payload.side / 2  # hull sites to the payload's centre
    net = float(hang.net_weight)
    cables = tuple(CablePlan(
        hull=g.names[i], length_m=float(lengths[i]), angle_deg=math.degrees(theta[i]), static_N=float(static[i]),
        stretch_m=float(stretch[i]), wll_N=float(wll), utilisation=float(static[i] / wll),
        stiffness_N_per_m=float(k[i]), axial_period_s=float(2 * math.pi / omega[i]),
        excursion_m=float(v_snap[i] / omega[i]), snap_velocity_mps=float(v_snap[i]),
        snap_load_N=float(peak[i] - static[i]), peak_N=float(peak[i]),
        dynamic_unloading_N=float(static[i] - least_dyn[i]), steady_unloading_N=float(steady[i]),
        least_N=float(least[i]), slack=bool(slack[i])) for i in range(g.n_hulls))
    worst = max(range(len(cables)), key=lambda i: cables[i].snap_load_N)
    plan = LiftPlan(
        scenario=sc.name, variant=sc.label, rope=_rope_dict(rope), cables=cables, dry_mass_kg=float(dry),
        added_mass_kg=float(added), net_weight_N=net, vertical_stiffness_N_per_m=k_vertical,
        vertical_period_s=2 * math.pi * math.sqrt(mass / k_vertical) if k_vertical > 0 else math.inf,
        pendulum_length_m=drop,
        pendulum_period_s=2 * math.pi * math.sqrt(mass * drop / net) if net > 0 else math.inf,
        control_period_s=float(dt), disturbance=sc.estimation.pose_disturbance if disturbed else None,
        end_jitter_m=float(delta), disturbance_band_s=disturbance_band(sc), wave_band_s=wave_band(sc),
        slack_sling_fraction=fraction, snap_velocity_mps=cables[worst].snap_velocity_mps,
        snap_load_N=cables[worst].snap_load_N, predicts_slack=bool(slack.any()),
        overloaded=tuple(c.hull for c in cables if c.static_N > c.wll_N))
    plan.warnings.extend(_warnings(plan))
    plan.notes.extend(_notes(plan, sc))
    return plan


def _rope_dict(rope) -> dict:
    soft = ({"stiffness_N_per_m": rope.soft_stiffness_N_per_m, "stroke_m": rope.soft_stroke_m}
            if rope.soft_element else None)
    return {"material": rope.material, "diameter_m": rope.diameter_m, "EA_N": rope.EA_N, "mbl_N": rope.mbl_N,
            "safety_factor": rope.safety_factor, "wll_N": rope.wll_N, "damping_ratio": rope.damping_ratio,
            "soft_element": soft}


# -- the cable's force-stretch law, taken up as work --------------------------------------------
def _work(rope, length: float, x: float) -> float:
    """J, the work that stretches the cable from slack to ``x`` m: the integral of its tension."""
    k_r = float(rope.stiffness(length))
    if not rope.soft_element:
        return 0.5 * k_r * max(x, 0.0) ** 2
    k = float(rope.axial_stiffness(length))
    x_b, t_b = float(rope.bottoming_stretch(length)), rope.bottoming_tension_N
    x = max(x, 0.0)
    if x <= x_b:
        return 0.5 * k * x**2
    return 0.5 * k * x_b**2 + t_b * (x - x_b) + 0.5 * k_r * (x - x_b) ** 2


def _loaded(rope, length: float, static: float, energy: float) -> float:
    """N, the greatest tension when the cable takes up ``energy`` J beyond its static point
    (tension ``static``): where the work against its tension, less the static tension's,
    equals the energy. For a linear rope, static + v sqrt(k m), DNV-RP-N103's snap load."""
    if energy <= 0.0:
        return float(static)
    x0 = float(rope.stretch(static, length))

    def excess(x):
        return _work(rope, length, x) - _work(rope, length, x0) - static * (x - x0) - energy

    k_low = float(rope.axial_stiffness(length))  # the softest part of the law: the widest bracket
    x1 = x0 + math.sqrt(2.0 * energy / k_low) * 1.01 + 1e-12
    x = brentq(excess, x0, x1, xtol=1e-15, rtol=1e-12)
    return float(rope.tension(x, length))


def _unloaded(rope, length: float, static: float, energy: float) -> float:
    """N, the least tension when the payload moves ``energy`` J towards the end: 0 where the
    energy exceeds what the static stretch stores beyond the static tension's work (slack)."""
    if energy <= 0.0 or static <= 0.0:
        return float(static)
    x0 = float(rope.stretch(static, length))

    def excess(x):  # the static tension's work back to x, less the cable's own
        return static * (x0 - x) - (_work(rope, length, x0) - _work(rope, length, x)) - energy

    if excess(0.0) <= 0.0:
        return 0.0
    x = brentq(excess, 0.0, x0, xtol=1e-15, rtol=1e-12)
    return float(rope.tension(x, length))


# -- the steady load: the payload's drag ---------------------------------------------------------
def _steady_unloading(sc, g, k: np.ndarray, payload, water) -> np.ndarray:
    """N, how far the payload's drag unloads each cable, the worst over the trajectory: the
    drag q |U| U of the water's flow past it (the current less each segment's mean reference
    velocity), in the leader's frame at each segment's end headings, shared among the cables
    by their stiffness (K x = F, K = sum k_i u_i u_i^T; a force the ropes do not hold in
    stretch, across a pair or on a lone cable, swings the payload instead)."""
    u = _cable_directions(g)
    K = (k[:, None, None] * u[:, :, None] * u[:, None, :]).sum(axis=0)
    q = float(payload.quadratic_damping(water)[0])  # 0.5 rho C_D a^2, N s^2/m^2
    worst = np.zeros(g.n_hulls)
    for flow, psi in _flows(sc):
        c, s = math.cos(psi), math.sin(psi)
        local = np.array([c * flow[0] + s * flow[1], -s * flow[0] + c * flow[1], flow[2]])  # earth -> leader
        force = q * np.linalg.norm(local) * local
        x = np.linalg.lstsq(K, force, rcond=None)[0]
        # the payload moving x along a cable's direction u_i shortens it: its tension falls by k_i u_i . x
        worst = np.maximum(worst, k * (u @ x))
    return worst


def _cable_directions(g) -> np.ndarray:
    """(H, 3) unit vectors from each padeye up to its hull's cable site, at the design hang."""
    d = g.stations[:, :2] - (g.payload_centre + g.padeyes[:, :2])
    reach = np.linalg.norm(d, axis=1)
    horizontal = np.divide(d, reach[:, None], out=np.zeros_like(d), where=reach[:, None] > 1e-9)
    theta = np.asarray(g.design_angles, float)
    return np.column_stack([horizontal * np.cos(theta)[:, None], np.sin(theta)])


def _flows(sc):
    """(flow past the payload, earth frame (3,) m/s; the leader's heading, rad) along the
    trajectory: each segment at its mean velocity, at its start and end headings, and the
    current alone at every waypoint (the team at rest there) or at a goal."""
    current = np.asarray(sc.current, float)
    t = sc.trajectory
    if t.goal is not None:
        yield current, float(t.goal[2])
        return
    wp = np.asarray(t.waypoints, float)
    for i, T in enumerate(t.segment_times):
        v = np.array([*(wp[i + 1, :2] - wp[i, :2]) / T, 0.0])
        for psi in (wp[i, 2], wp[i + 1, 2]):
            yield current - v, float(psi)
    for p in wp:
        yield current, float(p[2])


# -- the warnings ------------------------------------------------------------------------------
def _warnings(p: LiftPlan) -> list[str]:
    out = []
    for c in p.cables:
        if c.hull in p.overloaded:
            out.append(f"cable to {c.hull!r}: static tension {c.static_N:.4g} N is above its WLL {c.wll_N:.4g} N "
                       f"({c.utilisation:.0%}); fix: {_FIX_OVERLOAD}")
    if p.net_weight_N <= 0:
        out.append(f"the payload is not heavy in water (net weight {p.net_weight_N:.3g} N): its cables carry no "
                   f"static load and go slack at any motion; fix: a heavier payload (payload.net_buoyancy_fraction "
                   f"< 0)")
    slack = [c for c in p.cables if c.slack and c.static_N > 0]
    if slack:
        c = max(slack, key=lambda c: math.hypot(c.dynamic_unloading_N, c.steady_unloading_N) / c.static_N)
        names = ", ".join(repr(s.hull) for s in slack)
        drag = c.steady_unloading_N / c.stiffness_N_per_m  # m, the drag's unloading as stretch
        parts = []
        if c.excursion_m > 0:
            parts.append(f"the disturbance's {c.excursion_m * 1e3:.3g} mm ({p.end_jitter_m * 1e3:.2f} mm per period "
                         f"x {SNAP_PEAK_FACTOR:g} / sqrt(omega dt))")
        if drag > 0:
            parts.append(f"the payload's drag, {drag * 1e3:.3g} mm ({c.steady_unloading_N:.3g} N)")
        move = math.hypot(c.excursion_m, drag)
        snaps = f"; expect snaps of ~{c.snap_load_N:.3g} N" if c.snap_load_N > 0 else ""
        out.append(f"cable(s) {names} will go slack (the slack-sling criterion): for {c.hull!r}, "
                   f"{p.slack_sling_fraction:g} x its static stretch {c.stretch_m * 1e3:.3g} mm is below the "
                   f"{move * 1e3:.3g} mm its end is expected to move from the payload ({' and '.join(parts)}, "
                   f"root-sum-square){snaps}; fix: {_FIX_SLACK}")
    over = [c for c in p.cables if c.peak_N > c.wll_N and c.hull not in p.overloaded]
    if over:
        c = max(over, key=lambda c: c.peak_N)
        out.append(f"the expected peak of the cable to {c.hull!r}, {c.peak_N:.4g} N (static + snap), is above its WLL "
                   f"{c.wll_N:.4g} N; fix: a soft element ([cables.soft_element]) or a softer rope (cables.material, "
                   f"cables.EA_N), or a stronger one (cables.diameter_m)")
    periods = [("the rig's vertical period", p.vertical_period_s)]
    periods += [(f"the axial period of the cable to {c.hull!r}", c.axial_period_s) for c in p.cables]
    # the disturbance's band matters where it moves the cable ends (a lone hull's vertical cable: not)
    excited = p.disturbance_band_s if p.end_jitter_m > 0 else None
    for band, what in ((excited, f"the disturbance's band (white at the {p.control_period_s:g} s control "
                        f"period: every period above {2 * p.control_period_s:g} s)"),
                       (p.wave_band_s, "the waves' band")):
        if band is None:
            continue
        inside = [(name, T) for name, T in periods if band[0] < T < band[1]]
        if inside:
            name, T = max(inside, key=lambda nt: nt[1])
            more = f" (and {len(inside) - 1} more)" if len(inside) > 1 else ""
            out.append(f"{name}, {T:.3g} s{more}, lies inside {what}: the ropes ring at resonance; fix: keep "
                       f"them taut against it with {_FIX_SLACK}")
    return out


def _notes(p: LiftPlan, sc) -> list[str]:
    """What the estimate leaves out, said where it applies."""
    out = []
    if p.disturbance is None:
        out.append("no disturbance (estimation off or disturbance_std 0): v_snap = 0; the ends move only with the "
                   "trajectory and the current, whose drag is the steady unloading")
    elif p.disturbance == "kick":
        out.append("the pose disturbance is a kick: the jitter model was measured with the jump; with the kick "
                   "the built-in scenarios' peaks are 0.4-1.2 times the jump's (docs/payload.md, 'What the kick "
                   "changes')")
    elif p.disturbance == "water":
        out.append("the pose disturbance is moving water: the leader's hull answers the water through its drag "
                   "and moves far less than the jump's w dt a period, so this jump-measured jitter, and the snap "
                   "load it gives, are an upper bound (in current, 20 seeds, the ropes go slack and snap with it as "
                   "with no pose disturbance at all: docs/estimation.md, 'The pose disturbance as moving water')")
    if p.end_jitter_m == 0.0 and p.disturbance is not None:
        out.append("the leader's cable hangs straight down: a horizontal jump does not stretch it")
    return out
