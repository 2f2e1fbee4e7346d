"""Built-in results bit for bit against ``tests/regression/golden.json``.

The full set (every scenario, seeds 0-2, a sweep) is ``python tests/regression/record.py``;
the suite runs the cases that cover each part of the loop once: the paper's leader
(Table 7), the payload, the KF and noise, the current, a team of three and a chain.
They run in one process of their own, in the numerical environment the file was recorded
in (``record.PINNED``: the last bits of a run depend on the CPU's BLAS kernels).
"""

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
import record  # noqa: E402
import runcache  # noqa: E402

GOLDEN = json.loads(record.GOLDEN.read_text())
NAMES = ["nominal", "current", "kf", "team3", "chain3"]


@pytest.fixture(scope="module")
def found(tmp_path_factory):
    """The cases of NAMES, run in one process of their own (see record.PINNED), as record.py
    runs the full set: once per pytest run, shared by the tests below and the xdist workers
    through the run cache (tests/runcache.py)."""
    out = tmp_path_factory.mktemp("regression") / "found.json"
    return runcache.cached("regression-" + "-".join(NAMES), lambda: record.run_pinned(NAMES, out))


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_builtin_results_are_bit_identical(name, found):
    expected = {k: v for k, v in GOLDEN.items() if k.split("|")[0] in (name, f"{name}-no-payload")}
    assert expected, f"{name} has no recorded case"
    record.assert_unchanged(found, expected)  # compare() reads the expected keys only: not the other names


def test_compare_names_the_key_that_moved():
    key = next(iter(GOLDEN))
    moved = json.loads(json.dumps(GOLDEN[key]))
    moved["duration_s"] = moved["duration_s"] + 1e-12
    (line,) = record.compare({key: moved}, {key: GOLDEN[key]})
    assert ".duration_s" in line


def test_a_moved_result_fails_with_its_key_named():
    key = next(iter(GOLDEN))
    moved = json.loads(json.dumps(GOLDEN[key]))
    moved["simulated_s"] = moved["simulated_s"] * 2
    with pytest.raises(AssertionError, match="simulated_s"):
        record.assert_unchanged({key: moved}, {key: GOLDEN[key]})


def test_what_is_new_is_no_failure_but_what_moved_or_went_is():
    key = next(iter(GOLDEN))
    grown = json.loads(json.dumps(GOLDEN[key]))
    grown["a_new_metric"] = 1.0
    assert record.compare({key: grown, "new|case|seed=0": {}}, {key: GOLDEN[key]}) == []
    shrunk = {k: v for k, v in GOLDEN[key].items() if k != "duration_s"}
    (line,) = record.compare({key: shrunk}, {key: GOLDEN[key]})
    assert ".duration_s: missing" in line


def test_the_pinned_environment_keeps_what_is_set_and_fills_the_rest():
    env = record.pinned_environment({"OPENBLAS_CORETYPE": "Zen", "HOME": "/x"})
    assert env["OPENBLAS_CORETYPE"] == "Zen" and env["HOME"] == "/x"
    if "NPY_DISABLE_CPU_FEATURES" in env:  # an x86-64 machine with AVX2
        assert env["NPY_DISABLE_CPU_FEATURES"] == record.PINNED["NPY_DISABLE_CPU_FEATURES"]
