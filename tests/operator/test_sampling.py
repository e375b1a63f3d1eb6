"""Device sampling (rate, noise, quantisation) and the velocity estimate from samples."""

import numpy as np
import pytest

from bimanual.operator import (
    FALCON_QUANTUM_M,
    BackAndForth,
    DeviceSampler,
    estimate_velocity,
    lowpass_alpha,
)


def test_samples_are_quantised_at_the_rate_and_seeded() -> None:
    src = BackAndForth(amplitude=0.03, period=2.0, duration=1.0)
    sampler = DeviceSampler(seed=1)
    t, p = sampler.sample(src)
    assert t.size == 1001 and t[1] - t[0] == pytest.approx(1e-3)
    counts = p / FALCON_QUANTUM_M
    assert np.allclose(counts, np.round(counts), atol=1e-9)
    assert np.array_equal(p, DeviceSampler(seed=1).sample(src)[1])
    assert not np.array_equal(p, DeviceSampler(seed=2).sample(src)[1])
    # error from the exact motion: quantisation (<= half a count) plus the noise
    err = p - src.positions(t)
    assert np.max(np.abs(err)) < FALCON_QUANTUM_M / 2 + 5 * sampler.noise_std_m


def test_noise_without_quantisation_has_the_stated_spread() -> None:
    src = BackAndForth(amplitude=0.0, duration=10.0)
    _, p = DeviceSampler(noise_std_m=1e-5, quantum_m=0.0, seed=0).sample(src)
    assert np.std(p) == pytest.approx(1e-5, rel=0.02)  # 30 003 draws: ~0.4 % std error


def test_backward_difference_is_exact_on_a_ramp() -> None:
    x = np.outer(np.arange(50) * 1e-3, [0.1, -0.2, 0.3])  # 0.1 m/s ... at 1 kHz
    v = estimate_velocity(x, 1000.0)
    assert v[0] == pytest.approx([0, 0, 0])
    assert v[1:] == pytest.approx(np.tile([0.1, -0.2, 0.3], (49, 1)), rel=1e-9)


def test_lowpass_velocity_follows_the_first_order_step_response() -> None:
    rate, cutoff = 1000.0, 20.0
    alpha = lowpass_alpha(cutoff, 1 / rate)
    assert alpha == pytest.approx(1e-3 / (1e-3 + 1 / (2 * np.pi * 20)))
    x = np.outer(np.arange(200) * 1e-3, [1.0, 0.0, 0.0])  # a 1 m/s ramp from k = 0
    v = estimate_velocity(x, rate, cutoff)
    k = np.arange(1, 200)
    assert v[1:, 0] == pytest.approx(1 - (1 - alpha) ** k, rel=1e-12)
    assert lowpass_alpha(0.0, 1e-3) == 1.0
