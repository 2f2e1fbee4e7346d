"""Inputs the controllers must refuse or accept, found by the controllers' mutation sample
(docs/testing.md): each case would pass a mutant that the rest of the suite lets through."""

import numpy as np
import pytest

from lfmujoco.controllers.depth import DepthRollHold
from lfmujoco.controllers.estimation import LeaderKalmanFilter

MASS, DAMPING, DT = (753.0, 762.0, 107.31), (29.0, 41.0, 45.0), 0.1


def test_the_kf_refuses_a_wrench_of_too_few_entries():
    # u is (X, Y, N): two entries must be refused by the KF's own check, naming u
    f = LeaderKalmanFilter(MASS, DAMPING, DT)
    with pytest.raises(ValueError, match="u must be finite with 3 entries"):
        f.step(np.zeros(3), np.zeros(2))


def test_the_kf_refuses_an_indefinite_process_covariance():
    # V_d need only be semidefinite, but an eigenvalue of -1 ([[1, 2], [2, 1]] on x, y) is refused
    q = np.eye(6) * 0.1
    q[:2, :2] = [[1.0, 2.0], [2.0, 1.0]]
    with pytest.raises(ValueError, match="process_psd must be positive semidefinite"):
        LeaderKalmanFilter(MASS, DAMPING, DT, process_psd=q)
    LeaderKalmanFilter(MASS, DAMPING, DT, process_psd=np.diag([0.1, 0.1, 0.1, 0.1, 0.1, 0.0]))  # semidefinite: fine


def test_depth_gains_one_set_per_run():
    # (n_runs, 3) gains: each run's hold is that run's hold alone
    heave, roll = [[400.0, 20.0, 800.0], [200.0, 0.0, 100.0]], [[300.0, 0.0, 400.0], [100.0, 5.0, 50.0]]
    both = DepthRollHold(heave=heave, roll=roll, dt=DT)
    z, roll_angle = np.array([-0.1, -0.3]), np.array([0.02, -0.05])
    got = both.step(z=z, z_desired=np.zeros(2), roll=roll_angle)
    for r in range(2):
        alone = DepthRollHold(heave=heave[r], roll=roll[r], dt=DT)
        np.testing.assert_array_equal(got[r], alone.step(z=z[r], z_desired=0.0, roll=roll_angle[r]))
