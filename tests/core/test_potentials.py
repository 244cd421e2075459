"""Tests of pbsmc_robot.potentials: the math of U(sigma) and its (sub)gradient."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import pbsmc_robot
from pbsmc_robot import L1L2Potential, NormPotential, QuadraticPotential
from pbsmc_robot.exceptions import DimensionError, ParameterError

R_GRID = (1.0, 1.1, 1.3, 1.6, 1.9)
S_GRID = (1.0, 1.5, 2.0, 3.0, np.inf)
SIZES = (2, 6, 7)
GRID = list(itertools.product(R_GRID, S_GRID))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240611)


def _away_from_kinks(rng: np.random.Generator, n: int, s: float) -> np.ndarray:
    """Random sigma whose components are away from 0 and, for s = inf, with a unique max."""
    sigma = rng.uniform(0.2, 1.5, n) * rng.choice([-1.0, 1.0], n)
    if np.isinf(s):
        i = int(rng.integers(n))
        sigma[i] = np.sign(sigma[i]) * 1.3 * np.max(np.abs(sigma))
    return sigma


def _central_fd(f, x: np.ndarray, h: float) -> np.ndarray:
    grad = np.empty_like(x)
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        grad[i] = (f(x + e) - f(x - e)) / (2.0 * h)
    return grad


# --------------------------------------------------------------------- NormPotential


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize(("r", "s"), GRID)
def test_norm_potential_value_is_k_norm_power(rng: np.random.Generator, r: float, s: float, n: int) -> None:
    k = 1.7
    pot = NormPotential(k, r, s)
    for scale in (1e-3, 1.0, 50.0):
        sigma = scale * rng.standard_normal(n)
        expected = k * np.linalg.norm(sigma, s) ** r
        assert pot.value(sigma) == pytest.approx(expected, rel=1e-13)


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize(("r", "s"), GRID)
def test_norm_potential_gradient_matches_finite_differences(
    rng: np.random.Generator, r: float, s: float, n: int
) -> None:
    pot = NormPotential(2.3, r, s)
    for _ in range(3):
        sigma = _away_from_kinks(rng, n, s)
        grad = pot.gradient(sigma)
        fd = _central_fd(pot.value, sigma, 1e-6)
        np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-7 * np.linalg.norm(grad))


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize(("r", "s"), GRID)
def test_norm_potential_euler_identity(rng: np.random.Generator, r: float, s: float, n: int) -> None:
    """U is positively homogeneous of degree r, so grad U . sigma = r U (subgradients too)."""
    pot = NormPotential(0.9, r, s)
    for scale in (1e-6, 1.0, 1e3):
        sigma = scale * rng.standard_normal(n)
        assert pot.gradient(sigma) @ sigma == pytest.approx(r * pot.value(sigma), rel=1e-12)


@pytest.mark.parametrize(("r", "s"), GRID)
def test_norm_potential_gradient_at_zero_is_zero(r: float, s: float) -> None:
    pot = NormPotential(3.0, r, s)
    for n in SIZES:
        grad = pot.gradient(np.zeros(n))
        assert grad.shape == (n,)
        assert np.all(np.isfinite(grad))
        assert np.array_equal(grad, np.zeros(n))
        assert pot.value(np.zeros(n)) == 0.0


def _tiny_sigmas(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    subnormal = np.zeros(n)
    subnormal[0] = 5e-324
    subnormal[-1] = -5e-324
    mixed = np.where(rng.random(n) < 0.5, 5e-324, 1e-323) * rng.choice([-1.0, 1.0], n)
    return [1e-300 * rng.standard_normal(n), 1e-200 * rng.standard_normal(n), subnormal, mixed]


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize(("r", "s"), GRID)
def test_norm_potential_tiny_sigma_is_finite(rng: np.random.Generator, r: float, s: float, n: int) -> None:
    pot = NormPotential(1.5, r, s)
    for sigma in _tiny_sigmas(rng, n):
        grad = pot.gradient(sigma)
        value = pot.value(sigma)
        assert np.all(np.isfinite(grad)), sigma
        assert np.isfinite(value) and value >= 0.0
        if r == 1.0:
            # Degree-0 homogeneous gradient: same as at unit scale, nonzero.
            np.testing.assert_allclose(grad, pot.gradient(sigma / np.max(np.abs(sigma))), rtol=1e-12)


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize("k", [0.3, 1.0, 12.5])
def test_norm_potential_r1_s2_gradient_is_k_times_unit_direction(rng: np.random.Generator, k: float, n: int) -> None:
    pot = NormPotential(k, 1.0, 2.0)
    sigmas = _tiny_sigmas(rng, n) + [rng.standard_normal(n), 1e5 * rng.standard_normal(n)]
    for sigma in sigmas:
        grad = pot.gradient(sigma)
        assert np.linalg.norm(grad) == pytest.approx(k, rel=1e-12), sigma
        # Parallel to sigma, same orientation.
        assert np.all(np.sign(grad) == np.sign(sigma))


@pytest.mark.parametrize("r", R_GRID)
def test_norm_potential_inf_norm_ties_average_the_subgradient(r: float) -> None:
    k = 2.0
    pot = NormPotential(k, r, np.inf)
    sigma = np.array([0.5, -2.0, 2.0, 1.0, -2.0, 0.0])
    grad = pot.gradient(sigma)
    ties = np.abs(sigma) == 2.0
    coef = k * r * 2.0 ** (r - 1.0)
    expected = np.where(ties, coef * np.sign(sigma) / ties.sum(), 0.0)
    np.testing.assert_allclose(grad, expected, rtol=1e-14)
    assert np.all(grad[~ties] == 0.0)
    assert grad @ sigma == pytest.approx(r * pot.value(sigma), rel=1e-14)
    assert pot.value(sigma) == pytest.approx(k * 2.0**r, rel=1e-14)


@pytest.mark.parametrize("n", [2, 7])
@pytest.mark.parametrize("r", R_GRID)
def test_norm_potential_inf_norm_all_tied(rng: np.random.Generator, r: float, n: int) -> None:
    pot = NormPotential(1.0, r, np.inf)
    sigma = 0.7 * rng.choice([-1.0, 1.0], n)
    grad = pot.gradient(sigma)
    np.testing.assert_allclose(np.abs(grad), r * 0.7 ** (r - 1.0) / n, rtol=1e-14)
    assert grad @ sigma == pytest.approx(r * pot.value(sigma), rel=1e-14)


@pytest.mark.parametrize("r", R_GRID)
@pytest.mark.parametrize("k", [0.5, 4.0])
def test_norm_potential_s2_satisfies_asm_U_exactly(rng: np.random.Generator, k: float, r: float) -> None:
    """Assumption asm_U: ||grad U|| >= c U^rho, rho = (r-1)/r; for s = 2 the ratio is constant."""
    rho = (r - 1.0) / r
    assert rho < 0.5
    pot = NormPotential(k, r, 2.0)
    expected = k * r / k**rho
    for scale in np.logspace(-8, 3, 23):
        for n in SIZES:
            sigma = scale * rng.standard_normal(n)
            ratio = np.linalg.norm(pot.gradient(sigma)) / pot.value(sigma) ** rho
            assert ratio == pytest.approx(expected, rel=1e-10)


@pytest.mark.parametrize(("r", "s"), GRID)
def test_norm_potential_asm_U_bounded_below(rng: np.random.Generator, r: float, s: float) -> None:
    """For every norm the asm_U ratio stays above a positive constant over many scales."""
    rho = (r - 1.0) / r
    pot = NormPotential(1.3, r, s)
    ratio_list: list[float] = []
    for scale in np.logspace(-8, 3, 23):
        for n in SIZES:
            sigma = scale * rng.standard_normal(n)
            ratio_list.append(np.linalg.norm(pot.gradient(sigma)) / pot.value(sigma) ** rho)
    ratios = np.asarray(ratio_list)
    assert np.all(np.isfinite(ratios))
    # Norm equivalence on R^7 bounds the ratio below; 1e-2 is far below the true bound.
    assert ratios.min() > 1e-2
    # The ratio depends on the direction only (degree-0 homogeneous), so it does not decay.
    assert ratios.max() / ratios.min() < 1e2


# --------------------------------------------------------------------- L1L2Potential


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize(("alpha", "beta"), [(0.1, 1.0), (1.0, 0.1), (2.5, 3.0)])
def test_l1l2_potential_closed_form(rng: np.random.Generator, alpha: float, beta: float, n: int) -> None:
    pot = L1L2Potential(alpha, beta)
    for scale in (1e-4, 1.0, 30.0):
        sigma = scale * rng.standard_normal(n)
        value = alpha * np.sum(np.abs(sigma)) + 0.5 * beta * sigma @ sigma
        assert pot.value(sigma) == pytest.approx(value, rel=1e-13)
        np.testing.assert_allclose(pot.gradient(sigma), alpha * np.sign(sigma) + beta * sigma, rtol=1e-14)


@pytest.mark.parametrize("n", SIZES)
def test_l1l2_potential_gradient_matches_finite_differences(rng: np.random.Generator, n: int) -> None:
    pot = L1L2Potential(0.7, 1.9)
    sigma = _away_from_kinks(rng, n, 2.0)
    np.testing.assert_allclose(pot.gradient(sigma), _central_fd(pot.value, sigma, 1e-6), rtol=1e-6)


def test_l1l2_potential_zero_subgradient_at_origin() -> None:
    pot = L1L2Potential(1.0, 2.0)
    assert np.array_equal(pot.gradient(np.zeros(4)), np.zeros(4))
    assert pot.value(np.zeros(4)) == 0.0
    # Componentwise: a zero component has zero subgradient.
    np.testing.assert_allclose(pot.gradient(np.array([0.0, 1.0])), [0.0, 3.0])


# ---------------------------------------------------------------- QuadraticPotential


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize("k", [0.2, 1.0, 7.0])
def test_quadratic_potential(rng: np.random.Generator, k: float, n: int) -> None:
    pot = QuadraticPotential(k)
    sigma = rng.standard_normal(n)
    np.testing.assert_allclose(pot.gradient(sigma), k * sigma, rtol=1e-15)
    assert pot.value(sigma) == pytest.approx(0.5 * k * sigma @ sigma, rel=1e-14)
    np.testing.assert_allclose(pot.gradient(sigma), _central_fd(pot.value, sigma, 1e-5), rtol=1e-7)
    assert pot.is_smooth


def test_gradient_accepts_lists_and_ints() -> None:
    np.testing.assert_allclose(QuadraticPotential(2.0).gradient([1, -2]), [2.0, -4.0])  # type: ignore[arg-type]
    np.testing.assert_allclose(NormPotential(1.0, 1.0, 2.0).gradient([3, 4]), [0.6, 0.8])  # type: ignore[arg-type]


# ------------------------------------------------------------------------ errors


@pytest.mark.parametrize("k", [0.0, -1.0, np.nan, np.inf])
def test_norm_potential_rejects_bad_k(k: float) -> None:
    with pytest.raises(ParameterError, match=r"NormPotential needs k > 0 \(Assumption asm_U\)"):
        NormPotential(k, 1.0, 2.0)


@pytest.mark.parametrize("r", [0.5, 0.999, 2.0, 2.5, np.nan])
def test_norm_potential_rejects_bad_r(r: float) -> None:
    with pytest.raises(ParameterError, match=r"NormPotential needs 1 <= r < 2 .*rho = \(r-1\)/r < 1/2"):
        NormPotential(1.0, r, 2.0)


@pytest.mark.parametrize("s", [0.5, 0.0, -np.inf, np.nan])
def test_norm_potential_rejects_bad_s(s: float) -> None:
    with pytest.raises(ParameterError, match=r"NormPotential needs s >= 1 \(a norm\)"):
        NormPotential(1.0, 1.5, s)


@pytest.mark.parametrize(("alpha", "beta"), [(0.0, 1.0), (-1.0, 1.0), (1.0, 0.0), (1.0, -2.0), (np.nan, 1.0)])
def test_l1l2_potential_rejects_bad_parameters(alpha: float, beta: float) -> None:
    with pytest.raises(ParameterError, match=r"L1L2Potential needs alpha > 0 and beta > 0"):
        L1L2Potential(alpha, beta)


@pytest.mark.parametrize("k", [0.0, -3.0, np.nan])
def test_quadratic_potential_rejects_bad_k(k: float) -> None:
    with pytest.raises(ParameterError, match=r"QuadraticPotential needs k > 0"):
        QuadraticPotential(k)


def test_parameter_error_is_a_value_error() -> None:
    with pytest.raises(ValueError, match="NormPotential needs k > 0"):
        NormPotential(-1.0)
    assert issubclass(ParameterError, pbsmc_robot.exceptions.PbsmcError)


@pytest.mark.parametrize(
    "pot", [NormPotential(1.0, 1.5, 2.0), L1L2Potential(1.0, 1.0), QuadraticPotential(1.0)], ids=repr
)
@pytest.mark.parametrize("method", ["gradient", "value"])
def test_two_dimensional_sigma_raises_dimension_error(pot: pbsmc_robot.potentials.Potential, method: str) -> None:
    with pytest.raises(DimensionError, match=r"sigma must have shape \(n,\), got \(2, 3\)"):
        getattr(pot, method)(np.ones((2, 3)))
