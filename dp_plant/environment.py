"""The environment acting on the vessel: a stateful, seeded step that the plant state owns.

An environment model is a frozen config with two pure functions:
    state_0 = model.initial(seed)
    sea_k, state_k+1 = model.step(state_k, t_k, dt, eta_k, nu_k)
    eta_w(t) = model.motion(state, t, psi)    (wave-frequency motion, or None)
sea_k is what acts over [t_k, t_k + dt]: a body-frame generalized force [N, N, N m] (eq 2's d:
bias, wind) and the earth-fixed current velocity, which acts through the relative velocity
nu_r = nu - R(psi)^T v_c in the damping (Fossen 2021, ch. 10; `dp_plant.dynamics`). The state
carries the processes' values and the step count; random numbers are a pure function of (seed,
step) (`dp_common.noise`), so a run is reproducible, every step is a pure function of its inputs,
and switching one component on or off does not change another's noise. Every function works on
one vessel or a batch of them (`dp_common.frames`: vectors (..., 3), scalars (..., 1)).
`steady()` is the mean force, for the feasibility check (can the thrusters hold it?).

Models (each optional; all zero = the paper's constant d):
- bias: first-order Gauss-Markov per axis around the constant d, x' = -x / T + w, stationary
  standard deviation sigma, correlation exp(-tau / T); integrated exactly, so the statistics do
  not depend on the sample time;
- current: Gauss-Markov speed and direction around their means, speed clamped to [0, max];
- wind: mean speed plus a Gauss-Markov gust, loads 1/2 rho_a V_rw^2 [C_X A_F, C_Y A_L, C_N A_L L]
  with C_X = -c_x cos(gamma), C_Y = c_y sin(gamma), C_N = c_n sin(2 gamma) over the relative wind
  angle gamma = -atan2(v_rw, u_rw) (0: head wind), Fossen 2021, sec. 10.1.1 (typical c_x
  0.50-0.90, c_y 0.70-0.95, c_n 0.05-0.20);
- waves (`Waves`): a long-crested JONSWAP sea (gamma = 1: Pierson-Moskowitz) as a sum of
  components with random phases and random frequencies within equal bins, evaluated at a fixed
  point (a DP vessel's excursions are small against a wave length). First order: wave-frequency
  motion added to the low-frequency position the hull integrates (y = eta + eta_w, Fossen 2021
  ch. 10.2), through the particle kinematics averaged over the hull length. Second order:
  Newman's approximation, F(t) = rho g |Z(t)|^2 / 2 [c_x B cos b, c_y L sin b, c_n L^2 sin 2b]
  with Z the complex elevation envelope (its mean 1/2 |Z|^2 = m0 = Hs^2 / 16: the mean drift;
  its difference-frequency part: the slowly varying drift) and b the wave direction relative to
  the heading.
Current, wind and waves are stated at full scale (as a sea state is) and scaled to the model by
Froude's law (`Froude`) inside the step; the bias and d are at model scale, like the paper's d.

Composition: `Weather` is a list of components (`Component`: the bias around d, the current,
the wind, the waves), each owning its part of the truth topic and its share of the step's
normal draws (bias 3, current 2, wind 1, waves 0, in this order, so a component's noise never
depends on another being on; an extra component draws from a stream of its own). A new sea
model is one more class with `start`, `act` and `advance`; `Weather` adds up what the
components do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from dp_common.arrays import FloatArray
from dp_common.frames import heading, mv, planar, rotate_t
from dp_common.noise import normals
from dp_common.validation import vector

WEATHER_STREAM = 0  # the environment's noise stream (`dp_common.noise`)
EXTRA_STREAMS = 1000  # an extra sea component i draws from stream EXTRA_STREAMS + i


GRAVITY = 9.81  # [m/s^2]
WATER_DENSITY = 1025.0  # [kg/m^3]


@dataclass(frozen=True, eq=False)
class Sea:
    """What acts over one period: body-frame force [N, N, N m], shape (3,); the earth-fixed
    current [m/s north, m/s east], shape (2,), or None without current; parts: each
    component's values, for the truth topic (`PARTS`)."""

    force: FloatArray
    current: FloatArray | None = None
    parts: dict[str, FloatArray] = field(default_factory=dict)


