"""The sea (lfmujoco/sea.py): the Gauss-Markov current's statistics, limits, seeding and
batching, the depth profile in the physics, and the [sea] table's validation."""

import math

import numpy as np
import pytest

from lfmujoco._mujoco import mujoco
from lfmujoco.hydro import Hydrodynamics, engine, generalized_force, hydro_bodies
from lfmujoco.loop import simulate
from lfmujoco.scenario import ScenarioError, load_scenario
from lfmujoco.scene import CURRENT_MAGIC, build_scene, current_userdata_size
from lfmujoco.sea import Sea, compose, mean_polar, profile_factor


def _sea_scenario(**changes):
    return load_scenario("current").replace(**changes)


def _series(sea: Sea, n: int) -> np.ndarray:
    """(n, n_runs, 3) speed, horizontal and vertical angle over n periods."""
    out = np.empty((n, sea.n_runs, 3))
    for k in range(n):
        sea.step()
        out[k] = sea.state
    return out


@pytest.mark.slow
def test_gauss_markov_mean_spread_and_time_constant_match_their_settings():
    """20 runs x 20,000 periods (0.1 s) of a speed with mean 0.3 m/s, std 0.05 m/s, tau 2 s.

    Tolerances from the AR(1) process x_k = m + a (x_{k-1} - m) + ..., a = exp(-T/tau) =
    0.951, over N = 4e5 samples less 5 tau of start-up per run:
    - the mean: Var = sigma^2 (1 + a) / (1 - a) / N, se = 0.05 * sqrt(40 / 4e5) = 0.0005 m/s;
      allowed 0.0025 m/s (5 se);
    - the variance: Var(s^2) = 2 sigma^4 (1 + a^2) / (1 - a^2) / N, se 1.0 % of sigma^2,
      0.5 % of sigma; allowed 3 % of sigma (6 se);
    - the time constant from the lag-1 autocorrelation: se(a) = sqrt((1 - a^2) / N) =
      4.9e-4, se(tau) = T se(a) / (a ln^2 a) = 1.0 % of tau; allowed 5 % (5 se).
    The limits are 6 sigma away: clipped in a fraction 1e-9 of the samples, no bias."""
    runs, n, skip = 20, 20_000, 100
    mean, std, tau = 0.3, 0.05, 2.0
    sc = _sea_scenario(current=[0.3, 0.0, 0.0], **{"sea.speed.std": std, "sea.speed.time_constant_s": tau})
    sea = Sea([sc] * runs, [np.random.SeedSequence(s) for s in range(runs)])
    x = _series(sea, n)[skip:, :, 0]  # (n - skip, runs)
    assert abs(x.mean() - mean) < 0.0025
    assert abs(x.std() - std) < 0.03 * std
    d = x - x.mean()
    a = (d[1:] * d[:-1]).sum() / (d * d).sum()
    tau_hat = -sc.control_period / math.log(a)
    assert abs(tau_hat - tau) < 0.05 * tau, tau_hat
    # the runs are independent: the correlation of neighbouring runs' series is noise,
    # se 1/sqrt(N_eff) = 1/sqrt(19,900 / 40) = 0.045 per pair; allowed 0.25 for the largest of 19
    rho = [np.corrcoef(x[:, i], x[:, i + 1])[0, 1] for i in range(runs - 1)]
    assert max(abs(v) for v in rho) < 0.25, rho
    # the angles did not move (their std is 0): only the speed varies
    assert np.all(sea.state[:, 1:] == sea.mean[:, 1:])


def test_the_limits_hold_and_are_reached():
    sc = _sea_scenario(current=[0.2, 0.0, 0.0], **{
        "sea.speed.std": 0.2, "sea.speed.time_constant_s": 1.0, "sea.speed.min": 0.15, "sea.speed.max": 0.3,
        "sea.horizontal_angle_deg.std": 30.0, "sea.horizontal_angle_deg.min": -10.0,
        "sea.horizontal_angle_deg.max": 20.0})
    x = _series(Sea([sc], [np.random.SeedSequence(4)]), 5000)[:, 0]
    assert x[:, 0].min() >= 0.15 and x[:, 0].max() <= 0.3
    assert np.mean(x[:, 0] == 0.15) > 0.05 and np.mean(x[:, 0] == 0.3) > 0.05  # clipped, as UUV Simulator does
    h = np.degrees(x[:, 1])
    assert h.min() >= -10.0 - 1e-9 and h.max() <= 20.0 + 1e-9


