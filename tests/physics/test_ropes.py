"""The cables as ropes (lfmujoco.cables, params.Cable, docs/payload.md): statics, stretch,
the rope's snaps and slack, the slack-sling criterion, a cable that breaks, bad parameters.

The physics is checked against hand statics: hulls pinned at their stations (their pose
and velocity written back before every physics step), the payload free on its ropes.
"""

import dataclasses
import math

import numpy as np
import pytest

from lfmujoco.cables import rope_of, slack_sling, static_hang, static_hang_of
from lfmujoco.loop import simulate
from lfmujoco.params import CABLE, Cable
from lfmujoco.scenario import ScenarioError, load_scenario, parse_scenario
from lfmujoco.scene import cable_tension_sensors, scene_for
from lfmujoco.sim import Simulation
from lfmujoco.team import TeamError, team_geometry

NET = 1025.0 * 9.807 * 0.5**3 * (1 / 0.97 - 1)  # N, the 3 % heavy payload's weight in water, 38.86 N


def _pinned(sim, steps, *, lift=0.0, force=0.0):
    """Hold every hull where it starts for ``steps`` physics steps, the payload raised ``lift`` m
    at the start and pushed down by ``force`` N throughout; each step's tensions (steps, H), read
    at each step's start (after it, the hulls have moved a few micrometres under the ropes' pull)."""
    held = {h: (sim.qpos(h).copy(), sim.qvel(h).copy()) for h in sim.hulls}
    sim.qpos("payload")[:, 2] += lift
    sim._xfrc[:, sim._body_id["payload"], 2] = -force
    out = []
    for _ in range(steps):
        for h, (q, v) in held.items():
            sim.qpos(h)[:], sim.qvel(h)[:] = q, 0.0 * v
        sim.step(1)
        out.append(sim.rope.peak[0].copy())  # at the step's start, the hulls where they were held
    return np.array(out)


@pytest.mark.parametrize("name", ["nominal", "team3", "chain3"])
def test_a_static_hang_gives_each_cables_tension_from_statics_within_1_percent(name):
    # let go 0.1 mm above its static hang (its ropes stretch 0.2-0.3 mm), the payload rings on its
    # ropes without going slack; its mean tensions are the statics
    sc = load_scenario(name)
    hang = static_hang_of(sc, team_geometry(sc))
    with Simulation(scene_for(sc)) as sim:
        sim.reset(depth=sc.depth.depth)
        t = _pinned(sim, 600, lift=1e-4)[300:]
    np.testing.assert_allclose(t.mean(axis=0), hang.tensions, rtol=0.01)
    # and the statics are the geometry's: the net weight shared by the cables' vertical pulls
    if name == "nominal":  # two cables at 45 deg
        np.testing.assert_allclose(hang.tensions, NET / (2 * math.sin(math.radians(45))), rtol=1e-3)


@pytest.mark.parametrize("EA", [4.52e5, 1.0e5])
def test_a_step_in_load_stretches_the_rope_by_F_over_EA_over_L_within_2_percent(EA):
    # a lone hull on a vertical 3 m rope: pushing the payload down by 200 N stretches it 200 N / (EA / L) more
    sc = parse_scenario({"name": "lone", "trajectory": {"goal": [0, 0, 0]}, "leader": {"kp": 0.0},
                         "formation": {"followers": []}, "payload": {"net_buoyancy_fraction": -0.03},
                         "cables": {"EA_N": EA}})
    scene = scene_for(sc)
    length = float(scene.geometry.cable_lengths[0])
    k = EA / length
    stretch = []
    for force in (0.0, 200.0):
        with Simulation(scene) as sim:
            sim.reset()
            _pinned(sim, 800, force=force)
            stretch.append(np.linalg.norm(sim.cable_vectors()[0, 0]) - length)
    assert stretch[0] == pytest.approx(NET / k, rel=0.02)
    assert stretch[1] - stretch[0] == pytest.approx(200.0 / k, rel=0.02)


