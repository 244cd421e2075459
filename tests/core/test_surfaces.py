"""Tests of pbsmc_robot.surfaces: linear and nonlinear sliding surfaces."""

from __future__ import annotations

import numpy as np
import pytest

from pbsmc_robot import LinearSurface, NonlinearSurface
from pbsmc_robot.exceptions import DimensionError, NonFiniteError, ParameterError, SurfaceError


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(7)


def _random_gain(rng: np.random.Generator, n: int) -> np.ndarray:
    """A well-conditioned, non-symmetric gain matrix."""
    return 2.0 * np.eye(n) + 0.3 * rng.standard_normal((n, n))


# --------------------------------------------------------------------- LinearSurface


@pytest.mark.parametrize("n", [1, 2, 6, 7])
def test_linear_surface_evaluate(rng: np.random.Generator, n: int) -> None:
    K = _random_gain(rng, n)
    surface = LinearSurface(K)
    assert surface.n == n
    q_err, eta_err = rng.standard_normal(n), rng.standard_normal(n)
    sigma, phi_q, phi_eta = surface.evaluate(q_err, eta_err)
    np.testing.assert_allclose(sigma, K @ q_err + eta_err, rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(phi_q, K)
    np.testing.assert_array_equal(phi_eta, np.eye(n))
    np.testing.assert_array_equal(surface(q_err, eta_err), sigma)


def test_linear_surface_is_zero_at_origin_and_linear(rng: np.random.Generator) -> None:
    surface = LinearSurface(_random_gain(rng, 4))
    zero = np.zeros(4)
    np.testing.assert_array_equal(surface(zero, zero), zero)
    a, b = rng.standard_normal((2, 4)), rng.standard_normal((2, 4))
    np.testing.assert_allclose(surface(a[0] + b[0], a[1] + b[1]), surface(*a) + surface(*b), rtol=1e-13, atol=1e-14)


def test_linear_surface_copies_and_freezes_K(rng: np.random.Generator) -> None:
    K = _random_gain(rng, 3)
    surface = LinearSurface(K)
    assert K.flags.writeable  # the caller's array is neither frozen nor aliased
    K[0, 0] = 100.0
    assert surface.K[0, 0] != 100.0
    with pytest.raises(ValueError, match="read-only"):
        surface.K[0, 0] = 1.0


@pytest.mark.parametrize("n", [1, 3, 6])
def test_linear_surface_scalar_gain_with_n(n: int) -> None:
    surface = LinearSurface(2.5, n=n)
    assert surface.n == n
    np.testing.assert_array_equal(surface.K, 2.5 * np.eye(n))


def test_linear_surface_scalar_gain_needs_n() -> None:
    with pytest.raises(ParameterError, match=r"scalar k needs n \(the number of joints\)"):
        LinearSurface(2.0)


def test_linear_surface_vector_gain_is_diagonal() -> None:
    surface = LinearSurface(np.array([1.0, 2.0, 3.0]))
    assert surface.n == 3
    np.testing.assert_array_equal(surface.K, np.diag([1.0, 2.0, 3.0]))
    sigma = surface(np.ones(3), np.array([0.5, 0.0, -1.0]))
    np.testing.assert_allclose(sigma, [1.5, 2.0, 2.0])


@pytest.mark.parametrize(
    "K",
    [np.zeros((3, 3)), np.array([[1.0, 2.0], [2.0, 4.0]]), np.diag([1.0, 0.0, 2.0]), np.array([1.0, 1e-14])],
    ids=["zero", "rank-1", "zero-diagonal-entry", "ill-conditioned-vector"],
)
def test_linear_surface_rejects_singular_K(K: np.ndarray) -> None:
    with pytest.raises(ParameterError, match=r"needs a nonsingular K .*Lemma lem_genKPES.*cond\(K\)"):
        LinearSurface(K)


def test_linear_surface_scalar_zero_gain_is_singular() -> None:
    with pytest.raises(ParameterError, match="nonsingular K"):
        LinearSurface(0.0, n=2)


@pytest.mark.parametrize("shape", [(2, 3), (3, 2), (2, 2, 2)])
def test_linear_surface_rejects_non_square_K(shape: tuple[int, ...]) -> None:
    with pytest.raises(ParameterError, match=rf"needs a square K, got shape \({shape[0]}, {shape[1]}"):
        LinearSurface(np.ones(shape))


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_linear_surface_rejects_non_finite_K(bad: float) -> None:
    K = np.eye(3)
    K[1, 2] = bad
    with pytest.raises(ParameterError, match="LinearSurface needs a finite K"):
        LinearSurface(K)
    with pytest.raises(ParameterError, match="LinearSurface needs a finite K"):
        LinearSurface(bad, n=2)


def test_linear_surface_errors_are_value_errors() -> None:
    with pytest.raises(ValueError, match="square"):
        LinearSurface(np.ones((2, 3)))


# ------------------------------------------------------------------ NonlinearSurface

N = 4
K_NL = np.array([[2.0, 0.3, 0.0, 0.0], [0.0, 1.5, -0.2, 0.0], [0.1, 0.0, 3.0, 0.4], [0.0, 0.0, 0.5, 1.0]])


def _phi(q: np.ndarray, eta: np.ndarray) -> np.ndarray:
    return K_NL @ q + eta + 0.1 * np.tanh(eta) + 0.2 * np.sin(q)


def _phi_q(q: np.ndarray, eta: np.ndarray) -> np.ndarray:
    return K_NL + np.diag(0.2 * np.cos(q))


def _phi_eta(q: np.ndarray, eta: np.ndarray) -> np.ndarray:
    return np.eye(q.shape[0]) + np.diag(0.1 / np.cosh(eta) ** 2)


@pytest.fixture
def nonlinear_surface() -> NonlinearSurface:
    return NonlinearSurface(_phi, _phi_q, _phi_eta, N)


def _fd_jacobian(f, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        cols.append((f(x + e) - f(x - e)) / (2.0 * h))
    return np.column_stack(cols)


def test_nonlinear_surface_jacobians_match_finite_differences(
    rng: np.random.Generator, nonlinear_surface: NonlinearSurface
) -> None:
    for _ in range(10):
        q, eta = rng.uniform(-2.0, 2.0, (2, N))
        sigma, phi_q, phi_eta = nonlinear_surface.evaluate(q, eta)
        np.testing.assert_allclose(sigma, _phi(q, eta), rtol=1e-15, atol=0)
        np.testing.assert_allclose(phi_q, _fd_jacobian(lambda x: _phi(x, eta), q), rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(phi_eta, _fd_jacobian(lambda x: _phi(q, x), eta), rtol=1e-7, atol=1e-9)
        assert sigma.shape == phi_q.shape[:1] == phi_eta.shape[:1] == (N,)


def test_nonlinear_surface_zero_at_origin_and_call(
    rng: np.random.Generator, nonlinear_surface: NonlinearSurface
) -> None:
    zero = np.zeros(N)
    np.testing.assert_array_equal(nonlinear_surface(zero, zero), zero)
    q, eta = rng.standard_normal((2, N))
    np.testing.assert_array_equal(nonlinear_surface(q, eta), nonlinear_surface.evaluate(q, eta)[0])
    assert nonlinear_surface.n == N


def test_nonlinear_surface_reduces_to_linear(rng: np.random.Generator) -> None:
    K = _random_gain(rng, 3)
    linear = LinearSurface(K)
    nonlinear = NonlinearSurface(lambda q, e: K @ q + e, lambda q, e: K, lambda q, e: np.eye(3), 3)
    q, eta = rng.standard_normal((2, 3))
    for a, b in zip(linear.evaluate(q, eta), nonlinear.evaluate(q, eta), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-15)


def test_nonlinear_surface_requires_phi_zero_at_origin() -> None:
    with pytest.raises(ParameterError, match=r"needs phi\(0, 0\) = 0, got \[0\.5, 0\.5\]"):
        NonlinearSurface(lambda q, e: q + e + 0.5, lambda q, e: np.eye(2), lambda q, e: np.eye(2), 2)


def test_nonlinear_surface_phi_wrong_shape_at_construction() -> None:
    with pytest.raises(DimensionError, match=r"phi\(0, 0\) must have shape \(3,\), got \(2,\)"):
        NonlinearSurface(lambda q, e: (q + e)[:2], lambda q, e: np.eye(3), lambda q, e: np.eye(3), 3)


def test_nonlinear_surface_phi_wrong_shape_at_evaluation() -> None:
    def phi(q: np.ndarray, e: np.ndarray) -> np.ndarray:
        sigma = q + e
        return sigma if not np.any(sigma) else np.append(sigma, 0.0)

    surface = NonlinearSurface(phi, lambda q, e: np.eye(2), lambda q, e: np.eye(2), 2)
    with pytest.raises(DimensionError, match=r"phi\(q_err, eta_err\) must have shape \(2,\), got \(3,\)"):
        surface.evaluate(np.ones(2), np.zeros(2))


@pytest.mark.parametrize("which", ["q", "eta"])
def test_nonlinear_surface_jacobian_wrong_shape(which: str) -> None:
    good, bad = (lambda q, e: np.eye(2)), (lambda q, e: np.eye(3))
    jac_q, jac_eta = (bad, good) if which == "q" else (good, bad)
    surface = NonlinearSurface(lambda q, e: q + e, jac_q, jac_eta, 2)
    name = "dphi/dq~" if which == "q" else "dphi/deta~"
    with pytest.raises(DimensionError, match=rf"{name} must have shape \(2, 2\), got \(3, 3\)"):
        surface.evaluate(np.ones(2), np.ones(2))


def test_nonlinear_surface_jacobian_non_finite() -> None:
    surface = NonlinearSurface(
        lambda q, e: q + e, lambda q, e: np.array([[1.0, np.nan], [0.0, 1.0]]), lambda q, e: np.eye(2), 2
    )
    with pytest.raises(NonFiniteError, match=r"dphi/dq~ must be finite, got NaN or inf at indices \[1\]"):
        surface.evaluate(np.ones(2), np.ones(2))


def test_nonlinear_surface_singular_jacobian_q_at_evaluated_point() -> None:
    # phi = (q - q^3/3) + eta: dphi/dq = diag(1 - q^2), singular where some |q_i| = 1.
    surface = NonlinearSurface(
        lambda q, e: q - q**3 / 3.0 + e, lambda q, e: np.diag(1.0 - q**2), lambda q, e: np.eye(2), 2
    )
    surface.evaluate(np.array([0.3, -0.5]), np.zeros(2))  # fine away from |q_i| = 1
    with pytest.raises(SurfaceError, match=r"dphi/dq~ is singular at q~ = \[1\.0, 0\.2\].*lem_genKPES"):
        surface.evaluate(np.array([1.0, 0.2]), np.zeros(2))


def test_nonlinear_surface_singular_jacobian_eta_at_evaluated_point() -> None:
    # phi = q + (eta - eta^3/3): dphi/deta = diag(1 - eta^2), singular where some |eta_i| = 1.
    surface = NonlinearSurface(
        lambda q, e: q + e - e**3 / 3.0, lambda q, e: np.eye(2), lambda q, e: np.diag(1.0 - e**2), 2
    )
    surface.evaluate(np.zeros(2), np.array([0.5, 0.9]))
    with pytest.raises(SurfaceError, match=r"dphi/deta~ is singular .*eta~ = \[0\.5, -1\.0\]") as info:
        surface.evaluate(np.zeros(2), np.array([0.5, -1.0]))
    assert info.type is SurfaceError
    assert isinstance(info.value, ValueError)
