"""Counter-based random numbers: the draw of (seed, k, stream) is a pure function of those integers.

Every random process of a run (the environment's Gauss-Markov processes, the sensors' noise and
dropouts) draws its numbers for sample k from `normals(seed, k, stream, count)`. Nothing is carried
from one sample to the next, so a node, the in-process loop and the ensemble loop (a batch of
seeds at once: `seed` an array) give the same numbers for the same (seed, k, stream), and one
component switched on or off does not change another's noise.

The generator is SplitMix64 (Steele, Lea and Flood 2014, the seeding generator of Java's
SplittableRandom and of numpy's SeedSequence family): the 64-bit finalizer applied to a Weyl
sequence, here keyed by a hash of (seed, stream, k); uniforms from the top 53 bits, normals by
the Box-Muller transform. It is vectorised over any shape of seeds, which numpy's own
generators (one object per seed and sample: docs/performance.md) are not.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from dp_common.arrays import FloatArray

_MASK = (1 << 64) - 1
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)  # the Weyl increment of SplitMix64
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11)
_UNIT = 2.0**-53


def keys(seed: Any) -> np.ndarray:
    """Seeds (an int or ints of any shape) as the generator's uint64 keys (seeds taken mod 2^64)."""
    if isinstance(seed, np.ndarray) and seed.dtype == np.uint64:
        return seed
    if isinstance(seed, np.ndarray) and seed.dtype.kind in "iu":
        return np.asarray(
            seed.astype(np.uint64)
        )  # two's complement: a negative seed is seed mod 2^64
    if isinstance(seed, int | np.integer):
        return np.array(int(seed) & _MASK, dtype=np.uint64)
    values = np.asarray(seed, dtype=object)
    flat = [int(s) & _MASK for s in values.reshape(-1)]
    return np.array(flat, dtype=np.uint64).reshape(values.shape)


def _mix(x: np.ndarray) -> np.ndarray:
    """The SplitMix64 finalizer (a bijection of uint64 with full avalanche)."""
    x = (x ^ (x >> _S30)) * _M1
    x = (x ^ (x >> _S27)) * _M2
    return np.asarray(x ^ (x >> _S31))


def _bits(seed: Any, k: int, stream: int, count: int) -> np.ndarray:
    """count uint64 words per seed, shape seed.shape + (count,)."""
    key = np.atleast_1d(keys(seed))
    base = _mix(_mix(key ^ np.uint64(stream & _MASK)) + np.uint64(k & _MASK))
    step = np.arange(1, count + 1, dtype=np.uint64) * _GOLDEN
    return _mix(base[..., None] + step)


def uniforms(seed: Any, k: int, stream: int, count: int) -> FloatArray:
    """count uniforms in (0, 1) per seed for sample k: shape np.shape(seed) + (count,)."""
    u = ((_bits(seed, k, stream, count) >> _S11).astype(float) + 0.5) * _UNIT
    return np.asarray(u.reshape((*np.shape(seed), count)))


def normals(seed: Any, k: int, stream: int, count: int) -> FloatArray:
    """count standard normals per seed for sample k (Box-Muller on pairs of uniforms):
    shape np.shape(seed) + (count,)."""
    pairs = (count + 1) // 2
    u = uniforms(seed, k, stream, 2 * pairs)
    radius = np.sqrt(-2.0 * np.log(u[..., :pairs]))
    angle = (2.0 * math.pi) * u[..., pairs:]
    z = np.concatenate([radius * np.cos(angle), radius * np.sin(angle)], axis=-1)
    return np.asarray(z[..., :count])
