"""The contract of every built-in scenario and controller, in short rollouts (in the way of
dm_control's suite_test.py): for each built-in scenario, each of its ``[[variant]]`` tables,
and each built-in controller as the leader's and the followers', a run of a few simulated
seconds completes, its states and its headline metrics are finite, its metrics carry the
documented keys (docs/outputs.md), its log has one record per control period, and the same
seed gives the same run bit for bit.

Each rollout is a fraction of a second to a second or two; the whole runs and their numbers
are judged elsewhere (tests/scenario/test_nominal.py, test_current.py, tests/metrics/...).
"""

import math
import re

import numpy as np
import pytest

from lfmujoco.controllers.protocol import BUILTIN
from conftest import strip_wall
from lfmujoco.loop import simulate
from lfmujoco.metrics.strict_json import to_json
from lfmujoco.scenario import ScenarioError, builtin_scenarios, load_scenario

DURATION = 2.0  # simulated seconds: 20 control periods of the built-in scenarios
#: the controllers a scenario can name by a word: "pid" (the tables' own keys) and lfmujoco.controllers.protocol's
CONTROLLERS = ["pid", *sorted(BUILTIN)]
#: the keys every metrics.json has (docs/outputs.md); "payload" and "rigging" with a payload
REQUIRED = {"scenario", "variant", "seed", "status", "complete", "partial", "diverged", "duration_s", "simulated_s",
            "control_period_s", "timestep_s", "payload_enabled", "team", "leader", "followers", "formation",
            "requirements", "requirement_limits", "thrust_requests_within_limit_after_settle", "wall_time_s",
            "realtime_factor"}
LEADER = {"name", "rmse_m", "peak_thrust_N", "peak_requested_thrust_N", "saturation_fraction", "max_depth_error_m"}
FOLLOWER = {"name", "follows", "rmse_m", "station_keeping"}


def _runs() -> list[tuple[str, str | None]]:
    """(scenario, variant label or None) of every built-in run."""
    out = []
    for name in builtin_scenarios():
        sc = load_scenario(name)
        out += [(name, v.label) for v in sc.variants()] if sc.variant else [(name, None)]
    return out


RUNS = _runs()
RUN_IDS = [name if label is None else f"{name}[{label}]" for name, label in RUNS]


def _short(name: str, label: str | None, leader: str = "", follower: str = ""):
    """The run ``label`` of scenario ``name`` (its own controllers, or those named), cut to
    ``DURATION`` with its timed events (faults, the open-loop pulse) moved inside the cut."""
    over = {f"{role}.controller": c for role, c in (("leader", leader), ("follower", follower)) if c}
    sc = load_scenario(name, over)
    if label is not None:
        (sc,) = [v for v in sc.variants() if v.label == label]
    changes = {"duration": DURATION}
    if sc.faults:
        changes["faults"] = [{**f.model_dump(), "start_s": DURATION / 2} for f in sc.faults]
    if sc.pulse is not None:
        changes.update({"pulse.start": DURATION / 4, "pulse.stop": DURATION / 2})
    return sc.replace(**changes)


def _own_controllers(name: str) -> tuple[str, str]:
    sc = load_scenario(name)
    return sc.leader.controller, sc.follower.controller


