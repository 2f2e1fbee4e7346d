"""The lift plan (lfmujoco.rigging): a symmetric pair against its hand-computed statics and
periods, DNV-RP-N103's snap load against its closed form and against energy conservation,
each warning just inside and just outside its threshold, every team, material and soft
element, a scenario without a payload, the metrics' ``rigging`` key, and the plan's
prediction against runs of ``current``."""

import json
import math

import numpy as np
import pytest
from pytest import approx

from conftest import run_scenario
from lfmujoco.cables import payload_parameters, rope_of, water_of
from lfmujoco.metrics import to_json
from lfmujoco.rigging import SNAP_PEAK_FACTOR, lift_plan, snap_load, snap_velocity
from lfmujoco.scenario import load_scenario

RHO, G = 1025.0, 9.807  # kg/m^3, m/s^2 [Mo15], lfmujoco.params.Water
SIDE, C_A = 0.5, 0.67  # the payload cube, m, and its added-mass coefficient [DNV-RP-H103, a cube]
EA = 20 * 22.6e3  # N, the default rope
STILL = {"current": [0.0, 0.0, 0.0], "trajectory.waypoints": [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
         "trajectory.segment_times": [50.0]}  # a team at rest in still water: no drag on the payload


def _masses(f):
    """(dry mass, added mass, net weight) of the 0.5 m cube, net buoyancy fraction ``f``, by hand."""
    displaced = RHO * SIDE**3
    dry = displaced / (1 + f)
    return dry, C_A * displaced, (dry - displaced) * G


# -- a symmetric pair, by hand ------------------------------------------------------------------
def test_a_symmetric_pair_has_the_hand_computed_tensions_stretches_and_periods():
    p = lift_plan(load_scenario("nominal"))  # two Minervas 4.24 m apart, the cables at 45 deg
    dry, added, net = _masses(-0.03)
    theta, length = math.radians(45.0), math.hypot(2.12, 2.12)
    k = EA / length
    tension = net / (2 * math.sin(theta))  # each cable carries half the net weight, along itself
    assert p.net_weight_N == approx(net, rel=1e-12)
    assert (p.dry_mass_kg, p.added_mass_kg) == (approx(dry, rel=1e-12), approx(added, rel=1e-12))
    for c in p.cables:
        assert c.length_m == approx(length, rel=1e-12) and c.angle_deg == approx(45.0, rel=1e-9)
        assert c.static_N == approx(tension, rel=2e-4)  # the solved hang, its payload rotated a hair
        assert c.stretch_m == approx(tension / k, rel=2e-4)
        assert c.wll_N == approx(22.6e3 / 5) and c.utilisation == approx(tension / 4520.0, rel=2e-4)
        assert c.axial_period_s == approx(2 * math.pi * math.sqrt((dry + added) / k), rel=1e-9)
    assert tension == approx(27.48, abs=0.005)
    # the rig: K = sum k sin^2(theta) = k for the pair at 45 deg; its heave period; its swing,
    # restored by the net weight: omega^2 = W_net / ((M + A) L_eff), L_eff from the hull sites
    # down to the payload's centre
    assert p.vertical_stiffness_N_per_m == approx(2 * k * math.sin(theta) ** 2, rel=1e-9)
    assert p.vertical_period_s == approx(2 * math.pi * math.sqrt((dry + added) / k), rel=1e-9)
    drop = length * math.sin(theta) + SIDE / 2
    assert p.pendulum_length_m == approx(drop, rel=1e-9)
    assert p.pendulum_period_s == approx(2 * math.pi * math.sqrt((dry + added) * drop / net), rel=1e-9)
    assert p.vertical_period_s == approx(0.2389, abs=1e-4) and p.pendulum_period_s == approx(22.9, abs=0.05)


# -- the snap load -------------------------------------------------------------------------------
def test_the_snap_load_is_dnv_rp_n103s_v_sqrt_k_m():
    assert snap_load(0.1, 150e3, 216.0) == approx(0.1 * math.sqrt(150e3 * 216.0), rel=1e-15)
    assert snap_load(0.0, 150e3, 216.0) == 0.0
    # v_snap = c delta sqrt(omega / dt): quadrupling omega doubles it, halving dt too
    v = snap_velocity(1e-3, 25.0, 0.1)
    assert v == approx(SNAP_PEAK_FACTOR * 1e-3 * 5.0 / math.sqrt(0.1), rel=1e-15)
    assert snap_velocity(1e-3, 100.0, 0.1) == approx(2 * v) and snap_velocity(1e-3, 25.0, 0.025) == approx(2 * v)


def test_the_plans_snap_load_follows_from_the_leaders_jump_by_hand():
    sc = load_scenario("current")
    p = lift_plan(sc)
    dry, added, _ = _masses(-0.03)
    m = dry + added
    delta = 0.01 * 0.1 * math.cos(math.radians(45.0))  # w dt along the cable: 0.71 mm a period
    assert p.end_jitter_m == approx(delta, rel=1e-9) and p.disturbance == "jump"
    for c in p.cables:
        k = EA / c.length_m
        omega = math.sqrt(k / m)
        v = SNAP_PEAK_FACTOR * delta * math.sqrt(omega / 0.1)
        assert c.snap_velocity_mps == approx(v, rel=1e-9)
        # the plan takes the snap up as work on the rope; for a linear rope that is DNV's closed form
        assert c.snap_load_N == approx(v * math.sqrt(k * m), rel=1e-9)
        assert c.peak_N == approx(c.static_N + c.snap_load_N, rel=1e-12)
        assert c.excursion_m == approx(v / omega, rel=1e-9)
    assert p.snap_load_N == approx(460.1, abs=0.1) and p.snap_velocity_mps == approx(0.0803, abs=1e-4)


def test_a_soft_element_that_bottoms_out_takes_the_snap_up_as_work_on_both_springs():
    # 2 kN/m over 15 mm bottoms out at 30 N: the 27.4 N static hang is just below it
    sc = load_scenario("current", {"cables.soft_element": {"stiffness_N_per_m": 2000.0, "stroke_m": 0.015}})
    p, rope = lift_plan(sc), rope_of(sc)
    c = p.cables[0]
    dry, added, _ = _masses(-0.03)
    energy = 0.5 * (dry + added) * c.snap_velocity_mps**2
    x0, x1 = rope.stretch(c.static_N, c.length_m), rope.stretch(c.peak_N, c.length_m)
    x = np.linspace(x0, x1, 200_001)
    work = np.trapezoid(rope.tension(x, c.length_m) - c.static_N, x)  # energy conservation, numerically
    assert work == approx(energy, rel=1e-6)
    assert c.peak_N > rope.bottoming_tension_N > c.static_N  # it bottomed out onto the rope
    assert c.snap_load_N > c.snap_velocity_mps * math.sqrt(c.stiffness_N_per_m * (dry + added))  # stiffer than linear


# -- the warnings at their thresholds -----------------------------------------------------------
@pytest.mark.parametrize("factor, inside", [(1.01, True), (0.99, False)])
def test_the_disturbance_band_warning_fires_just_inside_twice_the_control_period(factor, inside):
    dry, added, _ = _masses(-0.03)
    length, period = math.hypot(2.12, 2.12), 2 * 0.1 * factor  # the axial period, s
    ea = length * (dry + added) * (2 * math.pi / period) ** 2  # 2 pi sqrt((M + A) L / EA) = period
    p = lift_plan(load_scenario("current", {"cables.EA_N": ea}))
    assert p.cables[0].axial_period_s == approx(period, rel=1e-9)
    band = [w for w in p.warnings if "disturbance's band" in w]
    assert bool(band) is inside, p.warnings
    if inside:
        assert "heavier payload" in band[0] and "soft element" in band[0] and "softer rope" in band[0]
    # without the disturbance there is no band to be inside
    off = lift_plan(load_scenario("current", {"cables.EA_N": ea, "estimation.enabled": False}))
    assert not [w for w in off.warnings if "band" in w] and off.disturbance_band_s is None
    assert p.wave_band_s is None  # no waves yet: the hook is empty


@pytest.mark.parametrize("factor, slack", [(1.01, True), (0.99, False)])
def test_the_slack_warning_fires_just_as_the_expected_excursion_passes_the_static_stretch(factor, slack):
    # a 30 % heavy payload at rest in still water: only the disturbance moves the ends
    changes = {**STILL, "payload.net_buoyancy_fraction": -0.3}
    still = lift_plan(load_scenario("current", {**changes, "estimation.enabled": False}))
    c = still.cables[0]
    dry, added, _ = _masses(-0.3)
    k = EA / c.length_m
    omega = math.sqrt(k / (dry + added))
    s0 = c.static_N / k
    # the criterion: an excursion c delta / sqrt(omega dt) beyond 0.9 of the static stretch, delta = sigma dt cos 45
    sigma = factor * 0.9 * s0 * math.sqrt(omega * 0.1) / (SNAP_PEAK_FACTOR * 0.1 * math.cos(math.radians(45.0)))
    p = lift_plan(load_scenario("current", {**changes, "estimation.disturbance_std": sigma}))
    assert all(c.steady_unloading_N == 0.0 for c in p.cables)
    assert p.cables[0].excursion_m == approx(factor * 0.9 * s0, rel=1e-6)
    assert p.predicts_slack is slack and p.prediction == ("will go slack" if slack else "will stay taut")
    warned = [w for w in p.warnings if "will go slack" in w]
    assert bool(warned) is slack, p.warnings
    if slack:
        assert "payload.net_buoyancy_fraction" in warned[0] and "[cables.soft_element]" in warned[0]


@pytest.mark.parametrize("factor, over", [(1.01, True), (0.99, False)])
def test_the_overload_warning_fires_just_as_the_static_tension_passes_the_wll(factor, over):
    static = lift_plan(load_scenario("current")).cables[0].static_N
    p = lift_plan(load_scenario("current", {"cables.safety_factor": 22.6e3 / (static / factor)}))
    assert p.cables[0].wll_N == approx(static / factor, rel=1e-9)
    assert (p.overloaded == ("leader", "follower")) is over
    warned = [w for w in p.warnings if "above its WLL" in w and "static tension" in w]
    assert bool(warned) is over
    if over:
        assert "cables.diameter_m" in warned[0] and "payload.net_buoyancy_fraction" in warned[0]


def test_an_expected_peak_above_the_wll_is_warned_of():
    # WLL 100 N: above the 27 N static tension, below the ~490 N expected peak
    p = lift_plan(load_scenario("current", {"cables.safety_factor": 22.6e3 / 100.0}))
    assert p.overloaded == ()
    assert [w for w in p.warnings if "expected peak" in w and "soft element" in w]


def test_the_payloads_drag_in_the_current_unloads_the_cable_behind():
    # `current`: the follower 4.24 m behind, the flow from ahead pushes the payload back onto its cable
    p = lift_plan(load_scenario("current"))
    q = 0.5 * RHO * 1.05 * SIDE**2  # drag coefficient 1.05, face-on [DNV-RP-H103]
    flow = np.array([-0.2 - 15.0 / 50.0, -7.0 / 50.0])  # the first segment: the current less the team's velocity
    drag_x = q * np.linalg.norm(flow) * flow[0]
    # the pair at 45 deg takes an in-plane force F as +-F / (2 cos 45) on its two cables
    assert p.cables[1].steady_unloading_N == approx(-drag_x / (2 * math.cos(math.radians(45.0))), rel=1e-6)
    assert p.cables[0].steady_unloading_N == 0.0
    # abreast: the same flow is across the pair and only swings the payload in its first segment
    ab = lift_plan(load_scenario("abreast"))
    assert ab.cables[1].steady_unloading_N < p.cables[1].steady_unloading_N


# -- every team, rope and soft element -------------------------------------------------------------
@pytest.mark.parametrize("name", ["current", "team3", "chain3", "mixed-team", "bluerov-trio", "team3-bis"])
def test_every_team_plans_with_its_own_statics_and_stiffness(name):
    sc = load_scenario(name)
    p = lift_plan(sc)
    payload, water = payload_parameters(sc), water_of(sc)
    net = (payload.dry_mass(water) - payload.displaced_mass(water)) * water.gravity
    static = np.array([c.static_N for c in p.cables])
    theta = np.radians([c.angle_deg for c in p.cables])
    assert (static * np.sin(theta)).sum() == approx(net, rel=2e-3)  # the cables carry the net weight
    k = rope_of(sc).EA_N / np.array([c.length_m for c in p.cables])
    assert p.vertical_stiffness_N_per_m == approx((k * np.sin(theta) ** 2).sum(), rel=1e-9)
    from lfmujoco.team import team_geometry

    assert [c.hull for c in p.cables] == list(team_geometry(sc).names)  # the leader's first
    assert json.loads(to_json(p.as_dict()))["cables"][0]["static_N"] == approx(static[0])


#: MoorPy's line-property coefficients (NREL MoorPy, MoorProps_default.yaml) at d = 12 mm:
#: (MBL N, static EA N), by hand
_D = 0.012
MATERIALS = {"polyester": (308e6 * _D**2, 14 * 308e6 * _D**2),
             "nylon": (230e6 * _D**3 + 207e6 * _D**2, 5 * (230e6 * _D**3 + 207e6 * _D**2)),
             "hmpe": (651e6 * _D**3 + 580e6 * _D**2, 56 * (651e6 * _D**3 + 580e6 * _D**2)),
             "wire": (1022e6 * _D**2, 97.1e9 * _D**2)}


@pytest.mark.parametrize("material", sorted(MATERIALS))
def test_each_material_gives_its_wll_and_stiffness(material):
    mbl, ea = MATERIALS[material]
    # HMPE and wire are too stiff for the 10 ms step with this payload (lfmujoco.team refuses them)
    step = {"timestep": 0.002} if material in ("hmpe", "wire") else {}
    p = lift_plan(load_scenario("current", {"cables.material": material, **step}))
    assert p.rope["material"] == material and p.rope["mbl_N"] == approx(mbl, rel=1e-9)
    for c in p.cables:
        assert c.wll_N == approx(mbl / 5, rel=1e-9) and c.utilisation == approx(c.static_N / (mbl / 5), rel=1e-9)
        assert c.stiffness_N_per_m == approx(ea / c.length_m, rel=1e-9)
        assert c.stretch_m == approx(c.static_N * c.length_m / ea, rel=1e-9)


@pytest.mark.parametrize("fraction", [-0.03, -0.3])
def test_a_soft_element_in_series_softens_and_stretches_the_cable_until_it_bottoms_out(fraction):
    k_s, stroke = 2000.0, 0.1  # bottoms out at 200 N: above the 3 % payload's 27 N, below the 30 % one's 370 N
    p = lift_plan(load_scenario("current", {"payload.net_buoyancy_fraction": fraction,
                                            "cables.soft_element": {"stiffness_N_per_m": k_s, "stroke_m": stroke}}))
    c = p.cables[0]
    k_r = EA / c.length_m
    k = k_r * k_s / (k_r + k_s)
    if c.static_N < k_s * stroke:
        assert c.stiffness_N_per_m == approx(k, rel=1e-12) and c.stretch_m == approx(c.static_N / k, rel=1e-12)
    else:
        x_b = stroke * (k_r + k_s) / k_r  # the element's stroke used up, and the rope's stretch under k_s stroke
        assert c.stiffness_N_per_m == approx(k_r, rel=1e-12)
        assert c.stretch_m == approx(x_b + (c.static_N - k_s * stroke) / k_r, rel=1e-12)
    assert p.rope["soft_element"] == {"stiffness_N_per_m": k_s, "stroke_m": stroke}
    assert c.axial_period_s == approx(2 * math.pi * math.sqrt((p.dry_mass_kg + p.added_mass_kg) / c.stiffness_N_per_m))


def test_a_scenario_without_a_payload_is_refused_naming_the_key():
    with pytest.raises(ValueError, match=r"payload\.enabled"):
        lift_plan(load_scenario("kf"))
    with pytest.raises(ValueError, match=r"payload\.enabled"):
        lift_plan(load_scenario("current", {"payload.enabled": False}))


def test_a_payload_that_is_not_heavy_goes_slack_and_says_so():
    p = lift_plan(load_scenario("current", {"payload.net_buoyancy_fraction": 0.0}))
    assert p.predicts_slack and all(c.static_N == 0 and c.slack for c in p.cables)
    assert math.isinf(p.pendulum_period_s) and p.as_dict()["pendulum_period_s"] is None  # JSON-safe
    assert [w for w in p.warnings if "not heavy" in w and "payload.net_buoyancy_fraction" in w]


def test_without_a_disturbance_there_is_no_snap_velocity_and_a_note_says_so():
    p = lift_plan(load_scenario("nominal"))
    assert p.disturbance is None and p.end_jitter_m == 0 and p.snap_load_N == 0 and p.snap_velocity_mps == 0
    assert [n for n in p.notes if "no disturbance" in n]
    kick = lift_plan(load_scenario("current", {"estimation.pose_disturbance": "kick"}))
    assert kick.disturbance == "kick" and [n for n in kick.notes if "kick" in n]


# -- the metrics' "rigging", and the plan against runs -----------------------------------------
def test_a_runs_metrics_carry_its_lift_plan_and_a_run_without_a_payload_none():
    from lfmujoco.loop import simulate

    sc = load_scenario("current", {"duration": 1.0})
    m = simulate(sc, progress=False, log=None).metrics
    assert json.loads(to_json(m["rigging"])) == json.loads(to_json(lift_plan(sc).as_dict()))
    assert list(m)[list(m).index("payload") + 1] == "rigging"
    bare = load_scenario("current", {"duration": 1.0, "payload.enabled": False})
    assert "rigging" not in simulate(bare, progress=False, log=None).metrics


@pytest.mark.slow
@pytest.mark.parametrize("changes", [{}, {"cables.material": "nylon", "payload.net_buoyancy_fraction": -0.3}])
def test_the_plan_predicts_the_runs_slack_sling_verdict_and_its_peaks_within_a_factor_2(changes):
    # `current`, seed 0, 200 s: the default rope snaps (measured: 528 and 307 N, utilisation 1.11); a
    # 30 % heavy payload on 12 mm nylon stays taut (0.67, peaks 546 and 538 N) (docs/payload.md)
    _, m = run_scenario("current", **changes)
    p = lift_plan(load_scenario("current", changes))
    assert p.predicts_slack is (not m["payload"]["slack_sling"]["ok"])
    for c, measured in zip(p.cables, m["payload"]["cables"]):
        assert 0.5 < measured["peak_N"] / c.peak_N < 2.0, (c.hull, measured["peak_N"], c.peak_N)
