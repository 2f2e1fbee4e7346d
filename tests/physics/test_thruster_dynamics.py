"""The thrusters' first-order lag ([thrusters] time_constant_s): MuJoCo's filterexact
dynamics against a hand-written exact filter and against the closed-form step response
1 - exp(-t / tau); tau = 0 is the ideal thruster, the very model of before; a negative
tau is refused naming its key."""

import math

import numpy as np
import pytest

from lfmujoco._mujoco import mujoco
from lfmujoco.scenario import ScenarioError, load_scenario
from lfmujoco.scene import build_scene
from lfmujoco.team import structure_key
from lfmujoco.thrusters import thruster_ids

TAU = 0.3  # s, a time constant of the order Yoerger et al. (1990) discuss (our choice for the test)


def _blob(model) -> np.ndarray:
    buf = np.zeros(mujoco.mj_sizeModel(model), np.uint8)
    mujoco.mj_saveModel(model, None, buf)
    return buf


def _step_response(tau: float, command: float, seconds: float):
    """MuJoCo's force of thruster 1 of one hull after a step of ``command`` at t = 0: (t, F)."""
    scene = build_scene(1, payload=False, thruster_time_constant=tau)
    m = scene.model
    d = mujoco.MjData(m)
    act = thruster_ids(m, scene.hulls)[0][0, 0]
    d.ctrl[act] = command
    n = int(round(seconds / m.opt.timestep))
    t, f = np.empty(n + 1), np.empty(n + 1)
    t[0], f[0] = 0.0, d.act[m.actuator_actadr[act]]
    for k in range(1, n + 1):
        mujoco.mj_step(m, d)
        t[k], f[k] = d.time, d.act[m.actuator_actadr[act]]  # the force the next step applies (unit gain)
    return m, t, f


def test_lagged_thrusters_are_filterexact_with_their_time_constant():
    m = build_scene(2, payload=False, thruster_time_constant=TAU).model
    assert m.na == 10  # one filter state per thruster
    assert np.all(m.actuator_dyntype == mujoco.mjtDyn.mjDYN_FILTEREXACT)
    assert np.all(m.actuator_dynprm[:, 0] == TAU)


def test_step_response_matches_a_hand_written_exact_filter():
    m, t, f = _step_response(TAU, 200.0, 2.0)
    alpha = 1.0 - math.exp(-m.opt.timestep / TAU)  # F_k+1 = F_k + (u - F_k)(1 - e^{-h/tau}), exact for a held u
    mine = np.empty_like(f)
    mine[0] = 0.0
    for k in range(1, len(f)):
        mine[k] = mine[k - 1] + (200.0 - mine[k - 1]) * alpha
    np.testing.assert_allclose(f, mine, rtol=0, atol=1e-9)


@pytest.mark.parametrize("tau", [0.05, 0.2, 1.0])
def test_step_response_time_constant_is_within_two_percent(tau):
    """tau measured as the time the force reaches 1 - 1/e of the step, interpolated."""
    _, t, f = _step_response(tau, -150.0, 5.0 * tau)
    y = f / -150.0
    i = int(np.argmax(y >= 1.0 - math.exp(-1.0)))
    measured = np.interp(1.0 - math.exp(-1.0), y[i - 1: i + 1], t[i - 1: i + 1])
    assert abs(measured - tau) <= 0.02 * tau
    # and the whole response is the closed form
    np.testing.assert_allclose(y, 1.0 - np.exp(-t / tau), atol=1e-9)


def test_zero_time_constant_is_the_ideal_thruster_bit_for_bit():
    assert np.array_equal(_blob(build_scene(2).model), _blob(build_scene(2, thruster_time_constant=0.0).model))
    m = build_scene(2).model
    assert m.na == 0 and np.all(m.actuator_dyntype == mujoco.mjtDyn.mjDYN_NONE)


def test_time_constant_reaches_the_scene_and_splits_batches():
    from lfmujoco.scene import scene_for

    sc = load_scenario("nominal", {"payload.enabled": False})
    lag = sc.replace(**{"thrusters.time_constant_s": TAU})
    assert scene_for(lag).model.actuator_dynprm[0, 0] == TAU
    assert scene_for(sc).model.na == 0
    assert structure_key(sc) != structure_key(lag)


@pytest.mark.parametrize("value", [-0.1, float("nan")])
def test_bad_time_constant_is_refused_naming_its_key(value):
    with pytest.raises(ScenarioError, match=r"thrusters\.time_constant_s"):
        load_scenario("nominal", {"thrusters.time_constant_s": value})
    with pytest.raises(ValueError, match="thruster_time_constant"):
        build_scene(1, payload=False, thruster_time_constant=value)