def test_the_rope_is_slack_in_compression_and_a_drop_onto_it_snaps():
    # raised 2 cm the ropes are slack (no tension, never a push); it falls onto them at ~8 cm/s:
    # EA / L x that is ~12 kN/s, far beyond the 1 kN/s of a snap; a snap rate above it counts none
    sc = load_scenario("nominal")
    counts = []
    for rate in (CABLE.snap_rate_N_per_s, 1e9):
        s = sc.replace(**{"cables.snap_rate_N_per_s": rate})
        with Simulation(scene_for(s)) as sim:
            sim.reset()
            held = {h: sim.qpos(h).copy() for h in sim.hulls}
            sim.qpos("payload")[:, 2] += 0.02
            snaps, slack = 0, 0
            for _ in range(150):
                for h, q in held.items():
                    sim.qpos(h)[:], sim.qvel(h)[:] = q, 0.0
                sim.step(2)
                snaps += int(sim.rope.snaps.sum())
                slack += int(sim.rope.slack_steps.sum())
                assert np.all(sim.rope.low >= 0.0)
        counts.append(snaps)
        assert slack > 20  # the fall: about 0.47 s, both cables slack
    assert counts[0] >= 2 and counts[1] == 0


def test_the_substep_rope_samples_are_those_of_a_substep_by_substep_count():
    # Simulation._sample_ropes counts a step's substeps at once; the plain count, one substep after
    # another, is the reference: random tensions (5 %, 35 % or 97 % of them slack), stretch rates about
    # the snap rate, steps of 1-11 substeps over a subset of the runs, carrying over between steps
    rng = np.random.default_rng(7)
    sc = load_scenario("team3")
    with Simulation(scene_for(sc), n_runs=4) as sim:
        n, H = sim.n_runs, len(sim.hulls)
        run, was, seen = np.zeros((n, H), int), np.zeros((n, H), bool), 0
        for _ in range(200):
            rows = np.sort(rng.choice(n, rng.integers(1, n + 1), replace=False))
            nstep = int(rng.integers(1, 12))
            rec = {"sensordata": np.zeros((len(rows), nstep, sim.model.nsensordata)),
                   "ten_velocity": np.zeros((len(rows), nstep, sim.model.ntendon))}
            tension = np.where(rng.uniform(size=(len(rows), nstep, H)) < rng.choice([0.05, 0.35, 0.97]), 0.0,
                               rng.uniform(0.0, 50.0, (len(rows), nstep, H)))
            rec["sensordata"][:, :, sim._tension_idx] = tension
            rec["ten_velocity"][:, :, sim._tendon_ids] = rng.uniform(0, 3, (len(rows), nstep, H)) * (
                sim._snap_rate[rows, None, None] / sim._rope_k[rows, None])
            sim._sample_ropes(rec, rows)
            rate = sim._rope_k[rows, None] * rec["ten_velocity"][:, :, sim._tendon_ids]
            r, w = run[rows], was[rows]
            longest, snaps = np.zeros_like(r), np.zeros_like(r)
            for k in range(nstep):
                slack = tension[:, k] <= 0.0
                snaps += w & ~slack & (rate[:, k] > sim._snap_rate[rows, None])
                r = np.where(slack, r + 1, 0)
                longest, w = np.maximum(longest, r), slack
            run[rows], was[rows], seen = r, w, max(seen, int(longest.max()))
            np.testing.assert_array_equal(sim.rope.snaps[rows], snaps)
            np.testing.assert_array_equal(sim.rope.slack_run[rows], longest)
            np.testing.assert_array_equal(sim.rope.slack_steps[rows], (tension <= 0.0).sum(axis=1))
            np.testing.assert_array_equal(sim.rope.peak[rows], tension.max(axis=1))
            np.testing.assert_array_equal(sim.rope.low[rows], tension.min(axis=1))
            np.testing.assert_array_equal(sim._slack_run, run)
            np.testing.assert_array_equal(sim._was_slack, was)
        assert seen > 11  # spells longer than a step were counted


