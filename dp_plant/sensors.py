"""What the vessel's sensors give the control side: a pure function of the true state and (seed, k).

A position reference (x, y) and a heading sensor sample every `every`-th plant sample (their
rate divides the plant's), with white Gaussian noise, a constant bias and, with probability
`dropout`, no fix at all. A velocity sensor (DVL-like: u, v, and a rate gyro's r) exists only
when asked for. `ideal` sensors are the true state at every sample, no noise: the paper's
perfect measurements of eta and nu.

The noise of sample k is the draw of (seed, k, SENSOR_STREAM) and its dropout that of (seed, k,
DROPOUT_STREAM) (`dp_common.noise`), apart from the environment's stream, so switching the
sensors on does not change the sea. `measure` takes one vessel (seed an int) or a batch (seeds
an array, states (N, 3)); a batch marks the members without a fix in `Measurement.fix`. Values
are at model scale (the sensors are the model ship's), angles in radians.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dp_common.arrays import FloatArray
from dp_common.frames import wrap_angles
from dp_common.noise import normals, uniforms
from dp_common.validation import vector

SENSOR_STREAM = 0x5E5
DROPOUT_STREAM = 0x5E6


@dataclass(frozen=True, eq=False)
class Measurement:
    """One sample of the sensor interface: eta [m, m, rad] or None (no fix this sample), nu
    [m/s, m/s, rad/s] or None (no velocity sensor or no fix), and their noise std (the
    covariance the message states); fix: for a batch, which members have a fix (N, 1) (None:
    all that have eta)."""

    eta: FloatArray | None
    nu: FloatArray | None
    eta_std: FloatArray
    nu_std: FloatArray
    fix: NDArray[np.bool_] | None = None


@dataclass(frozen=True, eq=False)
class SensorConfig:
    """ideal: the truth every sample. Otherwise: position and heading every `every` plant
    samples with noise std [m, m, rad] and bias [m, m, rad]; dropout: probability that a
    sample has no fix; velocity: a DVL/gyro [u, v, r] at the same samples, noise std
    velocity_std [m/s, m/s, rad/s]."""

    ideal: bool = True
    every: int = 1
    noise_std: FloatArray = field(default_factory=lambda: np.zeros(3))
    bias: FloatArray = field(default_factory=lambda: np.zeros(3))
    dropout: float = 0.0
    velocity: bool = True
    velocity_std: FloatArray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "noise_std", vector("sensors noise std", self.noise_std, 3))
        object.__setattr__(self, "bias", vector("sensors.bias", self.bias, 3))
        object.__setattr__(
            self, "velocity_std", vector("sensors velocity noise std", self.velocity_std, 3)
        )
        if not (isinstance(self.every, int) and self.every >= 1):
            raise ValueError(f"sensors: samples per measurement must be >= 1, got {self.every!r}")
        if np.any(self.noise_std < 0) or np.any(self.velocity_std < 0):
            raise ValueError("sensors: noise std must be >= 0")
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"sensors.dropout_probability must be in [0, 1), got {self.dropout!r}")
        if self.ideal and not self.velocity:
            raise ValueError("sensors: ideal sensors measure the velocity too (sensors.velocity)")

    def sampled(self, k: int) -> bool:
        """Sample k is a sensor sample (before dropouts)."""
        return k % self.every == 0


def measure(cfg: SensorConfig, seed: Any, k: int, eta: FloatArray, nu: FloatArray) -> Measurement:
    """The sensor interface at plant sample k for the true pose eta and velocity nu."""
    if cfg.ideal:
        return Measurement(eta, nu, cfg.noise_std, cfg.velocity_std)
    none = Measurement(None, None, cfg.noise_std, cfg.velocity_std)
    if not cfg.sampled(k):
        return none
    fix = None
    if cfg.dropout > 0.0 and k > 0:  # the first fix is always there
        kept = uniforms(seed, k, DROPOUT_STREAM, 1) >= cfg.dropout
        if np.ndim(seed) == 0:
            if not kept[0]:
                return none
        else:
            fix = kept
    w = normals(seed, k, SENSOR_STREAM, 6)
    y = np.asarray(eta + cfg.bias + cfg.noise_std * w[..., :3], dtype=float)
    y[..., 2] = wrap_angles(y[..., 2])  # a compass gives its heading in (-pi, pi]
    v = np.asarray(nu + cfg.velocity_std * w[..., 3:], dtype=float) if cfg.velocity else None
    return Measurement(y, v, cfg.noise_std, cfg.velocity_std, fix)
