"""Observer core: eq (10) error dynamics, exact discretization, any sample time."""

import numpy as np
import pytest

from dp_observer.observer import ObserverConfig, estimate, initial_state, propagate
from dp_plant.environment import Weather
from dp_plant.plant import PlantConfig, plant_step
from dp_plant.plant import initial_state as plant_initial


def _run(k0: np.ndarray, dt: float, t_end: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Observer on a plant moved by a varying thrust under constant d; returns t, d_tilde, d."""
    cfg = ObserverConfig(k0)
    d = np.array([1.0, 1.0, 0.1])
    plant = PlantConfig(environment=Weather(d=d))
    state = plant_initial(plant, [0.0, 0.0, 0.2], [0.1, 0.0, 0.0])
    q = initial_state(cfg, state.nu)
    times, errors = [], []
    for k in range(round(t_end / dt) + 1):
        t = k * dt
        times.append(t)
        errors.append(estimate(cfg, q, state.nu) - d)
        u = np.array([2.0 * np.sin(0.5 * t), 1.0, 0.5 * np.cos(0.3 * t)])
        step = plant_step(plant, state, u, t, dt)
        q = propagate(cfg, q, state.nu, step.state.nu, step.tau_applied, dt)
        state = step.state
    return np.array(times), np.array(errors), d


@pytest.mark.parametrize("k0", [np.diag([5.0, 5.0, 5.0]), np.diag([2.0, 8.0, 3.0])])
def test_error_decays_as_exp_minus_k0_t(k0: np.ndarray) -> None:
    # eq (10) for constant d: d_tilde(t) = exp(-K0 t) d_tilde(0).
    t, err, d = _run(k0, 1e-3, 2.0)
    expected = np.exp(-np.outer(t, np.diag(k0))) * err[0]
    np.testing.assert_allclose(err, expected, atol=1e-4 * np.abs(err[0]).max())
    np.testing.assert_allclose(err[0], -d)


def test_discretization_error_shrinks_with_the_sample_time() -> None:
    k0 = np.diag([5.0, 5.0, 5.0])
    worst = []
    for dt in (1e-2, 1e-3):
        t, err, _ = _run(k0, dt, 1.0)
        worst.append(np.abs(err - np.exp(-np.outer(t, np.diag(k0))) * err[0]).max())
    # first-order hold in nu: the error is O(dt^2)
    assert worst[1] < 0.02 * worst[0]


def test_full_symmetric_k0_gives_matrix_exponential_decay() -> None:
    k0 = np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 0.5], [0.0, 0.5, 2.0]])
    t, err, _ = _run(k0, 1e-3, 1.0)
    lam, vec = np.linalg.eigh(k0)
    expected = np.array([(vec * np.exp(-lam * ti)) @ vec.T @ err[0] for ti in t])
    np.testing.assert_allclose(err, expected, atol=1e-4)


@pytest.mark.parametrize("dt", [0.5, 2.0, 30.0])
def test_stable_for_any_sample_time_where_euler_would_diverge(dt: float) -> None:
    # Forward Euler diverges for dt > 2 / lambda_max(K0) = 0.02 s here.
    cfg = ObserverConfig(np.diag([100.0, 100.0, 100.0]))
    q = initial_state(cfg, np.zeros(3))
    nu, tau = np.array([0.1, -0.1, 0.02]), np.array([1.0, 2.0, 0.3])
    for _ in range(50):
        q = propagate(cfg, q, nu, nu, tau, dt)
    # Fixed point of the exact map: q* = -v, so d_hat = -v + K0 M nu = D nu - tau (eq 2, steady).
    np.testing.assert_allclose(estimate(cfg, q, nu), cfg.model.D @ nu - tau, atol=1e-9)


def test_first_estimate_is_the_prior() -> None:
    cfg = ObserverConfig()
    q = initial_state(cfg, [0.3, 0.1, 0.0], d_hat0=[0.5, 0.0, 0.0])
    np.testing.assert_allclose(estimate(cfg, q, [0.3, 0.1, 0.0]), [0.5, 0.0, 0.0], atol=1e-14)