# -- the response the allocator knows: slew, reverse, dead band, the reachable range ---------
from lfmujoco.controllers.allocation import ThrusterResponse, ThrustAllocator  # noqa: E402
from lfmujoco.loop import Episode  # noqa: E402


def _matrix():
    from lfmujoco.thrusters import thrust_allocation_matrix
    return thrust_allocation_matrix(build_scene(1, payload=False).model, "leader")


def test_reachable_range_is_the_closed_form_of_slew_and_lag():
    r = ThrusterResponse(300.0, time_constant=0.2, slew_rate=500.0, reverse_fraction=0.5)
    f0 = np.array([0.0, 290.0, -140.0])
    lo, hi = r.reachable(f0, 0.1)
    a = 1.0 - math.exp(-0.5)  # 1 - e^{-T/tau}
    # commands within f0 +- S tau = +-100 N, and within [-150, 300] N
    np.testing.assert_allclose(lo, f0 + (np.array([-100.0, 190.0, -150.0]) - f0) * a, rtol=1e-14)
    np.testing.assert_allclose(hi, f0 + (np.array([100.0, 300.0, -40.0]) - f0) * a, rtol=1e-14)
    # without lag the slew bounds the step per period: S T = 50 N
    lo, hi = ThrusterResponse(300.0, slew_rate=500.0).reachable(f0, 0.1)
    np.testing.assert_allclose(hi, [50.0, 300.0, -90.0])


def test_command_for_reaches_the_planned_force_and_the_dead_band_gives_nothing():
    r = ThrusterResponse(300.0, time_constant=0.2, slew_rate=500.0, dead_band=5.0)
    f0 = np.array([10.0, 0.0])
    lo, hi = r.reachable(f0, 0.1)
    plan = np.array([(lo[0] + hi[0]) / 2, 1.0])  # the second asks for a command inside the dead band
    u = r.command_for(plan, f0, 0.1)
    assert math.isclose(r.delivered(u, f0, 0.1)[0], plan[0], rel_tol=1e-12)
    assert u[1] == 0.0 and r.delivered(u, f0, 0.1)[1] == 0.0


@pytest.mark.parametrize("mode", ["priority", "clip", "scale"])
def test_symmetric_bounds_give_the_unbounded_allocation(mode):
    """Bit for bit, but for "scale", whose bounded path also clips the scaled forces'
    last-ulp overshoot of the bound."""
    alloc = ThrustAllocator(_matrix(), saturation=mode)
    rng = np.random.default_rng(1)
    h, v = rng.normal(0, 400, (500, 3)), rng.normal(0, 300, (500, 2))
    free = alloc.allocate(h, v)
    bound = alloc.allocate(h, v, lower=np.full((500, 5), -300.0), upper=np.full((500, 5), 300.0))
    assert np.array_equal(free.saturated, bound.saturated)
    if mode == "scale":
        np.testing.assert_allclose(free.forces, bound.forces, rtol=1e-14, atol=0)
    else:
        assert np.array_equal(free.forces, bound.forces)


def test_priority_rule_holds_within_a_reachable_range():
    """Against a brute force over the factor s of f = a + s b (a: the yaw moment's
    allocation, b: the forces'): the moment is kept whenever some s in [0, 1] fits the
    range, with the largest such s; a request that fits is met exactly."""
    T = _matrix()
    alloc = ThrustAllocator(T)
    inv = np.linalg.inv(T[np.ix_([0, 1, 5], [0, 3, 4])])
    rng = np.random.default_rng(2)
    n = 300
    lower, upper = rng.uniform(-200, -20, (n, 5)), rng.uniform(20, 200, (n, 5))
    h = rng.normal(0, 150, (n, 3)) * [1.0, 1.0, 0.2]
    out = alloc.allocate(h, np.zeros((n, 2)), lower=lower, upper=upper)
    cols = [0, 3, 4]
    assert np.all(out.forces >= lower - 1e-9) and np.all(out.forces <= upper + 1e-9)
    grid = np.linspace(0.0, 1.0, 2001)
    kept_any = 0
    for i in range(n):
        a = inv @ np.array([0.0, 0.0, h[i, 2]])
        b = inv @ np.array([h[i, 0], h[i, 1], 0.0])
        f = a[None] + grid[:, None] * b[None]
        ok = np.all((f >= lower[i, cols] - 1e-9) & (f <= upper[i, cols] + 1e-9), axis=1)
        w = out.wrench_applied[i, [0, 1, 5]]
        if ok[-1]:
            np.testing.assert_allclose(w, h[i], atol=1e-6)  # it fits: met exactly
        elif ok.any():
            kept_any += 1
            assert math.isclose(w[2], h[i, 2], abs_tol=1e-6)  # the moment kept
            s_best = grid[ok].max()
            s = np.linalg.lstsq(h[i, :2, None], w[:2], rcond=None)[0][0]
            np.testing.assert_allclose(w[:2], s * h[i, :2], atol=1e-6)  # the forces' direction kept
            assert s_best - 1e-3 <= s <= s_best + 1e-3  # by the largest factor that fits
    assert kept_any > 20  # the case is exercised


