"""Fuzzy compensator core (dp_control.fuzzy), eq (25)-(28): basis, exact update, boundedness,
validation."""

import math

import numpy as np
import pytest

from dp_control.fuzzy import FuzzyConfig, basis, compensation, initial_fuzzy, update


def test_fuzzy_basis_is_bounded_and_peaks_at_the_centres() -> None:
    cfg = FuzzyConfig()
    xi = basis(cfg, [0.0, 0.25, -0.5])
    assert xi.shape == (15,) and np.all((xi > 0) & (xi <= 1))
    assert xi[2] == pytest.approx(1.0)  # e_1 = 0 sits on the middle centre
    assert xi[5 + 3] == pytest.approx(1.0)  # e_2 = 0.5 (0.25 / scale 0.5)
    assert xi[10 + 0] == pytest.approx(1.0)  # e_3 = -1


def test_fuzzy_update_is_the_exact_solution_of_eq_26_and_28() -> None:
    cfg = FuzzyConfig()
    z2 = np.array([0.3, -0.1, 0.05])
    state = initial_fuzzy(cfg)
    exact = update(cfg, state, z2, 0.5)
    euler = state
    for _ in range(50000):  # eq (26), (28) by tiny Euler steps
        xi = basis(cfg, z2)
        euler = type(state)(
            euler.omega + 1e-5 * cfg.gamma_omega * (np.outer(xi, z2) - cfg.K3 * euler.omega),
            euler.eps + 1e-5 * cfg.gamma_eps * (z2 - cfg.K4 * euler.eps),
        )
    np.testing.assert_allclose(exact.omega, euler.omega, atol=1e-5)
    np.testing.assert_allclose(exact.eps, euler.eps, atol=1e-5)


def test_fuzzy_states_stay_bounded_by_the_leakage_bound() -> None:
    # for any z2 history |z2| <= zmax: |omega_hat_ij| <= zmax / K3 and |eps_hat| <= zmax / K4
    cfg = FuzzyConfig()
    rng = np.random.default_rng(3)
    state = initial_fuzzy(cfg)
    zmax = 0.8
    for _ in range(20000):
        state = update(cfg, state, rng.uniform(-zmax, zmax, 3), 0.05)
        comp = compensation(cfg, state, rng.uniform(-1, 1, 3))
        assert np.all(np.isfinite(comp))
    assert np.abs(state.omega).max() <= zmax / cfg.K3 + 1e-12
    assert np.abs(state.eps).max() <= zmax / cfg.K4 + 1e-12


def test_fuzzy_states_forget_when_the_error_is_gone() -> None:
    cfg = FuzzyConfig()
    state = update(cfg, initial_fuzzy(cfg), [0.5, 0.5, 0.5], 2.0)
    for _ in range(200):
        state = update(cfg, state, [0.0, 0.0, 0.0], 0.1)
    decay = math.exp(-cfg.gamma_eps * cfg.K4 * 20.0)
    assert np.abs(state.eps).max() <= 0.5 / cfg.K4 * decay * 1.01


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"K3": 0.0}, "fuzzy.K3 must be a finite number > 0"),
        ({"gamma_eps": -1.0}, "fuzzy.gamma_eps must be a finite number > 0"),
        ({"scale": [0.5, 0.0, 0.5]}, r"fuzzy.scale must be > 0 per axis"),
    ],
)
def test_fuzzy_config_rejects_what_eq_36_forbids(kwargs, match) -> None:
    with pytest.raises(ValueError, match=match):
        FuzzyConfig(**kwargs)
