"""A sea whose every std is 0 is held, not stepped (lfmujoco.sea.Sea): its currents, at the
reference height and at the bodies, are bit for bit those of the process stepped with its
draws, as the sea stepped every run before (the reference below is that code), whatever the
means' signs of zero, the limits (a mean outside them is clipped) and the batch's mixture."""

import numpy as np
import pytest

from lfmujoco.scenario import load_scenario
from lfmujoco.sea import SEA_STREAM, Sea, compose, gauss_markov_step
from lfmujoco.link import link_seed


class _Stepped:
    """The sea as it was stepped before: every run, one draw of three normals a period."""

    def __init__(self, sea: Sea):
        self.sea = sea
        self.state = sea.mean.copy()
        self.rng = [np.random.default_rng(link_seed(s, SEA_STREAM)) for s in sea.seeds]
        self.started = np.zeros(sea.n_runs, bool)

    def step(self, rows):
        s = self.sea
        for r in np.flatnonzero(rows):
            if not self.started[r]:
                self.started[r] = True
                continue
            n = self.rng[r].standard_normal(3)
            self.state[r] = gauss_markov_step(self.state[r], s.mean[r], s._a[r], s._b[r], n, s.lo[r], s.hi[r])
        return compose(self.state[:, 0], self.state[:, 1], self.state[:, 2])

    def at(self, z):
        c = compose(self.state[:, 0], self.state[:, 1], self.state[:, 2])
        return c[:, None, :] * self.sea.factor(z)[..., None]


def _bits(a):
    return np.asarray(a).tobytes()


def _case(name):
    held = {"sea.speed.std": 0.0, "sea.horizontal_angle_deg.std": 0.0, "sea.vertical_angle_deg.std": 0.0}
    base = load_scenario("current")
    cases = {
        "waves": [load_scenario("waves").variants()[0]],  # the [sea] a [sea.waves] brings: all std 0
        "held": [base.replace(**held)],
        "signed zeros": [base.replace(**held, current=[0.2, -0.0, -0.0]), base.replace(**held, current=[0.0, 0.0, 0.0]),
                         base.replace(**held, current=[-0.0, -0.2, 0.0])],
        "tight limits": [base.replace(**held, **{"sea.speed.min": 0.19, "sea.speed.max": 0.21}),
                         base.replace(**held, **{"sea.horizontal_angle_deg.min": 179.0,
                                                 "sea.horizontal_angle_deg.max": 181.0}),
                         base.replace(**held, **{"sea.horizontal_angle_deg.min": -181.0,
                                                 "sea.horizontal_angle_deg.max": -170.0})],
        "mixed batch": [base.replace(**held), base.replace(**{"sea.speed.std": 0.05}),
                        load_scenario("waves").variants()[1], base.replace(**held, seed=3)],
    }
    return cases[name]


@pytest.mark.parametrize("name", ["waves", "held", "signed zeros", "tight limits", "mixed batch"])
def test_a_held_sea_gives_the_stepped_process_s_currents_bit_for_bit(name):
    scenarios = _case(name)
    seeds = [np.random.SeedSequence(sc.seed) for sc in scenarios]
    sea = Sea(scenarios, seeds)
    ref = _Stepped(Sea(scenarios, seeds))
    if name in ("waves", "held"):
        assert sea._held.all()
    if name == "mixed batch":
        assert sea._held.tolist() == [True, False, True, True]
    rng = np.random.default_rng(0)
    n = sea.n_runs
    for k in range(60):
        rows = np.ones(n, bool) if k < 5 else rng.random(n) < 0.8
        if k == 30:  # a partial reset, as a restart's
            rows = np.zeros(n, bool)
            rows[0] = True
            sea.reset(rows)
            ref.sea.reset(rows)
            ref.state[0], ref.started[0] = ref.sea.mean[0], False
            ref.rng[0] = np.random.default_rng(link_seed(ref.sea.seeds[0], SEA_STREAM))
        got, want = sea.step(rows), ref.step(rows)
        assert _bits(got) == _bits(want), (k, got, want)
        assert _bits(sea.state) == _bits(ref.state)
        z = rng.uniform(-20.0, 0.0, (n, 3))
        assert _bits(sea.at(z)) == _bits(ref.at(z))
        assert _bits(sea.current()) == _bits(want)


def test_a_sea_that_varies_is_still_stepped_and_a_held_one_draws_nothing():
    sc = load_scenario("current").replace(**{"sea.speed.std": 0.05, "sea.speed.time_constant_s": 60.0})
    sea = Sea([sc], [np.random.SeedSequence(0)])
    assert not sea._held.any()
    first, second = sea.step(), sea.step()
    assert not np.array_equal(first, second)  # it moves
    held = load_scenario("waves").variants()[0]
    sea = Sea([held], [np.random.SeedSequence(0)])
    before = sea._rng[0].bit_generator.state
    currents = [sea.step() for _ in range(5)]
    assert sea._rng[0].bit_generator.state == before
    assert all(_bits(c) == _bits(currents[0]) for c in currents)