# The components of the truth topic (environment/truth) and their values, in this order.
PARTS: dict[str, tuple[str, ...]] = {
    "bias": ("X", "Y", "N"),  # the bias force incl. d [N, N, N m]
    "current": ("X", "Y", "N", "north_mps", "east_mps"),  # load D R^T v_c; velocity
    "wind": ("X", "Y", "N", "speed_mps", "direction_rad"),  # load; speed, model scale
    "waves": ("X", "Y", "N", "elevation_m", "x_m", "y_m", "psi_rad"),  # drift; zeta; motion
}
PART_NAMES: tuple[str, ...] = tuple(f"{c}.{v}" for c, vs in PARTS.items() for v in vs)
_NANS = {c: np.full(len(v), np.nan) for c, v in PARTS.items()}  # a part that is off


class Environment(Protocol):
    def initial(self, seed: int) -> Any: ...

    def step(
        self, state: Any, t: float, dt: float, eta: FloatArray, nu: FloatArray
    ) -> tuple[Sea, Any]: ...

    def motion(self, state: Any, t: float, psi: Any) -> FloatArray | None: ...

    def steady(self, D: FloatArray) -> FloatArray: ...


@dataclass(frozen=True, eq=False)
class Effect:
    """What one component does over a period: a body-frame force (..., 3) or None, the
    earth-fixed current velocity (..., 2) or None, and its values on the truth topic."""

    force: FloatArray | None
    current: FloatArray | None
    values: FloatArray


class Component(Protocol):
    """One part of the sea: its name on the truth topic (`PARTS`), its normal draws per step,
    and three pure functions of its own state."""

    @property
    def part(self) -> str: ...

    @property
    def draws(self) -> int: ...

    @property
    def on(self) -> bool: ...

    @property
    def random(self) -> bool: ...

    def start(self, seed: Any, w: FloatArray, froude: Froude) -> Any: ...

    def act(self, state: Any, t: float, psi: Any, nu: FloatArray, froude: Froude) -> Effect: ...

    def advance(self, state: Any, dt: float, w: FloatArray, froude: Froude) -> Any: ...


def gauss_markov(x: Any, sigma: Any, T: Any, dt: float, w: Any) -> FloatArray:
    """Exact step of x' = -x / T + white noise with stationary std sigma: a x + sigma sqrt(1-a^2) w,
    a = exp(-dt / T); w standard normal. Returns a new array."""
    a = np.exp(-dt / np.asarray(T))
    return np.asarray(a * x + sigma * np.sqrt(1.0 - a * a) * w)


def _non_negative(name: str, value: Any, size: int | None = None) -> Any:
    v = vector(name, value, size) if size is not None else float(value)
    if not np.all(np.asarray(v) >= 0.0) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return v


def _at_most(name: str, value: Any, limit: float, unit: str) -> None:
    """A plausibility range: a value beyond limit is not a sea a DP vessel works in."""
    if np.any(np.asarray(value, dtype=float) > limit):
        raise ValueError(f"{name} must be <= {limit:g} {unit}".rstrip() + f", got {value!r}")


def _positive(name: str, value: float) -> float:
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Froude:
    """Froude scaling of a 1:scale model: lengths 1/s, velocities and times 1/sqrt(s), areas
    1/s^2, forces 1/s^3, moments 1/s^4."""

    scale: float = 70.0

    def __post_init__(self) -> None:
        _positive("environment.scale", self.scale)

    def length(self, full: Any) -> Any:
        return full / self.scale

    def area(self, full: Any) -> Any:
        return full / self.scale**2

    def speed(self, full: Any) -> Any:
        return full / math.sqrt(self.scale)

    def time(self, full: Any) -> Any:
        return full / math.sqrt(self.scale)


