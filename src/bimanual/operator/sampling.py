"""What a real haptic device does to a motion: sampling, noise, quantisation; and velocity.

The paper's IK receives the Falcon's position samples and computes ``Xd_d`` from them
(Sec. II-B); an analytic velocity would make both IK forms trivially exact. This module makes
the samples a device would send and estimates the velocity from them, for ``ik-check`` and for
the simulation alike.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bimanual._jit import compiled
from bimanual.operator.replay import sample_times
from bimanual.operator.source import Source, require

#: Falcon position resolution: "> 400 dpi" (Novint Falcon technical specifications), i.e.
#: one count is at most 25.4 mm / 400 = 63.5 um.
FALCON_QUANTUM_M = 25.4e-3 / 400.0

#: Falcon haptic loop rate [Hz] (docs/sources.md, 'Haptic device').
FALCON_RATE_HZ = 1000.0


@dataclass(frozen=True)
class DeviceSampler:
    """Samples of a source as a device would send them: noisy, quantised, at a fixed rate.

    .. math:: \\tilde p_k = \\Delta \\operatorname{round}((p(k / f) + n_k) / \\Delta),
              \\quad n_k \\sim \\mathcal N(0, \\sigma^2 I)

    Parameters
    ----------
    rate_hz : float
        ``f``, the device rate [Hz]; the Falcon's haptic loop runs at 1 kHz.
    noise_std_m : float
        ``sigma`` [m], sensing noise before quantisation. Default 5 um, under a tenth of a
        count: a resting encoder flickers by one count only near a count edge. Not from the
        paper; white noise of a third of a count or more would make multi-count jumps within
        one millisecond, i.e. spurious hand speeds of 0.1-0.2 m/s that neither a hand nor an
        encoder produces.
    quantum_m : float
        ``Delta`` [m], one encoder count in the device frame (0 disables quantisation).
    seed : int
        Seed of the noise.
    """

    rate_hz: float = FALCON_RATE_HZ
    noise_std_m: float = 5e-6
    quantum_m: float = FALCON_QUANTUM_M
    seed: int = 0

    def __post_init__(self) -> None:
        require(self.rate_hz > 0.0, f"device: rate_hz must be > 0, got {self.rate_hz}")
        require(
            self.noise_std_m >= 0.0, f"device: noise_std_m must be >= 0, got {self.noise_std_m}"
        )
        require(self.quantum_m >= 0.0, f"device: quantum_m must be >= 0, got {self.quantum_m}")

    def corrupt(self, p: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Add noise to exact positions (n, 3) [m] and quantise them."""
        noisy = p + rng.normal(0.0, self.noise_std_m, size=p.shape) if self.noise_std_m else p
        if self.quantum_m == 0.0:
            return np.array(noisy, dtype=np.float64)
        return self.quantum_m * np.round(noisy / self.quantum_m)

    def sample(
        self, source: Source, duration_s: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Device samples of ``source``: times (n,) [s] and positions (n, 3) [m]."""
        duration = source.duration_s if duration_s is None else duration_s
        t = sample_times(duration, self.rate_hz)
        rng = np.random.default_rng(self.seed)
        return t, self.corrupt(source.positions(t), rng)


def lowpass_alpha(cutoff_hz: float, dt: float) -> float:
    """Smoothing factor of a first-order low-pass: ``dt / (dt + 1 / (2 pi f_c))``; 1 if off."""
    if cutoff_hz <= 0.0:
        return 1.0
    tau = 1.0 / (2.0 * np.pi * cutoff_hz)
    return dt / (dt + tau)


@compiled
def velocity_step(
    v: np.ndarray, x: np.ndarray, x_prev: np.ndarray, dt: float, alpha: float
) -> None:
    """One step of the velocity estimate, in place on ``v`` (3,).

    .. math:: v_k = v_{k-1} + \\alpha \\left(\\frac{x_k - x_{k-1}}{\\Delta t} - v_{k-1}\\right)

    ``alpha = 1`` is the plain backward difference; smaller values low-pass it
    (see :func:`lowpass_alpha`).
    """
    for i in range(3):
        v[i] += alpha * ((x[i] - x_prev[i]) / dt - v[i])


def estimate_velocity(x: np.ndarray, rate_hz: float, cutoff_hz: float = 0.0) -> np.ndarray:
    """Velocity (n, 3) [m/s] estimated causally from samples (n, 3) [m] at ``rate_hz``.

    A backward difference, low-passed at ``cutoff_hz`` when that is > 0 (see
    :func:`velocity_step`); the first sample's velocity is 0 (no earlier sample).
    """
    dt = 1.0 / rate_hz
    out = np.zeros_like(x, dtype=np.float64)
    _estimate_into(np.ascontiguousarray(x, dtype=np.float64), dt, lowpass_alpha(cutoff_hz, dt), out)
    return out


@compiled
def _estimate_into(x: np.ndarray, dt: float, alpha: float, out: np.ndarray) -> None:
    """:func:`estimate_velocity`'s loop over the samples (compiled: ~1 us a sample in Python)."""
    v = np.zeros(3)
    for k in range(1, x.shape[0]):
        velocity_step(v, x[k], x[k - 1], dt, alpha)
        out[k] = v
