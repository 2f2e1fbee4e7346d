"""examples/rigging_study.py: each cell's rig is the one it names (a soft element sized to its
load, a timestep the rope guard accepts), and the table judges a cell by its seeds' majority."""

import importlib.util
from pathlib import Path

import pytest

from lfmujoco.rigging import lift_plan
from lfmujoco.scenario import load_scenario

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "rigging_study.py"


@pytest.fixture(scope="module")
def study():
    spec = importlib.util.spec_from_file_location("rigging_study", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_cell_s_soft_element_stretches_5_cm_under_its_most_loaded_cable(study):
    over = study.cell_overrides("nylon", 0.10, soft=True)
    soft = over["cables.soft_element"]
    static = max(c.static_N for c in lift_plan(study._loaded({k: v for k, v in over.items()
                                                               if k != "cables.soft_element"})).cables)
    assert soft["stiffness_N_per_m"] == pytest.approx(static / 0.05)
    assert soft["stroke_m"] == pytest.approx(0.15)
    assert over["payload.net_buoyancy_fraction"] == -0.10 and over["timestep"] in study.STEPS


def test_a_cell_takes_the_largest_step_its_rope_allows(study, monkeypatch):
    # 12 mm wire on the 3 %-heavy payload: EA 14 MN over 3 m rings too fast for 10 ms
    monkeypatch.setitem(study.MATERIALS, "wire", 0.012)
    over = study.cell_overrides("wire", 0.03, soft=False)
    assert over["timestep"] < 0.01
    load_scenario("current", over)  # and it loads


def _cell(slack_flags, predicts_slack):
    n = len(slack_flags)
    return {"material": "nylon", "diameter_m": 0.012, "heavy": 0.1, "soft_element": False, "timestep_s": 0.01,
            "soft": None, "plan": {"predicts_slack": predicts_slack, "snap_load_N": 100.0},
            "measured": {"slack_sling_ok": [not s for s in slack_flags], "peak_N": [150.0] * n, "snaps": [3] * n,
                         "safe": [False] * n}}


@pytest.mark.parametrize("flags, predicts, agrees", [
    ([True, True, False], True, True),     # 2 of 3 seeds slack: the cell went slack
    ([True, False, False], True, False),   # 1 of 3: it stayed taut, against the plan
    ([False, False, False], False, True),
])
def test_the_table_judges_a_cell_by_the_majority_of_its_seeds(study, flags, predicts, agrees):
    row = study.table([_cell(flags, predicts)]).splitlines()[2]
    assert ("| yes |" in row) is agrees and ("**no**" in row) is (not agrees)
    assert "| 1.50 |" in row  # the median peak over the plan's snap load