@dataclass(frozen=True, eq=False)
class Bias:
    """Slowly varying bias: Gauss-Markov per axis, std sigma [N, N, N m], time constant T [s]."""

    sigma: FloatArray = field(default_factory=lambda: np.zeros(3))
    T: float = 120.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "sigma", _non_negative("bias.sigma", self.sigma, 3))
        _positive("bias.time_constant_s", self.T)


@dataclass(frozen=True, eq=False)
class BiasLoad:
    """The component of the paper's constant d plus the slowly varying bias around it (model
    scale); always on (d may be zero). Its state: the deviation from d, (..., 3)."""

    d: FloatArray
    bias: Bias
    part: str = "bias"
    draws: int = 3

    @property
    def on(self) -> bool:
        return True

    @property
    def random(self) -> bool:
        return bool(np.any(self.bias.sigma > 0))

    def start(self, seed: Any, w: FloatArray, froude: Froude) -> Any:
        return self.bias.sigma * w

    def act(self, state: Any, t: float, psi: Any, nu: FloatArray, froude: Froude) -> Effect:
        force = self.d + state
        return Effect(force, None, force)

    def advance(self, state: Any, dt: float, w: FloatArray, froude: Froude) -> Any:
        return gauss_markov(state, self.bias.sigma, self.bias.T, dt, w)


@dataclass(frozen=True, eq=False)
class Current:
    """Earth-fixed current, full scale: mean speed [m/s] towards `direction` [rad, NED],
    Gauss-Markov deviations (std, time constant [s]) of speed and direction, speed clamped to
    [0, max_speed]."""

    speed: float = 0.0
    direction: float = 0.0
    speed_sigma: float = 0.0
    speed_T: float = 1800.0
    direction_sigma: float = 0.0
    direction_T: float = 1800.0
    max_speed: float = math.inf

    MAX_SPEED = 10.0  # [m/s] full scale: the strongest tidal races run at about 5-8 m/s

    def __post_init__(self) -> None:
        for name, value in (
            ("current.speed_mps", self.speed),
            ("current.speed_sigma_mps", self.speed_sigma),
            ("current.direction_sigma_deg", self.direction_sigma),
        ):
            _non_negative(name, value)
        for name, value in (
            ("current.speed_mps", self.speed),
            ("current.speed_sigma_mps", self.speed_sigma),
        ):
            _at_most(name, value, self.MAX_SPEED, "m/s (full scale)")
        _positive("current.speed_time_constant_s", self.speed_T)
        _positive("current.direction_time_constant_s", self.direction_T)
        if not self.max_speed >= self.speed:
            raise ValueError(
                f"current.max_speed_mps must be >= the mean speed {self.speed!r}, "
                f"got {self.max_speed!r}"
            )

    part = "current"
    draws = 2  # speed and direction

    @property
    def on(self) -> bool:
        return bool(np.any(self.speed > 0.0) or np.any(self.speed_sigma > 0.0))

    @property
    def random(self) -> bool:
        return bool(np.any(self.speed_sigma) or np.any(self.direction_sigma))

    def start(self, seed: Any, w: FloatArray, froude: Froude) -> Any:
        """The deviations of speed (model scale) and direction, (..., 2)."""
        return np.concatenate(
            [froude.speed(self.speed_sigma) * w[..., 0:1], self.direction_sigma * w[..., 1:2]],
            axis=-1,
        )

    def act(self, state: Any, t: float, psi: Any, nu: FloatArray, froude: Froude) -> Effect:
        """The current velocity; its load is the plant's (it needs the damping)."""
        speed = np.clip(
            froude.speed(self.speed) + state[..., 0:1], 0.0, froude.speed(self.max_speed)
        )
        towards = self.direction + state[..., 1:2]
        current = np.concatenate([speed * np.cos(towards), speed * np.sin(towards)], axis=-1)
        nan = np.full((*speed.shape[:-1], 3), np.nan)
        return Effect(None, current, np.concatenate([nan, current], axis=-1))

    def advance(self, state: Any, dt: float, w: FloatArray, froude: Froude) -> Any:
        return np.concatenate(
            [
                gauss_markov(
                    state[..., 0:1], froude.speed(self.speed_sigma), froude.time(self.speed_T),
                    dt, w[..., 0:1],
                ),
                gauss_markov(
                    state[..., 1:2], self.direction_sigma, froude.time(self.direction_T), dt,
                    w[..., 1:2],
                ),
            ],
            axis=-1,
        )  # fmt: skip


