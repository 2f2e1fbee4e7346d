"""The project's rope against MoorDyn, the offshore industry's open lumped-mass line model.

One rope (the default: 12 mm polyester, EA 452 kN, 3 m) hangs the 3 %-heavy payload below one
hull whose height is prescribed; MoorDyn (20 segments, the same EA, length and mass per metre,
the payload a free point with its mass, volume, added mass and drag) is moved the same way.
Both are built by examples/rope_vs_moordyn.py, which prints docs/payload.md's table ("MoorDyn
as the reference"). Targets of issue 34: static tension within 1 %, tension RMS within 10 %,
snap peak within 15 %.

At the scene's own damping (``cables.damping_ratio`` 0.05, a 505 N s/m dashpot) MoorDyn is the
reference only while the rope is taut: its internal damping BA acts in compression too, so a
slack MoorDyn line pushes. Where the rope goes slack the comparison is made at MoorDyn's
recommended segment damping, with the project's damping ratio set to the same dashpot.
"""

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

try:  # not installed, or installed without its library (ImportError): skipped, saying why
    import moordyn  # noqa: F401
except ImportError as exc:
    pytest.skip(f"MoorDyn is not importable ({exc}); it is the [reference] extra, in [test]: "
                "pip install -e '.[test]'", allow_module_level=True)

_PATH = Path(__file__).resolve().parents[2] / "examples" / "rope_vs_moordyn.py"
_spec = importlib.util.spec_from_file_location("rope_vs_moordyn", _PATH)
rv = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = rv  # its dataclasses look their module up by name
_spec.loader.exec_module(rv)

MOTIONS = rv.motions(0.01)
TAUT = ["step 0.2 mm", "heave 0.20 mm (taut)", "heave 0.35 mm (near slack)", "jitter 0.1 mm (taut)"]
SLACK = ["heave 1.00 mm (slack)", "jitter 1.0 mm (slack)"]


@pytest.fixture(scope="module")
def rig():
    rig = rv.rig_of(rv.rig_scenario())
    assert rig.sc.timestep == 0.01  # the motions are sampled at the project's step
    return rig


@pytest.fixture(scope="module")
def pairs(rig):
    return rv.rigs(rig)


def _within(project, reference, tolerance):
    return abs(project / reference - 1.0) <= tolerance


def _check(project, reference):
    assert _within(project.static, reference.static, rv.TARGETS["static"]), (project, reference)
    assert _within(project.rms, reference.rms, rv.TARGETS["rms"]), (project, reference)
    assert _within(project.peak, reference.peak, rv.TARGETS["peak"]), (project, reference)


def test_the_static_tension_is_moordyn_s_and_the_payload_s_net_weight(rig, pairs):
    # at rest both hang the payload's weight in water, (m - rho V) g, on the rope: 38.86 N
    project_rig, BA = pairs["segment"]
    z = np.zeros(21)
    project, reference = rv.compare(project_rig, "rest", z, BA)
    assert rig.net_weight == pytest.approx(38.8615, abs=1e-3)
    assert reference.static == pytest.approx(rig.net_weight, rel=1e-3)
    assert project.static == pytest.approx(reference.static, rel=rv.TARGETS["static"])
    # and it stays there: neither model drifts at rest
    assert project.rms < 0.01 and reference.rms < 0.01


@pytest.mark.slow
@pytest.mark.parametrize("name", TAUT + SLACK)
def test_the_rope_matches_moordyn_at_moordyn_s_segment_damping(pairs, name):
    project_rig, BA = pairs["segment"]
    project, reference = rv.compare(project_rig, name, MOTIONS[name], BA)
    _check(project, reference)
    if name in SLACK:  # the rope did go slack and snap in both
        assert project.low == 0.0 and reference.low < 0.05 * reference.static
        assert reference.peak > 4 * reference.static


@pytest.mark.slow
@pytest.mark.parametrize("name", TAUT)
def test_the_rope_matches_moordyn_at_the_scene_s_damping_while_taut(rig, pairs, name):
    project_rig, BA = pairs["scene"]
    assert project_rig is rig and BA == pytest.approx(rig.damper * rig.length)
    project, reference = rv.compare(project_rig, name, MOTIONS[name], BA)
    _check(project, reference)
    assert reference.low > 0.0  # taut throughout: MoorDyn's damper never pushes here


@pytest.mark.slow
def test_a_slack_rope_at_the_scene_s_damping_differs_by_moordyn_s_pushing_damper(rig, pairs):
    """MoorDyn's line damping acts in compression (a slack MoorDyn line pushes); the project's
    rope acts only while taut. With the project's dashpot moved to the tendon's passive damping,
    which also acts slack, the two agree again: the difference is that, not the rope."""
    project_rig, BA = pairs["scene"]
    name = "heave 1.00 mm (slack)"
    z = MOTIONS[name]
    two_sided, reference = rv.compare(project_rig, name, z, BA, two_sided_damper=True)
    assert reference.low < -0.1 * reference.static  # MoorDyn's slack line pushes
    assert two_sided.low == pytest.approx(reference.low, rel=0.1)  # and so does a two-sided damper, as much
    assert _within(two_sided.rms, reference.rms, 0.05) and _within(two_sided.peak, reference.peak, 0.05)
    project = rv.Loads.of(rv.project_tension(project_rig, z), 10)
    assert project.low == 0.0  # the project's rope never pushes


def test_moordyn_s_step_is_what_its_damping_allows(rig, pairs):
    """The scene's dashpot as MoorDyn's BA (1514 N s) overdamps each 15 cm segment 48 times over:
    an explicit step must stay below 2 m / c of that mode, about 7e-7 s, some 300 times below the
    2 pi / omega_n = 2.2e-4 s of MoorDyn's guidance. Past it MoorDyn diverges at once."""
    _, BA = pairs["scene"]
    omega_n = 2 * rv.SEGMENTS / rig.length * math.sqrt(rig.EA / rig.mass_per_m)  # [MoorDyn, Troubleshooting]
    limit = rig.mass_per_m * rig.length**2 / (2 * BA * rv.SEGMENTS**2)
    assert limit < 2 * math.pi / omega_n / 200
    z = MOTIONS["step 0.2 mm"][:21]
    with pytest.raises(RuntimeError, match="MoorDyn"):
        rv.moordyn_tension(rig, z, 0.01, BA, dt=1.5 * limit)
    assert rv.stable_dt(rig, BA) < limit  # and the step the tests run at is inside it
