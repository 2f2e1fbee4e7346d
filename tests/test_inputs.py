"""Bad input is rejected with a message naming the parameter."""

import pytest

from lfmujoco.params import Minerva, Payload, Water
from lfmujoco.scene import build_scene
from lfmujoco.sim import Simulation


@pytest.mark.parametrize(
    "make,name",
    [
        (lambda: Minerva(rigid_mass=0.0), "Minerva.rigid_mass"),
        (lambda: Minerva(rigid_mass=-460.0), "Minerva.rigid_mass"),
        (lambda: Minerva(rigid_inertia=(1.0, 0.0, 1.0)), "Minerva.rigid_inertia"),
        (lambda: Minerva(hull_size=(1.44, 0.82)), "Minerva.hull_size"),
        (lambda: Water(density=0.0), "Water.density"),
        (lambda: Payload(net_buoyancy_fraction=-1.0), "Payload.net_buoyancy_fraction"),
        (lambda: Payload(cog_below_cob=0.3), "Payload.cog_below_cob"),
        (lambda: build_scene(0), "n_hulls"),
        (lambda: build_scene(2, timestep=0.02), "timestep"),
    ],
)
def test_rejected_with_the_parameter_named(make, name):
    with pytest.raises(ValueError, match=name):
        make()


def test_thrust_beyond_the_limit_is_rejected_not_clipped():
    with Simulation(build_scene(1, payload=False)) as sim:
        sim.reset()
        with pytest.raises(ValueError, match="300"):
            sim.set_thrust("leader", [0, 0, 0, 301.0, 0])
        with pytest.raises(ValueError, match="hull"):
            sim.set_thrust("nobody", [0] * 5)
        with pytest.raises(ValueError, match="poses"):
            sim.reset({"nobody": (0, 0, 0)})
        with pytest.raises(ValueError, match="current"):
            sim.current = (float("nan"), 0, 0)