@dataclass(frozen=True, eq=False)
class Wind:
    """Wind, full scale: mean speed [m/s] towards `direction` [rad, NED], Gauss-Markov gust
    (std [m/s], time constant [s]); coefficients c_x, c_y, c_n; frontal and lateral projected
    areas [m^2] and length [m] of the ship (defaults: an estimate for the ~88 m supply vessel
    CyberShip II models, 1.255 m x 70); air density [kg/m^3]."""

    speed: float = 0.0
    direction: float = 0.0
    gust_sigma: float = 0.0
    gust_T: float = 30.0
    c_x: float = 0.7
    c_y: float = 0.8
    c_n: float = 0.1
    frontal_area: float = 300.0
    lateral_area: float = 900.0
    length: float = 87.85
    air_density: float = 1.226

    MAX_SPEED = 80.0  # [m/s] full scale: above any sustained wind measured at sea (hurricane: 33)
    MAX_COEFFICIENT = 5.0  # wind load coefficients of ships are O(1)

    def __post_init__(self) -> None:
        for name in ("speed", "gust_sigma", "c_x", "c_y", "c_n"):
            _non_negative(f"wind.{name}", getattr(self, name))
        _at_most("wind.speed_mps", self.speed, self.MAX_SPEED, "m/s (full scale)")
        _at_most("wind.gust_sigma_mps", self.gust_sigma, self.MAX_SPEED / 2, "m/s (full scale)")
        for name in ("c_x", "c_y", "c_n"):
            _at_most(f"wind.{name}", getattr(self, name), self.MAX_COEFFICIENT, "")
        for name in ("gust_T", "frontal_area", "lateral_area", "length", "air_density"):
            _positive(f"wind.{name}", getattr(self, name))

    part = "wind"
    draws = 1  # the gust

    @property
    def on(self) -> bool:
        return bool(np.any(self.speed > 0.0) or np.any(self.gust_sigma > 0.0))

    @property
    def random(self) -> bool:
        return bool(np.any(self.gust_sigma))

    def start(self, seed: Any, w: FloatArray, froude: Froude) -> Any:
        """The gust (model scale), (..., 1)."""
        return froude.speed(self.gust_sigma) * w

    def act(self, state: Any, t: float, psi: Any, nu: FloatArray, froude: Froude) -> Effect:
        speed = np.maximum(froude.speed(self.speed) + state, 0.0)
        load = self.load(speed, psi, nu, froude)
        values = np.concatenate([load, speed, np.broadcast_to(self.direction, speed.shape)], -1)
        return Effect(load, None, values)

    def advance(self, state: Any, dt: float, w: FloatArray, froude: Froude) -> Any:
        gust_T = froude.time(self.gust_T)
        return gauss_markov(state, froude.speed(self.gust_sigma), gust_T, dt, w)

    def load(self, speed: Any, psi: Any, nu: FloatArray, froude: Froude) -> FloatArray:
        """Wind force on the model [N, N, N m] (body frame) for a wind of `speed` [m/s, model
        scale]; areas and length scaled to the model. speed, psi: (..., 1), nu: (..., 3)."""
        rel = self.direction - np.asarray(psi)
        u_rw = nu[..., 0:1] - speed * np.cos(rel)
        v_rw = nu[..., 1:2] - speed * np.sin(rel)
        gamma = -np.arctan2(v_rw, u_rw)
        q = 0.5 * self.air_density * (u_rw * u_rw + v_rw * v_rw)
        a_f, a_l = froude.area(self.frontal_area), froude.area(self.lateral_area)
        return np.concatenate(
            [
                -self.c_x * np.cos(gamma) * q * a_f,
                self.c_y * np.sin(gamma) * q * a_l,
                self.c_n * np.sin(2.0 * gamma) * q * a_l * froude.length(self.length),
            ],
            axis=-1,
        )