@pytest.mark.slow
def test_peak_tension_converges_with_the_timestep_where_the_ropes_do_not_snap():
    # nominal for 60 s (no noise, the ropes never go slack): every cable's peak within 5 %
    # of its value at a quarter of the timestep (the 3-seed check is examples/rope_convergence.py)
    sc = load_scenario("nominal").replace(duration=60.0)
    a, b = (simulate([s], progress=False, log=None)[0].metrics["payload"]["cables"]
            for s in (sc, sc.replace(timestep=sc.timestep / 4)))
    for ca, cb in zip(a, b):
        assert ca["snaps"] == cb["snaps"] == 0
        assert ca["peak_N"] == pytest.approx(cb["peak_N"], rel=0.05)
        assert ca["daf"] == pytest.approx(ca["peak_N"] / ca["static_N"], rel=1e-12)


@pytest.mark.parametrize("least,ok", [(0.1 * 27.5 + 1e-6, True), (0.1 * 27.5 - 1e-6, False)])
def test_the_slack_sling_criterion_on_both_sides_of_its_threshold(least, ok):
    # DNV-RP-H103 4.4.3: unloading (static - least) at most 0.9 x static, i.e. least >= 0.1 x static
    r = slack_sling(np.array([least, 27.5]), np.array([27.5, 27.5]), 0.9)
    assert r["ok"] is ok
    assert r["utilisation"][0] == pytest.approx(1.0, abs=1e-6)
    assert slack_sling(np.array([0.0]), np.array([0.0]), 0.9)["ok"] is False  # no static tension: no margin


def test_the_slack_sling_criterion_in_a_run_its_threshold_in_requirements():
    sc = load_scenario("nominal").replace(duration=40.0)
    m = simulate([sc], progress=False, log=None)[0].metrics["payload"]
    util = m["slack_sling"]["worst"]
    assert m["slack_sling"]["ok"] and 0.3 < util < 1.0
    least = min(c["min_N"] for c in m["cables"])
    assert least > 0.1 * min(c["static_N"] for c in m["cables"])
    # the same run judged with a threshold just below its utilisation fails, the verdict apart
    frac = 0.9 * util * 0.99
    m2 = simulate([sc.replace(**{"requirements.slack_sling_fraction": frac})], progress=False,
                  log=None)[0].metrics["payload"]
    assert not m2["slack_sling"]["ok"] and m2["stable"] == m["stable"]
    assert m2["slack_sling"]["worst"] == pytest.approx(util * 0.9 / frac, rel=1e-9)


def test_a_broken_cable_carries_nothing_from_its_period_on_and_the_verdict_says_so():
    sc = load_scenario("nominal").replace(duration=50.0, cable_faults=[{"hull": "follower", "start_s": 20.05}])
    r = simulate([sc], progress=False, log="memory")[0]
    p = r.metrics["payload"]
    t, peak = r.log["t"], r.log["payload"]["tension_peak"]
    assert p["cable_breaks"] == [{"hull": "follower", "start_s": 20.05, "broke_at_s": pytest.approx(20.1)}]
    assert np.all(peak[t > 20.15, 1] == 0.0) and np.all(peak[(t > 1) & (t < 20.05), 1] > 5.0)
    assert peak[t > 25, 0].mean() > 1.5 * peak[t < 20, 0].mean()  # the leader's cable takes the payload
    assert p["cables"][1]["broken_at_s"] == pytest.approx(20.1)
    assert p["cables"][1]["min_N"] > 5.0  # judged until it broke, not as slack after


def test_a_cable_break_leaves_a_run_without_one_untouched():
    base = load_scenario("nominal").replace(duration=30.0)
    broken = base.replace(cable_faults=[{"hull": "leader", "start_s": 10.0}])
    both = simulate([base, broken], progress=False, log=None)
    alone = simulate([base], progress=False, log=None)[0]
    assert both[0].metrics["payload"] == alone.metrics["payload"]
    assert both[1].metrics["payload"]["cables"][0]["broken_at_s"] == pytest.approx(10.0)