def test_in_the_loop_the_slew_limit_holds_and_the_physics_delivers_the_predicted_force():
    sc = load_scenario("current", {"thrusters": "realistic", "duration": 20.0, "payload.enabled": False})
    r = ThrusterResponse(sc.thrust_limit, time_constant=0.2, slew_rate=500.0)
    with Episode([sc], log=None) as ep:
        assert ep.team.allocator.response.slew_rate == 500.0
        for _ in range(sc.n_steps):
            f0 = ep.sim.thruster_forces()
            out = ep.apply(ep.decide())
            u = ep.sim.thrust("follower")
            rate = np.abs(u - f0[:, 1]) / r.time_constant  # N/s, the largest over the period: at its start
            assert np.all(rate <= 500.0 * (1 + 1e-12))
            assert np.all(u >= -sc.thrusters.reverse_fraction * sc.thrust_limit - 1e-9)
            ep.advance()
            np.testing.assert_allclose(ep.sim.thruster_forces(), out.forces, atol=1e-6)  # the delivered force
            np.testing.assert_allclose(out.wrench_applied, ep.matrix_apply(out.forces), atol=1e-9)


def test_slew_limit_holds_at_every_physics_step():
    scene = build_scene(1, payload=False, thruster_time_constant=0.2)
    m = scene.model
    d = mujoco.MjData(m)
    r = ThrusterResponse(300.0, time_constant=0.2, slew_rate=500.0)
    f = np.zeros(5)
    forces = [f.copy()]
    for period in range(30):
        u = r.command_for(np.full(5, 300.0 if period < 15 else -300.0), f, 0.1)
        d.ctrl[:] = u
        for _ in range(10):
            mujoco.mj_step(m, d)
            forces.append(d.act.copy())
        f = d.act.copy()
    rate = np.abs(np.diff(np.array(forces), axis=0)) / m.opt.timestep
    assert rate.max() <= 500.0 * (1 + 1e-9)
    assert rate.max() > 0.9 * 500.0  # the limit is reached, so the test can fail


def test_realistic_preset_takes_the_t200_reverse_fraction_and_keys_override_it():
    th = load_scenario("current", {"thrusters": "realistic"}).thrusters
    assert math.isclose(th.reverse_fraction, 4.1 / 5.25) and th.time_constant_s == 0.2
    th = load_scenario("current", {"thrusters.preset": "realistic", "thrusters.slew_rate_N_per_s": 900.0}).thrusters
    assert th.slew_rate_N_per_s == 900.0 and th.time_constant_s == 0.2
    m = build_scene(1, payload=False, reverse_fraction=0.5).model
    np.testing.assert_allclose(m.actuator_ctrlrange, [[-150.0, 300.0]] * 5)


@pytest.mark.parametrize("key, value", [("thrusters.reverse_fraction", 1.5), ("thrusters.reverse_fraction", 0.0),
                                        ("thrusters.dead_band_N", -1.0), ("thrusters.slew_rate_N_per_s", 0.0),
                                        ("thrusters.preset", "fast")])
def test_bad_thruster_values_are_refused_naming_the_key(key, value):
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
        load_scenario("current", {key: value})


# -- the dead band and the slew limit together (issue 37) -------------------------------------
#: The ``realistic`` preset's thruster (lfmujoco/scenario.py THRUSTER_PRESETS), written out
#: here so that a change to the preset does not change what these tests check.
REALISTIC = dict(time_constant=0.2, slew_rate=500.0, dead_band=(25.0 / 400.0) ** 2 * 340.0,
                 reverse_fraction=4.1 / 5.25)


