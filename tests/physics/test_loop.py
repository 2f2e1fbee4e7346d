"""The loop (lfmujoco/loop.py): what it logs each period, scheduled open-loop inputs, and
batches.

- What the loop logs each period that no other test reads against an independent value
  (found by loop.py's mutation sample, docs/testing.md); formerly tests/physics/test_loop.py.
- Scheduled open-loop inputs act from their start until just before their stop, to the
  control period (issue 25: the timing of open-loop inputs). The kf scenario's pulse is the
  one such input today; its filter error alone does not show a pulse one period late;
  formerly tests/physics/test_loop.py.
- Runs stepped together in one batch are the runs alone: nothing of run 0 (its filter
  design, its payload's drop, its formation) reaches the others, and what happened to one
  run before its reset does not follow it; a run alone equals the same run in a batch of 20
  at any thread count (formerly in tests/physics/test_engine.py).

The timing of what each controller reads is tests/physics/test_loop_timing.py; a run restarted
inside a batch, tests/physics/test_batched_restart.py."""

import numpy as np
import pytest

from lfmujoco.loop import Episode, simulate, simulate_batch
from lfmujoco.scenario import load_scenario

BASE = {"duration": 20.0}


def _same_alone_and_together(runs):
    together = simulate(runs, progress=False)
    for sc, res in zip(runs, together):
        alone = simulate(sc, progress=False)
        assert res.status == alone.status == "completed"
        np.testing.assert_array_equal(res.records["hull"]["eta"], alone.records["hull"]["eta"])
        if "estimate" in alone.records.dtype.names:
            np.testing.assert_array_equal(res.records["estimate"], alone.records["estimate"])
    return together


@pytest.mark.slow
def test_each_run_keeps_its_own_kalman_filter_design():
    base = load_scenario("current", BASE)
    runs = [base, base.replace(**{"estimation.measurement_cov": 25.0, "estimation.process_psd": [5.0] * 6})]
    together = _same_alone_and_together(runs)
    assert not np.array_equal(together[0].records["estimate"], together[1].records["estimate"])


@pytest.mark.slow
def test_each_run_hangs_its_payload_at_its_own_drop():
    base = load_scenario("current", {**BASE, "payload.cable_lengths": [3.5, 3.5]})
    runs = [base, base.replace(**{"payload.swing_angle_deg": 30.0})]
    together = _same_alone_and_together(runs)
    z0 = [r.records["payload"]["position"][0, 2] for r in together]
    assert z0[0] != pytest.approx(z0[1], abs=0.1)  # 2.12 m against 1.22 m of drop


@pytest.mark.slow
def test_each_run_flies_its_own_formation():
    base = load_scenario("current", BASE)
    _same_alone_and_together([base.replace(**{"formation.offset": o}) for o in
                              ([-4.24, 0.0, 0.0], [0.0, 4.24, 0.0], [3.0, -3.0, 0.0])])


def test_a_mujoco_error_does_not_outlive_the_run_s_reset():
    from lfmujoco._mujoco import mujoco

    sc = load_scenario("current", {"duration": 2.0})
    with Episode([sc, sc.replace(seed=1)], log=None) as ep:
        real = ep.sim.batch.rollout  # a payload run steps through rollout: every substep's cable tensions

        def failing(*args, **kwargs):
            real(*args, **kwargs)
            raise mujoco.batch.SimulationError([1], "injected")

        ep.sim.batch.rollout = failing
        ep.apply(ep.decide())
        assert ep.advance() == [1]
        ep.sim.batch.rollout = real
        ep.reset_runs(np.array([False, True]))
        ep.apply(ep.decide())
        assert ep.advance() == []  # run 1 starts again clean


def test_a_single_path_as_the_log_is_one_file(tmp_path):
    sc = load_scenario("current", {"duration": 2.0})
    for path in (str(tmp_path / "a.rec"), tmp_path / "b.rec"):
        res = simulate(sc, progress=False, log=path)
        assert len(res.log) == 20
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.rec", "b.rec"]


