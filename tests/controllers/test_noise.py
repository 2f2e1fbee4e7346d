"""Tests for lfmujoco.controllers.noise: the simulated disturbance and noise, against the
run's own generator drawn by hand and the sample statistics."""

from __future__ import annotations

import numpy as np
import pytest

from lfmujoco.controllers.noise import NoiseBank


def _one(seed, **kwargs) -> NoiseBank:
    """A single run: a bank of one."""
    return NoiseBank([np.random.default_rng(seed)], **kwargs)


def test_a_run_s_draws_are_reproducible():
    def draws(seed):
        g = _one(seed, disturbance_std=0.5, measurement_std=np.ones(3))
        return np.concatenate([np.concatenate(g.draw(), axis=1)[0] for _ in range(20)])

    np.testing.assert_array_equal(draws(3), draws(3))
    assert not np.array_equal(draws(3), draws(4))


def test_each_period_draws_w_then_v_in_chunks():
    # Period k takes 6 + 3 standard normals from the run's generator, w first; drawing
    # 256 periods at once is the same stream as one period at a time.
    w_std, v_std = np.array([0.5, 1.0, 2.0, 0.0, 0.1, 3.0]), np.array([1.0, 0.2, 0.7])
    chunked = _one(5, disturbance_std=w_std, measurement_std=v_std)
    single = _one(5, disturbance_std=w_std, measurement_std=v_std, chunk=1)
    assert chunked.chunk == 256  # the default
    by_hand = np.random.default_rng(5)
    for k in range(600):  # past two chunk boundaries
        w, v = chunked.draw()
        w1, v1 = single.draw()
        row = by_hand.standard_normal(9)
        np.testing.assert_array_equal(w[0], w_std * row[:6], err_msg=f"period {k}")
        np.testing.assert_array_equal(v[0], v_std * row[6:], err_msg=f"period {k}")
        np.testing.assert_array_equal(np.c_[w, v], np.c_[w1, v1])
    assert w.shape == (1, 6) and v.shape == (1, 3)


def test_each_run_of_a_bank_draws_as_it_would_alone():
    seeds = [11, 12, 13]
    w_std = np.array([[0.01] * 6, [0.1] * 6, np.linspace(0.0, 0.5, 6)])
    v_std = np.array([[1.0, 1.0, 0.1], [0.5, 0.5, 0.05], [2.0, 0.0, 1.0]])
    bank = NoiseBank([np.random.default_rng(s) for s in seeds], disturbance_std=w_std, measurement_std=v_std)
    alone = [_one(s, disturbance_std=w_std[i], measurement_std=v_std[i]) for i, s in enumerate(seeds)]
    # a bank with other company: run 0 must not notice
    other = NoiseBank([np.random.default_rng(11), np.random.default_rng(99)], disturbance_std=w_std[0],
                      measurement_std=v_std[0])
    for k in range(300):
        w, v = bank.draw()
        assert w.shape == (3, 6) and v.shape == (3, 3)
        for i in range(3):
            (wi,), (vi,) = alone[i].draw()
            np.testing.assert_array_equal(w[i], wi, err_msg=f"run {i}, period {k}")
            np.testing.assert_array_equal(v[i], vi, err_msg=f"run {i}, period {k}")
        w_o, v_o = other.draw()
        np.testing.assert_array_equal(w_o[0], w[0])
        np.testing.assert_array_equal(v_o[0], v[0])


def test_the_stds_scale_the_sample_stds():
    w_std = np.array([0.5, 1.0, 2.0, 0.0, 0.1, 3.0])
    v_std = np.array([1.0, 0.2, 0.0])
    g = _one(11, disturbance_std=w_std, measurement_std=v_std)
    n = 20000
    pairs = [g.draw() for _ in range(n)]
    w = np.array([p[0][0] for p in pairs])
    v = np.array([p[1][0] for p in pairs])
    # sample std has relative std 1/sqrt(2n) = 0.5 %; 5 of those is 2.5 %
    for sample, std in ((w, w_std), (v, v_std)):
        np.testing.assert_allclose(sample.std(axis=0), std, rtol=0.025, atol=0)
        assert np.all(np.abs(sample.mean(axis=0)) < 5 * std / np.sqrt(n) + 1e-15)


def test_bad_arguments_are_refused_naming_them():
    with pytest.raises(TypeError, match="rng"):
        NoiseBank([np.random.RandomState(0)], disturbance_std=1.0, measurement_std=[1.0])
    with pytest.raises(ValueError, match="rngs"):
        NoiseBank([], disturbance_std=1.0, measurement_std=[1.0])
    with pytest.raises(ValueError, match="disturbance_std"):
        _one(0, disturbance_std=-1.0, measurement_std=np.ones(3))
    with pytest.raises(ValueError, match="disturbance_std"):
        _one(0, disturbance_std=np.ones(3), measurement_std=np.ones(3))
    with pytest.raises(ValueError, match="measurement_std"):
        _one(0, disturbance_std=1.0, measurement_std=[1.0, np.nan, 1.0])
    with pytest.raises(ValueError, match="measurement_std"):
        _one(0, disturbance_std=1.0, measurement_std=1.0)  # p is the length of measurement_std
    with pytest.raises(ValueError, match="chunk"):
        _one(0, disturbance_std=1.0, measurement_std=np.ones(3), chunk=0)
