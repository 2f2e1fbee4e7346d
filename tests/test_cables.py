"""Cables: taut at 45 deg under a hanging load, and they only ever pull."""

import math

import numpy as np
import pytest

from lfmujoco.params import Cable, Payload
from lfmujoco.scene import build_scene
from lfmujoco.sim import Simulation

SPACING = 2 * 3.0 * math.cos(math.radians(45))  # 4.24 m, Table 2


def _hold(sim, poses, seconds):
    """Step while holding the hulls still at ``poses``; return the tension log, read
    each step with the hulls back in place and at rest."""
    log = []
    for _ in range(int(round(seconds / sim.timestep))):
        for hull, (x, y) in poses.items():
            sim.set_pose(hull, [x, y, 0.0])
        log.append(list(sim.cable_tensions().values()))
        sim.step()
    return np.array(log)


def _cable_angle(sim, hull):
    m, d = sim.model, sim.data
    top = d.site_xpos[m.site(f"{hull}/cable").id]
    i = sim.scene.hulls.index(hull)
    bottom = d.site_xpos[m.site(f"payload/padeye{i}").id]
    delta = top - bottom
    return math.degrees(math.atan2(delta[2], np.linalg.norm(delta[:2])))


def test_geometry_of_the_nominal_formation():
    scene = build_scene(2, payload=True)
    with Simulation(scene) as sim:
        sim.reset()
        lead = sim.hull_state("leader").position
        follow = sim.hull_state("follower").position
        box = sim.body_state("payload").position
        assert np.linalg.norm(lead - follow) == pytest.approx(SPACING, abs=1e-3)
        assert np.linalg.norm((lead - box)[:2]) == pytest.approx(SPACING / 2, abs=1e-3)
        assert _cable_angle(sim, "leader") == pytest.approx(45.0, abs=0.1)


def test_loaded_payload_hangs_at_45_deg_with_positive_tension():
    # A 10 % heavy payload loads the cables; a neutral one would leave them at 0 N.
    scene = build_scene(2, payload=True, payload_params=Payload(net_buoyancy_fraction=-0.1))
    poses = {"leader": (SPACING / 2, 0.0), "follower": (-SPACING / 2, 0.0)}
    with Simulation(scene) as sim:
        sim.reset({"leader": (*poses["leader"], 0.0), "follower": (*poses["follower"], 0.0)})
        tensions = _hold(sim, poses, 30.0)
        for hull in scene.hulls:
            assert _cable_angle(sim, hull) == pytest.approx(45.0, abs=0.5)
        assert np.all(tensions[-100:] > 0)
        # Statics: 2 T sin 45 = net weight.
        p = scene.payload_params
        net_weight = (p.dry_mass(scene.water) - p.displaced_mass(scene.water)) * scene.water.gravity
        expected = net_weight / (2 * math.sin(math.radians(45)))
        np.testing.assert_allclose(tensions[-1], expected, rtol=0.02)


def test_cables_go_slack_and_never_push_when_the_hulls_close_in():
    scene = build_scene(2, payload=True)
    with Simulation(scene) as sim:
        sim.reset()
        log = []
        for k in range(300):  # bring the follower 3 m closer over 3 s, then hold
            x = -SPACING / 2 + min(k, 100) * 0.03
            log.append(_hold(sim, {"leader": (SPACING / 2, 0.0), "follower": (x, 0.0)}, 0.01))
        log = np.concatenate(log)
        assert np.all(log >= 0.0)
        np.testing.assert_array_equal(log[-50:], 0.0)
        lengths = sim.data.ten_length
        assert np.all(lengths < scene.cable.length)


def test_cable_too_short_for_clearance_is_rejected_naming_it():
    with pytest.raises(ValueError, match="cable.length"):
        build_scene(2, payload=True, cable=Cable(length=0.3))


@pytest.mark.parametrize(
    "make,name",
    [
        (lambda: Cable(length=0.0), "Cable.length"),
        (lambda: Cable(length=-3.0), "Cable.length"),
        (lambda: Payload(side=0.0), "Payload.side"),
    ],
)
def test_non_positive_lengths_are_rejected_naming_them(make, name):
    with pytest.raises(ValueError, match=name):
        make()