@pytest.mark.parametrize("key,value,named", [
    ("cables.EA_N", -4.5e5, "cables.EA_N"),
    ("cables.EA_N", 0.0, "cables.EA_N"),
    ("cables.damping_ratio", -0.1, "cables.damping_ratio"),
    ("cables.snap_rate_N_per_s", 0.0, "cables.snap_rate_N_per_s"),
    ("payload.cable_lengths", [0.0, 3.0], "payload.cable_lengths.0"),
    ("requirements.slack_sling_fraction", 1.5, "requirements.slack_sling_fraction"),
    ("cable_faults", [{"hull": "nobody", "start_s": 1.0}], "cable_faults.0.hull"),
    ("cable_faults", [{"hull": "leader", "start_s": 500.0}], "cable_faults.0.start_s"),
])
def test_bad_rope_parameters_are_refused_with_the_key_named(key, value, named):
    with pytest.raises(ScenarioError, match=named.replace(".", r"\.")):
        load_scenario("nominal", {key: value})


def test_bad_rope_parameters_in_params_are_refused_by_name():
    for kwargs, name in (({"EA_N": -1.0}, "Cable.EA_N"), ({"length": 0.0}, "Cable.length"),
                         ({"diameter_m": 0.0}, "Cable.diameter_m")):
        with pytest.raises(ValueError, match=name):
            Cable(**kwargs)


def test_a_payload_that_is_not_heavy_has_no_static_tension():
    sc = load_scenario("nominal", {"payload.net_buoyancy_fraction": 0.0})
    hang = static_hang(team_geometry(sc))
    assert np.all(hang.tensions == 0.0) and hang.net_weight <= 0.0


def test_a_hang_is_solved_once_per_distinct_inputs_and_each_call_gets_its_own_arrays(monkeypatch):
    # the simulation and the metrics of a run, and the seeds of a batch, ask for the same hang;
    # another rope, payload, padeye spread or vehicle is solved again, to the numbers it gives alone
    import lfmujoco.cables as cables
    from lfmujoco.params import MINERVA

    base = load_scenario("nominal")
    runs = [base, base.replace(seed=5), base.replace(**{"cables.EA_N": 1.0e5}), base.replace(seed=9),
            base.replace(**{"payload.cog_below_cob": 0.05}), base.replace(**{"payload.side": 0.6}), base]
    fresh = [cables._solve_hang(team_geometry(sc), cables.payload_parameters(sc), cables.rope_of(sc), cables.WATER)
             for sc in runs]
    monkeypatch.setattr(cables, "_SOLVED", type(cables._SOLVED)())
    solves = []
    real = cables._solve_hang
    monkeypatch.setattr(cables, "_solve_hang", lambda *a: solves.append(a) or real(*a))
    got = [static_hang_of(sc, team_geometry(sc)) for sc in runs]
    assert len(solves) == 4  # nominal's three seeds (and nominal again): one solve
    for hang, ref in zip(got, fresh):
        np.testing.assert_array_equal(hang.tensions, ref.tensions)
        np.testing.assert_array_equal(hang.offset, ref.offset)
        np.testing.assert_array_equal(hang.rotation, ref.rotation)
    assert len({h.tensions.tobytes() for h in got}) == 3  # the centre of gravity under the centre: the same pulls
    got[0].tensions[:] = -1.0  # a caller's arrays are its own
    np.testing.assert_array_equal(static_hang_of(base, team_geometry(base)).tensions, fresh[0].tensions)
    taller = dataclasses.replace(MINERVA, hull_size=(MINERVA.hull_size[0], MINERVA.hull_size[1], 0.9))
    static_hang(team_geometry(base, taller), cables.payload_parameters(base), cables.rope_of(base))
    assert len(solves) == 5
    monkeypatch.setattr(cables, "_SOLVED_MAX", 2)  # the least recently asked for go first
    for r in (2, 5, 0, 4):  # cached (the cache shrinks at its next solve): runs[4]'s is the most recent
        static_hang_of(runs[r], team_geometry(runs[r]))
    assert len(cables._SOLVED) == 5 and len(solves) == 5
    static_hang(team_geometry(base, dataclasses.replace(taller, hull_size=(1.5, 0.8, 1.0))),
                cables.payload_parameters(base), cables.rope_of(base))
    assert len(cables._SOLVED) == 2 and len(solves) == 6  # this one and runs[4]'s are kept
    static_hang_of(runs[4], team_geometry(runs[4]))
    assert len(solves) == 6
    static_hang_of(runs[2], team_geometry(runs[2]))  # asked for before runs[4]'s: gone
    assert len(solves) == 7