def _floats(obj, where=""):
    """Every float in a nested metrics dict, with its dotted place."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _floats(v, f"{where}.{k}" if where else str(k))
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            yield from _floats(v, f"{where}[{i}]")
    elif isinstance(obj, (float, np.floating)):
        yield where, float(obj)


def _finite_fields(records, prefix=""):
    """(field, all finite) for every float field of the structured log, nested ones too."""
    for name in records.dtype.names:
        col = records[name]
        if col.dtype.names:
            yield from _finite_fields(col, f"{prefix}{name}.")
        elif col.dtype.kind == "f":
            yield prefix + name, bool(np.isfinite(col).all())


def _check_contract(sc, result):
    m = result.metrics
    assert result.status == "completed", (result.status, result.reason)
    assert m["status"] == "completed" and m["complete"] is True and m["diverged"] is None
    n = int(round(sc.duration / sc.control_period))
    assert len(result.records) == n, (len(result.records), n)
    np.testing.assert_allclose(result.t, np.arange(n) * sc.control_period, rtol=0, atol=1e-9)
    bad = [f for f, ok in _finite_fields(result.records) if not ok]
    if len(result.geometry.names) == 1:  # one hull has no pair: its least separation and clearance are +inf
        for field in ("hull_separation", "hull_clearance"):
            assert np.isposinf(result.records[field]).all(), field
        bad = [f for f in bad if f not in ("hull_separation", "hull_clearance")]
    assert not bad, f"non-finite states in {bad}"
    missing = REQUIRED - set(m)
    assert not missing, f"metrics lack {sorted(missing)}"
    assert LEADER <= set(m["leader"]), sorted(LEADER - set(m["leader"]))
    assert len(m["followers"]) == len(result.followers) == len(result.geometry.names) - 1
    for f in m["followers"]:
        assert FOLLOWER <= set(f), sorted(FOLLOWER - set(f))
        assert all(math.isfinite(v) for v in f["rmse_m"].values()), f["rmse_m"]
    assert ("payload" in m) == bool(m["payload_enabled"]) == sc.payload.enabled
    assert all(math.isfinite(v) for v in m["leader"]["rmse_m"].values()), m["leader"]["rmse_m"]
    assert all(math.isfinite(v) for v in m["leader"]["peak_thrust_N"])
    # a NaN is "no value" (a window the short run never reached: null in metrics.json); never an infinity
    assert not [p for p, v in _floats(m) if math.isinf(v)]
    assert m["simulated_s"] == pytest.approx(sc.duration)


@pytest.mark.parametrize("follower", CONTROLLERS, ids=lambda c: f"follower-{c}")
@pytest.mark.parametrize("leader", CONTROLLERS, ids=lambda c: f"leader-{c}")
@pytest.mark.parametrize("name,label", RUNS, ids=RUN_IDS)
def test_a_short_rollout_keeps_the_contract(name, label, leader, follower):
    own = dict(zip(("leader", "follower"), _own_controllers(name)))
    swapped = [role for role, c in (("leader", leader), ("follower", follower)) if own[role] != c]
    bis = _short(name, label).gains == "bis" and (leader, follower) != ("pid", "pid")
    try:
        sc = _short(name, label, leader, follower)
    except ScenarioError as exc:
        # a file whose table holds another controller's keys may lack the PID's gains: the load names the key
        lacks_pid = [r for r in swapped if own[r] != "pid" and f"missing required key {r}." in str(exc)]
        # Bis gains are the PID's only (lfmujoco.scaling knows their dimensions): a check across sections, in the
        # scenario's root, so refused at load, naming both controllers
        refused_bis = bis and re.search(r"gains = 'bis' needs the PID.*leader\.controller.*follower\.controller",
                                        str(exc))
        assert lacks_pid or refused_bis, exc
        return
    assert not bis, "Bis gains with another controller than the PID were loaded"
    assert (sc.leader.controller, sc.follower.controller) == (leader, follower)
    _check_contract(sc, simulate(sc, progress=False))


@pytest.mark.parametrize("name,label", RUNS, ids=RUN_IDS)
def test_the_same_seed_gives_the_same_rollout(name, label):
    sc = _short(name, label)
    a, b = simulate(sc, progress=False), simulate(sc, progress=False)
    np.testing.assert_array_equal(a.records, b.records)
    # compared as metrics.json writes them: a NaN ("no value") is null in both
    assert to_json(strip_wall(a.metrics), sort_keys=True) == to_json(strip_wall(b.metrics), sort_keys=True)


def test_every_built_in_scenario_and_controller_is_in_the_suite():
    assert {name for name, _ in RUNS} == set(builtin_scenarios())
    assert "pid" in CONTROLLERS and "lqr" in CONTROLLERS