# -- what the loop logs each period (formerly tests/physics/test_loop.py) -----------------
def test_the_logged_hull_separation_is_the_least_centre_distance():
    # every period the distance of the logged centres in 3-D (not the least coordinate's)
    res = simulate(load_scenario("current", {"duration": 1.0}), progress=False)
    pos = res.records["hull"]["position"]  # (n, 2 hulls, 3)
    want = np.linalg.norm(pos[:, 0] - pos[:, 1], axis=-1)
    np.testing.assert_allclose(res.records["hull_separation"], want, rtol=1e-12, atol=0)
    assert want.min() > 1.0


def test_the_fields_derived_a_chunk_at_a_time_are_those_of_each_period_bit_for_bit():
    # Euler angles, tilts, the least separation and eq. (34)'s pose are filled at each chunk's
    # end (Episode._complete); they must be what the period's own state gives, exactly, also
    # across a chunk boundary (256 periods) and in a batch with a run ended early
    from lfmujoco.controllers.formation import desired_follower_pose
    from lfmujoco.kinematics import euler_from_quat, tilt_from_quat

    sc = load_scenario("team3", {"duration": 30.0})
    seen = []  # the state each period's record is read from: after the physics of the one before

    def grab(sim, k):
        h, p = sim.hull_states(), sim.body_state("payload")
        seen.append((h.quaternion.copy(), h.position.copy(), h.eta.copy(), p.quaternion.copy()))

    runs = [sc, sc.replace(seed=4, duration=20.0)]
    results = simulate_batch(runs, progress=False, on_step=grab)
    for r, res in enumerate(results):
        rec, n = res.records, len(res.records)
        assert n == (300 if r == 0 else 200)
        for k in range(1, n):
            q, pos, eta, pq = (a[r] for a in seen[k - 1])
            hull = rec["hull"][k]
            assert np.array_equal(hull["euler"], euler_from_quat(q)) and np.array_equal(hull["tilt"], tilt_from_quat(q))
            assert np.array_equal(rec["payload"]["euler"][k], euler_from_quat(pq))
            assert np.array_equal(rec["payload"]["tilt"][k], tilt_from_quat(pq))
            chi_d = np.array(res.geometry.offsets[1:])
            want = desired_follower_pose(eta[list(res.geometry.targets[1:])], chi_d)
            assert np.array_equal(rec["follower"]["desired_pose"][k], want)
            d = [np.sqrt(np.square(pos[i] - pos[j]).sum()) for i in range(3) for j in range(i + 1, 3)]
            assert rec["hull_separation"][k] == min(d)


# -- open-loop inputs (formerly tests/physics/test_loop.py) ----------------------------
@pytest.fixture(scope="module")
def pulsed():
    sc = load_scenario("kf", {"duration": 3.0, "pulse.start": 1.0, "pulse.stop": 2.0})
    result = simulate(sc, progress=False)
    return sc, result.records


def test_the_pulse_acts_from_its_start_to_just_before_its_stop(pulsed):
    sc, rec = pulsed
    dt = sc.control_period
    t = rec["t"]
    surge = rec["hull"]["wrench_requested"][:, 0, 0]  # the leader's requested surge, N
    on = np.isclose(surge, sc.pulse.wrench[0])
    first, last = t[on].min(), t[on].max()
    assert first == pytest.approx(sc.pulse.start, abs=1e-9)  # the sample at t = start acts
    assert last == pytest.approx(sc.pulse.stop - dt, abs=1e-9)  # the one at t = stop does not
    assert on.sum() == round((sc.pulse.stop - sc.pulse.start) / dt)  # and every one between
    assert np.all(surge[~on] == 0.0)  # open loop: nothing else is asked of the leader's surge


@pytest.mark.slow
def test_a_run_alone_equals_the_same_run_in_a_batch_of_20_at_any_thread_count():
    base = load_scenario("current", {"duration": 15.0})
    runs = [base.replace(seed=s) for s in range(20)]
    one = simulate_batch(runs, progress=False, nthread=1)
    two = simulate_batch(runs, progress=False, nthread=2)
    alone = simulate(runs[7], progress=False)
    np.testing.assert_array_equal(one[7].records, alone.records)
    for a, b in zip(one, two):
        np.testing.assert_array_equal(a.records, b.records)
    assert not np.array_equal(one[7].records["hull"]["eta"], one[8].records["hull"]["eta"])  # seeds differ
