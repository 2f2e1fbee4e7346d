"""The batch structure comes from the schema (issue 32, part 2): every key declares whether
runs that differ in it can share a batch, the derived key groups every built-in scenario as
the hand-kept one did, and runs that differ in a per-run key, stepped together, are the
runs stepped alone."""

import json
import typing

import numpy as np
import pytest
from pydantic import BaseModel

from lfmujoco import batching, team
from lfmujoco.knowledge import needed
from lfmujoco.loop import simulate
from lfmujoco.scenario import Scenario, ScenarioError, builtin_scenarios, load_scenario, scenario_json_schema
from lfmujoco.scenario.fields import BATCH_KINDS


def _models(annotation):
    """The section models an annotation holds (through Optional, tuple, Annotated)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        yield annotation
    for arg in typing.get_args(annotation):
        yield from _models(arg)


def _every_field():
    """(dotted key, section class, field name, FieldInfo) of every key, walked from the root."""
    todo, seen = [("", Scenario)], set()
    while todo:
        prefix, model = todo.pop()
        if model in seen:
            continue
        seen.add(model)
        for name, field in model.model_fields.items():
            yield prefix + name, model, name, field
            todo.extend((f"{prefix}{name}.", sub) for sub in _models(field.annotation))


def test_every_key_of_the_schema_declares_its_batch():
    keys = list(_every_field())
    assert len(keys) > 150  # the walk reaches every section
    for key, model, name, field in keys:
        decl = batching.declaration(field)
        assert decl.get("kind") in BATCH_KINDS, f"{key} declares no batch (per_run, shared, derived or table)"
        subs = list(_models(field.annotation))
        assert (decl["kind"] == "table") == bool(subs), f"{key}: 'table' is for the keys that hold sections"
        if "when" in decl:
            assert decl["when"] in batching.CONDITIONS, key
        if decl["kind"] == "derived":
            assert decl.get("through") in batching.DERIVED, key
        if "via" in decl:
            owner = subs[0] if decl["kind"] == "table" else model
            assert hasattr(owner, decl["via"]), key


def test_the_declarations_are_in_the_json_schema():
    schema = scenario_json_schema()
    assert schema["properties"]["control_period"]["batch"] == {"kind": "shared"}
    assert schema["properties"]["seed"]["batch"] == {"kind": "per_run"}
    assert schema["$defs"]["Estimation"]["properties"]["sensors"]["batch"] == {
        "kind": "shared", "when": "estimation.enabled"}


# -- the derived key against the hand-kept one -------------------------------------------
# team.structure_key as it stood before the key was derived from the schema (main at cca3abb),
# frozen here as the reference: the derived key must group every built-in run (and each
# overridden copy below) exactly as the hand-kept one did.
def _hand_kept_key(sc) -> tuple:
    """What runs must share to be stepped in one batch: everything but numbers that
    can differ per run (gains, offsets, currents, seeds, trajectories, durations)."""
    g = team.team_geometry(sc)
    e = sc.estimation
    return (
        g.names, tuple(g.targets), sc.payload.enabled, sc.control_period, sc.timestep, sc.saturation,
        sc.thrust_limit, sc.follower.method, sc.follower.output, sc.follower.first_step,
        sc.follower.derivative_filter_tau, sc.follower.formation_control, sc.follower.anti_windup,
        sc.leader.first_step, sc.leader.derivative, sc.leader.anti_windup, sc.pulse is not None,
        *(("bis",) if sc.gains == "bis" else ()),
        *_hand_controller_key(sc.leader), *_hand_controller_key(sc.follower),
        e.enabled, e.sensors if e.enabled else (), e.moving_average if e.enabled else 0,
        # one Kalman filter design serves every run of a batch
        tuple(e.process_psd) if e.enabled else (), e.per_sensor("measurement_cov") if e.enabled else (),
        e.followers_see, team.resolved_contacts(sc), sc.hydro.coriolis,
        *_hand_knowledge_key(sc),
        # one thruster response serves the batch (its lag and reverse limit are in the model)
        *((sc.thrusters.time_constant_s, sc.thrusters.slew_rate_N_per_s, sc.thrusters.dead_band_N,
           sc.thrusters.reverse_fraction) if not sc.thrusters.ideal else ()),
        bool(sc.faults),  # faults take the response's path; each run has its own
        *(("sea", sc.sea.profile is not None) if getattr(sc, "sea", None) is not None else ()),  # lfmujoco.sea
        # [sea.waves] (issue 33): its presence and component count size the wave block of the model
        *(("waves", sc.sea.waves.components) if getattr(sc, "sea", None) is not None and sc.sea.waves is not None
          else ()),
        *(() if team.hull_vehicles(sc) is None else (tuple(team.vehicle_names(sc)),)),  # the hulls' vehicles
        # a soft element adds a tendon and a sensor per cable (lfmujoco.scene): another layout
        *(("soft_element",) if sc.payload.enabled and sc.cables.soft_element is not None else ()),
    )


def _hand_controller_key(section) -> tuple:
    """A leader's or follower's controller and, for one other than the PID, its parameters:
    one design serves every run of a batch (the PID's gains may differ per run)."""
    if section.controller == "pid":
        return ("pid",)
    return (section.controller, json.dumps(section.controller_params(), sort_keys=True))


def _hand_knowledge_key(sc) -> tuple:
    """What runs share of the followers' knowledge (lfmujoco.knowledge): whether they have
    it, and one design of their filters. The link's numbers may differ per run."""
    if not needed(sc):
        return ()
    e = sc.estimation
    return (sc.link.ideal, e.followers, tuple(e.follower_sensors), e.per_sensor("follower_measurement_cov"),
            tuple(e.follower_process_psd),
            e.target_model, tuple(e.target_process_psd), tuple(e.message_cov), e.compensate_delay)


def _hand_grouping(scenarios) -> list[list[int]]:
    """The indices of ``scenarios`` grouped by :func:`structure_key`, each group one batch,
    in the order each structure first appears."""
    groups: dict = {}
    for i, sc in enumerate(scenarios):
        groups.setdefault(_hand_kept_key(sc), []).append(i)
    return list(groups.values())



OVERRIDES = [
    {}, {"seed": 7}, {"duration": 40.0}, {"control_period": 0.2}, {"timestep": 0.005}, {"thrust_limit": 250.0},
    {"saturation": "clip"}, {"current": [0.1, 0.0, 0.0]}, {"settle_time": 10.0}, {"payload.enabled": False},
    {"formation.k": 0.5}, {"follower.kp": [8.0, 8.0, 8.0]}, {"follower.kd": [10.0, 10.0, 1.0]},
    {"follower.method": 2}, {"follower.derivative_filter_tau": 0.5}, {"leader.first_step": "hold"},
    {"leader.anti_windup": False}, {"hydro.coriolis": "paper"}, {"estimation.enabled": True},
    {"estimation.measurement_cov": 25.0}, {"estimation.process_psd": [5.0] * 6}, {"estimation.moving_average": 3},
    {"estimation.sensors": ["x", "y"], "estimation.measurement_cov": 1.0, "estimation.measurement_std": 1.0},
    {"estimation.followers_see": "estimate"}, {"estimation.followers": True}, {"link.latency_s": 0.5},
    {"link.period_s": 1.0}, {"link.loss": 0.2}, {"estimation.target_model": "constant_velocity"},
    {"thrusters": "realistic"}, {"thrusters.time_constant_s": 0.3}, {"payload.net_buoyancy_fraction": -0.03},
    {"payload.swing_angle_deg": 30.0}, {"cables.soft_element": {"stiffness_N_per_m": 5e4, "stroke_m": 0.05}},
    {"hull_contacts": False}, {"initial": "origin", "payload.enabled": False}, {"gains": "bis"},
    {"sea": {"speed": {"std": 0.05}}}, {"sea": {"profile": {}}}, {"depth.depth": 2.0},
    {"formation.shape": "vee", "formation.count": 2}, {"leader.vehicle": "bluerov2_heavy"},
    {"faults": [{"hull": "leader", "thruster": 4, "start_s": 5.0, "kind": "dead"}]},
    {"pulse": {"wrench": [100.0, 0.0, 0.0], "start": 1.0, "stop": 2.0}},
]


def _population():
    """Every built-in scenario's runs (its variants), and copies of each with one override."""
    out = []
    for name in builtin_scenarios():
        for over in OVERRIDES:
            try:
                sc = load_scenario(name, over)
            except (ScenarioError, team.TeamError):
                continue  # an override this scenario cannot take
            out.extend(sc.variants())
    return out


def test_the_derived_key_groups_every_built_in_run_as_the_hand_kept_one():
    runs = _population()
    assert len(runs) > 300
    assert batching.group_by_structure(runs) == _hand_grouping(runs)


# -- per-run keys: together as alone -----------------------------------------------------
def _fields_equal(a, b, where="records"):
    if a.dtype.names is None:
        np.testing.assert_array_equal(a, b, err_msg=where)  # NaN equals NaN here
        return
    for name in a.dtype.names:
        _fields_equal(a[name], b[name], f"{where}.{name}")


def _together_as_alone(runs):
    assert len(batching.group_by_structure(runs)) == 1 == len(_hand_grouping(runs))
    together = simulate(runs, progress=False)
    for sc, res in zip(runs, together):
        alone = simulate(sc, progress=False)
        assert res.status == alone.status == "completed"
        _fields_equal(res.records, alone.records)


@pytest.mark.parametrize("change", [
    {"leader.kp": [300.0, 300.0, 600.0]},  # a gain
    {"formation.offset": [0.0, 4.24, 0.0]},  # an offset
    {"current": [0.1, 0.05, 0.0]},  # a current
    {"seed": 11},  # a seed
    {"duration": 2.0},  # a duration
    {"trajectory.segment_times": [30.0, 70.0, 50.0]},  # a trajectory number
], ids=lambda c: next(iter(c)))
def test_runs_that_differ_in_a_per_run_key_step_together_as_alone(change):
    base = load_scenario("current", {"duration": 3.0})
    _together_as_alone([base, base.replace(**change)])


def test_runs_that_differ_in_a_link_number_step_together_as_alone():
    base = load_scenario("acoustic", {"duration": 3.0})
    assert not base.link.ideal
    _together_as_alone([base, base.replace(**{"link.latency_s": base.link.latency_s + 0.3})])