def test_seeded_reproducible_and_rows_of_a_batch_independent():
    sc = _sea_scenario(**{"sea.speed.std": 0.05, "sea.horizontal_angle_deg.std": 5.0,
                          "sea.vertical_angle_deg.std": 1.0})
    seeds = [np.random.SeedSequence(s) for s in (0, 1, 2)]
    batch = _series(Sea([sc] * 3, seeds), 300)
    again = _series(Sea([sc] * 3, [np.random.SeedSequence(s) for s in (0, 1, 2)]), 300)
    np.testing.assert_array_equal(batch, again)
    for r, s in enumerate((0, 1, 2)):  # each row is the run alone
        alone = _series(Sea([sc], [np.random.SeedSequence(s)]), 300)
        np.testing.assert_array_equal(batch[:, r], alone[:, 0])
    assert not np.array_equal(batch[:, 0], batch[:, 1])
    # making the angle vary changes none of the speed's draws
    only_speed = _series(Sea([_sea_scenario(**{"sea.speed.std": 0.05})], [np.random.SeedSequence(0)]), 300)
    np.testing.assert_array_equal(only_speed[:, 0, 0], batch[:, 0, 0])


def test_it_starts_at_the_scenario_current_and_composes_as_uuv_simulator():
    c = (-0.2, 0.1, 0.05)
    speed, h, v = mean_polar(c)
    np.testing.assert_allclose(compose(speed, h, v), c, atol=1e-15)
    sc = _sea_scenario(current=list(c), **{"sea.speed.std": 0.05})
    sea = Sea([sc], [np.random.SeedSequence(0)])
    np.testing.assert_allclose(sea.step()[0], c, atol=1e-15)
    assert not np.allclose(sea.step()[0], c)


def test_an_angle_s_mean_is_taken_by_whole_turns_into_its_limits():
    from lfmujoco.sea import angle_within

    assert angle_within(-179.0, 150.0, 210.0, 360.0) == 181.0
    assert angle_within(-179.0, -math.inf, 200.0, 360.0) == -179.0  # fits already
    assert angle_within(10.0, 150.0, 210.0, 360.0) == 10.0  # no turn fits: left for the check to refuse
    sc = _sea_scenario(current=[-0.2, -0.001, 0.0], **{"sea.horizontal_angle_deg.std": 5.0,
                                                       "sea.horizontal_angle_deg.min": 150.0,
                                                       "sea.horizontal_angle_deg.max": 210.0})
    sea = Sea([sc], [np.random.SeedSequence(0)])
    assert math.degrees(sea.mean[0, 1]) == pytest.approx(180.0 + math.degrees(math.atan2(0.001, 0.2)))
    np.testing.assert_allclose(sea.step()[0], sc.current, atol=1e-15)  # the same vector


def test_profile_factor_is_the_power_law_and_zero_below_the_seabed():
    z = np.array([-25.0, -20.0, -15.0, -10.0, 0.0, 5.0])
    f = profile_factor(z, -20.0, 0.0, 1.0 / 7.0)
    expected = [0.0, 0.0, 0.25 ** (1 / 7), 0.5 ** (1 / 7), 1.0, 1.25 ** (1 / 7)]
    np.testing.assert_allclose(f, expected, rtol=1e-15)


def test_a_run_with_the_profile_gives_each_hull_its_current_and_logs_it():
    # the seabed 4 m down, below the payload's bottom (3.02 m down: one at -3 m is refused)
    sc = _sea_scenario(duration=2.0, **{"sea.profile.seabed_z_m": -4.0, "sea.profile.reference_z_m": 0.0,
                                        "sea.profile.exponent": 0.5})
    r = simulate(sc, progress=False)
    rec = r.records
    z = rec["hull"]["position"][..., 2]
    expected = np.array(sc.current) * np.sqrt((z + 4.0) / 4.0)[..., None]
    np.testing.assert_allclose(rec["current"], expected, rtol=1e-12, atol=1e-15)
    assert r.metrics["sea"]["speed_mps"]["max"] == pytest.approx(np.linalg.norm(rec["current"][:, 0], axis=1).max())


@pytest.mark.skipif(engine() != "c", reason="the C extension is not built here")
def test_per_body_current_in_c_equals_numpy_and_differs_from_opt_wind():
    scene = build_scene(2, payload=True, current_per_body=True)
    m = scene.model
    assert m.nuserdata == current_userdata_size(m.nbody)
    m.opt.wind[:] = (0.2, 0.0, 0.0)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(1)
    d.qvel[:] = rng.normal(0, 0.3, m.nv)
    bodies = hydro_bodies(m)
    mujoco.mj_forward(m, d)
    with Hydrodynamics():
        mujoco.mj_forward(m, d)
        wind_force = d.qfrc_passive.copy()
        d.userdata[0] = CURRENT_MAGIC
        for i, b in enumerate(bodies):
            d.userdata[1 + 3 * b: 4 + 3 * b] = (0.05 * i, -0.1, 0.02)
        mujoco.mj_forward(m, d)
        per_body = d.qfrc_passive.copy()
    np.testing.assert_allclose(per_body, generalized_force(m, d), rtol=1e-10, atol=1e-9)
    assert np.abs(per_body - wind_force).max() > 1.0
    d.userdata[0] = 0.0  # without the magic every body sees opt.wind again
    np.testing.assert_allclose(generalized_force(m, d), wind_force, rtol=1e-10, atol=1e-9)