def test_the_convergence_example_prints_a_row_per_cable_and_step(capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "rope_convergence.py"
    spec = importlib.util.spec_from_file_location("rope_convergence", path)
    ex = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ex)
    ex.main(["nominal", "--seeds", "1", "--divisors", "1", "2", "--set", "duration=3.0"])
    rows = [r for r in capsys.readouterr().out.splitlines() if r.startswith("| nominal |")]
    assert len(rows) == 2 and all(len(r.split("|")) == 2 + 3 + 2 + 1 + 2 for r in rows)
    with pytest.raises(SystemExit):
        ex.main(["nominal", "--divisors", "4", "1"])


def test_the_rope_loads_example_adds_the_ropes_weight_to_a_hang(capsys):
    # nominal's first 5 s: the team at rest, so the lumped loads are the ropes' weight in water,
    # half of each at the payload: each cable's mean tension rises by about that half's pull along it
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "rope_loads.py"
    spec = importlib.util.spec_from_file_location("rope_loads", path)
    ex = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ex)
    sc = load_scenario("nominal").replace(duration=5.0)
    a, b = ex.run(sc, False)["payload"], ex.run(sc, True)["payload"]
    half = 0.5 * ex.WET_MASS_PER_M * 3.0 * 9.807  # N, half of a 3 m rope's weight in water
    extra = 2 * half / (2 * math.sin(math.radians(45)))  # shared by the two 45 deg cables
    for ta, tb in zip(a["mean_tension_N"], b["mean_tension_N"]):
        assert tb - ta == pytest.approx(extra, rel=0.25)


# -- the soft in-line element (Cable.soft_*, lfmujoco.scene._rope_limits) ----------------------------
SOFT = {"stiffness_N_per_m": 2000.0, "stroke_m": 0.05}  # bottoms out at 100 N: above the static loads here
BOTTOMED = {"stiffness_N_per_m": 2000.0, "stroke_m": 0.005}  # bottoms out at 10 N: below them


def _lone(cables: dict):
    """A lone hull on a vertical 3 m rope below it, the payload 3 % heavy (NET in water)."""
    return parse_scenario({"name": "lone", "trajectory": {"goal": [0, 0, 0]}, "leader": {"kp": 0.0},
                           "formation": {"followers": []}, "payload": {"net_buoyancy_fraction": -0.03},
                           "cables": cables})


def _settled_stretch(sim, length, steps, *, lift=0.0, force=0.0):
    """The lone cable's stretch (m) and tension (N) after ``steps`` pinned steps (:func:`_pinned`),
    read with the hull put back where it was held."""
    held = {h: sim.qpos(h).copy() for h in sim.hulls}
    _pinned(sim, steps, lift=lift, force=force)
    for h, q in held.items():
        sim.set_pose(h, q[0, :3], q[0, 3:])
    return np.linalg.norm(sim.cable_vectors()[0, 0]) - length, float(sim.cable_tensions()[0, 0])


