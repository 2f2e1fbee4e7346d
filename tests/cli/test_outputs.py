"""The time series on disk: written a block at a time, and an interrupted rewrite leaves
the earlier pair of files as they were."""

import numpy as np
import pytest

from lfmujoco import outputs
from lfmujoco.loop import simulate
from lfmujoco.scenario import load_scenario


@pytest.fixture(scope="module")
def result():
    return simulate(load_scenario("current", {"duration": 30.0}), progress=False)


def test_npz_and_csv_hold_the_same_rows(result, tmp_path):
    npz, csv = outputs.write_timeseries(result, tmp_path)
    data = np.load(npz)
    rows = np.loadtxt(csv, delimiter=",", skiprows=1)
    header = csv.read_text().splitlines()[0].split(",")
    assert rows.shape == (300, len(header)) and sorted(data.files) == sorted(header)
    np.testing.assert_allclose(rows[:, header.index("leader_x_m")], data["leader_x_m"], rtol=1e-8)
    assert [p.name for p in tmp_path.iterdir()] and not [p for p in tmp_path.iterdir() if p.is_dir()]


def test_an_interrupted_rewrite_leaves_the_earlier_files(result, tmp_path, monkeypatch):
    npz, csv = outputs.write_timeseries(result, tmp_path)
    before = npz.read_bytes(), csv.read_text()
    calls = []
    real = np.savetxt

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    blocks = outputs._blocks
    monkeypatch.setattr(outputs, "_blocks", lambda log, rows=8192: blocks(log, 100))  # 3 blocks of 100 rows
    monkeypatch.setattr(np, "savetxt", interrupted)
    with pytest.raises(KeyboardInterrupt):
        outputs.write_timeseries(result, tmp_path)
    assert (npz.read_bytes(), csv.read_text()) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["timeseries.csv", "timeseries.npz"]