def test_a_steady_sea_keeps_the_constant_current():
    """[sea] at its defaults (nothing varies, no profile): the current is the constant one."""
    sc = _sea_scenario(duration=3.0, sea={})
    r = simulate(sc, progress=False)
    np.testing.assert_allclose(r.records["current"], np.broadcast_to(sc.current, r.records["current"].shape),
                               atol=1e-15)
    plain = simulate(load_scenario("current").replace(duration=3.0), progress=False)
    assert "current" not in plain.records.dtype.names
    np.testing.assert_allclose(r.records["hull"]["eta"], plain.records["hull"]["eta"], atol=1e-9)


def test_a_run_in_a_batch_draws_its_current_as_alone():
    from lfmujoco.loop import simulate_batch

    sc = _sea_scenario(duration=2.0, **{"sea.speed.std": 0.1, "sea.speed.time_constant_s": 1.0})
    batch = simulate_batch([sc.replace(seed=s) for s in (0, 1)], progress=False)
    alone = simulate(sc.replace(seed=1), progress=False)
    np.testing.assert_array_equal(batch[1].records["current"], alone.records["current"])
    assert not np.array_equal(batch[0].records["current"], batch[1].records["current"])


@pytest.mark.parametrize("changes, key", [
    ({"sea.speed.std": -0.1}, "sea.speed.std"),
    ({"sea.speed.time_constant_s": 0.0}, "sea.speed.time_constant_s"),
    ({"sea.speed.min": 0.3}, "sea.speed.min"),
    ({"sea.speed.max": 0.1}, "sea.speed.max"),
    ({"sea.speed.min": -0.1}, "sea.speed.min"),
    ({"sea.horizontal_angle_deg.min": 10.0, "sea.horizontal_angle_deg.max": 5.0}, "sea.horizontal_angle_deg"),
    ({"sea.horizontal_angle_deg.min": -90.0, "sea.horizontal_angle_deg.max": 90.0},
     "sea.horizontal_angle_deg.max"),  # the mean is 180 deg: no whole turn brings it within
    ({"sea.vertical_angle_deg.std": float("nan")}, "sea.vertical_angle_deg.std"),
    ({"sea.profile.exponent": 0.0}, "sea.profile.exponent"),
    ({"sea.profile.exponent": 1.5}, "sea.profile.exponent"),
    ({"sea.profile.reference_z_m": -25.0}, "sea.profile"),
    ({"sea.waves": 1}, "sea.waves"),
    ({"sea.speed.mean": 0.2}, "sea.speed.mean"),
])
def test_bad_sea_values_are_refused_naming_the_key(changes, key):
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
        _sea_scenario(**changes)


def test_a_profile_whose_seabed_lies_above_the_team_is_refused_naming_the_key_and_the_depths():
    # issue 37: sea.profile.seabed_z_m = 5 (reference 10 m) with the hulls at z = 0 ran, every body in
    # zero current. The seabed must lie below the hulls' bottoms (a Minerva's: 0.40 m below its origin)
    # and below the payload's (0.40 + 2.12 m drop + 0.5 m side = 3.02 m below z = 0 in `current`).
    with pytest.raises(ScenarioError, match=r"sea\.profile\.seabed_z_m \(5 m\) must lie below the team: the hulls "
                                            r"fly at z = 0 m \(depth\.depth = 0 m\), their bottoms down to "
                                            r"z = -0\.40 m, and the payload's bottom hangs at z = -3\.02 m"):
        _sea_scenario(**{"sea.profile.seabed_z_m": 5.0, "sea.profile.reference_z_m": 10.0})
    with pytest.raises(ScenarioError, match=r"sea\.profile\.seabed_z_m \(-3 m\)"):
        _sea_scenario(**{"sea.profile.seabed_z_m": -3.0})  # between the hulls and the payload's bottom
    _sea_scenario(**{"sea.profile.seabed_z_m": -3.03})  # just below the payload
    # without the payload the hulls' bottoms are the team's lowest point
    with pytest.raises(ScenarioError, match=r"bottoms down to z = -0\.40 m$"):
        _sea_scenario(**{"payload.enabled": False, "sea.profile.seabed_z_m": -0.39})
    _sea_scenario(**{"payload.enabled": False, "sea.profile.seabed_z_m": -0.41})