def jonswap(omega: FloatArray, hs: float, tp: float, gamma: float) -> FloatArray:
    """JONSWAP spectrum S(omega) [m^2 s/rad] for significant height hs [m] and peak period tp
    [s] (ITTC form, sigma 0.07 below the peak, 0.09 above; gamma = 1: Pierson-Moskowitz).

    The level alpha is the one of the continuous spectrum, 5/16 Hs^2 w_p^4 (1 - 0.287 ln gamma)
    (Goda's fit), so that m0 = Hs^2 / 16 to within a percent for gamma in [1, 7]."""
    w = np.asarray(omega, dtype=float)
    wp = 2.0 * math.pi / tp
    sigma = np.where(w <= wp, 0.07, 0.09)
    r = np.exp(-((w - wp) ** 2) / (2.0 * sigma**2 * wp**2))
    alpha = 5.0 / 16.0 * hs**2 * wp**4 * (1.0 - 0.287 * math.log(gamma))
    return np.asarray(alpha * w**-5 * np.exp(-1.25 * (wp / w) ** 4) * gamma**r)


@dataclass(frozen=True, eq=False)
class Waves:
    """Long-crested irregular sea, full scale: significant height hs [m] (0: no waves), peak
    period tp [s], peak enhancement gamma (3.3 JONSWAP, 1 Pierson-Moskowitz), direction the
    waves travel towards [rad, NED]; `components` frequencies in [low, high] x the peak
    frequency; drift coefficients c_x, c_y, c_n; the ship's length and beam [m], full scale
    (CyberShip II x 70). The range of hs and tp is that of sea states 0-7 (WMO)."""

    hs: float = 0.0
    tp: float = 10.0
    gamma: float = 3.3
    direction: float = 0.0
    components: int = 100
    low: float = 0.5
    high: float = 3.0
    c_x: float = 0.1
    c_y: float = 0.3
    c_n: float = 0.01
    length: float = 87.85
    beam: float = 20.3

    MAX_HS = 14.0  # [m] full scale: sea state 8 and above is not a DP operation
    TP_RANGE = (3.0, 25.0)  # [s] full scale

    def __post_init__(self) -> None:
        if not (math.isfinite(self.hs) and 0.0 <= self.hs <= self.MAX_HS):
            raise ValueError(
                f"waves.hs_m must be in [0, {self.MAX_HS}] m (full scale), got {self.hs!r}"
            )
        lo, hi = self.TP_RANGE
        if not (math.isfinite(self.tp) and lo <= self.tp <= hi):
            raise ValueError(f"waves.tp_s must be in [{lo}, {hi}] s (full scale), got {self.tp!r}")
        if not (math.isfinite(self.gamma) and 1.0 <= self.gamma <= 7.0):
            raise ValueError(f"waves.gamma must be in [1, 7], got {self.gamma!r}")
        if not (isinstance(self.components, int) and 1 <= self.components <= 1000):
            raise ValueError(f"waves.components must be 1..1000, got {self.components!r}")
        if not (0.0 < self.low < 1.0 < self.high):
            raise ValueError(
                f"waves.band_low, band_high must be 0 < low < 1 < high (x the peak frequency), "
                f"got [{self.low!r}, {self.high!r}]"
            )
        for name in ("c_x", "c_y", "c_n"):
            _non_negative(f"waves.drift_{name}", getattr(self, name))
        for name in ("length", "beam"):
            _positive(f"waves.{name}_m", getattr(self, name))

    @property
    def on(self) -> bool:
        return bool(np.any(self.hs > 0.0))

    part = "waves"
    draws = 0  # the realisation is drawn once, from the seed

    @property
    def random(self) -> bool:
        return False  # nothing drawn per step

    def start(self, seed: Any, w: FloatArray, froude: Froude) -> Any:
        """The realisation of the seed (None without waves)."""
        return self.field(seed, froude) if self.on else None

    def act(self, state: Any, t: float, psi: Any, nu: FloatArray, froude: Froude) -> Effect:
        """The drift; the motion at t is the plant state's (`PlantState.motion`)."""
        re, im = state.envelope(t)
        drift = state.drift_of(0.5 * (re * re + im * im), psi)
        return Effect(drift, None, np.concatenate([drift, re, np.full_like(drift, np.nan)], -1))

    def advance(self, state: Any, dt: float, w: FloatArray, froude: Froude) -> Any:
        return state

    def model_spectrum(self, omega: FloatArray, froude: Froude) -> FloatArray:
        """The target spectrum at model scale, S_m(w_m) [m^2 s/rad]: zeta / s, w x sqrt(s), so
        S_m(w_m) = S(w_m / sqrt(s)) / s^2.5 (the variance scales by 1/s^2)."""
        root = math.sqrt(froude.scale)
        w = np.asarray(omega, dtype=float)
        return np.asarray(jonswap(w / root, self.hs, self.tp, self.gamma) / froude.scale**2 / root)

    def field(self, seed: int, froude: Froude) -> WaveField:
        """The realisation at model scale: frequencies, amplitudes, phases from the seed."""
        rng = np.random.default_rng((seed, 0x5EA))
        wp = 2.0 * math.pi / self.tp
        edges = np.linspace(self.low * wp, self.high * wp, self.components + 1)
        dw = np.diff(edges)
        omega = edges[:-1] + dw * rng.uniform(size=self.components)
        amplitude = np.sqrt(2.0 * jonswap(omega, self.hs, self.tp, self.gamma) * dw)
        phase = rng.uniform(0.0, 2.0 * math.pi, size=self.components)
        s = math.sqrt(froude.scale)
        omega_m = omega * s  # times scale 1/sqrt(s): frequencies x sqrt(s)
        k = omega_m**2 / GRAVITY  # deep water
        return WaveField(
            omega_m,
            amplitude / froude.scale,
            phase,
            k,
            froude.length(self.length),
            froude.length(self.beam),
            self,
        )


