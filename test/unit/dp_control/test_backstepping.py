"""Controller core: eq (12)-(15), analytic phi_dot against a central finite difference."""

import numpy as np
import pytest

from dp_common.frames import rotation
from dp_common.vessel import VesselModel
from dp_control.backstepping import (
    BacksteppingConfig,
    control_law,
    convergence_rate,
    virtual_control,
    virtual_control_rate,
)

CASES = [
    # eta, nu, eta_d, eta_d_dot
    ([5.0, 5.0, 0.17], [0.3, -0.1, 0.05], [10.0, 10.0, 0.0], [0.0, 0.0, 0.0]),
    ([-1.0, 2.0, 3.0], [0.0, 0.4, -0.3], [0.0, 0.0, -3.0], [0.1, -0.2, 0.05]),
    ([0.0, 0.0, -2.5], [1.0, 0.0, 1.0], [3.0, -4.0, 2.9], [0.0, 0.3, 0.0]),
]


@pytest.mark.parametrize(("eta", "nu", "eta_d", "eta_d_dot"), CASES)
def test_phi_dot_matches_central_difference(eta, nu, eta_d, eta_d_dot) -> None:
    k1 = np.diag([2.0, 1.5, 3.0])
    eta, nu, eta_d, eta_d_dot = map(np.asarray, (eta, nu, eta_d, eta_d_dot))
    eta_dot = rotation(eta[2]) @ nu  # eq (1)
    h = 1e-6

    eta_d_ddot = np.array([0.05, -0.02, 0.01])

    def phi_at(s: float) -> np.ndarray:
        return virtual_control(
            k1, eta + s * eta_dot, eta_d + s * eta_d_dot, eta_d_dot + s * eta_d_ddot
        )

    fd = (phi_at(h) - phi_at(-h)) / (2 * h)
    analytic = virtual_control_rate(k1, eta, nu, eta_d, eta_d_dot, eta_d_ddot)
    np.testing.assert_allclose(analytic, fd, atol=1e-7)


def test_virtual_control_is_minus_rt_k1_z1() -> None:
    k1 = np.diag([2.0, 2.0, 2.0])
    phi = virtual_control(k1, [1.0, 0.0, np.pi / 2], [0.0, 0.0, np.pi / 2])
    # 1 m north of the setpoint while heading east: move to port (negative body y).
    np.testing.assert_allclose(phi, [0.0, 2.0, 0.0], atol=1e-15)


def test_at_the_setpoint_at_rest_the_law_only_cancels_the_estimate() -> None:
    cfg = BacksteppingConfig()
    d_hat = np.array([1.0, 1.0, 0.1])
    tau = control_law(cfg, [10.0, 10.0, 0.0], [0.0, 0.0, 0.0], d_hat, [10.0, 10.0, 0.0])
    np.testing.assert_allclose(tau, -d_hat, atol=1e-15)


def test_law_matches_eq_15_term_by_term() -> None:
    cfg = BacksteppingConfig()
    eta, nu, d_hat, eta_d = (np.array(v) for v in (*CASES[0][:2], [0.2, -0.1, 0.0], CASES[0][2]))
    phi = virtual_control(cfg.K1, eta, eta_d)
    phi_dot = virtual_control_rate(cfg.K1, eta, nu, eta_d)
    m, d = cfg.model.M, cfg.model.D
    expected = -cfg.K2 @ (nu - phi) + d @ nu - d_hat + m @ phi_dot
    np.testing.assert_allclose(control_law(cfg, eta, nu, d_hat, eta_d), expected)


def test_convergence_rate_of_the_paper_gains() -> None:
    # mu = min(2 - 1/2, (7 - 1)/33.8, 5 - 1): the sway inertia limits the rate.
    mu = convergence_rate(np.diag([5.0, 5.0, 5.0]), BacksteppingConfig())
    assert mu == pytest.approx(6.0 / 33.8)


COUPLED = VesselModel(
    M=[[25.8, 0.0, 0.0], [0.0, 33.8, 1.0948], [0.0, 1.0948, 2.76]],
    D=[[0.72, 0.0, 0.0], [0.0, 0.86, -0.11], [0.0, -0.11, 0.5]],
)


@pytest.mark.parametrize(
    "cfg",
    [
        BacksteppingConfig(),
        BacksteppingConfig(K2=[[8.0, 0.5, 0.0], [0.5, 9.0, 0.2], [0.0, 0.2, 7.5]], model=COUPLED),
    ],
    ids=["paper", "coupled hull, full K2"],
)
def test_one_vessel_in_floats_equals_the_batch_of_one(cfg: BacksteppingConfig) -> None:
    """The law's one-vessel path (float arithmetic) against its numpy path on a batch of one:
    tau and z2 agree to the rounding of the matrix products (headings beyond +-pi, a moving
    reference)."""
    rng = np.random.default_rng(3)
    for _ in range(300):
        eta, nu, d_hat, eta_d, eta_d_dot, eta_d_ddot = (rng.normal(size=3) * 5.0 for _ in range(6))
        one = cfg.force(None, 0.05, eta, nu, d_hat, eta_d, eta_d_dot, eta_d_ddot)
        batch = cfg.force(
            None, 0.05, eta[None], nu[None], d_hat[None], eta_d[None], eta_d_dot[None],
            eta_d_ddot[None],
        )  # fmt: skip
        for a, b in zip(one[:2], batch[:2], strict=True):
            assert a.shape == (3,)
            np.testing.assert_allclose(a, b[0], rtol=1e-13, atol=1e-12)