def _slew_step(r: ThrusterResponse, period: float) -> float:
    """N, the largest |u - F0| the slew limit allows: S tau with a lag (|dF/dt| = |u - F| / tau
    is largest at the period's start), S T without one (the force is a step)."""
    return r.slew_rate * (r.time_constant if r.time_constant > 0 else period)


def test_a_slew_clipped_command_inside_the_dead_band_is_kept():
    """Issue 37's case: from 100.97 N the slew limit allows at most 100 N less (S tau), a
    command of 0.97 N, inside the 1.33 N dead band. Zeroing it made the force fall at
    100.97 / 0.2 = 505 N/s; the command must stay at the slew bound, 500 N/s."""
    r = ThrusterResponse(300.0, **REALISTIC)
    assert r.dead_band == 1.328125  # the case's dead band
    u = float(r.command_for(1.0, 100.97, 0.1))
    assert u == pytest.approx(100.97 - 500.0 * 0.2, rel=1e-12)  # 0.97 N: the slew bound, kept
    assert abs(u - 100.97) / r.time_constant <= 500.0 * (1 + 1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("tau", [0.0, 0.05, 0.2, 1.0])
def test_the_command_never_breaks_the_slew_limit_or_the_thrust_limits(tau):
    """Random requests (within and beyond the limits, many inside the dead band) from
    random forces and from the forces a random sequence of requests leaves behind: every
    command is within the slew step of the force it starts from and within the limits,
    and so is every force delivered (a convex mix of the two)."""
    rng = np.random.default_rng(37)
    r = ThrusterResponse(300.0, **{**REALISTIC, "time_constant": tau, "dead_band": 5.0})
    low, high = -r.reverse_fraction * r.limit, r.limit
    n = 20_000
    pick = rng.integers(0, 3, n)  # a third each: anywhere, inside or near the dead band, about the slew step
    f_end = np.select([pick == 0, pick == 1], [rng.uniform(-1.5 * high, 1.5 * high, n),
                                               rng.uniform(-2 * r.dead_band, 2 * r.dead_band, n)],
                      rng.uniform(-120.0, 120.0, n))
    f0 = np.where(rng.random(n) < 0.5, rng.uniform(low, high, n), rng.uniform(-110.0, 110.0, n).clip(low, high))
    period = rng.choice([0.01, 0.05, 0.1, 0.3], n)
    for _ in range(2):  # the random starts, then the forces a second request moves on from
        u = np.array([r.command_for(f_end[i], f0[i], period[i]) for i in range(n)])
        step = np.array([_slew_step(r, p) for p in period])
        excess = np.abs(u - f0) - step * (1 + 1e-12) - 1e-12  # N beyond the slew step
        assert excess.max() <= 0, f"{excess.max():.4g} N beyond the slew step, from {f0[excess.argmax()]!r} N"
        assert np.all((low - 1e-12 <= u) & (u <= high + 1e-12))
        at_bound = np.mean(excess > -1e-9)  # the slew clip active: the test can fail
        assert at_bound > 0.05 or tau == 1.0  # tau = 1 s: S tau = 500 N, beyond any step here
        f0 = np.array([r.delivered(u[i], f0[i], period[i]) for i in range(n)])
        assert np.all((low - 1e-12 <= f0) & (f0 <= high + 1e-12))
        f_end = rng.permutation(f_end)


@pytest.mark.parametrize("request_N, start_N", [(1.0, 0.0), (-1.0, 0.0), (1.0, 100.97), (-1.3, -60.0)])
def test_a_request_inside_the_dead_band_delivers_nothing(request_N, start_N):
    """A force inside the dead band cannot be held (the propeller does not turn): held
    over many periods, the request is delivered as zero, from rest at once and from a
    running thruster once the slew limit lets it stop, without a pulse in between. Before,
    the lag's lead pulsed the command between 0 and 1.63 N: 1 N came out at 0.80 N mean."""
    r = ThrusterResponse(300.0, **REALISTIC)
    assert abs(request_N) < r.dead_band
    f, delivered, commands = start_N, [], []
    for _ in range(100):
        u = float(r.command_for(request_N, f, 0.1))
        assert abs(u - f) <= 500.0 * 0.2 * (1 + 1e-12)
        f = float(r.delivered(u, f, 0.1))
        commands.append(u)
        delivered.append(f)
    assert np.all(np.array(delivered[10:]) == 0.0) and np.all(np.array(commands[10:]) == 0.0)
    assert np.mean(delivered[10:]) == 0.0


def test_a_request_just_outside_the_dead_band_is_delivered_and_held():
    r = ThrusterResponse(300.0, **REALISTIC)
    f, delivered = 0.0, []
    for _ in range(20):
        f = float(r.delivered(r.command_for(1.5, f, 0.1), f, 0.1))
        delivered.append(f)
    np.testing.assert_allclose(delivered, 1.5, rtol=1e-12)  # reached in the first period, then held


def test_in_a_closed_loop_with_the_realistic_preset_no_force_changes_faster_than_the_slew_rate():
    """`current` with the realistic thrusters and its payload, 8 s (the first breach was at
    5.0 s, 505.6 N/s, before the fix). With the command u held over a period, the
    filter's rate |dF/dt| = |u - F| / tau only falls over it, so its largest is at the
    period's start, |u - F0| / tau, read here from the physics (the filter's state) and the
    command the physics holds; after the period the physics' force is checked against the
    closed form F0 + (u - F0) alpha."""
    sc = load_scenario("current", {"thrusters": "realistic", "duration": 8.0})
    tau = sc.thrusters.time_constant_s
    worst = 0.0
    with Episode([sc], log=None) as ep:
        r = ep.team.allocator.response
        names = ep.sim.hulls
        for _ in range(sc.n_steps):
            f0 = ep.sim.thruster_forces()
            ep.apply(ep.decide())
            u = np.stack([ep.sim.thrust(h) for h in names], axis=1)  # (runs, hulls, 5), the held commands
            worst = max(worst, float(np.abs(u - f0).max()) / tau)
            assert np.all(u >= -sc.thrusters.reverse_fraction * sc.thrust_limit - 1e-9)
            assert np.all(u <= sc.thrust_limit + 1e-9)
            ep.advance()
            np.testing.assert_allclose(ep.sim.thruster_forces(), r.delivered(u, f0, sc.control_period), atol=1e-6)
    assert worst <= 500.0 * (1 + 1e-12)
    assert worst > 0.95 * 500.0  # the limit is reached: the test can fail


@pytest.mark.parametrize("tau, substeps", [(0.05, 10), (0.2, 10), (0.2, 1), (1.0, 25)])
def test_mujocos_filter_and_the_allocators_alpha_agree_over_a_period(tau, substeps):
    """One object, two models of one lag: MuJoCo's filterexact over a control period of
    ``substeps`` physics steps reaches the fraction ThrusterResponse.alpha says, to
    rounding (an Euler filter, alpha = T / tau, differs by 10-20 % here)."""
    scene = build_scene(1, payload=False, thruster_time_constant=tau)
    m = scene.model
    d = mujoco.MjData(m)
    acts = thruster_ids(m, scene.hulls)[0][0]
    r = ThrusterResponse(300.0, time_constant=tau)
    period = substeps * m.opt.timestep
    f0 = np.array([0.0, 40.0, -80.0, 120.0, 300.0])
    d.act[m.actuator_actadr[acts]] = f0
    u = np.array([200.0, -30.0, -80.0, 300.0, -300.0])
    d.ctrl[acts] = u
    for _ in range(substeps):
        mujoco.mj_step(m, d)
    np.testing.assert_allclose(d.act[m.actuator_actadr[acts]], r.delivered(u, f0, period), rtol=1e-12, atol=1e-9)
    assert math.isclose(r.alpha(period), -math.expm1(-period / tau), rel_tol=1e-15)


@pytest.mark.parametrize("kwargs, name", [
    (dict(time_constant=-0.1), "time_constant"), (dict(time_constant=float("nan")), "time_constant"),
    (dict(time_constant=float("inf")), "time_constant"), (dict(slew_rate=0.0), "slew_rate"),
    (dict(slew_rate=-5.0), "slew_rate"), (dict(slew_rate=float("nan")), "slew_rate"),
    (dict(dead_band=-1.0), "dead_band"), (dict(dead_band=300.0), "dead_band"),
    (dict(dead_band=float("nan")), "dead_band"), (dict(reverse_fraction=0.0), "reverse_fraction"),
    (dict(reverse_fraction=1.01), "reverse_fraction"),
])
def test_a_bad_response_is_refused_naming_the_argument_and_the_edges_are_allowed(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ThrusterResponse(300.0, **kwargs)
    edge = ThrusterResponse(300.0, time_constant=0.0, slew_rate=float("inf"), dead_band=0.0, reverse_fraction=1.0)
    assert edge.ideal
    ThrusterResponse(300.0, time_constant=5.0, slew_rate=1e-3, dead_band=299.9, reverse_fraction=1e-3)