@dataclass(frozen=True, eq=False)
class WaveField:
    """One realisation at model scale: omega [rad/s], amplitude [m], phase [rad], wave number
    [rad/m] per component; the hull's length and beam [m]."""

    omega: FloatArray
    amplitude: FloatArray
    phase: FloatArray
    k: FloatArray
    length: float
    beam: float
    waves: Waves

    def envelope(self, t: float) -> tuple[FloatArray, FloatArray]:
        """Z(t) = sum a_i exp(j (w_i t + phase_i)) as (Re Z, Im Z), each (..., 1): the elevation
        is Re Z, the drift comes from |Z|^2 / 2."""
        phase = self.omega * t + self.phase
        return (
            np.sum(self.amplitude * np.cos(phase), axis=-1, keepdims=True),
            np.sum(self.amplitude * np.sin(phase), axis=-1, keepdims=True),
        )

    def elevation(self, t: FloatArray) -> FloatArray:
        """zeta(t) [m] at the reference point, for an array of times (one field)."""
        tt = np.asarray(t, dtype=float)[..., None]
        return np.asarray(np.sum(self.amplitude * np.cos(self.omega * tt + self.phase), axis=-1))

    def motion(self, t: float, psi: Any) -> FloatArray:
        """First-order motion [m, m, rad]: surge and sway follow the horizontal particle
        displacement (amplitude a, a quarter period ahead of the elevation), averaged over the
        hull's length along the wave direction (sinc(k L cos b / 2)); yaw follows the rotation of
        that displacement field along the hull, k a sin b cos b, with the same averaging.
        psi (..., 1); returns (..., 3)."""
        b = self.waves.direction - np.asarray(psi)
        avg = self.amplitude * np.sinc(self.k * (self.length / (2.0 * math.pi)) * np.cos(b))
        phase = self.omega * t + self.phase
        s = np.sum(avg * np.sin(phase), axis=-1, keepdims=True)
        yaw = np.sum(self.k * avg * np.cos(phase), axis=-1, keepdims=True)
        towards = self.waves.direction
        return np.concatenate(
            [s * np.cos(towards), s * np.sin(towards), yaw * np.sin(b) * np.cos(b)], axis=-1
        )

    def drift(self, t: float, psi: Any) -> FloatArray:
        """Mean and slowly varying drift force [N, N, N m], body frame (Newman): the drift
        coefficients times |Z(t)|^2 / 2."""
        re, im = self.envelope(t)
        return self.drift_of(0.5 * (re * re + im * im), psi)

    def mean_drift(self, psi: Any) -> FloatArray:
        """The drift's mean: |Z|^2 / 2 averages to m0 = sum a_i^2 / 2."""
        return self.drift_of(0.5 * np.sum(self.amplitude**2, axis=-1, keepdims=True), psi)

    def drift_of(self, level: Any, psi: Any) -> FloatArray:
        """rho g level [c_x B cos b, c_y L sin b, c_n L^2 sin 2b], b the relative direction."""
        b = self.waves.direction - np.asarray(psi)
        w = self.waves
        q = WATER_DENSITY * GRAVITY * level
        return np.concatenate(
            [
                q * w.c_x * self.beam * np.cos(b),
                q * w.c_y * self.length * np.sin(b),
                q * w.c_n * self.length**2 * np.sin(2.0 * b),
            ],
            axis=-1,
        )


