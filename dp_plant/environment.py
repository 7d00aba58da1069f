"""The environment acting on the vessel: a stateful, seeded step that the plant state owns.

An environment model is a frozen config with two pure functions:
    state_0 = model.initial(seed)
    sea_k, state_k+1 = model.step(state_k, t_k, dt, eta_k, nu_k)
sea_k is what acts over [t_k, t_k + dt]: a body-frame generalized force [N, N, N m] (eq 2's d:
bias, wind) and the earth-fixed current velocity, which acts through the relative velocity
nu_r = nu - R(psi)^T v_c in the damping (Fossen 2021, ch. 10; `dp_plant.dynamics`). The state
carries the processes' values and the step count; random numbers come from a generator seeded by
(seed, step), so a run is reproducible, every step is a pure function of its inputs, and
switching one component on or off does not change another's noise. `steady()` is the mean
force, for the feasibility check (can the thrusters hold it?).

Models (each optional; all zero = the paper's constant d):
- bias: first-order Gauss-Markov per axis around the constant d, x' = -x / T + w, stationary
  standard deviation sigma, correlation exp(-tau / T); integrated exactly, so the statistics do
  not depend on the sample time;
- current: Gauss-Markov speed and direction around their means, speed clamped to [0, max];
- wind: mean speed plus a Gauss-Markov gust, loads 1/2 rho_a V_rw^2 [C_X A_F, C_Y A_L, C_N A_L L]
  with C_X = -c_x cos(gamma), C_Y = c_y sin(gamma), C_N = c_n sin(2 gamma) over the relative wind
  angle gamma = -atan2(v_rw, u_rw) (0: head wind), Fossen 2021, sec. 10.1.1 (typical c_x
  0.50-0.90, c_y 0.70-0.95, c_n 0.05-0.20).
Current and wind are stated at full scale (as a sea state is) and scaled to the model by
Froude's law (`Froude`) inside the step; the bias and d are at model scale, like the paper's d.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np

from dp_common.arrays import FloatArray
from dp_common.frames import rotation
from dp_common.validation import vector

# normal draws per step: bias (3), current speed and direction (2), gust (1)
_DRAWS = 6


@dataclass(frozen=True, eq=False)
class Sea:
    """What acts over one period: body-frame force [N, N, N m], shape (3,), and the earth-fixed
    current [m/s north, m/s east], shape (2,), or None without current."""

    force: FloatArray
    current: FloatArray | None = None


class Environment(Protocol):
    def initial(self, seed: int) -> Any: ...

    def step(
        self, state: Any, t: float, dt: float, eta: FloatArray, nu: FloatArray
    ) -> tuple[Sea, Any]: ...

    def steady(self, D: FloatArray) -> FloatArray: ...


def gauss_markov(x: Any, sigma: Any, T: float, dt: float, w: Any) -> FloatArray:
    """Exact step of x' = -x / T + white noise with stationary std sigma: a x + sigma sqrt(1-a^2) w,
    a = exp(-dt / T); w standard normal. Returns a new array."""
    a = math.exp(-dt / T)
    return np.asarray(a * x + sigma * math.sqrt(1.0 - a * a) * w)


def _non_negative(name: str, value: Any, size: int | None = None) -> Any:
    v = vector(name, value, size) if size is not None else float(value)
    if not np.all(np.asarray(v) >= 0.0) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return v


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

    def length(self, full: float) -> float:
        return full / self.scale

    def area(self, full: float) -> float:
        return full / self.scale**2

    def speed(self, full: float) -> float:
        return full / math.sqrt(self.scale)

    def time(self, full: float) -> float:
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

    def __post_init__(self) -> None:
        for name, value in (
            ("current.speed_mps", self.speed),
            ("current.speed_sigma_mps", self.speed_sigma),
            ("current.direction_sigma_deg", self.direction_sigma),
        ):
            _non_negative(name, value)
        _positive("current.speed_time_constant_s", self.speed_T)
        _positive("current.direction_time_constant_s", self.direction_T)
        if not self.max_speed >= self.speed:
            raise ValueError(
                f"current.max_speed_mps must be >= the mean speed {self.speed!r}, "
                f"got {self.max_speed!r}"
            )

    @property
    def on(self) -> bool:
        return self.speed > 0.0 or self.speed_sigma > 0.0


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

    def __post_init__(self) -> None:
        for name in ("speed", "gust_sigma", "c_x", "c_y", "c_n"):
            _non_negative(f"wind.{name}", getattr(self, name))
        for name in ("gust_T", "frontal_area", "lateral_area", "length", "air_density"):
            _positive(f"wind.{name}", getattr(self, name))

    @property
    def on(self) -> bool:
        return self.speed > 0.0 or self.gust_sigma > 0.0

    def load(self, speed: float, psi: float, nu: FloatArray, froude: Froude) -> FloatArray:
        """Wind force on the model [N, N, N m] (body frame) for a wind of `speed` [m/s, model
        scale]; areas and length scaled to the model."""
        u_w, v_w = speed * math.cos(self.direction - psi), speed * math.sin(self.direction - psi)
        u_rw, v_rw = float(nu[0]) - u_w, float(nu[1]) - v_w
        gamma = -math.atan2(v_rw, u_rw)
        q = 0.5 * self.air_density * (u_rw * u_rw + v_rw * v_rw)
        a_f, a_l = froude.area(self.frontal_area), froude.area(self.lateral_area)
        return np.array(
            [
                -self.c_x * math.cos(gamma) * q * a_f,
                self.c_y * math.sin(gamma) * q * a_l,
                self.c_n * math.sin(2.0 * gamma) * q * a_l * froude.length(self.length),
            ]
        )


@dataclass(frozen=True, eq=False)
class WeatherState:
    k: int
    bias: FloatArray  # (3,) deviation from d
    current: FloatArray  # (2,) deviations of speed [m/s] and direction [rad]
    gust: float


@dataclass(frozen=True, eq=False)
class Weather:
    """The paper's constant d [N, N, N m] plus optional bias (model scale), current and wind
    (full scale, scaled to the model by `froude`), seeded."""

    d: FloatArray = field(default_factory=lambda: np.zeros(3))
    bias: Bias = field(default_factory=Bias)
    current: Current = field(default_factory=Current)
    wind: Wind = field(default_factory=Wind)
    froude: Froude = field(default_factory=Froude)

    random: bool = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "d", vector("disturbance.d", self.d, 3))
        sigmas = (self.current.speed_sigma, self.current.direction_sigma, self.wind.gust_sigma)
        object.__setattr__(self, "random", bool(np.any(self.bias.sigma > 0) or any(sigmas)))

    @staticmethod
    def _noise(seed: int, k: int) -> FloatArray:
        return np.random.default_rng((seed, k)).standard_normal(_DRAWS)

    def initial(self, seed: int) -> tuple[int, WeatherState]:
        """Every process starts from its stationary distribution (a draw), at step 0."""
        w = self._noise(seed, 0)
        f = self.froude
        return seed, WeatherState(
            0,
            self.bias.sigma * w[:3],
            np.array(
                [f.speed(self.current.speed_sigma) * w[3], self.current.direction_sigma * w[4]]
            ),
            f.speed(self.wind.gust_sigma) * float(w[5]),
        )

    def step(
        self,
        state: tuple[int, WeatherState],
        t: float,
        dt: float,
        eta: FloatArray,
        nu: FloatArray,
    ) -> tuple[Sea, tuple[int, WeatherState]]:
        seed, s = state
        psi = float(eta[2])
        force = self.d + s.bias
        cur, wind, f = self.current, self.wind, self.froude
        current = None
        if cur.on:  # model-scale speed, deviations already at model scale
            speed = min(max(f.speed(cur.speed) + float(s.current[0]), 0.0), f.speed(cur.max_speed))
            heading = cur.direction + float(s.current[1])
            current = np.array([speed * math.cos(heading), speed * math.sin(heading)])
        if wind.on:
            force = force + wind.load(max(f.speed(wind.speed) + s.gust, 0.0), psi, nu, f)
        if not self.random:  # all deterministic: no generator to draw from
            return Sea(np.asarray(force), current), (seed, replace(s, k=s.k + 1))
        w = self._noise(seed, s.k + 1)

        nxt = WeatherState(
            s.k + 1,
            gauss_markov(s.bias, self.bias.sigma, self.bias.T, dt, w[:3]),
            np.array(
                [
                    float(
                        gauss_markov(
                            s.current[0], f.speed(cur.speed_sigma), f.time(cur.speed_T), dt, w[3]
                        )
                    ),
                    float(
                        gauss_markov(
                            s.current[1], cur.direction_sigma, f.time(cur.direction_T), dt, w[4]
                        )
                    ),
                ]
            ),
            float(
                gauss_markov(
                    np.asarray(s.gust), f.speed(wind.gust_sigma), f.time(wind.gust_T), dt, w[5]
                )
            ),
        )
        return Sea(np.asarray(force), current), (seed, nxt)

    def steady(self, D: FloatArray) -> FloatArray:
        """The mean force to hold at rest heading north: d, the mean wind load and the damping
        force D R^T v_c of the mean current (D: the true linear damping)."""
        f = self.froude
        force = self.d.copy()
        if self.wind.on:
            force = force + self.wind.load(f.speed(self.wind.speed), 0.0, np.zeros(3), f)
        if self.current.on:
            mean = f.speed(self.current.speed) * np.array(
                [math.cos(self.current.direction), math.sin(self.current.direction)]
            )
            force = force + current_load(D, 0.0, mean)
        return force


def current_load(D: FloatArray, psi: float, current: FloatArray | None) -> FloatArray:
    """The generalized force of a current on a hull at rest: D R(psi)^T v_c [N, N, N m]."""
    if current is None:
        return np.zeros(3)
    return np.asarray(D @ (rotation(psi).T @ np.array([current[0], current[1], 0.0])))