@pytest.mark.parametrize("soft", [None, SOFT, BOTTOMED], ids=["rope", "soft", "bottomed"])
def test_one_cable_carrying_the_payload_stretches_by_Cable_stretch_within_1_percent(soft):
    # let go at the design hang (the cable just taut), the payload settles on its rope; by hand,
    # with k_r = EA / L: NET / k_r alone; NET (1 / k_r + 1 / k_s) in series; and with the element
    # at full stroke, s + NET / k_r
    cables = {"damping_ratio": 1.0} | ({} if soft is None else {"soft_element": soft})
    sc = _lone(cables)
    scene = scene_for(sc)
    length = float(scene.geometry.cable_lengths[0])
    k_r = CABLE.EA_N / length
    if soft is None:
        hand = NET / k_r
    elif NET < soft["stiffness_N_per_m"] * soft["stroke_m"]:
        hand = NET * (1 / k_r + 1 / soft["stiffness_N_per_m"])
    else:
        hand = soft["stroke_m"] + NET / k_r
    rope = rope_of(sc)
    assert float(rope.stretch(NET, length)) == pytest.approx(hand, rel=1e-9)
    with Simulation(scene) as sim:
        sim.reset()
        stretch, tension = _settled_stretch(sim, length, 800, lift=hand)
    assert stretch == pytest.approx(hand, rel=0.01)
    assert tension == pytest.approx(NET, rel=0.01)  # the tension read is the sum of the two limits


def test_past_its_stroke_the_soft_element_bottoms_out_onto_the_ropes_stiffness():
    # the lone rope with SOFT (bottoming at 100 N), pushed down: dT/dx is the series stiffness
    # k_r k_s / (k_r + k_s) = 1973.8 N/m below the knee, and the rope's k_r = 150.7 kN/m above it
    sc = _lone({"damping_ratio": 1.0, "soft_element": SOFT})
    scene = scene_for(sc)
    length = float(scene.geometry.cable_lengths[0])
    k_r = CABLE.EA_N / length
    k = 1 / (1 / k_r + 1 / SOFT["stiffness_N_per_m"])
    read = {}
    for force in (0.0, 20.0, 150.0, 250.0):  # N pushed down: tensions 38.9, 58.9 | 188.9, 288.9 N
        with Simulation(scene) as sim:
            sim.reset()
            read[force] = _settled_stretch(sim, length, 800, force=force)
        assert read[force][1] == pytest.approx(NET + force, rel=0.01)
    below = (read[20.0][1] - read[0.0][1]) / (read[20.0][0] - read[0.0][0])
    above = (read[250.0][1] - read[150.0][1]) / (read[250.0][0] - read[150.0][0])
    assert below == pytest.approx(k, rel=0.01)
    assert above == pytest.approx(k_r, rel=0.02)


@pytest.mark.parametrize("name,soft", [("nominal", SOFT), ("nominal", BOTTOMED), ("team3", SOFT),
                                       ("team3", BOTTOMED)])
def test_with_a_soft_element_the_static_hang_is_the_simulations_at_reset_and_after(name, soft):
    # the reset hangs the payload at the static hang (Cable.tension's law); MuJoCo's two limits
    # give those tensions at once, and hold them: let go 0.1 mm above, the mean over 3 s
    sc = load_scenario(name, {"cables.soft_element": soft})
    hang = static_hang_of(sc, team_geometry(sc))
    rope = rope_of(sc)
    lengths = team_geometry(sc).cable_lengths
    bottomed = hang.tensions >= rope.bottoming_tension_N
    assert np.all(bottomed) if soft is BOTTOMED else not np.any(bottomed)
    with Simulation(scene_for(sc)) as sim:
        sim.reset(depth=sc.depth.depth)
        np.testing.assert_allclose(sim.cable_tensions()[0], hang.tensions, rtol=0.01)
        np.testing.assert_allclose(sim._rope_k[0], rope.axial_stiffness(lengths), rtol=1e-12)  # snaps: the series k
        t = _pinned(sim, 600, lift=1e-4)[300:]
    np.testing.assert_allclose(t.mean(axis=0), hang.tensions, rtol=0.01)