def test_each_period_s_current_is_the_exact_ar1_step_of_that_period_s_own_draws():
    """Period by period, against the closed form written out here (Fossen 2011 Sec. 8.3, the process
    dx/dt = -(x - m)/tau + w discretised exactly over the control period T, docs/sea.md):

        x_0 = m (the first period's current is the mean: UUV Simulator's Reset),
        x_{k+1} = clip(m + a (x_k - m) + sigma sqrt(1 - a^2) n_k),  a = exp(-T / tau),

    with n_k the sea's own three standard normals of period k. A current one period late, a rate
    used as the time constant (exp(-T tau)), Euler's a = 1 - T/tau, or the physics timestep (0.01 s)
    in place of the control period (0.1 s) each moves the first stepped value by more than 1e-3."""
    from lfmujoco.link import link_seed
    from lfmujoco.sea import SEA_STREAM

    T = 0.1  # s, `current`'s control period (its physics step is 0.01 s)
    spec = {"sea.speed.std": 0.05, "sea.speed.time_constant_s": 0.5, "sea.speed.min": 0.1, "sea.speed.max": 0.5,
            "sea.horizontal_angle_deg.std": 20.0, "sea.horizontal_angle_deg.time_constant_s": 0.3,
            "sea.vertical_angle_deg.std": 2.0, "sea.vertical_angle_deg.time_constant_s": 2.0}
    sc = _sea_scenario(current=[0.3, 0.0, 0.0], **spec)
    assert sc.control_period == T and sc.timestep == 0.01
    mean = np.array([0.3, 0.0, 0.0])  # m/s, rad, rad: |current| and its direction, by hand
    sigma = np.array([0.05, math.radians(20.0), math.radians(2.0)])
    a = np.exp(-T / np.array([0.5, 0.3, 2.0]))
    lo, hi = np.array([0.1, -np.inf, -np.inf]), np.array([0.5, np.inf, np.inf])
    seed = np.random.SeedSequence(11)
    rng = np.random.default_rng(link_seed(seed, SEA_STREAM))
    sea = Sea([sc], [seed])
    x = mean.copy()
    for k in range(200):
        if k:
            x = np.clip(mean + a * (x - mean) + sigma * np.sqrt(1.0 - a * a) * rng.standard_normal(3), lo, hi)
        c = sea.step()[0]
        np.testing.assert_allclose(sea.state[0], x, rtol=1e-12, atol=1e-15, err_msg=f"period {k}")
        expected = x[0] * np.array([math.cos(x[1]) * math.cos(x[2]), math.sin(x[1]) * math.cos(x[2]), math.sin(x[2])])
        np.testing.assert_allclose(c, expected, rtol=1e-12, atol=1e-15, err_msg=f"period {k}")


@pytest.mark.slow
def test_the_stationary_variance_and_autocorrelation_are_the_closed_form_at_a_short_time_constant():
    """tau = 0.2 s over T = 0.1 s periods: the lag-k autocorrelation of the exact AR(1) step is
    exp(-k T / tau) = 0.607, 0.368, 0.223, and the stationary variance is sigma^2. Euler's step
    (a = 1 - T/tau = 0.5), a rate used as the time constant (a = exp(-T tau) = 0.98) or the physics
    step for the period (a = exp(-0.01/0.2) = 0.95) miss these by 40 to 150 standard errors.

    20 runs x 5,000 periods, less 50 periods (25 tau) of start-up each: N = 99,000 samples.
    se of the lag-1 estimate sqrt((1 - a^2)/N) = 0.0025, allowed 0.0125 (5 se) at every lag;
    se of the variance sigma^2 sqrt(2 (1 + a^2)/(1 - a^2)/N) = 0.66 % of sigma^2, allowed 4 % (6 se).
    No limits: nothing is clipped."""
    runs, n, skip = 20, 5000, 50
    std, tau, T = 0.05, 0.2, 0.1
    sc = _sea_scenario(current=[0.3, 0.0, 0.0], **{"sea.speed.std": std, "sea.speed.time_constant_s": tau,
                                                   "sea.speed.min": None})
    sea = Sea([sc] * runs, [np.random.SeedSequence(100 + s) for s in range(runs)])
    x = _series(sea, n)[skip:, :, 0]  # (n - skip, runs)
    d = x - 0.3
    assert abs((d * d).mean() / std**2 - 1.0) < 0.04
    for lag in (1, 2, 3):
        rho = (d[lag:] * d[:-lag]).sum() / (d * d).sum()
        assert abs(rho - math.exp(-lag * T / tau)) < 0.0125, (lag, rho)