@dataclass(frozen=True, eq=False)
class WeatherState:
    """The seed, the step count and each component's state (in `Weather.components` order)."""

    seed: Any
    k: int
    parts: tuple[Any, ...]


@dataclass(frozen=True, eq=False)
class Weather:
    """The paper's constant d [N, N, N m] plus optional bias (model scale), current, wind and
    waves (full scale, scaled to the model by `froude`), seeded: the components (bias around
    d, current, wind, waves) of `components`, added up."""

    d: FloatArray = field(default_factory=lambda: np.zeros(3))
    bias: Bias = field(default_factory=Bias)
    current: Current = field(default_factory=Current)
    wind: Wind = field(default_factory=Wind)
    waves: Waves = field(default_factory=Waves)
    froude: Froude = field(default_factory=Froude)

    extra: tuple[Component, ...] = ()  # more sea models, after the four (their draws last)
    components: tuple[Component, ...] = field(init=False, repr=False)
    random: bool = field(init=False, repr=False)
    _on: tuple[bool, ...] = field(init=False, repr=False)  # each component's `on`, once

    def __post_init__(self) -> None:
        object.__setattr__(self, "d", vector("disturbance.d", self.d, 3))
        parts: tuple[Component, ...] = (
            BiasLoad(self.d, self.bias), self.current, self.wind, self.waves, *self.extra,
        )  # fmt: skip
        object.__setattr__(self, "components", parts)
        object.__setattr__(self, "random", any(c.random for c in parts))
        object.__setattr__(self, "_on", tuple(c.on for c in parts))

    @property
    def draws(self) -> int:
        return sum(c.draws for c in self.components)

    def _draws(self, seed: Any, k: int) -> list[FloatArray]:
        """Each component's normal draws for step k, in order: the four built-in ones share the
        environment's stream (one draw of their 6, sliced, as ever), every extra component has
        a stream of its own, so adding one changes no other's noise."""
        builtin = self.components[: len(self.components) - len(self.extra)]
        w = normals(seed, k, WEATHER_STREAM, sum(c.draws for c in builtin))
        out, at = [], 0
        for c in builtin:
            out.append(w[..., at : at + c.draws])
            at += c.draws
        for i, c in enumerate(self.extra):
            out.append(normals(seed, k, EXTRA_STREAMS + i, c.draws))
        return out

    def initial(self, seed: Any) -> WeatherState:
        """Every process starts from its stationary distribution (a draw), at step 0; the wave
        field is drawn once from the seed."""
        w = self._draws(seed, 0)
        parts = tuple(
            c.start(seed, wc, self.froude) for c, wc in zip(self.components, w, strict=True)
        )
        return WeatherState(seed, 0, parts)

    def step(
        self, state: WeatherState, t: float, dt: float, eta: FloatArray, nu: FloatArray
    ) -> tuple[Sea, WeatherState]:
        psi = heading(eta)
        force: FloatArray | None = None
        current = None
        values: dict[str, FloatArray] = {}
        for c, on, own in zip(self.components, self._on, state.parts, strict=True):
            if not on:
                continue
            effect = c.act(own, t, psi, nu, self.froude)
            if effect.force is not None:
                force = effect.force if force is None else force + effect.force
            if effect.current is not None:
                current = effect.current
            values[c.part] = effect.values
        assert force is not None  # the bias around d is always on
        sea = Sea(np.asarray(force), current, values)
        if not self.random:  # all deterministic: no generator to draw from
            return sea, WeatherState(state.seed, state.k + 1, state.parts)
        w = self._draws(state.seed, state.k + 1)
        parts = tuple(
            c.advance(own, dt, wc, self.froude)
            for c, own, wc in zip(self.components, state.parts, w, strict=True)
        )
        return sea, WeatherState(state.seed, state.k + 1, parts)

    def motion(self, state: WeatherState, t: float, psi: Any) -> Any:
        """The wave-frequency motion [m, m, rad] at time t, or None without waves."""
        for c, own in zip(self.components, state.parts, strict=True):
            if c.part == "waves":
                return None if own is None else own.motion(t, psi)
        return None

    def steady(self, D: FloatArray, seed: int = 0) -> FloatArray:
        """The mean force to hold at rest heading north: d, the mean wind load, the damping
        force D R^T v_c of the mean current (D: the true linear damping) and the mean wave
        drift (of the realisation of `seed`)."""
        f = self.froude
        force = self.d.copy()
        if self.wind.on:
            force = force + self.wind.load(f.speed(self.wind.speed), 0.0, np.zeros(3), f)
        if self.current.on:
            mean = f.speed(self.current.speed) * np.array(
                [math.cos(self.current.direction), math.sin(self.current.direction)]
            )
            force = force + current_load(D, 0.0, mean)
        if self.waves.on:
            force = force + self.waves.field(seed, f).mean_drift(0.0)
        return force


def parts_vector(parts: dict[str, FloatArray]) -> FloatArray:
    """The truth topic's values in PART_NAMES order (..., len(PART_NAMES)); NaN for a component
    that is off."""
    if all(np.ndim(v) == 1 for v in parts.values()):  # one vessel: no broadcasting
        return np.concatenate(
            [np.asarray(parts[c], float) if c in parts else _NANS[c] for c in PARTS]
        )
    lead = np.broadcast_shapes(*(np.shape(v)[:-1] for v in parts.values()))
    return np.concatenate(
        [
            np.broadcast_to(np.asarray(parts[c], float), (*lead, len(v)))
            if c in parts
            else np.full((*lead, len(v)), np.nan)
            for c, v in PARTS.items()
        ],
        axis=-1,
    )


def current_load(D: FloatArray | None, psi: Any, current: FloatArray | None) -> FloatArray:
    """The generalized force of a current on a hull at rest: D R(psi)^T v_c [N, N, N m]."""
    if current is None or D is None:
        return np.zeros(3)
    return mv(D, rotate_t(psi, planar(current)))