def test_the_default_rope_builds_no_second_limit_and_a_soft_element_an_invisible_one_per_cable():
    plain = scene_for(load_scenario("team3")).model
    assert plain.ntendon == 3 and not [plain.sensor(i).name for i in range(plain.nsensor)
                                       if plain.sensor(i).name.endswith("_stop_tension")]
    assert cable_tension_sensors(plain, "leader") == (int(plain.sensor("cable_leader_tension").adr[0]),)
    sc = load_scenario("team3", {"cables.soft_element": SOFT})
    scene = scene_for(sc)
    m = scene.model
    rope = rope_of(sc)
    assert m.ntendon == 6
    for i, h in enumerate(scene.hulls):
        cable, stop = m.tendon(f"cable_{h}").id, m.tendon(f"cable_{h}_stop").id
        assert m.tendon_rgba[stop, 3] == 0.0 and m.tendon_group[stop] == 5  # drawn: the cable alone
        L = scene.geometry.cable_lengths[i]
        # the second limit from x_b = s (k_r + k_s) / k_r on
        assert m.tendon_range[stop, 1] == pytest.approx(L + SOFT["stroke_m"] * (1 + 2000.0 * L / rope.EA_N))
        assert m.tendon_invweight0[stop] == pytest.approx(m.tendon_invweight0[cable], rel=1e-12)
        # the two stiffnesses (direct solref, lfmujoco.params.Cable.solref): the series k, then k_r - k
        k_r, a0, d = rope.EA_N / L, m.tendon_invweight0[cable], 1e-4
        k = 1 / (1 / k_r + 1 / 2000.0)
        assert -m.tendon_solref_lim[cable, 0] == pytest.approx(k * (1 - d) * a0, rel=1e-12)
        assert -m.tendon_solref_lim[stop, 0] == pytest.approx((k_r - k) * (1 - d) * a0, rel=1e-12)
        # damping: the ratio on k while the element works, on k_r (the sum) once it bottoms out
        zeta = rope.damping_ratio
        assert -m.tendon_solref_lim[cable, 1] == pytest.approx(2 * zeta * (1 - d) * np.sqrt(k * a0), rel=1e-12)
        assert -m.tendon_solref_lim[[cable, stop], 1].sum() == pytest.approx(2 * zeta * (1 - d) * np.sqrt(k_r * a0),
                                                                             rel=1e-12)
        assert len(cable_tension_sensors(m, h)) == 2


def test_runs_with_other_ropes_in_one_batch_each_simulate_their_own():
    # one batch of three ropes (a softer EA, a soft element): each run as it runs alone
    base = load_scenario("nominal").replace(duration=3.0)
    runs = [base, base.replace(**{"cables.EA_N": 4.52e4}), base.replace(**{"cables.soft_element": BOTTOMED}),
            base.replace(**{"cables.material": "nylon"})]
    together = simulate(runs, progress=False, log=None)
    for sc, r in zip(runs, together):
        alone = simulate([sc], progress=False, log=None)[0]
        assert r.metrics["payload"]["cables"] == alone.metrics["payload"]["cables"]
    peaks = {c["peak_N"] for r in together for c in r.metrics["payload"]["cables"][:1]}
    assert len(peaks) == 4


def test_a_broken_cable_with_a_bottomed_soft_element_carries_nothing():
    sc = load_scenario("nominal", {"cables.soft_element": BOTTOMED}).replace(
        duration=6.0, cable_faults=[{"hull": "follower", "start_s": 3.0}])
    r = simulate([sc], progress=False, log="memory")[0]
    t, peak = r.log["t"], r.log["payload"]["tension_peak"]
    assert np.all(peak[t > 3.05, 1] == 0.0) and np.all(peak[(t > 0.5) & (t < 3.0), 1] > 20.0)


def test_the_rope_step_guard_uses_the_stiffness_that_holds_the_payload():
    # current (dt 0.01 s): HMPE's 4.74 MN EA is refused; a soft element that the static load does not
    # bottom out lets it run; one that it bottoms out is refused again, naming the stroke
    with pytest.raises(TeamError, match=r"cables\.material = 'hmpe'.*omega x timestep = 1\.20 > 1"):
        team_geometry(load_scenario("current", {"cables.material": "hmpe"}))
    team_geometry(load_scenario("current", {"cables.material": "hmpe", "cables.soft_element": SOFT}))
    with pytest.raises(TeamError, match=r"bottomed out on 2 of them.*cables\.soft_element\.stroke_m"):
        team_geometry(load_scenario("current", {"cables.material": "hmpe",
                                                "cables.soft_element": {"stiffness_N_per_m": 5e3, "stroke_m": 1e-3}}))
